"""Metrics, results files and the figures of each paper."""

from rehab_drake.analysis.results import Results

__all__ = ["Results"]

"""Offline fitting: reversible-DMP weights and Gaussian Mixture Regression."""

from rehab_drake.learning.gmr import GmrModel, fit_gmr
from rehab_drake.learning.rdmp import RdmpModel, fit_rdmp

__all__ = ["GmrModel", "RdmpModel", "fit_gmr", "fit_rdmp"]

"""Headless test set-up: matplotlib without a display."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

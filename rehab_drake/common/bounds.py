"""The upper bounds of the command line's counts and durations, in one light module: the
command line checks them before it imports the experiments (a bad value fails in
milliseconds, not after seconds of imports), and the functions that take them check the
same bounds again for callers from Python."""

__all__ = ["MAX_PATIENTS", "MAX_SHOW_DURATION"]

#: The most virtual patients one sweep takes (``rehab-drake sweep --patients``): its tasks
#: are built (each scenario loaded and checked) before anything runs, about 1 ms each, and a
#: study of 10,000 patients is weeks of runs on a laptop and hours on a cluster.
MAX_PATIENTS = 10_000

#: The longest tour ``rehab-drake show --duration`` records, s (30 frames a second, every
#: frame kept in memory until the file is written).
MAX_SHOW_DURATION = 3600.0

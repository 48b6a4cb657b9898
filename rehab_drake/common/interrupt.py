"""What every run does to survive an interrupt: the output folder checked before any
simulation, and SIGTERM turned into an exception the run can save its logs on.

``CheckOutputFolder`` fails in milliseconds, before a run starts, where a run would
otherwise fail at its first save, minutes in. ``SaveOnInterrupt`` makes SIGTERM (a
scheduler's or ``kill``'s stop) raise ``Terminated``, a KeyboardInterrupt, inside whatever
Python code runs next, so the same ``except BaseException`` that saves the partial results
of a Ctrl-C saves them on a SIGTERM too; the command line exits 128 + the signal's number
(130 for SIGINT, 143 for SIGTERM).

Python runs a signal handler between two bytecodes: a simulation stepping only C++ systems
would not see it until it returns, but every experiment's diagram holds Python systems
called at each control step, so the exception comes within one step.
"""

import contextlib
import os
import signal
import tempfile
import threading
from pathlib import Path

__all__ = ["CheckOutputFolder", "ExitStatus", "SaveOnInterrupt", "Terminated"]


class Terminated(KeyboardInterrupt):
    """SIGTERM (or another stopping signal) received during a ``SaveOnInterrupt`` block.

    Attributes:
        signum: the signal's number (``signal.SIGTERM``).
    """

    def __init__(self, signum: int):
        super().__init__(f"terminated by {signal.Signals(signum).name}")
        self.signum = int(signum)


def ExitStatus(error: BaseException) -> int:
    """The command line's exit status for an interrupt: 128 + the signal (130: SIGINT)."""
    return 128 + int(getattr(error, "signum", signal.SIGINT))


@contextlib.contextmanager
def SaveOnInterrupt():
    """Within the block SIGTERM raises ``Terminated`` (a KeyboardInterrupt); the previous
    handler comes back after it. Outside the main thread (where Python cannot set a
    handler, e.g. in a Dask worker's thread) the block runs unchanged."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Terminated(signum)

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def CheckOutputFolder(path, option: str = "--out", create: bool = True) -> Path:
    """``path`` as a Path once it is a writable folder (created with its parents when
    missing); otherwise a ValueError naming ``option`` and why: an existing file, a parent
    that is a file, no permission. With ``create`` False nothing is created: the nearest
    existing folder on the way must be writable (the command line's first check, before
    it imports the experiments)."""
    path = Path(path)
    for parent in [path, *path.parents]:
        if parent.exists():
            if not parent.is_dir():
                raise ValueError(f"{option} must be a folder; {str(parent)!r} is a file")
            if not create:
                if not os.access(parent, os.W_OK | os.X_OK):
                    raise ValueError(f"{option} must be a writable folder; {str(parent)!r} is not writable")
                return path
            break
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(
            f"{option} must be a folder that can be created; {str(path)!r}: {e.strerror}"
        ) from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise ValueError(f"{option} must be a writable folder; {str(path)!r} is not writable")
    try:  # what os.access cannot see (a read-only mount, an ACL)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as e:
        raise ValueError(f"{option} must be a writable folder; {str(path)!r}: {e.strerror}") from None
    return path

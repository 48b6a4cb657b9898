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
import sys
import tempfile
import threading
from pathlib import Path

__all__ = ["CheckOutputFolder", "DeferInterrupts", "ExitStatus", "SaveOnInterrupt", "Terminated"]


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


_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: Shared by nested ``SaveOnInterrupt`` blocks: how deep, and whether one has raised (then
#: every block ignores further signals until the outermost ends).
_STATE = {"depth": 0, "raised": False}


def _Raise(signum: int):
    raise KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)


@contextlib.contextmanager
def SaveOnInterrupt():
    """Within the block SIGTERM raises ``Terminated`` and SIGINT KeyboardInterrupt, once:
    after the first, further SIGINTs and SIGTERMs are noted on stderr and ignored, so the
    saving of what was logged that the first one starts is not cut short by a second
    Ctrl-C. The previous handlers come back after the block. Outside the main thread
    (where Python cannot set a handler, e.g. in a Dask worker's thread) the block runs
    unchanged."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        if _STATE["raised"]:
            sys.stderr.write("rehab-drake: saving what was logged; the run ends when it is saved\n")
            return
        _STATE["raised"] = True
        _Raise(signum)

    previous = {s: signal.signal(s, handler) for s in _SIGNALS}
    _STATE["depth"] += 1
    try:
        yield
    finally:
        _STATE["depth"] -= 1
        if not _STATE["depth"]:
            _STATE["raised"] = False  # the outermost block is done: the next run starts afresh
        for s, h in previous.items():
            signal.signal(s, h)


@contextlib.contextmanager
def DeferInterrupts(reraise: bool = True):
    """Within the block SIGINT and SIGTERM wait: a save it protects is not cut short. With
    ``reraise`` the first one that came is raised when the block ends (as
    ``SaveOnInterrupt`` would have raised it); without, it is dropped (the block runs while
    an interrupt is already being handled). Outside the main thread the block runs
    unchanged."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    came = []
    previous = {s: signal.signal(s, lambda signum, frame: came.append(signum)) for s in _SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    if came and reraise:
        _Raise(came[0])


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

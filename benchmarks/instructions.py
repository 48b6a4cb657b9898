"""Instruction counts of simulation phases, from valgrind's callgrind: the load-immune peer of
the wall-clock figures on a machine whose timings swing by 2x within minutes.

A benchmark runs a child copy of itself under ``valgrind --tool=callgrind`` (``RunCounted``);
the child marks each phase it wants counted with ``Mark(tag)`` before and after it (a dump
requested through ``callgrind_control``, which holds the child until the dump is written),
and the parent reads the instructions executed between consecutive marks. The same program
with the same inputs gives the same counts whatever else the machine is doing (within about
0.2 % between two copies of one phase in one run, measured). OpenBLAS's worker threads are
held to one: their busy-waiting adds billions of instructions that vary from run to run.

Counts are not seconds: a C++ instruction and a Python bytecode's share cost differently,
but two versions of the same diagram compare fairly. Needs valgrind and callgrind_control on
PATH (``Available()``)."""

import os
import re
import shutil
import subprocess
import sys
import tempfile


def Available() -> bool:
    """valgrind and callgrind_control on PATH."""
    return shutil.which("valgrind") is not None and shutil.which("callgrind_control") is not None


def Mark(tag: str) -> None:
    """In the child: closes the phase counted so far and opens the next, named ``tag``
    (a dump of the counts since the last mark). Does nothing outside callgrind."""
    if os.environ.get("REHAB_DRAKE_CALLGRIND") != "1":
        return
    subprocess.run(["callgrind_control", "--dump=" + tag, str(os.getpid())], capture_output=True, check=True)


def RunCounted(argv) -> dict:
    """Runs ``python argv...`` under callgrind; returns {tag: instructions executed from the
    mark before it to the mark ``tag``}, in the order of the marks."""
    if not Available():
        raise RuntimeError("instruction counts need valgrind and callgrind_control on PATH")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "callgrind.out")
        env = dict(os.environ, REHAB_DRAKE_CALLGRIND="1", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
        cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, *argv]
        done = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"the counted child failed ({done.returncode}):\n{done.stderr[-2000:]}")
        counts = {}
        dumps = sorted(
            (f for f in os.listdir(tmp) if re.fullmatch(r"callgrind\.out\.\d+", f)),
            key=lambda f: int(f.rsplit(".", 1)[1]),
        )
        for name in dumps:
            tag = total = None
            with open(os.path.join(tmp, name)) as f:
                for line in f:
                    if line.startswith("desc: Trigger: "):  # "dump <tag>" for a Mark
                        tag = line.split(":", 2)[2].strip().removeprefix("dump ")
                    elif line.startswith("summary:") or line.startswith("totals:"):
                        total = int(line.split()[1])
                        break
            counts[tag] = total
        return counts

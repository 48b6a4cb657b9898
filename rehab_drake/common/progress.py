"""Progress of a long simulation on stderr."""

import sys


class Progress:
    """Progress over simulated time on stderr: a bar redrawn in place on a terminal;
    otherwise (logs) a line when the stage's simulation is under way (its first report)
    and one when it is done."""

    def __init__(self, label: str, duration: float, enabled: bool):
        self.label, self.duration, self.enabled = label, duration, enabled
        self.tty = enabled and sys.stderr.isatty()
        self.started = False

    def __call__(self, t: float):
        if not self.enabled:
            return
        frac = min(t / self.duration, 1.0)
        if self.tty:
            bar = "#" * int(30 * frac)
            sys.stderr.write(f"\r  {self.label:<28s} [{bar:<30s}] {t:6.1f}/{self.duration:.1f} s")
            if frac >= 1.0:
                sys.stderr.write("\n")
        elif frac >= 1.0:
            sys.stderr.write(f"  {self.label:<28s} done: {self.duration:.1f} s simulated\n")
        elif not self.started:
            sys.stderr.write(f"  {self.label:<28s} under way: {t:.1f} of {self.duration:.1f} s\n")
        self.started = True
        sys.stderr.flush()

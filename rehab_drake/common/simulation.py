"""What every experiment's run does around its diagram: log named signals at one period, and
advance a simulator to its end with a progress bar and an optional meshcat recording."""

import dataclasses as dc
import time

import numpy as np
from pydrake.systems.primitives import Multiplexer, VectorLogSink, ZeroOrderHold

from rehab_drake.common.progress import Progress
from rehab_drake.common.validation import check_time_step

__all__ = ["AddLoggers", "AddSignalLog", "MergedSignalLog", "SignalLog", "SimulateTo"]


@dc.dataclass
class SignalLog:
    """Named signals logged together (``AddSignalLog``): the sink and each signal's rows."""

    sink: VectorLogSink
    signals: dict  # name -> slice of the stacked vector

    def Read(self, root_context) -> tuple:
        """(times (N,), {name: (N, size) array}), each row paired with the time its signals
        were sampled.

        The signals are sampled by a ZeroOrderHold with the discrete updates at t_k, and the
        sink publishes at t_k before them, so its sample at t_k holds the hold's sample of
        t_(k-1) (measured on a time source: 0, 0, 0.01, 0.02 at t = 0, 0.01, 0.02, 0.03):
        the first row (the hold's initial zeros) is dropped and the times shifted back."""
        log = self.sink.FindLog(root_context)
        data, times = log.data(), log.sample_times()
        return times[:-1], {name: data[rows, 1:].T.copy() for name, rows in self.signals.items()}


@dc.dataclass
class MergedSignalLog:
    """SignalLogs of one period (``AddSignalLog``), e.g. a station's and its controller's,
    read as one: ``Read(root_context)`` gives (times, {name: array}) as a single SignalLog
    would, the names in ``order`` first (any other after them, in the logs' order)."""

    logs: tuple
    order: tuple = ()

    def Read(self, root_context) -> tuple:
        times, signals = None, {}
        for log in self.logs:
            t, part = log.Read(root_context)
            if times is None:
                times = t
            elif not np.array_equal(t, times):
                raise RuntimeError("the merged logs were sampled at different times")
            signals.update(part)
        rank = {name: k for k, name in enumerate(self.order)}
        return times, dict(sorted(signals.items(), key=lambda item: rank.get(item[0], len(rank))))


def AddSignalLog(builder, ports: dict, period: float, name: str = "signals") -> SignalLog:
    """Logs the output ports ``ports`` (name -> port) every ``period`` s: one Multiplexer, one
    ZeroOrderHold (each signal taken with the updates at t_k, the state at t_k as the
    controllers read it) and one VectorLogSink. A VectorLogSink alone on a plant's sampled
    output pairs the plant's next state with t_k."""
    check_time_step("period", period)
    if not ports:
        raise ValueError("ports must name at least one signal to log")
    sizes = [port.size() for port in ports.values()]
    stack = builder.AddNamedSystem(f"logged_{name}", Multiplexer(sizes))
    for i, port in enumerate(ports.values()):
        builder.Connect(port, stack.get_input_port(i))
    hold = builder.AddNamedSystem(f"sample_{name}", ZeroOrderHold(period, sum(sizes)))
    sink = builder.AddNamedSystem(f"log_{name}", VectorLogSink(sum(sizes), period))
    builder.Connect(stack.get_output_port(), hold.get_input_port())
    builder.Connect(hold.get_output_port(), sink.get_input_port())
    ends = np.cumsum([0] + sizes)
    signals = {n: slice(int(a), int(z)) for n, a, z in zip(ports, ends[:-1], ends[1:], strict=True)}
    return SignalLog(sink, signals)


def AddLoggers(builder, ports: dict, period: float) -> dict:
    """One VectorLogSink (``log_<name>``) every ``period`` s on each port of ``ports`` (name ->
    output port); returns the sinks by name. Each sink's sample at t_k holds what the port
    gave at t_k before the discrete updates there (a sampled plant output: the state of
    t_k; see ``AddSignalLog`` for signals that must pair with the updates' time)."""
    loggers = {}
    for name, port in ports.items():
        loggers[name] = builder.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), period))
        builder.Connect(port, loggers[name].get_input_port())
    return loggers


def SimulateTo(
    simulator, end: float, label: str = "", progress=False, meshcat=None, fps: float = 30.0
) -> float:
    """Initializes ``simulator`` and advances it to ``end`` s, one simulated second at a time
    with a progress bar (``progress``: a Progress, or a bool: on stderr when True, named
    ``label``), recording ``meshcat`` at ``fps`` when given. Returns the wall time, s."""
    root = simulator.get_context()
    bar = progress if isinstance(progress, Progress) else Progress(label, end, progress)
    if meshcat is not None:
        meshcat.StartRecording(frames_per_second=fps, set_visualizations_while_recording=False)
    start = time.perf_counter()
    simulator.Initialize()
    try:
        while root.get_time() < end - 1e-9:
            simulator.AdvanceTo(min(root.get_time() + 1.0, end))
            bar(root.get_time())
    finally:
        if meshcat is not None:
            meshcat.StopRecording()
    return time.perf_counter() - start

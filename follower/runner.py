"""The runner: simulate a built diagram with progress and Ctrl-C handling, then its metrics.

Every command (``follower run``, sweeps, teleop, notebooks) builds a :class:`Simulation`
(a Diagram plus its loggers, see ``diagrams/follow.py``) and hands it to :func:`simulate`;
:mod:`follower.run_output` writes the files. The runner knows nothing of scenes or of
which stacks the diagram holds.
"""

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from pydrake.systems.analysis import Simulator, SimulatorStatus

from follower.evaluation.metrics import compute_metrics
from follower.interrupts import interruptible
from follower.recording import Recording


@dataclass
class MetricSettings:
    """What :func:`~follower.evaluation.metrics.compute_metrics` needs to know of the run.

    Attributes:
        reference_distance_m: the follow reference d_ref [m].
        tracker_period_s: the tracker's update period [s] (None: the robot did not follow).
        tracker_offset_s: the tracker's first update [s].
        other_people: names of the people who are not the target (passers-by).
        footprint_radius_m: the robot's footprint radius (from its model) [m].
    """

    reference_distance_m: float = 1.0
    tracker_period_s: float | None = None
    tracker_offset_s: float = 0.0
    other_people: tuple[str, ...] = ()
    footprint_radius_m: float = 0.0


@dataclass
class Simulation:
    """A built diagram ready to run.

    Attributes:
        diagram: the root Diagram.
        loggers: channel name -> (VectorLogSink, field names) (see :meth:`log`).
        visualizer: a MeshcatVisualizer in the diagram, or None.
        metrics: how to compute the metrics of a run.
        meta: JSON-ready facts of the build for ``meta.json`` (robot geometry, derived
            parameters).
    """

    diagram: object = None
    loggers: dict[str, tuple[object, tuple[str, ...]]] = field(default_factory=dict)
    visualizer: object | None = None
    metrics: MetricSettings = field(default_factory=MetricSettings)
    meta: dict = field(default_factory=dict)

    def log(self, builder, port, name: str, fields, period_s: float) -> None:
        """Adds a ``LogVectorOutput`` of ``port`` to ``builder`` as channel ``name``."""
        from pydrake.systems.primitives import LogVectorOutput

        logger = LogVectorOutput(port, builder, period_s)
        logger.set_name(f"log_{name}")
        fields = tuple(fields)
        if len(fields) != port.size():
            raise ValueError(f"channel {name}: {len(fields)} field names for a port of size "
                             f"{port.size()}")
        self.loggers[name] = (logger, fields)

    def recording(self, root_context) -> Recording:
        """Every logger's data so far, as a :class:`Recording`."""
        recording = Recording()
        for name, (logger, fields) in self.loggers.items():
            log = logger.FindLog(root_context)
            recording.add(name, log.sample_times(), log.data().T, fields)
        return recording


@dataclass
class RunResult:
    """Outcome of :func:`simulate`.

    Attributes:
        recording: every channel, up to where the run stopped.
        metrics: :func:`~follower.evaluation.metrics.compute_metrics` of the recording.
        completed: False if interrupted (Ctrl-C) or stopped by an error.
        sim_time_s: simulated time reached [s].
        wall_time_s: wall-clock time of the simulation [s].
    """

    recording: Recording
    metrics: dict
    completed: bool
    sim_time_s: float
    wall_time_s: float


class Progress:
    """A one-line progress bar on a terminal (silent when stderr is not a TTY)."""

    def __init__(self, total_s: float, enabled: bool, stream=None):
        self._total = total_s
        self._stream = stream or sys.stderr
        self._enabled = enabled and self._stream.isatty()
        self._start = time.perf_counter()

    def update(self, sim_s: float) -> None:
        if not self._enabled:
            return
        frac = min(1.0, sim_s / self._total) if self._total > 0 else 1.0
        wall = time.perf_counter() - self._start
        bar = "#" * int(30 * frac)
        rtf = sim_s / wall if wall > 0 else 0.0
        self._stream.write(f"\r[{bar:<30}] {sim_s:6.1f}/{self._total:.1f} s sim"
                           f"  {rtf:5.1f}x real time")
        self._stream.flush()

    def close(self) -> None:
        if self._enabled:
            self._stream.write("\n")


def simulate(sim: Simulation, *, duration_s: float, record_html: bool = False,
             live_view: bool = False,
             progress: bool = False, chunk_s: float = 0.5, realtime_rate: float = 0.0,
             on_initialized: Callable[[], None] | None = None,
             on_interrupt: Callable[[RunResult], None] | None = None) -> RunResult:
    """Runs ``sim`` for ``duration_s``; Ctrl-C or an error keeps what ran so far.

    Args:
        sim: the built diagram.
        duration_s: simulated time [s].
        record_html: record the visualizer's frames for a ``StaticHtml`` replay.
        live_view: while recording, keep publishing to the live Meshcat page too (off, a
            recording run sends nothing to the browser).
        progress: a progress bar on stderr (for runs longer than 3 s, on a terminal).
        chunk_s: simulated time between progress updates (and interrupt checks) [s].
        realtime_rate: 0 = as fast as possible; 1 = real time (teleoperation).
        on_initialized: called after ``Simulator.Initialize`` (e.g. to frame the Meshcat
            view, which the visualizer resets when it initializes).
        on_interrupt: called with the partial result before a KeyboardInterrupt or an error
            is re-raised (e.g. to write what ran so far). Under
            :func:`follower.interrupts.signals_interrupt`, SIGTERM and SIGHUP interrupt the
            run like Ctrl-C (:class:`follower.interrupts.Interrupted`, a KeyboardInterrupt),
            and only while it simulates: a signal during the build waits for the first
            step, one after the last step lets the outputs be written.

    A system that returns ``EventStatus.ReachedTermination`` (e.g. a Quit key) ends the run
    early; that run is complete (``completed`` True) at the time it ended.

    Returns:
        the result (``completed`` True).
    """
    simulator = Simulator(sim.diagram)
    simulator.set_target_realtime_rate(realtime_rate)
    context = simulator.get_mutable_context()
    if sim.visualizer is not None and record_html:
        sim.visualizer.StartRecording(live_view)
    bar = Progress(duration_s, progress and duration_s > 3.0)
    start = time.perf_counter()
    completed = False
    error: BaseException | None = None
    simulator.Initialize()
    if on_initialized is not None:
        on_initialized()
    try:
        with interruptible():  # SIGTERM / SIGHUP too, under signals_interrupt
            t = 0.0
            while t < duration_s - 1e-9:
                t = min(duration_s, t + chunk_s)
                status = simulator.AdvanceTo(t)
                bar.update(context.get_time())
                if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
                    break
        completed = True
    except KeyboardInterrupt as interrupt:
        error = interrupt
    except Exception as exception:  # keep the partial recording, then re-raise
        error = exception
    finally:
        bar.close()
    wall = time.perf_counter() - start
    sim_time = context.get_time()
    recording = sim.recording(context)
    settings = sim.metrics
    metrics = compute_metrics(
        recording, sim_time_s=sim_time, wall_time_s=wall,
        reference_distance_m=settings.reference_distance_m,
        tracker_period_s=settings.tracker_period_s, tracker_offset_s=settings.tracker_offset_s,
        other_people=settings.other_people, footprint_radius_m=settings.footprint_radius_m)
    if sim.visualizer is not None and record_html:
        sim.visualizer.StopRecording()
        sim.visualizer.PublishRecording()
    result = RunResult(recording=recording, metrics=metrics, completed=completed,
                       sim_time_s=sim_time, wall_time_s=wall)
    if error is not None:
        if on_interrupt is not None:
            on_interrupt(result)
        raise error
    return result


def make_meshcat():
    """Drake's Meshcat bound to localhost on a free port (never all interfaces)."""
    from pydrake.geometry import Meshcat, MeshcatParams

    params = MeshcatParams()
    params.host = "localhost"
    params.port = 0
    params.show_stats_plot = False
    return Meshcat(params)

"""Ziegler-Nichols tuning from a closed-loop experiment (SPEC §4.2, table 4.3): pure maths.

The ultimate-gain method: run the loop under proportional control only (I = D = 0), raise
``K_p`` until the error oscillates without decaying, and read off the *critical gain*
``K_pc`` and the *critical period* ``P_c`` of that oscillation. Three pieces, each usable on
its own:

1. :func:`analyze_oscillation`: is a sampled error signal's oscillation decaying,
   sustained or growing, and what is its period? The swings are found with a hysteresis
   ``delta`` (a wiggle smaller than ``delta`` is noise, not a swing), so the result does not
   depend on an offset or a slow drift of the signal. Over the last ``window_cycles`` cycles
   the half-swing amplitudes ``h_k`` (peak to trough, over two) are fitted by
   ``log h_k = a + b k``; one cycle (two half-swings) multiplies the amplitude by
   ``rho = exp(2 b)``::

       rho < 1 - tolerance          decaying (but sustained if the window's mean
                                    half-swing is at least the record's first one)
       rho > 1 + tolerance          growing
       otherwise                    sustained

   The exception: a loop with a saturation that is unstable at small amplitude grows from
   the excitation into a limit cycle, which it may approach from above; its window then
   shrinks a little, but towards a cycle larger than the first swing, not towards rest.

   A signal with fewer than two whole cycles of swings, or whose last swing ended more than
   ``settle_periods`` periods before the end of the record, has *settled* (decaying); one
   with NaN samples (the loop lost its measurement) is *lost* (not decaying).
   The period is the median time between alternate crossings of each swing's mid-level
   (halfway between its peak and trough, interpolated between samples) in the window: the
   median, so that a swing lost in noise does not lengthen it.

2. :func:`find_critical_gain`: a bracket ``[K_low, K_high]`` with a decaying oscillation at
   ``K_low`` (settled, or ``rho < 1 - tolerance``) and a sustained one (sustained, growing
   or lost) at ``K_high``, found by halving or doubling from a first guess, then narrowed by
   bisection until ``(K_high - K_low) / K_high <= rel_tol``. ``K_pc`` is reported as
   ``K_high``, the smallest gain seen to sustain an oscillation, and ``P_c`` as that
   oscillation's period. The split is at the edge ``rho = 1 - tolerance`` of "sustained",
   not at ``rho = 1``: a loop with a saturation (every real one: the PID's output limit,
   the drive's acceleration limit) settles above its critical gain into a limit cycle
   whose ``rho`` is 1 up to noise, so a split at 1 would wander into that plateau. The
   price on a linear loop is a small bias: near ``K_pc`` the amplitude ratio changes fast
   with the gain (for an integrator behind a delay ``rho ~ 1 + 3 (K / K_pc - 1)``), so
   ``K_pc`` comes out up to ``tolerance / 3`` low (1.7 % at the default 0.05). The
   experiment is a function ``kp -> (t [s], e)``: a closed-form plant in the tests, a Drake
   simulation in ``follower tune`` (``diagrams/tune.py``).

3. :func:`ziegler_nichols_classic`: the classic rule, in this project's PID units
   (:mod:`follower.control.pid`: ``V = Kp E + Ki sum(E dt) + Kd dE/dt``, so
   ``Ki = Kp / Ti`` [1/s] and ``Kd = Kp Td`` [s])::

       kind   Kp          Ti          Td          Ki = Kp/Ti        Kd = Kp Td
       P      0.5  K_pc   -           -           0                 0
       PI     0.45 K_pc   P_c / 1.2   -           0.54 K_pc / P_c   0
       PD     0.8  K_pc   -           P_c / 8     0                 0.1   K_pc P_c
       PID    0.6  K_pc   P_c / 2     P_c / 8     1.2  K_pc / P_c   0.075 K_pc P_c

   The thesis's table 4.3 writes its Ki and Kd columns with ``K_pc`` where the classic
   rule has ``K_p`` (PI: ``Ki = 1.2 K_pc dt / P_c``, i.e. ``K_pc / T_i``; PD and PID:
   ``Kd = K_pc P_c / (8 dt)``, i.e. ``K_pc T_d``; PID: ``Ki = 2 K_pc dt / P_c``), so its
   integral and derivative gains are larger than the classic ones by ``1 / 0.45``,
   ``1 / 0.8`` and ``1 / 0.6``. :func:`thesis_table_4_3` gives them, for comparison, through
   :func:`follower.control.pid.ziegler_nichols`.

Pure module: numpy only, no pydrake.
"""

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from follower.control.pid import ziegler_nichols as _thesis_ziegler_nichols

DECAYING = "decaying"
SUSTAINED = "sustained"
GROWING = "growing"
SETTLED = "settled"  # no oscillation left to measure: counts as decaying
LOST = "lost"  # the loop lost its measurement (NaN samples): counts as not decaying
KINDS = ("P", "PI", "PD", "PID")


@dataclass(frozen=True)
class Oscillation:
    """What :func:`analyze_oscillation` found in a signal.

    Attributes:
        verdict: ``"decaying"``, ``"sustained"``, ``"growing"``, ``"settled"`` or
            ``"lost"``.
        ratio_per_cycle: rho, the amplitude factor over one cycle (NaN if settled).
        period_s: median period of the window's cycles [s] (NaN if settled).
        amplitude: the last half-swing (peak to trough over two) [signal units] (0 if none).
        cycles: whole cycles in the analysed window.
    """

    verdict: str
    ratio_per_cycle: float = math.nan
    period_s: float = math.nan
    amplitude: float = 0.0
    cycles: int = 0

    @property
    def sustained(self) -> bool:
        """True if the oscillation does not decay: sustained, growing, or lost."""
        return self.verdict in (SUSTAINED, GROWING, LOST)


def _swing_indices(e: np.ndarray, delta: float) -> list[int]:
    """Indices of the alternating extrema of ``e`` (finite samples), hysteresis ``delta``."""
    out: list[int] = []
    hi_i = lo_i = 0
    looking = 0  # +1: after a trough, looking for a peak; -1: for a trough; 0: either
    for i in range(1, len(e)):
        if e[i] > e[hi_i]:
            hi_i = i
        if e[i] < e[lo_i]:
            lo_i = i
        if looking >= 0 and e[hi_i] - e[i] > delta:
            out.append(hi_i)
            looking, lo_i = -1, i
        elif looking <= 0 and e[i] - e[lo_i] > delta:
            out.append(lo_i)
            looking, hi_i = 1, i
    return out


def _check_signal(t, e, delta: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    if t.shape != e.shape or t.ndim != 1:
        raise ValueError(f"t and e must be 1-D of one length, got {t.shape} and {e.shape}")
    if not (math.isfinite(delta) and delta > 0):
        raise ValueError(f"delta must be > 0, got {delta}")
    return t, e


def swing_extrema(t: Sequence[float], e: Sequence[float],
                  delta: float) -> tuple[np.ndarray, np.ndarray]:
    """Alternating peaks and troughs of ``e``, each at least ``delta`` from the last one.

    A running extremum is confirmed once the signal has come back from it by more than
    ``delta`` (a peak detector with hysteresis), so noise smaller than ``delta`` makes no
    swing; the first sample is the first extremum once the signal has left it by more than
    ``delta``. NaN samples are skipped. Returns (times [s], values) of the confirmed
    extrema, alternating by construction.
    """
    t, e = _check_signal(t, e, delta)
    finite = np.isfinite(e)
    t, e = t[finite], e[finite]
    idx = _swing_indices(e, delta)
    return t[idx], e[idx]


def _mid_crossing(t: np.ndarray, e: np.ndarray, i: int, j: int) -> float:
    """Time at which ``e`` first crosses the level halfway between its extrema at ``i`` and
    ``j > i``, linearly interpolated between samples."""
    level = 0.5 * (e[i] + e[j])
    sign = np.sign(e[j] - e[i])
    k = i + int(np.argmax(sign * (e[i:j + 1] - level) >= 0))  # first sample past the level
    if k == i:
        return float(t[i])
    e0, e1 = e[k - 1], e[k]
    return float(t[k - 1] + (level - e0) / (e1 - e0) * (t[k] - t[k - 1]))


def analyze_oscillation(t: Sequence[float], e: Sequence[float], *, delta: float,
                        window_cycles: int = 3, tolerance: float = 0.05,
                        settle_periods: float = 1.5) -> Oscillation:
    """Classifies the oscillation of ``e(t)`` over its last ``window_cycles`` cycles.

    The period is the median time between alternate crossings of the mid-level of each
    swing (halfway between its peak and its trough), interpolated between samples, so it is
    not quantised to the sample period, and a swing lost in noise does not lengthen it.

    Args:
        t: sample times [s], increasing.
        e: the error signal; NaN samples mean the loop lost its measurement there (e.g.
            the marker left the camera's view): verdict ``"lost"``, not decaying.
        delta: hysteresis of a swing (above the signal's noise) [signal units].
        window_cycles: whole cycles judged, the last ones of the record (>= 1).
        tolerance: rho within 1 +- this counts as sustained.
        settle_periods: a record whose last extremum is more than this many periods before
            its end has settled.
    """
    if window_cycles < 1:
        raise ValueError(f"window_cycles must be >= 1, got {window_cycles}")
    if not (math.isfinite(tolerance) and 0 < tolerance < 1):
        raise ValueError(f"tolerance must be in (0, 1), got {tolerance}")
    t_arr, e_arr = _check_signal(t, e, delta)
    if np.any(np.isnan(e_arr)):
        return Oscillation(LOST)
    idx = _swing_indices(e_arr, delta)
    swings = np.abs(np.diff(e_arr[idx])) / 2.0  # half-swings h_k
    if len(swings) < 4:  # fewer than two whole cycles
        return Oscillation(SETTLED, amplitude=float(swings[-1]) if len(swings) else 0.0)
    n = min(len(swings), 2 * window_cycles)
    h = swings[-n:]
    window = idx[-(n + 1):]
    crossings = np.array([_mid_crossing(t_arr, e_arr, i, j)
                          for i, j in zip(window[:-1], window[1:], strict=True)])
    period = float(np.median(crossings[2:] - crossings[:-2]))
    if t_arr[-1] - t_arr[idx[-1]] > settle_periods * period:
        return Oscillation(SETTLED, period_s=period, amplitude=float(h[-1]), cycles=n // 2)
    slope = float(np.polyfit(np.arange(n, dtype=float), np.log(h), 1)[0])
    rho = math.exp(2.0 * slope)
    if rho < 1.0 - tolerance and np.mean(h) < swings[0]:
        verdict = DECAYING
    elif rho < 1.0 - tolerance:  # grown past the excitation, settling onto a limit cycle
        verdict = SUSTAINED
    elif rho > 1.0 + tolerance:
        verdict = GROWING
    else:
        verdict = SUSTAINED
    return Oscillation(verdict, ratio_per_cycle=rho, period_s=period, amplitude=float(h[-1]),
                       cycles=n // 2)


@dataclass(frozen=True)
class Trial:
    """One experiment of the search: the gain and what its error signal did."""

    kp: float
    oscillation: Oscillation

    def to_dict(self) -> dict:
        return {"kp": self.kp, **asdict(self.oscillation)}


@dataclass(frozen=True)
class CriticalGain:
    """Result of :func:`find_critical_gain`.

    Attributes:
        critical_gain: K_pc, the smallest gain seen to sustain an oscillation (K_high).
        critical_period_s: P_c, the period of the oscillation at K_pc [s]; if that trial
            has none (its measurement was lost), the period of the trial nearest K_pc (in
            log gain) that has one; NaN if none has.
        period_kp: the gain of the trial ``critical_period_s`` comes from (NaN if none).
        bracket: (K_low, K_high): decaying at K_low, not decaying at K_high.
        trials: every experiment, in the order run.
    """

    critical_gain: float
    critical_period_s: float
    period_kp: float
    bracket: tuple[float, float]
    trials: tuple[Trial, ...] = field(default_factory=tuple)


class CriticalGainNotFound(RuntimeError):
    """No bracket: the loop never oscillated below ``kp_max``, or always did above ``kp_min``."""


def find_critical_gain(experiment: Callable[[float], tuple[Sequence[float], Sequence[float]]],
                       *, kp_start: float, delta: float, rel_tol: float = 0.02,
                       kp_min: float = 1e-3, kp_max: float = 1e3, window_cycles: int = 3,
                       tolerance: float = 0.05, settle_periods: float = 1.5,
                       max_trials: int = 40,
                       on_trial: Callable[[Trial], None] | None = None) -> CriticalGain:
    """Bisection on ``K_p`` for the critical gain of a loop under P control.

    Args:
        experiment: ``kp -> (t [s], e)``, the loop's error signal under P control with gain
            ``kp`` (deterministic: the same ``kp`` gives the same signal).
        kp_start: first gain tried; the bracket grows from it by factors of 2.
        delta: swing hysteresis of :func:`analyze_oscillation` [signal units].
        rel_tol: stop when ``(K_high - K_low) / K_high <= rel_tol``.
        kp_min, kp_max: the search gives up outside these.
        window_cycles, tolerance, settle_periods: as in :func:`analyze_oscillation`.
        max_trials: at most this many experiments.
        on_trial: called after each experiment (progress).

    Raises:
        CriticalGainNotFound: no sustained oscillation up to ``kp_max`` (or one already at
            ``kp_min``), or ``max_trials`` reached first.
    """
    if not (0 < kp_min <= kp_start <= kp_max and math.isfinite(kp_max)):
        raise ValueError(f"need 0 < kp_min <= kp_start <= kp_max, got {kp_min}, {kp_start}, "
                         f"{kp_max}")
    if not (math.isfinite(rel_tol) and 0 < rel_tol < 1):
        raise ValueError(f"rel_tol must be in (0, 1), got {rel_tol}")
    trials: list[Trial] = []

    def run(kp: float) -> Oscillation:
        if len(trials) >= max_trials:
            raise CriticalGainNotFound(f"no result within {max_trials} trials")
        t, e = experiment(kp)
        osc = analyze_oscillation(t, e, delta=delta, window_cycles=window_cycles,
                                  tolerance=tolerance, settle_periods=settle_periods)
        trials.append(Trial(kp, osc))
        if on_trial is not None:
            on_trial(trials[-1])
        return osc

    kp = kp_start
    osc = run(kp)
    low: float | None = None
    high: tuple[float, Oscillation] | None = None
    if osc.sustained:
        high = (kp, osc)
        while low is None:
            kp /= 2.0
            if kp < kp_min:
                raise CriticalGainNotFound(f"the loop oscillates already at Kp = {kp * 2:g}")
            osc = run(kp)
            if osc.sustained:
                high = (kp, osc)
            else:
                low = kp
    else:
        low = kp
        while high is None:
            kp *= 2.0
            if kp > kp_max:
                raise CriticalGainNotFound(f"no sustained oscillation up to Kp = {kp / 2:g}")
            osc = run(kp)
            if osc.sustained:
                high = (kp, osc)
            else:
                low = kp
    while (high[0] - low) / high[0] > rel_tol:
        kp = 0.5 * (low + high[0])
        osc = run(kp)
        if osc.sustained:
            high = (kp, osc)
        else:
            low = kp
    timed = [trial for trial in trials if math.isfinite(trial.oscillation.period_s)]
    nearest = min(timed, key=lambda trial: abs(math.log(trial.kp / high[0])), default=None)
    return CriticalGain(
        critical_gain=high[0],
        critical_period_s=nearest.oscillation.period_s if nearest else math.nan,
        period_kp=nearest.kp if nearest else math.nan, bracket=(low, high[0]),
        trials=tuple(trials))


@dataclass(frozen=True)
class ZnGains:
    """Gains of one Ziegler-Nichols controller kind, in :class:`~follower.control.pid.PidGains`
    units (Ki [1/s] and Kd [s] times the output-per-error unit of Kp).

    Attributes:
        kp, ki, kd: the PID gains.
        ti_s: integral time T_i [s] (inf: no integral).
        td_s: derivative time T_d [s] (0: no derivative).
    """

    kp: float
    ki: float
    kd: float
    ti_s: float
    td_s: float

    def to_dict(self) -> dict:
        return {"kp": self.kp, "ki": self.ki, "kd": self.kd,
                "ti_s": None if math.isinf(self.ti_s) else self.ti_s, "td_s": self.td_s}


def _check_critical(critical_gain: float, critical_period_s: float) -> None:
    for name, value in (("critical_gain", critical_gain),
                        ("critical_period_s", critical_period_s)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be > 0, got {value}")


def ziegler_nichols_classic(critical_gain: float, critical_period_s: float
                            ) -> dict[str, ZnGains]:
    """The classic Ziegler-Nichols gains for P, PI, PD and PID (see the module docstring).

    ``Ki = Kp / Ti`` and ``Kd = Kp Td``, with Kp the kind's own proportional gain (the
    thesis's table 4.3 uses K_pc there: :func:`thesis_table_4_3`).
    """
    _check_critical(critical_gain, critical_period_s)
    K, P = critical_gain, critical_period_s
    rules = {  # kind: (Kp / K_pc, Ti / P_c, Td / P_c)
        "P": (0.5, math.inf, 0.0),
        "PI": (0.45, 1.0 / 1.2, 0.0),
        "PD": (0.8, math.inf, 1.0 / 8.0),
        "PID": (0.6, 1.0 / 2.0, 1.0 / 8.0),
    }
    out = {}
    for kind, (kp_factor, ti_factor, td_factor) in rules.items():
        kp = kp_factor * K
        ti = ti_factor * P
        td = td_factor * P
        out[kind] = ZnGains(kp=kp, ki=kp / ti, kd=kp * td, ti_s=ti, td_s=td)
    return out


def thesis_table_4_3(critical_gain: float, critical_period_s: float,
                     dt: float) -> dict[str, ZnGains]:
    """The thesis's table 4.3 (K_pc in the Ki and Kd columns), in the same units as
    :func:`ziegler_nichols_classic`, via :func:`follower.control.pid.ziegler_nichols`
    (``dt``: the PID's period [s]; the thesis's discrete gains scale with it, these do not).
    """
    _check_critical(critical_gain, critical_period_s)
    out = {}
    for kind in KINDS:
        kp, ki, kd = _thesis_ziegler_nichols(kind, critical_gain, critical_period_s, dt)
        out[kind] = ZnGains(kp=kp, ki=ki, kd=kd, ti_s=kp / ki if ki > 0 else math.inf,
                            td_s=kd / kp)
    return out


__all__ = ["Oscillation", "Trial", "CriticalGain", "CriticalGainNotFound", "ZnGains",
           "swing_extrema", "analyze_oscillation", "find_critical_gain",
           "ziegler_nichols_classic", "thesis_table_4_3", "KINDS",
           "DECAYING", "SUSTAINED", "GROWING", "SETTLED", "LOST"]

"""``follower tune SCENE.yaml [--loop distance|bearing]``: critical gain, period, Ziegler-Nichols.

The ultimate-gain experiment (SPEC §4.2, table 4.3) on the scene's robot: its camera,
detector, tracker, planner, controller and drive as the scene sets them, in a *tuning copy*
of the scene where

* the world is emptied (no passers-by, no obstacles: the planner's way is always free and
  nothing but the loop moves) and the target (the person, or the leader robot) walks, or
  drives, straight along the robot's start heading at ``--speed`` (default 0.8 m/s) from
  t = 0, starting
  - distance loop: ``reference + --offset`` (default 0.2 m) straight ahead: a step of
    the distance error on top of a ramp;
  - bearing loop: at the reference distance ahead and ``--offset`` (default 0.05 m) to the
    left: a step of the bearing error of about 0.06 rad.

  Small steps, because both loops saturate early: the bearing PID's output limit
  (1.2 rad/s) at ``Kp |e| > 1.2`` (0.075 rad at Kp = 16), and the drive's acceleration
  limits (1.5 m/s^2, 6 rad/s^2) at ``Kp |e| w > a`` for an oscillation of frequency ``w``.
  A saturated loop oscillates in a relay-like limit cycle whose period is set by the
  limits (the bearing loop's: 1.0 s, ten control periods, against 0.8 s unsaturated). The
  distance loop has no linear range above its noise (the acceleration limit binds above
  ~0.02 m at its critical gain: a small oscillation of a few cm, which the range noise keeps
  up, appears from Kp ~ 8-12 on), so its K_pc and P_c are those of the large limit cycle
  (the robot surging +-0.3-0.6 m) it grows into, and they depend little on the step (0.15 m:
  15.5, 2.9 s; 0.5 m: 15, 3.3 s on ``empty``);
* the tuned loop's PID is P only (Ki = Kd = 0) with no dead band; for the distance loop
  also no feed-forward of the target's speed (it is an input to the loop, not part of it),
  no braking cap, reversing allowed up to the PID's output limit (so the loop can swing
  both ways), and the safety layer off (``follow.safety.enabled: false``): its braking cap
  before people, the target included, is ``sqrt(2 a (d - 0.5 m)) - a t_r``, 0.98 m/s at the
  reference distance, so at walking speed it would cap the loop's swings and be measured
  instead of the PID; for the bearing loop no feed-forward of the line of sight's turn
  rate (likewise an input); the other loop keeps the scene's settings.

Each trial simulates the copy for ``--trial-duration`` seconds with the loop's ``kp`` set,
and judges the controller's own error signal (the tracker's ``distance_bearing`` minus the
reference, from the first detection on; NaN where the track is lost) with
:func:`follower.control.tuning.analyze_oscillation`; :func:`~follower.control.tuning.
find_critical_gain` brackets and bisects ``kp``. The Ziegler-Nichols gains are the classic
rule (:func:`~follower.control.tuning.ziegler_nichols_classic`); the thesis's table 4.3,
whose Ki and Kd columns use K_pc where the classic rule uses the kind's Kp, is printed and
written beside it. Nothing in the scene is changed; the defaults are the reader's to choose.

Every trial is deterministic (the scene's seed); the run prints one line per trial. A bad
argument, or a scene that does not follow a marker, exits 2 with one line before any
simulation; no bracket (no oscillation up to ``--kp-max``) exits 1.
"""

import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

from follower.control.tuning import (
    CriticalGainNotFound,
    find_critical_gain,
    thesis_table_4_3,
    ziegler_nichols_classic,
)
from follower.conventions import TrackStatus
from follower.errors import UserError
from follower.recording import write_text_atomic
from follower.scene import Scene, load_scene, load_scene_text, scene_to_yaml
from follower.sweep.overrides import apply_overrides

LOOPS = ("distance", "bearing")
DEFAULT_OFFSET = {"distance": 0.2, "bearing": 0.05}  # [m]
DEFAULT_TRIAL_S = {"distance": 16.0, "bearing": 10.0}
# Swing hysteresis (peak to trough). Bearing: 10 x its measurement noise (+-0.001 rad with
# the standard camera). Distance: above the range noise (+-0.015 m at 1.5 m) and above the
# small oscillation (+-0.02-0.05 m, 0.7-1.0 s) that noise keeps up from Kp ~ 8-12 on, held
# by the acceleration limit; a swing counts from 0.1 m, where the robot visibly surges.
SWING_DELTA = {"distance": 0.1, "bearing": 0.01}
WINDOW_CYCLES = 5  # cycles judged at the end of each trial (noise: more than the default 3)
UNITS = {"distance": {"error": "m", "output": "m/s"},
         "bearing": {"error": "rad", "output": "rad/s"}}
_CONTROLLER = "follow.controller"
# The channel the tracker's [distance_m, bearing_rad] is logged on (older recordings:
# tracker.range_bearing).
DISTANCE_BEARING_CHANNELS = ("tracker.distance_bearing", "tracker.range_bearing")


def add_arguments(parser) -> None:
    parser.add_argument("scene", type=Path, help="scene YAML file (one that follows a marker)")
    parser.add_argument("--loop", default="distance", metavar="distance|bearing",
                        help="the PID to tune (default: distance)")
    parser.add_argument("--out", type=Path, default=None, metavar="FILE",
                        help="write the result as JSON here")
    parser.add_argument("--speed", type=float, default=0.8, metavar="MPS",
                        help="the target's speed in the experiment [m/s] (default 0.8)")
    parser.add_argument("--offset", type=float, default=None, metavar="M",
                        help="the target's start offset [m]: beyond the reference distance "
                             "(distance loop, default 0.2) or to the left (bearing, 0.05)")
    parser.add_argument("--trial-duration", type=float, default=None, metavar="S",
                        help="simulated time per trial [s] (default: 16 distance, 10 bearing)")
    parser.add_argument("--rel-tol", type=float, default=0.05,
                        help="bisect until (K_high - K_low) / K_high <= this (default 0.05)")
    parser.add_argument("--tolerance", type=float, default=0.05,
                        help="an amplitude ratio per cycle within 1 +- this is 'sustained' "
                             "(default 0.05)")
    parser.add_argument("--kp-max", type=float, default=256.0,
                        help="give up without an oscillation up to this gain (default 256)")


def tuning_overrides(loop: str, scene: Scene) -> dict:
    """The dotted overrides that make the tuning copy's ``loop`` a clean P loop (its kp is
    set per trial)."""
    c = scene.follow.controller
    pid = f"{_CONTROLLER}.{loop}_pid"
    out = {f"{pid}.ki": 0.0, f"{pid}.kd": 0.0, f"{pid}.dead_band": 0.0}
    if loop == "distance":
        out.update({f"{_CONTROLLER}.velocity_feedforward": False,
                    f"{_CONTROLLER}.braking_decel_mps2": 0.0,
                    f"{_CONTROLLER}.max_reverse_mps": float(c.distance_pid.output_limit),
                    "follow.safety.enabled": False})
    else:  # the target's motion across the line of sight is an input, not the loop
        out[f"{_CONTROLLER}.bearing_feedforward"] = False
    return out


def excitation(loop: str, scene: Scene, *, speed_mps: float, offset_m: float,
               duration_s: float) -> dict:
    """Where the target starts and how it moves in the tuning copy (scene frame)."""
    r = scene.robot
    yaw = math.radians(r.start_yaw_deg)
    ahead = np.array([math.cos(yaw), math.sin(yaw)])
    left = np.array([-math.sin(yaw), math.cos(yaw)])
    d_ref = scene.follow.controller.reference_distance_m
    if loop == "distance":
        start = np.asarray(r.start_xy_m) + (d_ref + offset_m) * ahead
    else:
        start = np.asarray(r.start_xy_m) + d_ref * ahead + offset_m * left
    length = max(1.0, speed_mps * (duration_s + 5.0))
    return {"start_xy_m": [float(v) for v in start],
            "end_xy_m": [float(v) for v in start + length * ahead],
            "heading_deg": float(r.start_yaw_deg), "speed_mps": float(speed_mps),
            "offset_m": float(offset_m), "start_time_s": 0.0}


def tuning_copy_data(scene: Scene, loop: str, motion: dict) -> dict:
    """The scene's YAML data emptied, with the target on ``motion`` and the loop made P-only."""
    data = yaml.safe_load(scene_to_yaml(scene))
    data["passers_by"] = []
    data["obstacles"] = []
    data["variation"] = None
    if scene.leader is not None:
        leader = data["leader"]
        leader["start_xy_m"] = motion["start_xy_m"]
        leader["start_yaw_deg"] = motion["heading_deg"]
        travel_s = math.dist(motion["start_xy_m"], motion["end_xy_m"]) / max(
            motion["speed_mps"], 1e-9)
        leader["drive"] = [{"duration_s": travel_s, "v_mps": motion["speed_mps"],
                            "omega_radps": 0.0}]
    else:
        data["target"]["path"] = {"waypoints_m": [motion["start_xy_m"], motion["end_xy_m"]],
                                  "speed_mps": motion["speed_mps"],
                                  "start_time_s": motion["start_time_s"]}
    return apply_overrides(data, tuning_overrides(loop, scene))


def loop_error(recording, loop: str, reference: float) -> tuple[np.ndarray, np.ndarray]:
    """(t, e) of ``loop``'s error as the controller sees it, from the first detection on;
    NaN where the track is lost. Raises UserError if the target was never seen."""
    name = next((n for n in DISTANCE_BEARING_CHANNELS if n in recording), None)
    if name is None:
        raise RuntimeError(f"the recording has none of {DISTANCE_BEARING_CHANNELS}")
    db = recording[name]
    status = recording["tracker.status"].at(db.t)[:, 0]
    seen = np.flatnonzero(np.round(status) == TrackStatus.TRACKING)
    if len(seen) == 0:
        raise UserError("the robot never saw the target's marker in the tuning experiment")
    first = seen[0]
    field = "distance_m" if loop == "distance" else "bearing_rad"
    e = db[field][first:] - reference
    e = np.where(np.round(status[first:]) == TrackStatus.LOST, np.nan, e)
    return db.t[first:], e


def _check_args(args) -> tuple[str, float, float]:
    loop = args.loop
    if loop not in LOOPS:
        raise UserError(f"--loop: must be distance or bearing, got {loop!r}")
    offset = DEFAULT_OFFSET[loop] if args.offset is None else args.offset
    duration = DEFAULT_TRIAL_S[loop] if args.trial_duration is None else args.trial_duration
    closed = (("--speed", args.speed, 0.0, 2.5), ("--offset", offset, 0.0, 3.0))
    half_open = (("--trial-duration", duration, 2.0, 600.0),
                 ("--rel-tol", args.rel_tol, 0.0, 0.5), ("--tolerance", args.tolerance, 0.0, 0.9),
                 ("--kp-max", args.kp_max, 0.25, 1e6))
    for name, value, low, high in closed:
        if not (math.isfinite(value) and low <= value <= high):
            raise UserError(f"{name}: must be in [{low:g}, {high:g}], got {value}")
    for name, value, low, high in half_open:
        if not (math.isfinite(value) and low < value <= high):
            raise UserError(f"{name}: must be in ({low:g}, {high:g}], got {value}")
    if args.out is not None and args.out.is_dir():
        raise UserError(f"--out: {args.out} is a folder; give a file name")
    return loop, offset, duration


def _table(gains: dict, units: dict) -> list[str]:
    e, o = units["error"], units["output"]
    lines = [f"  {'kind':<5}{'Kp':>10}{'Ki':>10}{'Kd':>10}{'Ti [s]':>9}{'Td [s]':>9}"
             f"   (Kp [({o})/{e}], Ki [({o})/({e} s)], Kd [({o}) s/{e}])"]
    for kind, g in gains.items():
        ti = "-" if math.isinf(g.ti_s) else f"{g.ti_s:.3f}"
        td = "-" if g.td_s == 0 else f"{g.td_s:.3f}"
        lines.append(f"  {kind:<5}{g.kp:>10.4g}{g.ki:>10.4g}{g.kd:>10.4g}{ti:>9}{td:>9}")
    return lines


NOTE = ("Classic Ziegler-Nichols: Ki = Kp / Ti and Kd = Kp Td with the kind's own Kp. The "
        "thesis's table 4.3 (SPEC 4.2) writes its Ki and Kd columns with K_pc in place of Kp, "
        "so its Ki and Kd are larger by 1/0.45 (PI), 1/0.8 (PD), 1/0.6 (PID); they are "
        "given for comparison only.")


def run(args) -> int:
    loop, offset, duration = _check_args(args)
    scene = load_scene(args.scene)
    if not scene.follows():
        raise UserError(f"{args.scene}: the scene does not follow a marker (it has "
                        f"{'a robot.drive script' if scene.robot.drive else 'no target marker'})"
                        "; follower tune needs one that does")
    if args.out is not None:
        _writable(args.out)
    from diagrams.follow import run_scene  # pydrake: after the argument checks

    c = scene.follow.controller
    pid = getattr(c, f"{loop}_pid")
    reference = c.reference_distance_m if loop == "distance" else c.reference_bearing_rad
    motion = excitation(loop, scene, speed_mps=args.speed, offset_m=offset, duration_s=duration)
    base = tuning_copy_data(scene, loop, motion)
    key = f"{_CONTROLLER}.{loop}_pid.kp"
    units = UNITS[loop]
    where = "beyond the reference distance" if loop == "distance" else "to the left"
    settings = ", ".join(f"{k.removeprefix(_CONTROLLER + '.')}={v}"
                         for k, v in tuning_overrides(loop, scene).items())
    print(f"follower tune {scene.name}, {loop} loop: the target moves straight ahead at "
          f"{args.speed:g} m/s from t = 0, starting {offset:g} m {where}; no passers-by, no "
          f"obstacles; {duration:g} s per trial; P only: {settings}", flush=True)

    with tempfile.TemporaryDirectory(prefix="follower-tune-") as asset_dir:
        def experiment(kp: float):
            text = yaml.safe_dump(apply_overrides(base, {key: float(kp)}), sort_keys=False)
            copy = load_scene_text(text, filename=f"{args.scene} (tuning copy)")
            result, _ = run_scene(copy, duration_s=duration, asset_dir=Path(asset_dir))
            return loop_error(result.recording, loop, reference)

        def report(trial):
            o = trial.oscillation
            extra = "" if math.isnan(o.ratio_per_cycle) else (
                f", amplitude ratio per cycle {o.ratio_per_cycle:.3f}, period "
                f"{o.period_s:.3f} s, last half-swing {o.amplitude:.3g} {units['error']}")
            print(f"  Kp = {trial.kp:8.4g}: {o.verdict}{extra}", flush=True)

        try:
            found = find_critical_gain(
                experiment, kp_start=min(max(pid.kp, 0.25), args.kp_max),
                delta=SWING_DELTA[loop],
                rel_tol=args.rel_tol, tolerance=args.tolerance, kp_max=args.kp_max,
                window_cycles=WINDOW_CYCLES, on_trial=report)
        except CriticalGainNotFound as error:
            print(f"follower tune: no critical gain: {error}", file=sys.stderr)
            return 1
    K, P = found.critical_gain, found.critical_period_s
    at_critical = next(t for t in reversed(found.trials) if t.kp == K).oscillation
    if not math.isfinite(P):
        print(f"follower tune: K_pc = {K:.4g} (bracket {found.bracket[0]:.4g}-"
              f"{found.bracket[1]:.4g}), but no trial measured a period (the track was lost); "
              "try a smaller --offset", file=sys.stderr)
        return 1
    period_note = "" if found.period_kp == K else f" (from the trial at Kp = {found.period_kp:.4g})"
    zn = ziegler_nichols_classic(K, P)
    thesis = thesis_table_4_3(K, P, c.period_s)
    print(f"critical gain K_pc = {K:.4g} ({units['output']})/{units['error']} (bracket "
          f"{found.bracket[0]:.4g}-{found.bracket[1]:.4g}; {at_critical.verdict} there), "
          f"critical period P_c = {P:.3f} s{period_note}")
    print("Ziegler-Nichols, classic rule (PidGains units: V = Kp E + Ki sum(E dt) + Kd dE/dt):")
    print("\n".join(_table(zn, units)))
    print("thesis table 4.3 (Ki, Kd with K_pc where the classic rule has Kp; for comparison):")
    print("\n".join(_table(thesis, units)))
    print(f"scene's {loop} PID now: kp={pid.kp:g} ki={pid.ki:g} kd={pid.kd:g}")
    print(f"note: {NOTE}")
    if args.out is not None:
        out = {
            "scene": str(args.scene), "scene_name": scene.name, "loop": loop, "units": units,
            "excitation": motion, "tuning_overrides": tuning_overrides(loop, scene),
            "trial_duration_s": duration, "swing_delta": SWING_DELTA[loop],
            "window_cycles": WINDOW_CYCLES,
            "tolerance": args.tolerance, "rel_tol": args.rel_tol,
            "critical_gain": K, "critical_period_s": P, "period_from_kp": found.period_kp,
            "bracket": list(found.bracket),
            "verdict_at_critical_gain": at_critical.verdict,
            "trials": [t.to_dict() for t in found.trials],
            "ziegler_nichols": {k: g.to_dict() for k, g in zn.items()},
            "thesis_table_4_3": {k: g.to_dict() for k, g in thesis.items()},
            "current_gains": {"kp": pid.kp, "ki": pid.ki, "kd": pid.kd},
            "note": NOTE,
        }
        write_text_atomic(args.out, json.dumps(_json_safe(out), indent=2) + "\n")
        print(f"written: {args.out}")
    return 0


def _writable(path: Path) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=parent, prefix=".tune-check-"):
            pass
    except OSError as error:
        raise UserError(f"--out: cannot write into {parent}: {error.strerror}") from None


def _json_safe(value):
    """NaN and inf as null (JSON has neither)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value

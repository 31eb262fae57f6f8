"""Recorded pedestrian tracks: read an ETH/UCY file, build a scene that follows one pedestrian.

The ETH (BIWI Walking Pedestrians) and UCY (Crowds) sets, as shared by the trajectory
prediction community, are plain text: one line per sample, whitespace separated,
``frame id x y`` with positions in metres (extra columns are ignored). Frames are numbered
at 25 fps and sampled every 10 frames, so a frame number times 0.04 s is the time and the
samples come at 2.5 Hz.

:func:`read_eth_ucy` parses such a text into :class:`Track` s (every problem a
:class:`~follower.errors.UserError` naming the file and the line); :func:`scene_from_tracks`
makes one pedestrian the target (marker on the back) and everyone present during its track a
passer-by, each on a timed path (``samples_txy``). :func:`synthetic_walk` and
:func:`format_eth_ucy` make tracks with chosen statistics in the same format, for tests and
measurements (no recorded data ships with the project).

Pure module: numpy only, no pydrake.
"""

import math
from dataclasses import dataclass

import numpy as np

from follower.errors import UserError
from follower.markers import MarkerSpec
from follower.scene_spec import MarkerPlacement, PathSpec, PersonSpec, RobotSpec, Scene
from follower.world.walk_path import first_heading

ETH_UCY_FRAME_PERIOD_S = 0.04
"""Time per frame number in the ETH/UCY files [s]: 25 fps (the files sample every 10th)."""

TARGET_START_S = 1.0
"""An imported target's first sample is at this time [s]."""

ROBOT_BEHIND_M = 1.2
"""An imported scene's robot starts this far behind the target's first position [m]."""

TAIL_S = 3.0
"""An imported scene lasts the target's track plus this [s] (the first 1 s included)."""

PASSER_COLOURS = ([0.75, 0.35, 0.25, 1.0], [0.3, 0.6, 0.3, 1.0], [0.55, 0.45, 0.7, 1.0],
                  [0.8, 0.7, 0.3, 1.0], [0.4, 0.4, 0.4, 1.0])
"""Shirts of imported passers-by, in turn (the target keeps the default blue)."""


@dataclass(frozen=True)
class Track:
    """One pedestrian's samples, in file order.

    Attributes:
        id: the pedestrian id of the file.
        frames: (N,) frame numbers, strictly increasing.
        xy: (N, 2) positions [m].
        lines: (N,) 1-based line of each sample in the file.
    """

    id: int
    frames: np.ndarray
    xy: np.ndarray
    lines: np.ndarray


def read_eth_ucy(text: str, *, filename: str = "<tracks>") -> dict[int, Track]:
    """Parses an ETH/UCY track file: ``frame id x y [more columns]`` per line.

    Blank lines and lines starting with ``#`` are skipped.

    Raises:
        UserError: ``file:line: ...`` for a line that does not parse (fewer than 4 columns,
            a non-number, a non-integer id, a non-finite value) and for a frame of an id that
            does not come after the id's previous frame.
    """
    rows: dict[int, list[tuple[float, float, float, int]]] = {}
    for number, line in enumerate(text.splitlines(), 1):
        fields = line.split()
        if not fields or fields[0].startswith("#"):
            continue
        where = f"{filename}:{number}"
        if len(fields) < 4:
            raise UserError(f"{where}: expected 'frame id x y', got {line.strip()!r}")
        try:
            frame, ped, x, y = (float(v) for v in fields[:4])
        except ValueError:
            raise UserError(f"{where}: expected numbers 'frame id x y', "
                            f"got {line.strip()!r}") from None
        if not all(math.isfinite(v) for v in (frame, ped, x, y)):
            raise UserError(f"{where}: expected finite numbers, got {line.strip()!r}")
        if not ped.is_integer():
            raise UserError(f"{where}: the pedestrian id must be an integer, got {fields[1]}")
        samples = rows.setdefault(int(ped), [])
        if samples and not frame > samples[-1][0]:
            raise UserError(f"{where}: frame {fields[0]} of pedestrian {int(ped)} does not come "
                            f"after its frame {samples[-1][0]:g} on line {samples[-1][3]}")
        samples.append((frame, x, y, number))
    tracks = {}
    for ped, samples in rows.items():
        a = np.asarray(samples, dtype=float)
        tracks[ped] = Track(id=ped, frames=a[:, 0], xy=a[:, 1:3], lines=a[:, 3].astype(int))
    return tracks


def parse_others(value: str) -> int | None:
    """``--others``: ``"all"`` -> None (no limit), ``"none"`` -> 0, ``"N"`` -> N (>= 0).

    Raises:
        UserError: anything else.
    """
    if value == "all":
        return None
    if value == "none":
        return 0
    try:
        count = int(value)
    except ValueError:
        count = -1
    if count < 0:
        raise UserError(f"--others: expected all, none or a number >= 0, got {value!r}")
    return count


def scene_from_tracks(tracks: dict[int, Track], *, target_id: int,
                      frame_period_s: float = ETH_UCY_FRAME_PERIOD_S,
                      others: int | None = None, filename: str = "<tracks>",
                      name: str = "") -> tuple[Scene, list[str]]:
    """A follow scene of pedestrian ``target_id`` among the others of ``tracks``.

    * Time: a frame number times ``frame_period_s``, shifted so the target's first sample
      is at :data:`TARGET_START_S`; the scene lasts the target's track plus :data:`TAIL_S`.
    * Target: ``ped_<id>`` on a timed path, the default marker (ArUco ``DICT_4X4_50`` id 0)
      on the back.
    * Passers-by: every other pedestrian with a sample within the target's first and last
      frame, on its samples inside the scene's time ``[0, duration]`` (one with fewer than 2
      there is left out, with a note); ``others = N`` keeps the N that come closest to the
      target while both are sampled (``None``: all; 0: none).
    * Robot: :data:`ROBOT_BEHIND_M` behind the target's first position, facing its first
      direction of travel (:func:`~follower.world.walk_path.first_heading`).

    Returns:
        (scene, notes): the scene, and one line per pedestrian left out.

    Raises:
        UserError: no such id, a target with one sample, or a sample faster than
            ``PathSpec.HUMAN_MAX_SPEED_MPS`` from the one before (naming its line).
    """
    if not (math.isfinite(frame_period_s) and frame_period_s > 0):
        raise UserError(f"--frame-period: must be a positive number of seconds, "
                        f"got {frame_period_s}")
    if target_id not in tracks:
        known = ", ".join(str(i) for i in sorted(tracks)[:20])
        more = ", ..." if len(tracks) > 20 else ""
        raise UserError(f"{filename}: no pedestrian with id {target_id} "
                        f"(ids in the file: {known or 'none'}{more})")
    target = tracks[target_id]
    if len(target.frames) < 2:
        raise UserError(f"{filename}:{target.lines[0]}: pedestrian {target_id} has only one "
                        f"sample: nothing to follow")
    shift_s = TARGET_START_S - target.frames[0] * frame_period_s
    duration_s = round((target.frames[-1] - target.frames[0]) * frame_period_s + TAIL_S, 6)

    def samples_of(track: Track, keep: np.ndarray) -> list[list[float]]:
        t = np.round(track.frames[keep] * frame_period_s + shift_s, 6)
        xy = np.round(track.xy[keep], 4)
        rows = [[float(a), float(b), float(c)] for a, (b, c) in zip(t, xy, strict=True)]
        _check_speeds(rows, track.lines[keep], track.id, filename)
        return rows

    target_rows = samples_of(target, np.ones(len(target.frames), dtype=bool))
    notes: list[str] = []
    candidates = []
    for ped in sorted(tracks):
        track = tracks[ped]
        if ped == target_id:
            continue
        during = (track.frames >= target.frames[0]) & (track.frames <= target.frames[-1])
        if not during.any():
            continue
        t = track.frames * frame_period_s + shift_s
        keep = (t >= 0.0) & (t <= duration_s)
        if keep.sum() < 2:
            notes.append(f"pedestrian {ped} left out: fewer than 2 samples in the scene's "
                         f"{duration_s:g} s (line {track.lines[during][0]})")
            continue
        target_xy = np.stack([np.interp(track.frames[during], target.frames, target.xy[:, k])
                              for k in range(2)], axis=1)
        closest = float(np.min(np.linalg.norm(track.xy[during] - target_xy, axis=1)))
        candidates.append((closest, ped, samples_of(track, keep)))
    if others is not None:
        candidates = sorted(candidates)[:others]
        candidates.sort(key=lambda c: c[1])
    passers_by = [
        PersonSpec(name=f"ped_{ped}", path=PathSpec(samples_txy=rows),
                   shirt_rgba=list(PASSER_COLOURS[i % len(PASSER_COLOURS)]))
        for i, (_, ped, rows) in enumerate(candidates)
    ]
    txy = np.asarray(target_rows)
    heading = first_heading(txy[:, 0], txy[:, 1:])
    start = txy[0, 1:] - ROBOT_BEHIND_M * np.array([math.cos(heading), math.sin(heading)])
    scene = Scene(
        name=name or f"ped_{target_id}",
        description=(f"Pedestrian {target_id} of {filename} (frame period {frame_period_s:g} s) "
                     f"followed among {len(passers_by)} others."),
        duration_s=duration_s,
        robot=RobotSpec(start_xy_m=[round(float(start[0]), 4), round(float(start[1]), 4)],
                        start_yaw_deg=round(math.degrees(heading), 4)),
        target=PersonSpec(name=f"ped_{target_id}", path=PathSpec(samples_txy=target_rows),
                          marker=MarkerPlacement(marker=MarkerSpec(), placement="back")),
        passers_by=passers_by,
    )
    return scene, notes


def _check_speeds(rows, lines, ped: int, filename: str) -> None:
    limit = PathSpec.HUMAN_MAX_SPEED_MPS
    for k in range(1, len(rows)):
        (t0, x0, y0), (t1, x1, y1) = rows[k - 1], rows[k]
        speed = math.hypot(x1 - x0, y1 - y0) / (t1 - t0)  # [m/s]
        if speed > limit:
            raise UserError(f"{filename}:{lines[k]}: pedestrian {ped} moves {speed:.3g} m/s "
                            f"from line {lines[k - 1]}: faster than a person walks (at most "
                            f"{limit:g} m/s; is --frame-period right?)")


def format_eth_ucy(tracks: dict[int, np.ndarray],
                   frame_period_s: float = ETH_UCY_FRAME_PERIOD_S) -> str:
    """ETH/UCY text of tracks ``{id: (N, 3) [t_s, x_m, y_m]}``: lines ``frame id x y``
    sorted by frame then id, frames = t / ``frame_period_s`` (rounded to integers)."""
    lines = []
    for ped, txy in tracks.items():
        for t, x, y in np.asarray(txy, dtype=float):
            lines.append((round(t / frame_period_s), ped, x, y))
    lines.sort()
    return "".join(f"{f:.1f}\t{p:.1f}\t{x:.4f}\t{y:.4f}\n" for f, p, x, y in lines)


def synthetic_walk(rng: np.random.Generator, *, legs: int = 6,
                   speed_mps: tuple[float, float] = (0.8, 1.5),
                   stop_s: tuple[float, float] = (2.0, 10.0), stop_probability: float = 0.5,
                   leg_m: tuple[float, float] = (4.0, 9.0), turn_deg: float = 90.0,
                   stop_turn_deg: float = 90.0, turn_radius_m: float = 0.8,
                   accel_mps2: float = 0.8,
                   sample_period_s: float = 0.4, start_s: float = 0.0,
                   start_xy_m=(0.0, 0.0), start_heading_rad: float = 0.0) -> np.ndarray:
    """Samples (N, 3) ``[t_s, x_m, y_m]`` of a walk with chosen statistics.

    ``legs`` straight legs of a length uniform in ``leg_m``, each at a speed uniform in
    ``speed_mps`` (reached and left at ``accel_mps2``); between two legs a turn of
    ``turn_deg`` left or right (even odds) on an arc of ``turn_radius_m`` at the walking speed,
    or, with ``stop_probability``, a stop of a duration uniform in ``stop_s`` (decelerating to
    a stand, turning ``stop_turn_deg`` on the spot, left or right, and setting off that way).
    Integrated every 0.01 s, sampled every ``sample_period_s`` (ETH/UCY: 0.4 s); every draw
    comes from ``rng``.
    """
    dt = 0.01  # [s]
    p = np.asarray(start_xy_m, dtype=float).copy()
    heading, v, t = float(start_heading_rad), 0.0, float(start_s)
    times, points = [t], [p.copy()]

    def advance(distance: float, v_leg: float, stop_at_end: bool) -> None:
        nonlocal v, t, p
        travelled = 0.0
        while travelled < distance - 1e-9:
            remaining = distance - travelled
            v_max = math.sqrt(2 * accel_mps2 * remaining) if stop_at_end else v_leg
            v_next = min(v + accel_mps2 * dt, v_leg, max(v_max, accel_mps2 * dt))
            v_next = max(v_next, v - accel_mps2 * dt)
            step = min(0.5 * (v + v_next) * dt, remaining)
            p = p + step * np.array([math.cos(heading), math.sin(heading)])
            travelled += step
            v, t = v_next, t + dt
            times.append(t)
            points.append(p.copy())

    def arc(angle: float, v_leg: float) -> None:
        nonlocal heading, t, p
        length = abs(angle) * turn_radius_m
        n = max(1, math.ceil(length / (v_leg * dt)))
        for _ in range(n):
            heading += angle / n
            p = p + length / n * np.array([math.cos(heading), math.sin(heading)])
            t += length / n / v_leg
            times.append(t)
            points.append(p.copy())

    for leg in range(legs):
        v_leg = float(rng.uniform(*speed_mps))
        length = float(rng.uniform(*leg_m))
        last = leg == legs - 1
        stop = last or rng.uniform() < stop_probability
        side = 1.0 if rng.uniform() < 0.5 else -1.0
        advance(length, v_leg, stop_at_end=stop)
        if last:
            break
        if stop:
            t += float(rng.uniform(*stop_s))
            times.append(t)
            points.append(p.copy())
            heading += side * math.radians(stop_turn_deg)
            v = 0.0
        else:
            arc(side * math.radians(turn_deg), max(v, 0.1))
    times, points = np.asarray(times), np.asarray(points)
    # Sampled on to the first sample time at or after the end: the track ends standing.
    sample_t = np.arange(times[0], times[-1] + sample_period_s - 1e-9, sample_period_s)
    xy = np.stack([np.interp(sample_t, times, points[:, k]) for k in range(2)], axis=1)
    return np.column_stack([sample_t, xy])


__all__ = ["Track", "read_eth_ucy", "parse_others", "scene_from_tracks", "format_eth_ucy",
           "synthetic_walk", "ETH_UCY_FRAME_PERIOD_S", "TARGET_START_S", "ROBOT_BEHIND_M",
           "TAIL_S"]

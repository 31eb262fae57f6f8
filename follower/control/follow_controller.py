"""The follow law (pure maths): two PIDs, the planner's direction, and a search when lost.

Inputs per step: the tracker's distance d and bearing phi to the target (SPEC eqs. 3.20-3.21,
bearing positive to the left), its status, and the VFH+ planner's steering direction, free-way
flag and speed factor. With references d_ref = 1 m, phi_ref = 0::

    e_d   = r - d_ref                          r: the straight-line range (d - d_ref, the
                                               thesis's, with forward_distance True and the
                                               way to the target free; going round an
                                               obstacle d can be ~0 or negative)
    e_phi = phi - phi_ref                      if the way to the target is free
          = steering_direction                 otherwise (SPEC §4.2, last point)
    v     = (v_ff + PID_d(e_d)) * speed_factor * max(0, cos e_phi),  clipped to [-v_back, v_max]
    omega = PID_phi(e_phi)

``v_ff`` (an addition to the thesis) is the tracked target's speed along the line of sight,
``max(0, v_target . u)`` with ``u`` the unit vector from the robot to her (how fast her own
motion opens the range, the error the PID holds; ``feedforward_along`` "heading" takes her
speed along the robot's heading instead): a PID alone follows a walking person with a
steady lag of v / Kp, or needs an integral that winds up and overshoots when the person
stops.

``omega_ff`` (an addition too) does the same for the bearing: a person walking round a
corner turns the line of sight at ``(x_t v_y - y_t v_x) / r^2`` (the target's velocity
across the line of sight over the range; ``x_t, y_t`` as in eqs. 3.18-3.19, ``v`` the
tracked velocity in W), and a P controller alone lags that rate by ``omega / Kp``, always to
the side of the turn (SPEC §5.3's mean bearing). While the way is free and the target is
tracked (or coasting), ``omega = omega_ff + PID_phi(e_phi)``, clipped to the PID's limit.

The speed is also capped by a braking curve: the camera, detector and tracker see a stop
late, and a robot that cannot stop in time ends up too close. A person stops within a step
or two whatever her pace (~1 s), so braking from ``v_t`` in ``T`` she covers ``v_t T / 2``
(a 0.8 m/s stroller 0.36 m, a 1.3 m/s brisk walker 0.65 m); the robot sees it ``tau`` later
(tracker lag and control period) and brakes at ``a``, covering ``v tau + v^2 / (2 a)``. It
stops ``margin`` inside the reference if ``v tau + v^2 / (2 a) <= e_d + margin + v_t T / 2
= R``, so::

    v <= sqrt((a tau)^2 + 2 a R) - a tau          (0 when R <= 0)

(``a = braking_decel_mps2``, ``tau = reaction_time_s``, ``T = target_stop_time_s``; 0 drops
the target's term: it may stop dead, as it does while the target is not tracked (a coasting
prediction may have walked on through a wall she stopped behind); ``v_t`` the tracked
forward speed.) In company (someone else walking near the robot: she may stop short for
them) her term is the hardest stop people make, ``v_t^2 / (2 b)`` with
``b = company_stop_decel_mps2``, in place of ``v_t T / 2``. Behind a steady
walker this sets the distance kept, ``1 + v^2 / (2 a) + v tau - v T / 2 - margin``: 0.99 m at
0.8 m/s, 1.03 m at 0.9 m/s, 1.27 m at 1.3 m/s (a faster walker needs more room: her stop
costs the robot ``v tau`` more, and the robot brakes no harder than she does). Once she
slows, ``stop_keeps_decel`` leaves her only the rest of a stop at the deceleration she
began it with, so the robot brakes early enough with a shorter ``tau``.

``cos e_phi`` slows the robot while it turns towards a direction far off its heading (it
would otherwise swing wide round obstacles). Status WAITING (nothing seen yet): stand still.
COASTING: follow the prediction, at most ``coast_catch_up_mps`` faster than the target's own
speed ``|v_t|`` (or at ``search_speed_mps``): a prediction drifts, and racing after it carries the
robot far off. LOST (SPEC §1.1 rule 2), in two phases: first go to where
the target was last seen (the tracker's lost estimate), to within ``search_arrive_m``,
round obstacles like any other goal, without feed-forward and at most ``search_speed_mps``;
then (or at once, if every direction is blocked) turn on the spot towards the side where it
was last seen, at ``search_omega_radps``, until the tracker re-acquires it. The turn is
latched until the target is found: a steady turn sweeps the whole circle, while going back
and forth between approaching and turning would not.
"""

import math
from dataclasses import dataclass, field

from follower.control.pid import PidGains, dead_band, pid_step
from follower.conventions import TrackStatus

FEEDFORWARD_ALONG = ("heading", "line_of_sight", "detour")
"""The values of :attr:`FollowParams.feedforward_along`."""


@dataclass(kw_only=True)
class FollowParams:
    """Parameters of :class:`FollowController`.

    Attributes:
        reference_distance_m: d_ref (thesis: 1 m).
        reference_bearing_rad: phi_ref (thesis: 0).
        distance_pid: forward speed from the distance error (output limit = top speed).
        bearing_pid: angular speed from the bearing error (output limit = top turn rate,
            2.0 rad/s; the drive allows 3): at 1.2 the robot turned too slowly after her
            in the park's sharp corner and round the table (10 variants: 1.315 -> 1.278 m,
            RMSE 0.554 -> 0.487 m; variant 7 failed at 1.2; the other scenes within
            0.01 m). ``kp`` 6, a quarter of the loop's critical gain (``follower tune``:
            K_pc 23 in empty, 24 behind the leader robot): at the thesis's 2 the robot
            lagged every turn to the side of the turn, and swung wide round the table
            (park, 20 variants: mean bearing -0.030 -> -0.005 rad, mean abs bearing 0.043
            -> 0.021, RMSE 0.366 -> 0.340 m; crowd mean abs bearing 0.029 -> 0.015; the
            other scenes' distances within 0.005 m over 10 variants each). 8 was no better
            (park RMSE 0.354 m with ``forward_distance`` False against 0.329 at 6).
            ``ki`` 0.5, the target's integral (it acts only while she is seen on a free
            way, see :func:`follow_step`): what the gain and the feed-forward leave of the
            lag in her turns (park, 50 variants: mean bearing -0.0077 -> -0.0044 rad, mean
            abs bearing 0.0218 -> 0.0235 rad, RMSE 0.329 -> 0.331 m; at kp 2 it had made
            every scene's mean abs bearing worse). ``dead_band`` 0.002 and ``kd`` 0.15 did
            not move the mean bearing (20 variants).
        max_reverse_mps: the robot backs off at most this fast when too close [m/s]: after
            a stop that ended inside the reference it backs off to it (0: it stays; the
            safety layer refuses to back into anything behind, rule 4).
        search_omega_radps: turn rate while the target is lost (a full turn in ~6 s; the
            camera sees 60 deg, 20 frames a second).
        search_speed_mps: top speed while going to the last estimate of a lost target.
        coast_catch_up_mps: while coasting, the robot goes at most this much faster than
            the target's estimated speed (at least ``search_speed_mps``).
        search_arrive_m: a lost target's last position is approached to within this, then
            the robot turns on the spot.
        braking_decel_mps2: ``a`` of the braking cap [m/s^2] (0 disables the cap). 1.4:
            a little under the drive's braking limit, 1.5 (the robot tips forward when it
            brakes much harder), so the drive can follow the curve the cap plans even when
            the estimate of her stop jumps (person_stops variant 25 at 1.32 m/s, 20 Hz:
            the command fell faster than the drive could brake, 0.834 m at 1.5). It costs
            ``v^2 / 2 (1/1.4 - 1/1.5)`` of distance, 0.015 m at 0.8 m/s, 0.04 m at 1.3.
        braking_margin_m: how far inside the reference distance a stop may end [m].
        target_stop_time_s: ``T``, how long the braking cap assumes the target takes to
            stop from any pace [s] (0: she may stop dead, and the robot then trails a
            0.8 m/s walker at 1.2 m). 0.9: people stop within a step or two, and brake
            harder the faster they walk.
        stop_keeps_decel: once she slows, the braking cap assumes her stop keeps its
            deceleration (False: a stop from any speed takes ``T``, so a person half-way
            through a stop is given a fresh ``T`` from her present speed, ``v_t T / 2`` of
            room, and the robot sees the stop late). With it, she stops in ``T`` from her
            pace ``p`` (her recent top speed), at ``p / T``, and her room at her present
            speed ``s`` is ``v_t T / 2 * min(1, s / p)``: the same behind a steady walker
            (``s = p``), less and less as she slows down. The robot then brakes for her
            stop earlier, and ``reaction_time_s`` can be shorter.
        coast_room: while coasting, the braking cap leaves her the room of a stop that began
            when she was last seen, less what the prediction has walked on since:
            ``v_t max(0, h - c)`` after ``c`` seconds of coast, with ``h`` her stop's
            ``T / 2 * min(1, s / p)`` (alone) or ``v_t / (2 b)`` (in company), so the room
            falls from the tracked one to none over ``h`` (False: none from the first coasting
            step: she may have stopped dead where the prediction is). Her pace is kept
            through the coast.
        pace_decay_mps2: how fast her pace ``p`` follows her speed down [m/s^2]:
            ``p = max(s, p - pace_decay_mps2 dt)`` each period. Slowing more gently than this
            (for a turn) keeps ``p = s``; a stop (~1.3 m/s^2) leaves ``p`` behind.
        company_radius_m: with someone other than the target this close to the robot [m],
            the braking cap assumes the target stops as hard as people do
            (``company_stop_decel_mps2``; ``target_stop_time_s`` is not used): she stops
            short when someone crosses her way, and a robot that follows close leaves
            crossers no room (crowd variant 4: a passer-by walking into the robot's side).
            0: never.
        company_stop_decel_mps2: in company, the braking cap assumes the target stops
            this hard [m/s^2] (her room ``v_t^2 / (2 b)``; 0: she may stop dead). 3, the
            safety layer's ``person_decel_mps2`` (0.135 m at 0.9 m/s): crowd, 20 variants,
            RMSE 0.384 -> 0.331 m (better in 17, worse in none), park 1.202 -> 1.184 m,
            doorway 1.061 -> 1.054 m; no contact, no switch (the robot kept 1.49 m behind
            a 0.9 m/s walker in company at 0, 1.35 m at 3).
        company_min_speed_mps: only someone measured walking at least this fast is company
            [m/s]: a pillar, a tree trunk or someone standing is a person-like lidar
            candidate too, but crosses nobody's way (0: every candidate). 0.4 (session 14;
            0.25 before, the tracker's ``lidar_standing_speed_mps``, which took the park's
            mean distance 1.42 -> 1.32 m on 10 variants from none): the surface point of a
            thing slides round it as the robot drives past, and the park's flowers, pillar
            and trunk read 0.25-0.4 m/s for a scan or two; people walk at 0.6 or more.
            Park, 20 variants: 1.124 -> 1.120 m (15 better, 5 worse); crowd (20) the same to
            the bit.
        company_unknown_velocity: a candidate of unknown velocity (not paired with an
            earlier scan: just seen, or flickering in and out of the person detector) is
            company. True: someone who has just come into view may be walking. False
            (measured, session 14): in the park those candidates are mostly things (the
            armchair's and the table's corners, the flowers: 0.5-1.5 s a run), and with
            ``company_min_speed_mps`` 0.4 the park's mean distance went 1.124 -> 1.109 m
            (20 variants, 17 better), but in variant 21 bob, of unknown velocity as he
            came out from behind the flowers, no longer slowed the robot early, rule 3
            later sped up to pass in front of him, and he walked into its side (a
            contact; none with True).
        reaction_time_s: ``tau``, how late the robot sees the target's stop and brakes [s]
            (the tracker's velocity lags a stop, the command a control period). 0.33 at
            the 20 Hz camera (0.4 at 10 Hz): person_stops, 10 variants at 20 Hz, closest
            to her 0.898 m at 0.4, 0.855 m at 0.3 (target >= 0.85 in every run). 0.27
            with ``stop_keeps_decel`` (session 13; person_stops, 20 variants, closest
            0.864 -> 0.900 m with it at 0.33, 0.875 m at 0.27, 0.840 m at 0.22; park 1.147 ->
            1.124 m at 0.27, better in 20 of 20). 0.24 with the tracker's
            ``manoeuvre_velocity``, which sees her stops sooner (session 17, 50 variants:
            person_stops 1.111 -> 1.097 m, closest in each run 0.893 -> 0.915 m (median),
            of all 0.854 m; park 1.1215 -> 1.1149 m; at 0.22 person_stops variant 35
            stopped 0.846 m from her).
        forward_distance: the distance error of a free way is the forward distance
            ``d = r cos(phi)`` (eqs. 3.20-3.21, the thesis) rather than the range ``r``. At a
            large bearing (she has turned a corner, or comes out from behind an obstacle the
            robot went round) ``d`` is far shorter than ``r``: the thesis's robot stops to
            turn though she is 2.5 m away (the heading factor ``cos e_phi`` slows it anyway),
            and the command drops from ``r - d_ref`` to ``d - d_ref`` the moment the way
            round the table comes free (park variant 0: 1.3 m/s to backing off at
            0.2 m/s, she 2.1 m away 66 deg to the right). False (the range): park, 20
            variants, 1.182 -> 1.172 m, RMSE 0.340 -> 0.329 m (17 better, 3 worse); crowd
            RMSE 0.347 -> 0.344 m (15 better), no contact, no switch.
        velocity_feedforward: add the target's estimated forward speed to the distance PID.
        feedforward_along: which of the target's speeds the feed-forward and the braking
            cap use: ``"heading"``, along the robot's heading (her forward speed, as seen by
            the robot); ``"line_of_sight"``, along the line of sight (how fast her own
            motion opens the range, the error the distance PID holds); ``"detour"``, the
            line of sight while the planner steers round an obstacle and the heading
            otherwise. Going round an obstacle the robot's heading is the detour's, often
            across her way, and her speed along it is ~0: the robot then crept behind the
            park's table at the PID's ``r - 1`` (0.4-0.8 m/s) and raced after her later;
            the same after she turned the tree's corner. ``"line_of_sight"``: park, 20
            variants, 1.160 -> 1.148 m, RMSE 0.300 -> 0.273 m (18 better, 2 worse);
            doorway RMSE 0.130 -> 0.123 m (14 better); the crowd the same (RMSE 0.339 ->
            0.348 m, 11 better, 9 worse); no contact, no switch (all with VFH+'s
            ``s_max_sectors`` 6).
        bearing_feedforward: add the line of sight's turn rate from the target's estimated
            motion, ``omega_ff``, to the bearing PID (not while steering round an obstacle
            or searching).
        fresh_geometry: compute d and phi from the tracker's estimate, extrapolated by
            ``lead_time_s`` along its velocity, and the current odometry pose (True), or use
            the tracker's ``target_distance_bearing`` as it is (False, the thesis's wiring). The
            tracker's values are up to a tracker period old and lag the truth by ~0.2 m at
            walking speed (the frame is one camera period old when it is used).
        lead_time_s: extrapolation time of the estimate with ``fresh_geometry`` (0: the
            diagram runs the controller one plant step after the tracker, so the estimate is
            fresh; raise it when the controller runs between tracker updates).
        period_s: control period (the tracker's: nothing new arrives in between).
        offset_s: time of the first update; the diagram puts it one plant step after the
            tracker's, so each update uses the estimate of the same period.
    """

    reference_distance_m: float = 1.0
    reference_bearing_rad: float = 0.0
    distance_pid: PidGains = field(default_factory=lambda: PidGains(
        kp=1.0, ki=0.05, kd=0.05, dead_band=0.03, output_limit=2.5, anti_windup_ka=0.0))
    bearing_pid: PidGains = field(default_factory=lambda: PidGains(
        kp=6.0, ki=0.5, kd=0.05, dead_band=0.005, output_limit=2.0, anti_windup_ka=0.0))
    max_reverse_mps: float = 0.2
    search_omega_radps: float = 1.0
    search_speed_mps: float = 0.5
    coast_catch_up_mps: float = 0.0
    search_arrive_m: float = 0.5
    braking_decel_mps2: float = 1.4
    braking_margin_m: float = 0.1
    target_stop_time_s: float = 0.9
    reaction_time_s: float = 0.24
    stop_keeps_decel: bool = True
    coast_room: bool = False
    pace_decay_mps2: float = 0.5
    company_radius_m: float = 2.0
    company_stop_decel_mps2: float = 3.0
    company_min_speed_mps: float = 0.4
    company_unknown_velocity: bool = True
    forward_distance: bool = False
    velocity_feedforward: bool = True
    feedforward_along: str = "line_of_sight"
    bearing_feedforward: bool = True
    fresh_geometry: bool = True
    lead_time_s: float = 0.0
    period_s: float = 0.1
    offset_s: float = 0.0

    def validate(self) -> None:
        """Raises ValueError naming the field. Ranges: ``reference_distance_m`` [0.1, 10],
        ``reference_bearing_rad`` [-pi/2, pi/2], speeds (``max_reverse_mps``,
        ``search_speed_mps``, ``coast_catch_up_mps``) [0, 10], ``search_omega_radps``
        [0, 20], decelerations [0, 20] m/s^2, ``search_arrive_m`` and ``braking_margin_m``
        [0, 10], ``lead_time_s`` [0, 5], ``period_s`` [1e-3, 10], ``offset_s`` [0, 10],
        ``company_radius_m`` [0, 100], ``company_min_speed_mps`` [0, 10]; the PIDs' in
        :meth:`PidGains.validate`."""
        from follower.ranges import Range, check_ranges

        check_ranges(self, "FollowParams", {
            "reference_distance_m": Range(0.1, 10.0),
            "reference_bearing_rad": Range(-math.pi / 2.0, math.pi / 2.0),
            "max_reverse_mps": Range(0.0, 10.0), "search_speed_mps": Range(0.0, 10.0),
            "coast_catch_up_mps": Range(0.0, 10.0), "search_omega_radps": Range(0.0, 20.0),
            "braking_decel_mps2": Range(0.0, 20.0), "target_stop_time_s": Range(0.0, 10.0),
            "search_arrive_m": Range(0.0, 10.0), "braking_margin_m": Range(0.0, 10.0),
            "lead_time_s": Range(0.0, 5.0), "reaction_time_s": Range(0.0, 5.0),
            "company_radius_m": Range(0.0, 100.0),
            "company_min_speed_mps": Range(0.0, 10.0),
            "company_stop_decel_mps2": Range(0.0, 20.0),
            "pace_decay_mps2": Range(0.0, 20.0),
            "period_s": Range(1e-3, 10.0),
            "offset_s": Range(0.0, 10.0),
        })
        self.distance_pid.validate("FollowParams.distance_pid")
        self.bearing_pid.validate("FollowParams.bearing_pid")
        if self.feedforward_along not in FEEDFORWARD_ALONG:
            raise ValueError(f"FollowParams.feedforward_along must be one of "
                             f"{', '.join(FEEDFORWARD_ALONG)}, got {self.feedforward_along!r}")
        for name in ("reference_distance_m", "period_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"FollowParams.{name} must be > 0, got {value}")
        for name in ("max_reverse_mps", "search_omega_radps", "search_speed_mps",
                     "braking_decel_mps2", "braking_margin_m", "lead_time_s", "offset_s",
                     "search_arrive_m", "coast_catch_up_mps", "target_stop_time_s",
                     "reaction_time_s", "company_radius_m", "company_min_speed_mps",
                     "company_stop_decel_mps2", "pace_decay_mps2"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"FollowParams.{name} must be >= 0, got {value}")


@dataclass
class FollowMemory:
    """What the follow law carries from one step to the next."""

    distance_integral: float = 0.0
    distance_E: float = 0.0
    bearing_integral: float = 0.0
    bearing_E: float = 0.0
    last_bearing_rad: float = 0.0
    active: bool = False  # False: the next PID step starts without a derivative kick
    search_turning: bool = False  # lost, arrived (or blocked): turning on the spot
    target_pace_mps: float = 0.0  # her recent top speed (``stop_keeps_decel``)
    coast_s: float = 0.0  # how long the track has been coasting (``coast_room``)


def follow_step(*, distance_m: float, bearing_rad: float, status: int,
                steering_rad: float, free_way: bool, speed_factor: float,
                memory: FollowMemory, params: FollowParams,
                target_forward_speed_mps: float = 0.0,
                line_of_sight_rate_radps: float = 0.0,
                range_m: float | None = None,
                target_speed_mps: float | None = None,
                target_receding_speed_mps: float | None = None,
                in_company: bool = False) -> tuple[float, float, FollowMemory]:
    """One step of the follow law. Returns (v [m/s], omega [rad/s], the new memory).

    ``status`` is a :class:`follower.conventions.TrackStatus` value; any other int (the
    system passes -1 for a non-finite input) counts as not tracking: stand still.

    ``target_forward_speed_mps`` is the target's velocity along the robot's heading (used
    when ``params.velocity_feedforward``; negative values count as 0);
    ``line_of_sight_rate_radps`` is ``omega_ff`` (used when ``params.bearing_feedforward``).
    ``range_m`` is the
    straight-line distance to the target (default: ``distance_m``), used instead of the
    forward distance while the planner steers round an obstacle and while searching.
    ``target_speed_mps`` is the target's estimated speed ``|v_t|`` (default: the forward
    speed), the pace of a coasting prediction. ``in_company``: someone other than the
    target is within ``company_radius_m``; the braking cap then assumes she stops at
    ``company_stop_decel_mps2``.

    Anti-windup covers every limit downstream of the PID too: the distance integral grows by
    the share ``speed_factor * cos(e_phi)`` of its PID increment, and not at all while the
    braking cap, the search cap, the top speed or the no-reverse clip cut the command in the
    direction the error asks for; it integrates fully when nothing holds the robot back.
    """
    dt = params.period_s
    finite = math.isfinite(distance_m) and math.isfinite(bearing_rad)
    if range_m is None or not math.isfinite(range_m):
        range_m = distance_m
    # The search turn is latched, kept through a non-finite input.
    turning = memory.search_turning and status == TrackStatus.LOST
    if status == TrackStatus.LOST and finite:
        blocked = not (math.isfinite(speed_factor) and speed_factor > 0.0)
        turning = memory.search_turning or range_m <= params.search_arrive_m or blocked
    searching = status == TrackStatus.LOST and finite and not turning
    if status not in (TrackStatus.TRACKING, TrackStatus.COASTING) and not searching or not finite:
        omega = 0.0
        if status == TrackStatus.LOST:
            omega = math.copysign(params.search_omega_radps, memory.last_bearing_rad or 1.0)
        return 0.0, omega, FollowMemory(last_bearing_rad=memory.last_bearing_rad,
                                         search_turning=turning)
    e_d = (distance_m if params.forward_distance else range_m) - params.reference_distance_m
    e_phi = bearing_rad - params.reference_bearing_rad
    if not free_way and math.isfinite(steering_rad):
        e_phi = steering_rad
        e_d = range_m - params.reference_distance_m
    if searching:
        e_d = range_m - params.search_arrive_m
    d_gains, b_gains = params.distance_pid, params.bearing_pid
    previous_dE = memory.distance_E if memory.active else dead_band(e_d, d_gains.dead_band)
    previous_bE = memory.bearing_E if memory.active else dead_band(e_phi, b_gains.dead_band)
    v_pid, i_d, E_d = pid_step(e_d, memory.distance_integral, previous_dE, dt, d_gains)
    # The bearing integral is the target's: it integrates (and acts) only while the way to
    # her is free and she is seen; steering round an obstacle or searching it holds, or it
    # would carry the detour's steering into the follow after it.
    facing = free_way and status == TrackStatus.TRACKING and not searching
    omega, i_b, E_b = pid_step(e_phi, memory.bearing_integral if facing else 0.0,
                               previous_bE, dt, b_gains)
    if not facing:
        i_b = memory.bearing_integral
    v = v_pid
    # The target's speed for the feed-forward and the braking room (feedforward_along).
    v_t = target_forward_speed_mps
    along = params.feedforward_along
    if target_receding_speed_mps is not None and math.isfinite(target_receding_speed_mps) \
            and (along == "line_of_sight" or along == "detour" and not free_way):
        v_t = target_receding_speed_mps
    if params.bearing_feedforward and free_way and not searching \
            and math.isfinite(line_of_sight_rate_radps):
        limit = b_gains.output_limit
        omega = min(limit, max(-limit, omega + line_of_sight_rate_radps))
    if params.velocity_feedforward and math.isfinite(v_t) and not searching:
        v += max(0.0, v_t)
    # Multiplicative limits (planner's speed factor, heading factor) scale the command...
    scale = min(1.0, max(0.0, speed_factor if math.isfinite(speed_factor) else 0.0)) \
        * max(0.0, math.cos(e_phi))
    wanted = v * scale
    # ... and caps clip it: search speed, braking curve, top speed, no reverse.
    v_cap = d_gains.output_limit
    if searching:
        v_cap = min(v_cap, params.search_speed_mps)
    # Her speed |v_t| (the estimate's, whichever way she walks).
    speed = target_forward_speed_mps if target_speed_mps is None else target_speed_mps
    speed = max(0.0, speed) if math.isfinite(speed) else 0.0
    if status == TrackStatus.COASTING:
        # Unseen, the prediction drifts: keep pace with it (at its speed, whichever way it
        # goes: it may walk across the robot's heading round a corner), but do not race to
        # catch it up.
        v_cap = min(v_cap, max(params.search_speed_mps, speed + params.coast_catch_up_mps))
    # Her pace: her recent top speed, following her speed down at pace_decay_mps2.
    seen = (TrackStatus.TRACKING, TrackStatus.COASTING) if params.coast_room \
        else (TrackStatus.TRACKING,)
    pace = max(speed, memory.target_pace_mps - params.pace_decay_mps2 * dt) \
        if status in seen else 0.0
    coast_s = memory.coast_s + dt if status == TrackStatus.COASTING else 0.0
    slowed = min(1.0, speed / pace) if params.stop_keeps_decel and pace > 0.0 else 1.0
    if params.braking_decel_mps2 > 0:
        # Never faster than what can still stop short of (reference - margin), seeing the
        # stop tau late, behind a target that itself needs v_t T / 2 to stop.
        a, tau = params.braking_decel_mps2, params.reaction_time_s
        room = e_d + params.braking_margin_m
        v_stop = max(0.0, v_t)
        if math.isfinite(v_stop) and status in seen:
            her = 0.0  # her stop's room, v_stop h (h = T / 2 slowed, or v / (2 b))
            if not in_company and params.target_stop_time_s > 0:
                her = v_stop * params.target_stop_time_s / 2.0 * slowed
            elif in_company and params.company_stop_decel_mps2 > 0:
                her = v_stop * v_stop / (2.0 * params.company_stop_decel_mps2)
            # A coast of c seconds has walked v_stop c of it.
            room += her if status == TrackStatus.TRACKING else max(0.0, her - v_stop * coast_s)
        cap = math.sqrt((a * tau) ** 2 + 2.0 * a * room) - a * tau if room > 0.0 else 0.0
        v_cap = min(v_cap, cap)
    v = min(v_cap, max(-params.max_reverse_mps, wanted))
    # Anti-windup over everything after the PID: the integral grows by the scale's share of
    # its increment, and not at all while a cap clips the command in the direction the error
    # asks for (conditional integration).
    clipped = wanted - v
    if abs(clipped) > 1e-9 and math.copysign(1.0, clipped) == math.copysign(1.0, E_d):
        i_d = memory.distance_integral
    else:
        i_d = memory.distance_integral + scale * (i_d - memory.distance_integral)
    # The side to search on is where the target was last *seen*, not where a coast or a
    # search took the estimate.
    last_bearing = bearing_rad if status == TrackStatus.TRACKING else memory.last_bearing_rad
    memory = FollowMemory(distance_integral=i_d, distance_E=E_d, bearing_integral=i_b,
                          bearing_E=E_b, last_bearing_rad=last_bearing, active=True,
                          target_pace_mps=pace, coast_s=coast_s)
    return v, omega, memory

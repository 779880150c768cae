"""The controller's parameters as typed, frozen structures: the body PD and QP limits
(:class:`BalanceGains`), the leg-utility scheduler (:class:`UtilityParams`) and the whole
controller (:class:`ControllerParams`).

Their own module, free of the controller's numerics, so that reading a scenario (the analysis
does, to rebuild its schedules) needs neither numba nor the FIS machinery.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated

from fistool.config import Bounds, Fraction, NonNegative, Positive, check_bounds
from fistool.control.kinds import CONTROLLERS
from fistool.errors import ParameterError

FRICTION_PYRAMIDS = ("square", "inscribed", "clipped")
Duration = Annotated[float, Bounds(0.0, 10.0, low_open=True)]  # s: one swing or stance phase


@dataclass(frozen=True)
class BalanceGains:
    """Gains of the body PD, as accelerations per unit error (so they suit any robot's mass).

    Attributes:
        kp_height, kd_height: 1/s^2 and 1/s on base height.
        kp_xy, kd_xy: 1/s^2 and 1/s on horizontal position (vs the integrated command) and
            velocity.
        kp_lateral, kd_lateral: the same across the heading, if given (else ``kp_xy``,
            ``kd_xy``): a robot that should yield fore-aft (to a leash) keeps its lateral
            balance, which a diagonal support needs.
        max_xy_error_m: position error is clipped to this, so a pushed robot does not spring back
            hard; the reference follows the robot beyond it.
        kp_att, kd_att: 1/s^2 and 1/s on roll, pitch and yaw while the horizontal force asked
            is small (walking): 1000 and 63, 5 Hz, critically damped. Each swing pitches the
            body, twice a stride: 3.8 Hz in go1's utility trot at 0.3 m/s, 5.1 Hz in its
            clocked trot. At 200 and 30 (2.3 Hz) the PD met those moments as the body's inertia
            does, and the slower utility stride pitched more for the same unmodelled moment
            (|pitch| p95 0.0047 against 0.0026 rad; 0.0021 against 0.0014 now).
        kp_att_pushed, kd_att_pushed: the attitude gains once the horizontal force asked reaches
            what friction gives all feet (``friction_margin mu m g``, a push), linear in that
            force in between, as ``horizontal_force_weight`` rises on it; None: ``kp_att``,
            ``kd_att`` throughout. A pushed body that may roll brings its swinging feet down
            sooner, and the feet's friction goes into the force that stops it: with 1000 and 63
            throughout, anymal_c's leg utility fell after a 1.5 N s/kg push at 315 deg that it
            takes at 200 and 30, and over ``push-small`` (seed 0) the utility controller's
            largest recovered impulses summed to 68.5 N s/kg against 72.5. With these
            defaults they sum to 72.5 again, the clocked trot's to 72.5 (76.5 at 200 and 30
            throughout), while the duel's median |roll| p95 (24 robot x scenario cells, seeds
            0-2) fell from 0.006 to 0.0018 rad with leg utility and 0.005 to 0.0018 with the
            clocked trot, and |pitch| p95 from 0.006 to 0.0024 and 0.004 to 0.0022.
        ki_pitch: 1/s^3 on the pitch error's integral (about the heading's lateral axis),
            clamped where it asks what ``kp_att`` asks at 0.05 rad; 0 (default): none. A leash
            pulls at a point above the CoM, a moment the body model lacks, which the PD meets
            only with a static nose-down (go1, clocked trot: 0.0011 rad; utility control at
            ``kp_att`` 200: 0.011-0.013 rad on go1 and a1). ``kp_att`` over 0.5 s takes it out
            (mean pitch below 1e-4 rad); at ``kp_att`` 200 it did so at a cost: anymal_c
            walking at 0.3 m/s survived fewer 2 N s/kg pushes (12 of 24 over 8 directions x
            seeds 0-2, against 17 of 24), so it is off by default.
        friction_margin: fraction of the friction coefficient the QP may use: the half-width
            of the square (and clipped) pyramid, or the radius the octagon is inscribed in.
        friction_pyramid: how the QP linearises the friction cone ``|F_t| <= mu F_z``:
            ``"clipped"`` (default) the square ``|F_x|, |F_y| <= margin mu F_z`` with its
            corners cut at the cone itself; ``"square"`` without the cut (the usual
            linearisation: its corners admit ``sqrt(2) margin mu F_z``, 0.68 F_z against 0.6
            at margin 0.8, and the QP parks lightly loaded feet there, which then slide:
            anymal_c's front feet were off the ground in 15-28 % of their stance ticks on the
            CoT ramp, 3.5 % with the cone respected); ``"inscribed"`` the regular octagon with
            its vertices at ``margin mu``. With ``"clipped"`` the ``paper`` suite's anymal_c
            runs all pass (with ``"square"`` its board foot slid off split walkway 1 and it fell
            on the CoT ramp); ``"inscribed"`` at margin 0.95 passed 76/84.
        fz_min_frac: least normal force of a stance foot, fraction of the weight (keeps a newly
            landed foot pressed down: at 1 % go1's front feet bounced off after touchdown).
        fz_max_frac: largest normal force of one foot, fraction of the weight.
        support_margin_frac: the body sways ahead of a lift-off so that its CoM lies this far
            inside the support the lift will leave, when that support has three feet or more
            (:mod:`fistool.control.support`); a fraction of the stance half-width (the feet's
            mean lateral distance from the centre line). None: no sway.
        horizontal_force_weight: weight of the horizontal force's error in the QP, relative to
            the moments', while the horizontal force asked is small; it rises linearly to 1 as
            that force nears what friction gives all feet (``friction_margin mu m g``). About
            the line through two feet (a trot's diagonal), or the edge of three that the CoM
            lies near, only a horizontal force across it makes a moment. At weight 1 the QP
            kept the force and let the body roll (go1 leash, |roll| p95: utility 0.021 rad,
            clocked trot 0.010); at 0.25 it holds the attitude (0.003 and 0.001 rad). The rise
            gives a push its force back: at a fixed 0.25 anymal_c's clocked trot survived 18 of
            24 pushes of 2 N s/kg, 22 with the rise. Solo-8's clocked trot falls at weight 1.
        regularization: weight of ``||F||^2`` against the wrench error (normalised by m g).
    """

    kp_height: NonNegative = 150.0
    kd_height: NonNegative = 25.0
    kp_xy: NonNegative = 20.0
    kd_xy: NonNegative = 8.0
    kp_lateral: NonNegative | None = None
    kd_lateral: NonNegative | None = None
    max_xy_error_m: NonNegative = 0.1
    kp_att: NonNegative = 1000.0
    kd_att: NonNegative = 63.0
    kp_att_pushed: NonNegative | None = 200.0
    kd_att_pushed: NonNegative | None = 30.0
    ki_pitch: NonNegative = 0.0
    friction_margin: Annotated[float, Bounds(0.0, 1.0, low_open=True)] = 0.8
    friction_pyramid: str = "clipped"
    fz_min_frac: NonNegative = 0.05
    fz_max_frac: Positive = 2.0
    support_margin_frac: NonNegative | None = 0.2
    horizontal_force_weight: Annotated[float, Bounds(0.0, 1.0, low_open=True)] = 0.25
    regularization: Annotated[float, Bounds(0.0, 1e3)] = 1e-4

    def __post_init__(self) -> None:
        if self.friction_pyramid not in FRICTION_PYRAMIDS:
            raise ParameterError(
                "controller.balance.friction_pyramid",
                self.friction_pyramid,
                " or ".join(FRICTION_PYRAMIDS),
            )
        check_bounds(self, "controller.balance")


@dataclass(frozen=True)
class UtilityParams:
    """Parameters of the utility scheduler.

    Attributes:
        utility_threshold: ``U_bar`` (layer 1).
        marginal_utility_threshold: ``U*_bar`` (layer 2), 0.6-0.8 in the paper. Where it can
            act is a property of the robot's FIS (:mod:`fistool.fis.threshold`, printed by
            ``fistool precompute``): with three legs down a leg at ``U = 0.15`` has U* between
            0.33 and 0.56 on go1 (0.28-0.61 on anymal_c) while the other two are not past
            ``U_bar`` themselves, so values above that band delay a lift-off there only when
            they are; with ``utility_dims = 3`` the band is 0.52-0.70 on go1.
        touchdown_ratio: braking/propelling FIS ratio at touchdown (0.9 in the paper; 0.5 here:
            with 0.9, go1 and anymal_c landed their feet so far ahead (0.19 m and 0.24 m from
            the hip) that they fell within 2-7 s in 5 of 8 treadmill runs, none with 0.5).
        touchdown_ratio_hind: the setpoint of the hind legs (hips behind the hips' centre)
            instead; None (default) derives every leg's setpoint from ``touchdown_ratio``: the
            legs that reach the robot's highest brake/propel ratio take it, and a leg that
            brakes less takes it scaled by its own reach over theirs
            (:func:`fistool.fis.utility.leg_touchdown_ratios`; the paper notes the choice "may
            depend on the leg and its intended function"). A knee-forward hind leg (anymal_c)
            is biased to propel, its ratio reaching only 0.68 at its front limit against 1.47
            for the fore legs: at 0.5 it landed 0.21 m ahead of its hip, its diagonal pair
            lifted and landed 30-40 ms apart, and the body rolled 1.6-3.4x as much as with the
            clocked trot. Scaled (0.23) it lands just behind the hip, and anymal_c's |roll| p95
            is within 1.2x of the clocked trot's in 5 of the duel's 6 scenarios (seed 0; 1 of 6
            before). Identical legs (go1, a1, b1) keep the ratio itself.
        workspace_margin_frac: layer 4 triggers within this fraction of the sweep range from its
            limit (a leg swung from the very edge of its workspace lifts poorly).
        utility_dims: 2 computes U (eq. 7) and U* (eq. 6) from the areas of the sagittal
            (Fx, Fz) FIS, as the paper does; 3 from the volumes of the (Fx, Fy, Fz) FIS (the
            paper's future work). Touchdown ratios and push recovery stay sagittal either way.
            With volumes, k copies of a set have k^3 times its measure rather than k^2, so the
            same thresholds sit later in a stance: on go1 a leg at U = 0.15 has U* 0.52-0.70 with
            three legs down (0.32-0.56 with areas), which puts the paper's U*_bar of 0.6-0.8
            inside the range where layer 2 decides. So 3 is the default for every experiment;
            2 is the ablation (``experiments/gait-grid.toml`` runs both).
        fis_nodes: nodes per leg of the FIS tables built at start-up.
        fis_nodes_3d: nodes per leg of the 3D tables when ``utility_dims`` is 3 (their
            mixed-volume tensor grows as (legs x nodes)^3; U is interpolated between nodes).
        sweep_limit_frac: the stance workspace of those tables, ``|x| <= frac * hip height``
            (None: the whole reachable range). It sets U's and the trade-off ratios' ``lim``:
            go1 reaches 1.14 hip heights fore and aft, far into near-straight-leg
            configurations; capped at 0.8 its ratio-0.9 touchdown (+0.08 m) and U = 0.15
            lift-off (-0.087 m) are symmetric about the hip, the paper's geometry.
        min_speed_mps: speeds below this count as this in ``dt = delta / v``.
        direction_hysteresis_mps: the sweep direction switches beyond +- this speed.
        speed_filter_hz: cut-off of the low-pass on the body's speed over its feet (the FIS
            wants the average speed over a stance, not its within-stride oscillation).
        attitude_gain: the attitude term of swing onset (:mod:`fistool.control.utility`): a
            leg's ``U_bar`` moves by this times the fore-aft distance (m) by which the support
            left would miss the CoM at mid-swing, in units of the leg's own U per metre of
            stance (1 cancels the miss in one step; 0 is the paper's onset rule).
        capture_step: swing onset's layer 0 (:func:`fistool.control.utility.onset._capture_leg`):
            when the capture point of the body's velocity error leaves the stance feet's hull,
            the leg that can catch the body lifts at once, whatever its U (the paper keeps
            onset as it is and notes it "can be adjusted according to insights from the FIS";
            standing still, a sideways push moves no foot along its sweep, U stays at 1, and
            go1 rolled over a 1 N s/kg push on four planted feet). False: the paper's onset.
        capture_swing_frac: a capture step's swing lasts this fraction of the nominal swing
            time (the body falls while the foot is in the air: go1 standing, pushed sideways
            at 2 N s/kg, rolls over before a whole swing lands and is caught by swings of
            0.65).
        capture_hasten_frac: when the capture point of the body's velocity error lies more than
            this many stance half-widths from the CoM (a push), the legs in swing end their
            swings at ``capture_swing_frac`` of the nominal swing, or now if they are past it
            (0: off). A push mid-swing leaves a diagonal support, which cannot hold the roll a
            lateral push gives: go1 trotting at 0.3 m/s, pushed at 225 deg by 1 N s/kg while
            LF and RH swung, rolled 0.4 rad before they landed and fell on all three seeds
            (the clocked trot, whose swing was ending, 0.11 rad). With this rule it stands
            on all three. Over ``push-sweep``'s three seeds it trades between robots: walking,
            go1's summed largest impulse 15.5 -> 17.5 N s/kg, anymal_c's 18.0 -> 15.5 (at 2
            half-widths anymal_c keeps its pushes and go1 loses its own).
        lateral_workspace_frac: with the body at rest (the capture point of its velocity error
            within a tenth of a stance half-width), a stance foot that has carried it for a
            swing time or longer and lies more than this many stance half-widths across from
            where it stands under its hip is at its lateral workspace limit: layer 4 lifts it as
            it does a foot at the end of its sweep (0: the sweep's limits only). The tables are
            along the sweep, so nothing else lifts a foot that a push left out to the side: go1
            standing, pushed to the right by 1.5 N s/kg, caught itself with all four feet
            0.09-0.13 m to the right of their places, stood on them while the position loop
            drew the body back over its start, and rolled over its left feet 3 s later. At rest
            only: while the body still slides the foot it leaves behind is the capture layer's
            (go1 pushed at 225 deg by 1 N s/kg had RH lifted as it fell toward it, and rolled
            over, in all three seeds).
        swing_within_support: a swing lasts no longer than the support it leaves can carry the
            body, when that support has carried it for half a swing or more: until the first of
            its legs reaches the foot x where its U falls to ``U_bar``, at the speed its foot
            moves under its hip, and at least ``capture_swing_frac`` of the nominal swing
            (:meth:`~fistool.control.utility.scheduler.UtilityScheduler._fit_swings`). A
            trot's support has just landed and keeps the whole swing; one that has stood does
            not (go1 standing on a treadmill that starts at 0.6 m/s: |roll| at most 0.054 rad
            with whole swings, 0.025 with this rule). A leg whose whole workspace is shorter
            than a swing (an injured one's) ends the swings before it reaches its limit, however
            fresh the support.
        recovery: place feet by the push-recovery rule (else nominal touchdown only).
        recovery_margin_frac: required distance of the recovery impulse inside the FIS, as a
            fraction of the weight impulse ``m g T_h``.
        max_horizon_s: longest recovery horizon.
        lateral_step_in_frac, lateral_step_out_frac: the capture-point step is limited to these
            fractions of the stance half-width toward and away from the body's centre line (an
            unlimited inward step crossed anymal_c's legs at a sideways speed of 0.5 m/s: its
            right front foot landed 0.2 m left of its hip, and the robot fell).
        sagittal_feedback_gain: the same capture-point term added fore-aft to the FIS
            touchdown (0 is the paper's pure FIS placement, which let the body run away over its
            feet within a few steps in these simulations; the recovery rule alone did not catch
            it because the nominal touchdown was already feasible).
    """

    utility_threshold: Fraction = 0.15
    marginal_utility_threshold: Fraction = 0.7
    touchdown_ratio: Positive = 0.5
    touchdown_ratio_hind: Positive | None = None
    workspace_margin_frac: Fraction = 0.08
    utility_dims: int = 3
    fis_nodes: Annotated[int, Bounds(5, 200)] = 30
    fis_nodes_3d: Annotated[int, Bounds(5, 25)] = 16
    sweep_limit_frac: Positive | None = None
    attitude_gain: NonNegative = 1.0
    min_speed_mps: Positive = 0.05
    direction_hysteresis_mps: NonNegative = 0.15
    speed_filter_hz: Positive = 0.5
    capture_step: bool = True
    capture_swing_frac: Annotated[float, Bounds(0.0, 1.0, low_open=True)] = 0.65
    capture_hasten_frac: NonNegative = 1.0
    lateral_workspace_frac: NonNegative = 0.5
    swing_within_support: bool = True
    recovery: bool = True
    recovery_margin_frac: NonNegative = 0.05
    max_horizon_s: Annotated[float, Bounds(0.0, 10.0, low_open=True)] = 0.6
    capture_point_gain: NonNegative = 1.0
    lateral_step_in_frac: NonNegative = 0.5
    lateral_step_out_frac: NonNegative = 1.0
    sagittal_feedback_gain: NonNegative = 1.0

    def __post_init__(self) -> None:
        check_bounds(self, "controller.utility")
        if self.utility_dims not in (2, 3):
            raise ParameterError(
                "controller.utility.utility_dims",
                self.utility_dims,
                "2 (areas of the sagittal FIS, the paper's) or 3 (volumes of the 3D FIS)",
            )


@dataclass(frozen=True)
class ControllerParams:
    """Controller settings; defaults suit the bundled quadrupeds.

    Attributes:
        kind: ``"stand" | "baseline-trot" | "baseline-walk" | "utility"``. The clocked
            baselines follow the leg count: ``baseline-trot`` alternates two supports (a
            quadruped's trot, a hexapod's tripod), ``baseline-walk`` lifts one leg at a time
            (a quadruped's lateral-sequence walk, a hexapod's wave).
        swing_time_s: nominal swing duration; None (default): the paper's Cheetah 3 swing,
            0.25 s at a 0.5 m hip height, scaled by the pendulum time ``sqrt(h / g)`` of the
            robot's hip height h (equal Froude number): :func:`swing_time_for`.
        stance_time_s: nominal stance duration of the clocked gaits (default 1.2 swing times
            for the trot, 0.3 s on Cheetah 3; ``(legs - 1) x swing_time_s`` for the walk).
        step_height_m: swing apex height (default 0.25 x hip height).
        raibert_gain: velocity-error foot-placement gain, in units of sqrt(h/g).
        max_step_frac: largest touchdown distance from the hip, fraction of the hip height.
        start_delay_s: stand still this long before the first step.
        swing_kp_per_kg: Cartesian swing stiffness per kg of robot mass, N/m/kg.
        early_contact_phase: foot contact ends a swing only after this fraction of it (earlier
            contacts are the foot still leaving a moving belt, or scuffing).
        swing_damping_ratio: swing damping, relative to critical for a leg's own mass.
        swing_reaction: ask the stance feet also for the moment the swing legs take from the
            body, ``(foot - CoM) x F`` for each swing foot's PD force F. Without it the body met
            a swing's pitch only once it had pitched (go1 leash, |pitch| p95: utility 0.026 ->
            0.010 rad, clocked trot 0.015 -> 0.005; the utility's mean nose-down, 0.013 rad
            with its long strides, goes).
        surface_filter_hz: cut-off of the low-pass filter on the surface-velocity estimate.
        surface_settle_swings: a stance foot enters that estimate once it has been down this
            many swing times (a landing foot slides with the body at first); while no foot
            has, the estimate holds.
        balance: stance PD gains and QP limits.
        utility: the leg-utility scheduler's parameters (``kind = "utility"``).
    """

    kind: str = "baseline-trot"
    swing_time_s: Duration | None = None
    stance_time_s: Duration | None = None
    step_height_m: Positive | None = None
    raibert_gain: NonNegative = 0.5
    max_step_frac: Positive = 0.6
    start_delay_s: NonNegative = 0.3
    swing_kp_per_kg: Positive = 40.0
    early_contact_phase: Fraction = 0.6
    swing_reaction: bool = True
    swing_damping_ratio: NonNegative = 0.7
    surface_filter_hz: Positive = 5.0
    surface_settle_swings: NonNegative = 0.5
    balance: BalanceGains = field(default_factory=BalanceGains)
    utility: UtilityParams = field(default_factory=UtilityParams)

    def __post_init__(self) -> None:
        if self.kind not in CONTROLLERS:
            raise ParameterError("controller.kind", self.kind, f"one of {', '.join(CONTROLLERS)}")
        check_bounds(self, "controller")


#: The paper's Cheetah 3: 0.25 s swings at a 0.5 m nominal hip height (Sec. IV).
CHEETAH_SWING_TIME_S = 0.25
CHEETAH_HIP_HEIGHT_M = 0.5


def swing_time_for(p: ControllerParams, hip_height_m: float) -> float:
    """The swing time on a robot of nominal hip height ``hip_height_m``: ``p.swing_time_s`` if
    set, else Cheetah 3's scaled by ``sqrt(h / 0.5 m)``. Why: a swing must land before the
    stance legs run out of sweep, and the sweep shrinks with the legs. A 3 kg hexapod (0.12 m
    hips) fell at 0.4 m/s with 0.25 s swings, its stance tripod at the end of its workspace
    while the other still swung; at 0.12-0.18 s it walks 0.4 and 0.5 m/s."""
    if p.swing_time_s is not None:
        return p.swing_time_s
    return CHEETAH_SWING_TIME_S * math.sqrt(hip_height_m / CHEETAH_HIP_HEIGHT_M)

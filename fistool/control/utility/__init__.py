"""The leg-utility gait scheduler (Sec. III): no clock, no phase variable.

A leg lifts off because its impulse capability says so, and lands where the impulse trade-off
ratio says, or where the recovery impulse fits the combined FIS:

Swing onset, the four layers of Sec. III-B, for each stance leg every tick:
  1. ``U < U_bar``: its remaining impulse capability has run low (eq. 7), ``U_bar`` moved by
     the attitude term below;
  2. ``U* < U*_bar``: the other stance legs can do without it (eq. 6);
  3. it stays in stance while a neighbouring leg swings (footnote 4);
  4. a foot within ``workspace_margin_m`` of its sweep limit makes its swinging neighbours
     plant, then swings itself, whatever 1-2 say;
  and when layer 2 holds every spent leg while none swings, the least needed of them (lowest
  U*) lifts (else nothing would, until layer 4).

The attitude term (footnote 5, Sec. V: a leg may lift when the legs left can hold the body's
attitude). Lifting leg k leaves the other stance feet to carry the body over the swing, less
k's partners: the legs that landed with it (within ``TOGETHER_FRAC`` of a swing time) and are
not its neighbours, which lift with it as one support (a trot's diagonal pair, a tripod).
Where the body's heading line through the CoM crosses the support left (the segment of a
diagonal pair, the polygon of three or more feet), predicted at mid-swing with the feet moving
at the body's speed over them, gives the fore-aft distance ``e`` by which it misses the CoM (0
when it holds the CoM; :func:`_support_miss`). The gravity moment ``m g e`` is what a line
support cannot resist, and ``e`` only grows while k waits, so k's ``U_bar`` moves by
``attitude_gain e (1 - U) / (x_touchdown - x)`` (``e`` in units of k's own U per metre of its
stance so far; gain 1 cancels the miss in one step), within ``[0, (1 + U_bar) / 2]``: up when
the support left would trail the CoM (k lifts sooner), down when it would lead (k waits). It
moves up only for the most spent support (no stance leg outside k's partners has a lower U): a
fresher pair lifting first leaves the spent one to carry the swing. Partners are one support:
a partner of a leg that has just lifted follows it past layer 2, which decided for both; and a
leg whose ``U_bar`` the term raised passes layer 2 too (holding it on U* lets the body run on
past the support it would leave: go1's injured-leg runs rolled 0.45 rad that way). With
``attitude_gain = 0`` layer 2 judges each leg alone, as in the paper, and may hold a diagonal
partner: the "half-trot" of Fig. 5.

Why: without the term the onset rule has no preferred phase between legs, only bounds. A
trot's diagonal pairs drift until the neighbour rule holds one pair, and lock one swing apart
with the pair left in stance late in its own stance (go1 on a 0.3 m/s belt: pair offset 0.26 of
a cycle, |roll| p95 0.26 rad against 0.06 for the clocked trot; 0.50 and 0.03 rad with it).
From a square stance, where all four feet lose utility together, it lifts the first diagonal
pair early, before the pair left trails the CoM.

Touchdown (Sec. III-A): the foot x (relative to the hip) where the braking/propelling ratio of
the FIS equals the leg's setpoint (forward-movement FIS when the body moves forward over its
feet, backward-movement FIS when backward; switched online with hysteresis): ``touchdown_ratio``
for the legs that reach the robot's highest ratio, scaled by its own reach for a leg that
brakes less (:func:`fistool.fis.utility.leg_touchdown_ratios`). The FIS time scale
``dt = delta / v`` uses the body's speed relative to its stance feet (leg kinematics only), so
it holds on ground, on a treadmill and on a split walkway alike.

Push recovery (Sec. III-C, Fig. 3): the recovery impulse ``(m (v_cmd - v), m g T_h)`` over the
horizon ``T_h`` until the next swing onset must lie in the combined FIS of the stance legs over
that horizon plus the swing leg's from its touchdown; the touchdown is the feasible node
closest to nominal (with a margin), re-planned every tick (N-step recovery). Lateral placement
follows the capture point, limited so the legs never cross.

A stance leg counts as support once its foot has touched the ground (a swing that ran out of
time ends in a stance still reaching down). The per-tick work is compiled with numba (one
kernel for swing onset, one for a touchdown), on state kept in arrays by the scheduler object
and handed to them in named groups (:mod:`.structs`):
``benchmarks/bench_utility.py`` measures it against the explicit Minkowski sums.

Modules: :mod:`.onset` (layers 1-4, the attitude term, the yield rule), :mod:`.touchdown`,
:mod:`.recovery`, :mod:`.scheduler` (:class:`UtilityScheduler`), :mod:`.rules` (rule codes,
the recovery record's fields), :mod:`.structs` (the kernels' parameter and state records and
their argument groups, by name).
"""

from fistool.control.params import UtilityParams
from fistool.control.utility.onset import _partners, _support_miss
from fistool.control.utility.recovery import _interp
from fistool.control.utility.rules import (
    RECOVERY_FIELDS,
    RULE_MARGINAL_HIGH,
    RULE_NAMES,
    RULE_NEIGHBOUR,
    RULE_NONE,
    RULE_SWING,
    RULE_UTILITY_HIGH,
    RULE_WORKSPACE,
    RULE_YIELD,
)
from fistool.control.utility.scheduler import UtilityScheduler

__all__ = [
    "RECOVERY_FIELDS",
    "RULE_MARGINAL_HIGH",
    "RULE_NAMES",
    "RULE_NEIGHBOUR",
    "RULE_NONE",
    "RULE_SWING",
    "RULE_UTILITY_HIGH",
    "RULE_WORKSPACE",
    "RULE_YIELD",
    "UtilityParams",
    "UtilityScheduler",
    "_interp",
    "_partners",
    "_support_miss",
]

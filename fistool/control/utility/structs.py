"""The typed structures the utility scheduler's compiled kernels share, by name.

Constants and state are NumPy records, read and written by field name (they were packed
arrays read through hand-kept index constants, ``prm[P_U_BAR]``, ``st[S_DIRECTION]``):

- :data:`TICK_PARAMS` (:func:`tick_params`): the run's thresholds, gains and robot constants;
- :data:`STATE` (:func:`new_state`): the scheduler's scalar state across ticks.

The arrays come in named groups, ``NamedTuple`` s the scheduler holds: :class:`UtilityTables`,
:class:`SweepTables`, :class:`LegGeometry`, :class:`Decisions` and, per tick, :class:`Tick`.
A kernel takes them unpacked, ``kernel(*tables, *legs, params, state, *decisions, ...)``, its
parameters named as the groups' fields (``tests/control/test_utility.py`` checks the order).
The scheduler calls it through a compiled wrapper that takes all of them as one
:class:`KernelData` (a numba ``StructRef`` holding the same arrays, built once per run) plus
the tick's own values: numba unboxes every argument at every call, 9.4 us for 50 arrays
against 1 us for one structure (measured), and the tick has a 50 us budget.

Table arrays index legs in the tables' order (``LegGeometry.tl`` maps leg order to it).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba
import numpy as np
from numba.core import types
from numba.experimental import structref
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: The run's constants (``UtilityParams`` resolved for the robot), one record.
TICK_PARAMS = np.dtype(
    [
        ("u_bar", np.float64),  # U_bar, the utility threshold of layer 1
        ("us_bar", np.float64),  # U*_bar, the marginal-utility threshold of layer 2
        ("min_speed_mps", np.float64),  # speed floor of the FIS time scale delta / v
        ("hysteresis_mps", np.float64),  # speed that flips the sweep direction
        ("filter_hz", np.float64),  # low-pass of the body's speed over its feet
        ("half_width_m", np.float64),  # mean lateral foot offset from the centre line
        ("swing_time_s", np.float64),
        ("recovery", np.bool_),  # push recovery (Sec. III-C) on
        ("recovery_margin_frac", np.float64),  # margin the impulse needs, of m g horizon
        ("max_horizon_s", np.float64),  # longest recovery horizon
        ("capture_point_gain", np.float64),  # lateral touchdown step per capture-point error
        ("sagittal_gain", np.float64),  # fore-aft step per velocity error, in sqrt(h/g)
        ("step_in_frac", np.float64),  # largest inward lateral step, of the half width
        ("step_out_frac", np.float64),  # largest outward lateral step, of the half width
        ("mass_kg", np.float64),
        ("hip_height_m", np.float64),
        ("attitude_gain", np.float64),  # the attitude term's gain (0: off)
        ("capture_step", np.bool_),  # layer 0: step when the capture point leaves the support
        ("capture_swing_frac", np.float64),  # a capture step's swing time, of the nominal
        ("capture_hasten_frac", np.float64),  # capture-point offset that ends swings, half-widths
        ("lateral_workspace_frac", np.float64),  # lateral foot offset that lifts, half-widths
    ]
)

#: The scheduler's state across ticks: the body's filtered speed over its stance feet along
#: the heading (m/s), the last tick's time (NaN before the first), the sweep direction (0
#: forward, 1 backward), the FIS time scale of the first leg (s), the heading's cos and sin.
STATE = np.dtype(
    [
        ("v_rel", np.float64),
        ("t_last", np.float64),
        ("direction", np.int64),
        ("dt", np.float64),
        ("cos", np.float64),
        ("sin", np.float64),
    ]
)


def tick_params(**values: float | bool) -> NDArray[np.void]:
    """A one-record :data:`TICK_PARAMS` array; every field must be given."""
    missing = set(TICK_PARAMS.names or ()) - set(values)
    extra = set(values) - set(TICK_PARAMS.names or ())
    if missing or extra:
        raise TypeError(f"tick_params: missing {sorted(missing)}, unknown {sorted(extra)}")
    out = np.zeros(1, dtype=TICK_PARAMS)
    for k, v in values.items():
        out[0][k] = v
    return out


def new_state(direction: int) -> NDArray[np.void]:
    """A fresh one-record :data:`STATE` array (the kernels write its record in place)."""
    st = np.zeros(1, dtype=STATE)
    st[0] = (0.0, np.nan, direction, 0.0, 1.0, 0.0)
    return st


class UtilityTables(NamedTuple):
    """The tables of U and U*: ``u_dims`` 2 (mixed areas ``u_C2``) or 3 (volumes ``u_C3``)."""

    u_dims: int
    u_C2: FloatArray
    u_C3: FloatArray
    u_x0: FloatArray  # (L,) first node's x per table leg, m
    u_delta: FloatArray  # (L,) node spacing per table leg, m
    u_N: int  # nodes per leg


class SweepTables(NamedTuple):
    """The 2D tables of touchdown and recovery."""

    H: FloatArray  # support values of the node FFSs on the shared normals
    x0t: FloatArray  # (L,) first node's x per table leg, m
    deltat: FloatArray  # (L,) node spacing per table leg, m
    N: int  # nodes per leg
    normals: FloatArray  # (K, 2) the shared edge normals
    td_nominal: FloatArray  # (2, n) touchdown x from the hip by the impulse ratio, per direction
    area: FloatArray  # (2, n, N) pFIS area (or volume) profile of U's tables, per direction
    xnodes: FloatArray  # (n, N) node x of the 2D tables, m
    xnodes_u: FloatArray  # (n, N) node x of U's tables, m


class LegGeometry(NamedTuple):
    """Each leg (leg order): its table leg, sweep, workspace, neighbours and side."""

    tl: IntArray  # table leg of each leg
    x_min: FloatArray  # sweep limits, foot x from the hip, m
    x_max: FloatArray
    margin_x: FloatArray  # the workspace rule's margin inside the limits, m
    delta: FloatArray  # node spacing of the leg's sweep, m
    neighbours: IntArray  # (n, k) neighbour legs, -1 padded
    side: FloatArray  # +1 left, -1 right
    off_y: FloatArray  # standing lateral foot offset from the hip, m


class Decisions(NamedTuple):
    """What the tick decides and remembers per leg (arrays written in place, and logged)."""

    since_ref: FloatArray  # the stance start U's reference was taken at, s
    td_x: FloatArray  # foot x at the leg's last touchdown (U's reference), m
    x: FloatArray  # foot x from the hip along the heading now, m
    U: FloatArray
    Us: FloatArray
    u_bar_k: FloatArray  # the U_bar each leg lifts at after the attitude term
    miss: FloatArray  # fore-aft miss of the CoM by the support left if the leg lifts, m
    rule: IntArray  # the rule that decided (``rules.RULE_*``)
    partners: BoolArray  # (n, n) this tick's partners of each leg (``onset._partners``)
    plants: BoolArray  # swinging legs the workspace rule plants now
    swing_dir: IntArray  # sweep direction each swing started with (-1: none yet)
    caught: BoolArray  # the swing was started by layer 0 (a capture step)
    swing_scale: FloatArray  # this swing's duration, in nominal swing times
    lo_cache: FloatArray  # (n, 3) where U reaches U_bar: (touchdown x, direction, x)
    rec: FloatArray  # (n, 7) the last recovery decision (``rules.RECOVERY_FIELDS``)


class Tick(NamedTuple):
    """What the controller sees this tick (world frame)."""

    t: float
    R: FloatArray  # (3, 3) base orientation
    com: FloatArray  # (3,)
    foot_pos: FloatArray  # (n, 3)
    hip_pos: FloatArray  # (n, 3)
    base_vel: FloatArray  # (3,)
    surface_vel: FloatArray  # (3,) low-passed velocity of the ground under the stance feet
    v_cmd: FloatArray  # (3,) commanded velocity over the ground
    swing: BoolArray  # (n,) legs in swing
    landed: BoolArray  # (n,) stance legs whose foot has found the ground
    since_s: FloatArray  # (n,) when each leg's mode began, s


#: What :class:`KernelData` holds, by name: the fields of every group a kernel takes.
KERNEL_DATA_FIELDS = (
    *UtilityTables._fields,
    *SweepTables._fields,
    *LegGeometry._fields,
    "prm",
    "state",
    *Decisions._fields,
)


@structref.register
class KernelDataType(types.StructRef):
    """numba's type of :class:`KernelData`."""

    def preprocess_fields(self, fields: Any) -> tuple[tuple[str, Any], ...]:
        return tuple((name, types.unliteral(t)) for name, t in fields)


class KernelData(structref.StructRefProxy):
    """The groups' arrays and constants in one compiled structure (fields
    :data:`KERNEL_DATA_FIELDS`), shared with the scheduler: the arrays are the same buffers,
    so what a kernel writes the scheduler reads. Build it with :func:`kernel_data`."""

    args: tuple[Any, ...]  # the fields in order, for a Python-mode call of a kernel


structref.define_proxy(KernelData, KernelDataType, list(KERNEL_DATA_FIELDS))


def kernel_data(
    tables: UtilityTables,
    sweep: SweepTables,
    legs: LegGeometry,
    prm: NDArray[np.void],
    state: NDArray[np.void],
    decisions: Decisions,
) -> KernelData:
    """One :class:`KernelData` of the groups (the arrays are shared, not copied)."""
    args = (*tables, *sweep, *legs, prm, state, *decisions)
    d = _new_kernel_data(*args)
    d.args = args
    return d


@numba.njit(cache=True)
def _new_kernel_data(*args: Any) -> KernelData:
    """``KernelData(*args)``, compiled and cached: the proxy's own constructor is compiled in
    every process (1.1 s of every utility run's start-up, measured), since numba does not cache
    it."""
    return KernelData(*args)


def kernel_args(d: KernelData, kernel: Any) -> tuple[Any, ...]:
    """The fields of ``d`` that compiled ``kernel`` takes, in its parameters' order (its
    leading parameters are named as the groups' fields): a Python-mode call,
    ``kernel.py_func(*kernel_args(d, kernel), *tick)``, as the cross-check test makes."""
    import inspect

    fields = dict(zip(KERNEL_DATA_FIELDS, d.args, strict=True))
    names = list(inspect.signature(kernel.py_func).parameters)
    return tuple(fields[n] for n in names if n in fields)


# A group's fields out of a KernelData, as a tuple a wrapper passes on with ``*``: each group is
# spelt once, here, in its NamedTuple's order (a test checks it).


@numba.njit(cache=True)
def utility_tables(d: KernelData) -> tuple[Any, ...]:
    """The :class:`UtilityTables` fields of ``d``, in order."""
    return (
        d.u_dims,
        d.u_C2,
        d.u_C3,
        d.u_x0,
        d.u_delta,
        d.u_N,
    )


@numba.njit(cache=True)
def sweep_tables(d: KernelData) -> tuple[Any, ...]:
    """The :class:`SweepTables` fields of ``d``, in order."""
    return (
        d.H,
        d.x0t,
        d.deltat,
        d.N,
        d.normals,
        d.td_nominal,
        d.area,
        d.xnodes,
        d.xnodes_u,
    )


@numba.njit(cache=True)
def leg_geometry(d: KernelData) -> tuple[Any, ...]:
    """The :class:`LegGeometry` fields of ``d``, in order."""
    return (
        d.tl,
        d.x_min,
        d.x_max,
        d.margin_x,
        d.delta,
        d.neighbours,
        d.side,
        d.off_y,
    )


@numba.njit(cache=True)
def decisions(d: KernelData) -> tuple[Any, ...]:
    """The :class:`Decisions` fields of ``d``, in order."""
    return (
        d.since_ref,
        d.td_x,
        d.x,
        d.U,
        d.Us,
        d.u_bar_k,
        d.miss,
        d.rule,
        d.partners,
        d.plants,
        d.swing_dir,
        d.caught,
        d.swing_scale,
        d.lo_cache,
        d.rec,
    )

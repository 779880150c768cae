"""Precomputed FIS tables for a robot: the offline half of the method (Sec. II-B, "pFIS").

Everything the controller asks per tick reduces to look-ups in these tables:

* ``volume[d, l, i]``: area (2D) or volume (3D) of leg l's pFIS at node i for sweep direction d,
  and of its positive and negative parts (``volume_pos``, ``volume_neg``), in N^2 (N^3): multiply
  by ``dt^2`` (``dt^3``) for the FIS.
* ``mixed[a, b]`` (2D): mixed areas ``V(F_a, F_b)`` of every pair of node FFSs of all legs
  (``a = l * N + i``). Since the pFIS are Minkowski sums of node FFSs and mixed area is
  Minkowski-bilinear, every area of every combination of legs follows by cumulative sums.
  ``mixed[a, b, c]`` (3D): the mixed volumes of every triple, for the same reason (volume is a
  cubic form); built when ``L * N <= MAX_MIXED_3D`` (the tensor has ``(L N)^3`` entries), else
  empty.
* 2D only, ``support[l, i, k]``: support function of each node FFS along the shared unit
  ``normals[k]``, the union of all their edge normals: a Minkowski sum's edge normals are among
  its summands', so ``p in sum`` iff ``u_k . p <= sum h(u_k)`` for every k.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from fistool.errors import ParameterError
from fistool.fis.ffs import feasible_force_sets, fz_cap_active
from fistool.fis.sets import cumulative_pfis, positive_part, volume
from fistool.geometry import edge_normals, mixed_area_matrix, mixed_volume_tensor, support
from fistool.robot import LegSweep, RobotModel, leg_sweep

FloatArray = NDArray[np.float64]
GRAVITY = 9.81
FZ_MAX_WEIGHTS = 4.0  # default normal force cap: this many robot weights per leg


MAX_NODES = 1000  # nodes per leg sweep (sub-millimetre spacing on any legged robot)


@dataclass(frozen=True)
class FISParams:
    """Parameters of a precomputation; ``None`` fields resolve from the robot.

    Attributes:
        n_nodes: nodes per leg sweep (>= 2).
        hip_height_m: hip height over the ground for the sweep; default the robot's nominal.
        mu: friction coefficient; default the robot's (0.6 unless its override says).
        friction: False for the actuation-only sets (no friction cone; ``Fz >= 0`` stays).
        dims: 2 (sagittal Fx, Fz) or 3 (Fx, Fy, Fz).
        fz_max_N: normal force cap per leg, N; default ``FZ_MAX_WEIGHTS`` robot weights.
        sweep_limit_frac: caps the sweep at ``|x| <= sweep_limit_frac * hip height`` (the stance
            workspace short of full reach); None sweeps the whole reachable range.
    """

    n_nodes: int = 50
    hip_height_m: float | None = None
    mu: float | None = None
    friction: bool = True
    dims: int = 2
    fz_max_N: float | None = None
    sweep_limit_frac: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.n_nodes, int) or not 2 <= self.n_nodes <= MAX_NODES:
            # The mixed-area table grows as (legs x nodes)^2: 400 nodes take 4 s, 1000 about 25.
            raise ParameterError("nodes", self.n_nodes, f"an integer in [2, {MAX_NODES}]")
        if self.dims not in (2, 3):
            raise ParameterError("dims", self.dims, "2 or 3")
        if self.mu is not None and not (np.isfinite(self.mu) and self.mu > 0):
            raise ParameterError("mu", self.mu, "a friction coefficient > 0")
        if self.hip_height_m is not None and not (
            np.isfinite(self.hip_height_m) and self.hip_height_m > 0
        ):
            raise ParameterError("hip_height_m", self.hip_height_m, "a height > 0 m")
        if self.fz_max_N is not None and not (np.isfinite(self.fz_max_N) and self.fz_max_N > 0):
            raise ParameterError("fz_max_N", self.fz_max_N, "a force > 0 N")
        if self.sweep_limit_frac is not None and not (
            np.isfinite(self.sweep_limit_frac) and self.sweep_limit_frac > 0
        ):
            raise ParameterError("sweep_limit_frac", self.sweep_limit_frac, "a fraction > 0")

    def resolved(self, robot: RobotModel) -> FISParams:
        """These parameters with every ``None`` replaced by the robot's value."""
        return replace(
            self,
            hip_height_m=float(self.hip_height_m or robot.hip_height_m),
            mu=float(self.mu if self.mu is not None else robot.mu),
            fz_max_N=float(self.fz_max_N or FZ_MAX_WEIGHTS * robot.mass_kg * GRAVITY),
        )

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


def _ro(a: NDArray) -> NDArray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class FISTables:
    """Precomputed FFS/pFIS tables of one robot (see the module docstring for the layout).

    Attributes:
        robot: robot name; fingerprint: hash of its URDF and override.
        params: resolved :class:`FISParams`.
        legs: leg names, in table order.
        x: ``(L, N)`` node foot x relative to the hip, m, ascending per leg.
        spacing_m: ``(L,)`` internode distance delta per leg, m.
        singular: ``(L, N)`` near-singular nodes; cap_active: ``(L, N)`` nodes where the Fz cap
            shapes the FFS.
        ffs_vertices: ``(L, N, Vmax, d)`` node FFS vertices (CCW in 2D), padded; ffs_count:
            ``(L, N)`` how many are real.
        volume, volume_pos, volume_neg: ``(2, L, N)`` pFIS area/volume for the forward (0) and
            backward (1) sweeps, N^d.
        mixed: ``(L*N, L*N)`` node FFS mixed areas, N^2 (2D); ``(L*N, L*N, L*N)`` mixed
            volumes, N^3 (3D, when ``L*N <= MAX_MIXED_3D``, else empty).
        normals: ``(K, 2)`` unit normals; support: ``(L, N, K)`` node FFS support values, N (2D).
        meta: provenance (package versions, timing), not compared on load.
    """

    robot: str
    fingerprint: str
    params: FISParams
    legs: tuple[str, ...]
    x: FloatArray
    spacing_m: FloatArray
    singular: NDArray[np.bool_]
    cap_active: NDArray[np.bool_]
    ffs_vertices: FloatArray
    ffs_count: NDArray[np.int64]
    volume: FloatArray
    volume_pos: FloatArray
    volume_neg: FloatArray
    mixed: FloatArray
    normals: FloatArray
    support: FloatArray
    meta: dict[str, object] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        L, N = len(self.legs), self.params.n_nodes
        if self.x.shape != (L, N) or self.volume.shape != (2, L, N):
            raise ValueError("FISTables arrays disagree with legs x nodes")
        d = self.params.dims
        if self.mixed.ndim != d or (self.mixed.size and self.mixed.shape != (L * N,) * d):
            raise ValueError(f"mixed {self.mixed.shape}, expected {(L * N,) * d} for {d}D tables")
        for k in (
            "x",
            "spacing_m",
            "singular",
            "cap_active",
            "ffs_vertices",
            "ffs_count",
            "volume",
            "volume_pos",
            "volume_neg",
            "mixed",
            "normals",
            "support",
        ):
            object.__setattr__(self, k, _ro(getattr(self, k)))

    @property
    def n_nodes(self) -> int:
        return self.params.n_nodes

    @property
    def dims(self) -> int:
        return self.params.dims

    def leg_index(self, leg: str) -> int:
        """Row of a leg in the tables."""
        if leg not in self.legs:
            raise ParameterError("leg", leg, f"one of {', '.join(self.legs)}")
        return self.legs.index(leg)

    def ffs(self, leg: str, node: int) -> FloatArray:
        """``(V, d)`` vertices of a node's FFS, GRF on the foot, world-aligned, N."""
        l = self.leg_index(leg)
        return np.array(self.ffs_vertices[l, node, : self.ffs_count[l, node]])

    def ffs_list(self, leg: str) -> list[FloatArray]:
        return [self.ffs(leg, i) for i in range(self.n_nodes)]

    def pfis(self, leg: str, direction: str | int) -> list[FloatArray]:
        """Explicit pFIS vertices at every node for a sweep direction (recomputed sums), N."""
        return cumulative_pfis(self.ffs_list(leg), direction)


# Largest L * N for which 3D tables carry the mixed-volume tensor ((L N)^3 floats: 8 MB at 100;
# the per-tick query's cumulative tensor has 8 times as many).
MAX_MIXED_3D = 100


def _pack(sets: list[list[FloatArray]], dims: int) -> tuple[FloatArray, NDArray[np.int64]]:
    L, N = len(sets), len(sets[0])
    vmax = max(len(P) for row in sets for P in row)
    out = np.zeros((L, N, vmax, dims))
    count = np.zeros((L, N), dtype=np.int64)
    for l, row in enumerate(sets):
        for i, P in enumerate(row):
            out[l, i, : len(P)] = P
            out[l, i, len(P) :] = P[0] if len(P) else 0.0
            count[l, i] = len(P)
    return out, count


Progress = Callable[[str, int, int], None]


def precompute(
    robot: RobotModel, params: FISParams | None = None, progress: Progress | None = None
) -> FISTables:
    """Build the FIS tables of a robot: sweeps, node FFSs, pFIS volumes, mixed areas, supports.

    Args:
        robot: a loaded robot (:func:`fistool.load_robot`).
        params: precomputation parameters (defaults: 50 nodes, 2D, the robot's hip height and mu).
        progress: called as ``progress(stage, done, total)`` as each stage advances (per leg,
            per leg and direction, per row of mixed volumes).

    Returns:
        The tables; ``meta["seconds"]`` holds the wall time.
    """
    t0 = time.perf_counter()
    say: Progress = progress or (lambda stage, done, total: None)
    p = (params or FISParams()).resolved(robot)
    assert p.hip_height_m is not None and p.fz_max_N is not None
    mu = p.mu if p.friction else None
    L, N = len(robot.legs), p.n_nodes
    sweeps: list[LegSweep] = []
    ffs = []
    for k, leg in enumerate(robot.legs):
        limit = None if p.sweep_limit_frac is None else p.sweep_limit_frac * p.hip_height_m
        sw = leg_sweep(robot, leg, p.n_nodes, p.hip_height_m, limit)
        sweeps.append(sw)
        ffs.append(
            feasible_force_sets(
                sw.jacobian, leg.torque_lower, leg.torque_upper, mu, p.fz_max_N, p.dims
            )
        )
        say("leg sweeps and feasible force sets", k + 1, L)
    vol = np.zeros((3, 2, L, N))  # total, positive, negative
    for l in range(L):
        for d in (0, 1):
            for i, P in enumerate(cumulative_pfis(ffs[l], d)):
                total, pos = volume(P), volume(positive_part(P))
                vol[:, d, l, i] = total, pos, total - pos  # Fx = 0 splits the set in two
            say("pFIS volumes (legs x directions)", 2 * l + d + 1, 2 * L)
    if p.dims == 2:
        flat = [P for row in ffs for P in row]
        mixed = mixed_area_matrix(flat)
        normals = np.concatenate([edge_normals(P) for P in flat])
        ang = np.round(np.arctan2(normals[:, 1], normals[:, 0]), 12)
        _, keep = np.unique(ang, return_index=True)
        normals = normals[np.sort(keep)]
        sup = np.array([[support(P, normals) for P in row] for row in ffs])
    else:
        flat = [P for row in ffs for P in row]
        if L * N <= MAX_MIXED_3D:
            mixed = mixed_volume_tensor(
                flat, progress=lambda done, total: say("mixed volumes", done, total)
            )
        else:
            mixed = np.zeros((0, 0, 0))
        normals, sup = np.zeros((0, 3)), np.zeros((L, N, 0))
    verts, count = _pack(ffs, p.dims)
    return FISTables(
        robot=robot.name,
        fingerprint=robot.fingerprint,
        params=p,
        legs=robot.leg_names,
        x=np.array([s.x for s in sweeps]),
        spacing_m=np.array([s.spacing_m for s in sweeps]),
        singular=np.array([s.singular for s in sweeps]),
        cap_active=np.array([[fz_cap_active(P, p.fz_max_N) for P in row] for row in ffs]),
        ffs_vertices=verts,
        ffs_count=count,
        volume=vol[0],
        volume_pos=vol[1],
        volume_neg=vol[2],
        mixed=mixed,
        normals=normals,
        support=sup,
        meta={"seconds": time.perf_counter() - t0},
    )

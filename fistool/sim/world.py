"""Worlds: flat ground, treadmill belts (moving surfaces) and static boards.

Belts are static boxes whose top surface moves (MuJoCo's geom ``surfacevel``, set every tick
from the belt's speed schedule), so a treadmill adds no degrees of freedom and its speed can
change at run time. Boards sit on top of belts; a foot on a board stands still while its
neighbours on the belt are carried backward (the split walkway of the paper's Fig. 1 and 6).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from fistool.robot.model import RobotModel
from fistool.sim.mjcf import WORLD_CONTYPE, SimParams
from fistool.sim.scenario import Board, World

FloatArray = NDArray[np.float64]
BOX_THICKNESS_M = 0.05
GROUND = "ground"
WORLD_PRIORITY = 1  # above the robot geoms (0): the surface sets the contact's friction


@dataclass(frozen=True)
class Surface:
    """A walkable surface: its name, kind (``ground | belt | board``), extent and top height."""

    name: str
    kind: str
    x_range_m: tuple[float, float]
    y_range_m: tuple[float, float]
    height_m: float


def board_ranges(
    board: Board, robot: RobotModel, foot_xy: FloatArray
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The board's x and y ranges: explicit, or around the standing feet it lies under.

    A board laid under legs is padded by ``pad_m`` but stops half-way (fore-aft) to the
    standing foot of any other leg within its width: the same pad that fits a long robot
    (anymal_c's fore and hind feet stand 0.6 m apart) would reach under a short one's hind
    foot (go1's, 0.38 m behind), which would then land on the board and stop cycling.
    """
    if board.x_range_m is not None and board.y_range_m is not None:
        return board.x_range_m, board.y_range_m
    idx = [robot.leg_names.index(n) for n in board.under_legs]
    pts = foot_xy[idx]
    (px, py) = board.pad_m
    x_lo, x_hi = float(pts[:, 0].min() - px), float(pts[:, 0].max() + px)
    y_lo, y_hi = float(pts[:, 1].min() - py), float(pts[:, 1].max() + py)
    for k in range(len(foot_xy)):
        if k in idx or not y_lo <= foot_xy[k, 1] <= y_hi:
            continue
        x = float(foot_xy[k, 0])
        if x < pts[:, 0].min():
            x_lo = max(x_lo, 0.5 * (x + float(pts[:, 0].min())))
        elif x > pts[:, 0].max():
            x_hi = min(x_hi, 0.5 * (x + float(pts[:, 0].max())))
    return (x_lo, x_hi), (y_lo, y_hi)


def add_world(
    spec: mujoco.MjSpec,
    world: World,
    robot: RobotModel,
    foot_xy: FloatArray,
    params: SimParams,
) -> list[Surface]:
    """Add ground, belts and boards to ``spec``; return the surfaces, highest first.

    ``foot_xy`` is ``(n_legs, 2)``, the standing feet in the world (to lay boards under legs).
    """
    mu = world.mu if world.mu is not None else robot.mu
    common = dict(
        contype=WORLD_CONTYPE,
        conaffinity=WORLD_CONTYPE | 2,
        friction=[mu, 0.005, 0.0001],
        condim=3,
        solref=[params.contact_timeconst_s, 1.0],
        # MuJoCo mixes two geoms' friction by their maximum, so a slippery ground under a
        # foot of friction 0.6 would still grip at 0.6: the world's geoms take precedence.
        priority=WORLD_PRIORITY,
    )
    light = spec.worldbody.add_light(pos=[0, 0, 6], dir=[0.3, 0.2, -1])
    light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    light.diffuse = [0.8, 0.8, 0.8]
    surfaces: list[Surface] = []
    for b in world.boards:
        xr, yr = board_ranges(b, robot, foot_xy)
        _box(spec, f"board_{b.name}", xr, yr, b.height_m, [0.55, 0.42, 0.3, 1], **common)
        surfaces.append(Surface(b.name, "board", xr, yr, b.height_m))
    for belt in world.belts:
        _box(
            spec,
            f"belt_{belt.name}",
            belt.x_range_m,
            belt.y_range_m,
            belt.height_m,
            [0.15, 0.15, 0.18, 1],
            **common,
        )
        surfaces.append(Surface(belt.name, "belt", belt.x_range_m, belt.y_range_m, belt.height_m))
    if world.ground:
        spec.worldbody.add_geom(
            name=GROUND,
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[100.0, 100.0, 0.1],
            rgba=[0.75, 0.78, 0.8, 1],
            **common,
        )
        surfaces.append(Surface(GROUND, "ground", (-np.inf, np.inf), (-np.inf, np.inf), 0.0))
    return surfaces


def _box(
    spec: mujoco.MjSpec,
    name: str,
    xr: tuple[float, float],
    yr: tuple[float, float],
    top: float,
    rgba: list[float],
    **kw: object,
) -> None:
    spec.worldbody.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.5 * (xr[1] - xr[0]), 0.5 * (yr[1] - yr[0]), 0.5 * BOX_THICKNESS_M],
        pos=[0.5 * (xr[0] + xr[1]), 0.5 * (yr[0] + yr[1]), top - 0.5 * BOX_THICKNESS_M],
        rgba=rgba,
        **kw,
    )


def surface_at(surfaces: list[Surface], x: float, y: float) -> int:
    """Index of the highest surface containing ``(x, y)`` (boards, then belts, then ground)."""
    for i, s in enumerate(surfaces):
        if s.x_range_m[0] <= x <= s.x_range_m[1] and s.y_range_m[0] <= y <= s.y_range_m[1]:
            return i
    return len(surfaces) - 1


def enable_belts(m: mujoco.MjModel) -> None:
    """Let belt speeds change at run time: MuJoCo skips surface velocities entirely when every
    geom's ``surfacevel`` was zero at compile time, unless this flag is set."""
    m.flg_surfacevel = True

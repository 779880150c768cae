"""Command segments: the spans of a run over which the command and belt speeds are constant.

Boundaries are every command change and every belt-speed change of the scenario (the log's
resolved parameters read back as a :class:`~fistool.sim.scenario.Scenario`, so the simulator's
schedule code and defaults apply); metrics of a segment skip its first ``settle_s`` so the ramp
and the transient after a change do not count.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from fistool.config import from_dict
from fistool.errors import LogFormatError, ScenarioError
from fistool.sim.scenario import Scenario
from fistool.sim.schedules import change_times


@dataclass(frozen=True)
class Segment:
    """One span of constant command and belt speeds.

    Attributes:
        index: position in the run, from 0.
        start_s, end_s: the span, s.
        settled_s: where its metrics start (``start_s`` + settle time, capped at ``end_s``).
        command: ``{"vx_mps", "vy_mps", "yaw_rate_rps"}``.
        belts: belt name -> speed, m/s (positive: surface moving toward -x).
        walking_speed_mps: the speed the robot should make over the surface under it: the
            commanded forward speed plus the belt speed (on a belt the robot is asked to hold
            its place over the world, so it walks at the belt's speed).
    """

    index: int
    start_s: float
    end_s: float
    settled_s: float
    command: dict[str, float]
    belts: dict[str, float] = field(default_factory=dict)
    walking_speed_mps: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def _step_value(points: list[tuple[float, Any]], t: float, default: Any) -> Any:
    v = default
    for tp, val in points:
        if tp <= t + 1e-9:
            v = val
    return v


def scenario_of(params: dict[str, Any], source: str = "the log") -> Scenario:
    """The :class:`Scenario` a log's resolved parameters describe (its ``params`` metadata), so
    the analysis reads schedules with the simulator's own code and defaults."""
    try:
        return from_dict(Scenario, params, f"{source}'s parameters")
    except ScenarioError as err:
        raise LogFormatError(
            source, f"its scenario parameters do not fit this fistool's scenario schema ({err})"
        ) from err


def command_segments(sc: Scenario, duration_s: float, settle_s: float = 1.0) -> list[Segment]:
    """Segments of a run of scenario ``sc`` up to ``duration_s``."""
    cmd_pts = [
        (c.t_s, {"vx_mps": c.vx_mps, "vy_mps": c.vy_mps, "yaw_rate_rps": c.yaw_rate_rps})
        for c in sc.command
    ]
    belts = sc.world.belts
    belt_pts = {b.name: [(p.t_s, p.speed_mps) for p in b.speed] for b in belts}
    ramps = [sc.command_ramp_s] + [b.ramp_s for b in belts]
    cuts = {0.0, float(duration_s)} | {t for t in change_times(sc) if 0 < t < duration_s}
    edges = sorted(cuts)
    zero = {"vx_mps": 0.0, "vy_mps": 0.0, "yaw_rate_rps": 0.0}
    out = []
    for i, (a, b) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        if b - a < 1e-6:
            continue
        cmd = _step_value(cmd_pts, a, zero)
        speeds = {name: _step_value(pts, a, 0.0) for name, pts in belt_pts.items()}
        walking = float(cmd["vx_mps"]) + (max(speeds.values()) if speeds else 0.0)
        settle = (max(ramps) if a > 0 else 0.0) + settle_s
        out.append(Segment(len(out), a, b, min(a + settle, b), dict(cmd), speeds, walking))
        del i
    return out

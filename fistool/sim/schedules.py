"""Schedules of a scenario as pure functions of it: the command, the belt speeds, and the
disturbances with their effective ends. The simulator drives the run with them and the
analysis reads a log's segments and recoveries from them, so neither re-derives the other's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fistool.control.state import Command
from fistool.sim.scenario import Belt, CommandSegment, Scenario, SpeedPoint


def command_at(segments: tuple[CommandSegment, ...], t: float, ramp_s: float) -> Command:
    """The velocity command at ``t``: piecewise constant, each change ramped over ``ramp_s``."""
    return Command(*command_values(segments, t, ramp_s))


def command_values(
    segments: tuple[CommandSegment, ...], t: float, ramp_s: float
) -> tuple[float, float, float]:
    """:func:`command_at` as ``(vx_mps, vy_mps, yaw_rate_rps)``."""
    return command_held(segments, t, ramp_s)[0]


def command_held(
    segments: tuple[CommandSegment, ...], t: float, ramp_s: float
) -> tuple[tuple[float, float, float], float]:
    """:func:`command_values` at ``t``, and the time before which they stay exactly these
    (``t`` itself inside a ramp): the runner recomputes them only then."""
    cur = (0.0, 0.0, 0.0)
    for seg in segments:
        if t < seg.t_s:
            return cur, seg.t_s
        target = (seg.vx_mps, seg.vy_mps, seg.yaw_rate_rps)
        if ramp_s > 0 and t < seg.t_s + ramp_s:
            a = (t - seg.t_s) / ramp_s
            x, y, z = cur
            ramped = (x + a * (target[0] - x), y + a * (target[1] - y), z + a * (target[2] - z))
            return ramped, t
        cur = target
    return cur, math.inf


def scheduled(points: tuple[SpeedPoint, ...], t: float, ramp_s: float) -> float:
    """Value of a piecewise-constant schedule at ``t``, each change ramped linearly over
    ``ramp_s`` from its breakpoint; 0 before the first point."""
    return scheduled_held(points, t, ramp_s)[0]


def scheduled_held(points: tuple[SpeedPoint, ...], t: float, ramp_s: float) -> tuple[float, float]:
    """:func:`scheduled` at ``t``, and the time before which it stays exactly this (``t``
    itself inside a ramp)."""
    value = 0.0
    for p in points:
        if t < p.t_s:
            return value, p.t_s
        if ramp_s > 0 and t < p.t_s + ramp_s:
            value += (p.speed_mps - value) * (t - p.t_s) / ramp_s
            return value, t
        value = p.speed_mps
    return value, math.inf


def belt_speeds(belts: tuple[Belt, ...], t: float) -> list[float]:
    """Each belt's speed at ``t``, m/s (positive: surface moving toward -x)."""
    return belt_speeds_held(belts, t)[0]


def belt_speeds_held(belts: tuple[Belt, ...], t: float) -> tuple[list[float], float]:
    """:func:`belt_speeds` at ``t``, and the time before which they all stay exactly these."""
    held = [scheduled_held(b.speed, t, b.ramp_s) for b in belts]
    return [v for v, _ in held], min((u for _, u in held), default=math.inf)


@dataclass(frozen=True)
class Disturbance:
    """A push, or a change of a belt's speed.

    Attributes:
        kind: ``push``, ``belt start``, ``belt stop`` or ``belt change``.
        t_s: when it begins, s.
        effective_s: when it has fully acted: a push's end, a belt ramp's end, s.
        description: one line for reports.
    """

    kind: str
    t_s: float
    effective_s: float
    description: str

    def as_dict(self) -> dict[str, object]:
        return dict(self.__dict__)


def disturbances(sc: Scenario, until_s: float | None = None) -> list[Disturbance]:
    """The scenario's pushes and belt-speed changes that begin before ``until_s`` (default:
    its duration), in time order."""
    end = sc.duration_s if until_s is None else until_s
    out = [
        Disturbance(
            "push",
            p.t_s,
            p.t_s + p.duration_s,
            p.describe(),
        )
        for p in sc.pushes
    ]
    for b in sc.world.belts:
        prev = 0.0
        for pt in b.speed:
            v = pt.speed_mps
            if v != prev:
                kind = "belt start" if prev == 0 else ("belt stop" if v == 0 else "belt change")
                out.append(
                    Disturbance(
                        kind,
                        pt.t_s,
                        pt.t_s + b.ramp_s,
                        f"{kind} ({b.name}): {prev:g} -> {v:g} m/s",
                    )
                )
            prev = v
    return sorted((d for d in out if d.t_s < end), key=lambda d: d.t_s)


def change_times(sc: Scenario) -> list[float]:
    """Every time the command or a belt's speed schedule changes, s."""
    times = {c.t_s for c in sc.command}
    for b in sc.world.belts:
        times |= {p.t_s for p in b.speed}
    return sorted(times)

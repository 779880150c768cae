"""External forces on the base: pushes and a leash.

Both are returned as a world-frame force and the point it acts at, so the runner can turn them
into MuJoCo's ``xfrc_applied`` (force and torque about the base's centre of mass) and log them
exactly as applied.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from fistool.sim.scenario import Leash, Push

FloatArray = NDArray[np.float64]


class PushSchedule:
    """Pushes as constant forces over whole control ticks, so each delivers its impulse exactly.

    A push starting at ``t_s`` acts from the first tick at or after ``t_s`` for
    ``round(duration_s / dt)`` ticks (at least one) with force ``impulse / (ticks dt)``. A
    body-frame push takes its direction from the heading at its start and keeps it.
    """

    def __init__(self, pushes: tuple[Push, ...], dt: float, mass_kg: float) -> None:
        self.pushes = sorted(pushes, key=lambda p: p.t_s)
        self.mass_kg = mass_kg  # for impulses given per kg
        self.dt = dt
        self.ticks = [
            (int(np.ceil(p.t_s / dt - 1e-9)), max(1, int(round(p.duration_s / dt))))
            for p in self.pushes
        ]
        self._world: dict[int, FloatArray] = {}
        # The tick after the last push (no push to look for from there on).
        self._end = max((k0 + n for k0, n in self.ticks), default=0)

    def force(self, tick: int, yaw: float) -> tuple[FloatArray, int]:
        """``(3,)`` world force (N) during control tick ``tick`` and the active push (-1: none)."""
        if tick >= self._end:
            return _NO_FORCE, -1
        for i, (p, (k0, n)) in enumerate(zip(self.pushes, self.ticks, strict=True)):
            if k0 <= tick < k0 + n:
                f = self._world.get(i)
                if f is None:
                    J = np.asarray(p.impulse(self.mass_kg), dtype=float)
                    if p.frame == "body":
                        c, s = np.cos(yaw), np.sin(yaw)
                        J = np.array([c * J[0] - s * J[1], s * J[0] + c * J[1], J[2]])
                    f = J / (n * self.dt)
                    self._world[i] = f
                return f, i
        return _NO_FORCE, -1


#: The force when no push acts: one read-only array, not a new one every tick.
_NO_FORCE = np.zeros(3)
_NO_FORCE.flags.writeable = False


class LeashModel:
    """A rope (tension only) with spring and damper, from the base to a handle on a path."""

    def __init__(self, leash: Leash, attach_base: FloatArray, base_pos0: FloatArray) -> None:
        self.leash = leash
        self.attach_base = np.asarray(
            leash.attach_base_m if leash.attach_base_m is not None else attach_base, dtype=float
        )
        start = base_pos0 + self.attach_base + np.array([leash.rest_length_m, 0.0, 0.0])
        pts = [np.asarray(p, dtype=float) for p in leash.path_m] or [start, start + [100.0, 0, 0]]
        if len(pts) == 1:
            pts.append(pts[0] + [100.0, 0, 0])
        self.pts = np.array(pts)
        seg = np.diff(self.pts, axis=0)
        self.seg_len = np.linalg.norm(seg, axis=1)
        self.cum = np.concatenate([[0.0], np.cumsum(self.seg_len)])

    def handle(self, t: float) -> FloatArray:
        """``(3,)`` handle position at ``t``, world, m."""
        s = max(t - self.leash.start_s, 0.0) * self.leash.speed_mps
        s = min(s, float(self.cum[-1]))
        k = int(np.searchsorted(self.cum, s, side="right") - 1)
        k = min(k, len(self.seg_len) - 1)
        frac = (s - self.cum[k]) / self.seg_len[k] if self.seg_len[k] > 0 else 0.0
        return self.pts[k] + frac * (self.pts[k + 1] - self.pts[k])

    def force(
        self, t: float, attach_world: FloatArray, attach_vel: FloatArray
    ) -> tuple[FloatArray, float, FloatArray]:
        """World force on the base at the attachment, the tension (N), and the handle."""
        h = self.handle(t)
        d = h - attach_world
        dist = float(np.linalg.norm(d))
        stretch = dist - self.leash.rest_length_m
        if stretch <= 0 or dist == 0:
            return np.zeros(3), 0.0, h
        u = d / dist
        v_handle = (self.handle(t + 1e-3) - h) / 1e-3
        rate = float((v_handle - attach_vel) @ u)  # stretch rate seen by the damper
        tension = max(self.leash.stiffness_Npm * stretch + self.leash.damping_Nspm * rate, 0.0)
        return tension * u, tension, h

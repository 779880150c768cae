"""Generated test robots: legged URDFs of any size and leg count, written by plain Python.

Tests (and the census in issue 15's closing note) need robots that no vendor ships: a hexapod
of realistic mass, a large quadruped, a quadruped whose description uses continuous joints and
gives its feet only as collision spheres. :func:`legged_urdf` writes one from a few physical
numbers; the rest (link lengths, masses, inertias, effort limits) follows from them by the rules
in its docstring, so the robots are plausible rather than tuned.

Write the shipped set with ``python -m tests.robots OUTDIR``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

GRAVITY = 9.81


@dataclass(frozen=True)
class LeggedSpec:
    """What a generated robot is.

    Attributes:
        name: robot name.
        leg_pairs: legs per side (2: a quadruped, 3: a hexapod).
        mass_kg: total mass.
        hip_height_m: standing hip height; the legs (thigh = shank) are 1.25 times as long, so
            fistool's default standing height, 80 % of the highest reachable, is this.
        body_length_m, body_width_m: distance between the fore and hind hips, and across.
        continuous: leg joints declared ``continuous`` (no position limits), as many vendors do.
        frame_feet: a foot link (``<leg>_foot``) at the shank's end; else the foot exists only as
            the collision sphere at the shank's end.
        effort_factor: each joint's effort limit is this times the torque that holds the robot's
            weight shared by half the legs at the thigh's length.
    """

    name: str
    leg_pairs: int
    mass_kg: float
    hip_height_m: float
    body_length_m: float
    body_width_m: float
    continuous: bool = False
    frame_feet: bool = True
    effort_factor: float = 1.5


def _inertial(mass: float, ixx: float, iyy: float, izz: float, z: float = 0.0) -> str:
    return (
        f'<inertial><origin xyz="0 0 {z:.6g}"/><mass value="{mass:.6g}"/>'
        f'<inertia ixx="{ixx:.6g}" iyy="{iyy:.6g}" izz="{izz:.6g}" ixy="0" ixz="0" iyz="0"/>'
        "</inertial>"
    )


def _rod(mass: float, length: float, radius: float) -> str:
    """Inertial of a solid cylinder hanging from its origin along -z."""
    i = mass * (3 * radius**2 + length**2) / 12
    return _inertial(mass, i, i, 0.5 * mass * radius**2, -0.5 * length)


def legged_urdf(spec: LeggedSpec) -> str:
    """URDF text of a legged robot with abduction, hip and knee joints on every leg.

    Rules: the base carries 60 % of the mass (a box 1.2 body lengths long, one body width wide,
    a fifth of a body width high), each leg the rest evenly (hip 20 %, thigh 50 %, shank 30 %);
    thigh and shank are each 0.625 hip heights long, solid cylinders of radius 6 % of that;
    feet are spheres of 8 % of the shank's length. Legs are named by side and position
    (``L1``..``Ln`` front to back on the left, ``R1``..``Rn`` on the right); hips are spread
    evenly over the body length.
    """
    s = spec
    n = 2 * s.leg_pairs
    seg = 0.625 * s.hip_height_m
    rad = 0.06 * seg
    foot_r = 0.08 * seg
    m_base = 0.6 * s.mass_kg
    m_leg = 0.4 * s.mass_kg / n
    tau = s.effort_factor * s.mass_kg * GRAVITY / (n / 2) * seg
    L, W, H = 1.2 * s.body_length_m, s.body_width_m, 0.2 * s.body_width_m
    jtype = "continuous" if s.continuous else "revolute"

    def limit(lo: float, hi: float) -> str:
        rng = "" if s.continuous else f' lower="{lo}" upper="{hi}"'
        return f'<limit{rng} effort="{tau:.4g}" velocity="20"/>'

    parts = [
        f'<?xml version="1.0"?>\n<robot name="{s.name}">',
        f'<link name="base">{_inertial(m_base, m_base * (W**2 + H**2) / 12, m_base * (L**2 + H**2) / 12, m_base * (L**2 + W**2) / 12)}'
        f'<collision><geometry><box size="{L:.4g} {W:.4g} {H:.4g}"/></geometry></collision></link>',
    ]
    xs = [s.body_length_m * (0.5 - i / (s.leg_pairs - 1)) for i in range(s.leg_pairs)]
    for side, y in (("L", 0.5 * W), ("R", -0.5 * W)):
        for i, x in enumerate(xs):
            p = f"{side}{i + 1}"
            hip_m, thigh_m, shank_m = 0.2 * m_leg, 0.5 * m_leg, 0.3 * m_leg
            ih = hip_m * rad**2
            shank_inner = (
                _rod(shank_m, seg, rad)
                + f'<collision><origin xyz="0 0 {-0.5 * seg:.6g}"/><geometry><cylinder radius="{0.6 * rad:.4g}" length="{0.7 * seg:.4g}"/></geometry></collision>'
            )
            if not s.frame_feet:
                shank_inner += f'<collision><origin xyz="0 0 {-seg:.6g}"/><geometry><sphere radius="{foot_r:.4g}"/></geometry></collision>'
            parts += [
                f'<joint name="{p}_haa" type="{jtype}"><parent link="base"/><child link="{p}_hip"/>'
                f'<origin xyz="{x:.6g} {y:.6g} 0"/><axis xyz="1 0 0"/>{limit(-0.6, 0.6)}</joint>',
                f'<link name="{p}_hip">{_inertial(hip_m, ih, ih, ih)}</link>',
                f'<joint name="{p}_hfe" type="{jtype}"><parent link="{p}_hip"/><child link="{p}_thigh"/>'
                f'<origin xyz="0 {0.5 * rad if side == "L" else -0.5 * rad:.6g} 0"/><axis xyz="0 1 0"/>{limit(-1.6, 1.6)}</joint>',
                f'<link name="{p}_thigh">{_rod(thigh_m, seg, rad)}'
                f'<collision><origin xyz="0 0 {-0.5 * seg:.6g}"/><geometry><cylinder radius="{rad:.4g}" length="{0.7 * seg:.4g}"/></geometry></collision></link>',
                f'<joint name="{p}_kfe" type="{jtype}"><parent link="{p}_thigh"/><child link="{p}_shank"/>'
                f'<origin xyz="0 0 {-seg:.6g}"/><axis xyz="0 1 0"/>{limit(-2.7, -0.2)}</joint>',
                f'<link name="{p}_shank">{shank_inner}</link>',
            ]
            if s.frame_feet:
                parts += [
                    f'<joint name="{p}_foot_fixed" type="fixed"><parent link="{p}_shank"/>'
                    f'<child link="{p}_foot"/><origin xyz="0 0 {-seg:.6g}"/></joint>',
                    f'<link name="{p}_foot">{_inertial(1e-3 * s.mass_kg, 1e-7, 1e-7, 1e-7)}'
                    f'<collision><geometry><sphere radius="{foot_r:.4g}"/></geometry></collision></link>',
                ]
    parts.append("</robot>\n")
    return "\n".join(parts)


HEXAPOD = LeggedSpec("gen_hexapod", 3, 3.0, 0.12, 0.3, 0.16)
LARGE_QUADRUPED = LeggedSpec("gen_quadruped_60kg", 2, 60.0, 0.55, 0.75, 0.4)
CONTINUOUS_QUADRUPED = LeggedSpec(
    "gen_quadruped_continuous", 2, 12.0, 0.28, 0.38, 0.2, continuous=True, frame_feet=False
)
GENERATED = (HEXAPOD, LARGE_QUADRUPED, CONTINUOUS_QUADRUPED)


def write_all(folder: Path) -> list[Path]:
    """Write every robot of :data:`GENERATED` as ``folder/<name>.urdf``; their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for spec in GENERATED:
        path = folder / f"{spec.name}.urdf"
        path.write_text(legged_urdf(spec))
        out.append(path)
    return out


if __name__ == "__main__":
    for p in write_all(Path(sys.argv[1] if len(sys.argv) > 1 else ".")):
        print(p)

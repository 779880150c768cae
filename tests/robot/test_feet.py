"""Feet as users' robot descriptions give them: frames, links with an offset (--feet
LINK:x,y,z), or only a collision sphere on the distal link (its lowest point is the foot)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from fistool import load_robot
from fistool.errors import RobotModelError
from fistool.robot.model import split_feet
from tests.conftest import QUAD, make_urdf

CALVES = [f"{p}_calf" for p, _, _ in QUAD]


def _frame_world(robot, frame):  # type: ignore[no-untyped-def]
    d = robot.model.createData()
    pin.framesForwardKinematics(robot.model, d, robot.q_standing)
    return d.oMf[robot.model.getFrameId(frame)].translation


def test_feet_split_into_frames_and_links_with_offsets() -> None:
    assert split_feet("A,B:0,0,-0.02,C", "--feet") == ("A", "B:0,0,-0.02", "C")
    assert split_feet(" A , B : 1e-3, 0 ,-2 ", "--feet") == ("A", "B:1e-3,0,-2")
    for bad in ("B:0,0", "", ",", "A,,B"):
        with pytest.raises(RobotModelError, match="expected FRAME or LINK:x,y,z"):
            split_feet(bad, "--feet")


def test_a_link_with_an_offset_is_the_same_foot_as_a_frame_there(tmp_path) -> None:  # type: ignore[no-untyped-def]
    urdf = tmp_path / "q.urdf"
    urdf.write_text(make_urdf(QUAD, abduction=True))  # FL_foot: 0.2 m below FL_calf's joint
    framed = load_robot(urdf)
    linked = load_robot(urdf, feet=[f"{c}:0,0,-0.2" for c in CALVES])
    assert linked.hip_height_m == pytest.approx(framed.hip_height_m, abs=1e-9)
    for a, b in zip(framed.legs, linked.legs, strict=True):
        assert b.foot_frame == f"{b.joint_names[-1].split('_')[0]}_calf_contact"
        assert np.allclose(_frame_world(framed, a.foot_frame), _frame_world(linked, b.foot_frame))
    with pytest.raises(RobotModelError, match="'FL_shin' is not in the model"):
        load_robot(urdf, feet=["FL_shin:0,0,-0.2"])
    with pytest.raises(RobotModelError, match="three numbers"):
        load_robot(urdf, feet=["FL_calf:0,0,x"])


def _with_collisions(tmp_path, text: str, links: list[str], origin: str, geom: str):  # type: ignore[no-untyped-def]
    """``text`` with one collision shape added to each of ``links``, written to a file."""
    for link in links:
        text = text.replace(
            f'<link name="{link}">',
            f'<link name="{link}"><collision><origin xyz="{origin}"/>'
            f"<geometry>{geom}</geometry></collision>",
        )
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(text)
    return urdf


def test_feet_given_only_as_collision_spheres_touch_at_the_spheres_bottom(tmp_path) -> None:  # type: ignore[no-untyped-def]
    text = make_urdf(QUAD, abduction=True, foot_suffix="_end")  # no frame named like a foot
    r = 0.02
    geom = f'<sphere radius="{r}"/>'
    robot = load_robot(_with_collisions(tmp_path, text, CALVES, "0 0 -0.2", geom))
    assert [l.foot_frame for l in robot.legs] == [f"{c}_contact" for c in CALVES]
    # At the neutral posture the contact frame is the sphere's lowest point: r below its centre.
    d = robot.model.createData()
    q = np.clip(
        pin.neutral(robot.model), robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    )
    q[:7] = [0, 0, 0, 0, 0, 0, 1]
    pin.framesForwardKinematics(robot.model, d, q)
    for c in CALVES:
        calf = d.oMf[robot.model.getFrameId(c, pin.FrameType.BODY)]
        centre = calf.act(np.array([0.0, 0.0, -0.2]))
        contact = d.oMf[robot.model.getFrameId(f"{c}_contact")].translation
        assert np.allclose(contact, centre - [0, 0, r], atol=1e-12)
    # The simulator's contact sphere is the URDF's (the frame lies on it).
    from fistool.robot.collision import robot_collisions

    col = robot_collisions(robot)
    assert all(col.foot_radius_m[l] == pytest.approx(r) for l in robot.leg_names)


def _binary_stl(path, lo, hi) -> None:  # type: ignore[no-untyped-def]
    """A closed box from ``lo`` to ``hi`` as a binary STL (12 triangles)."""
    c = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1)]
    faces += [(2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    rec = np.zeros(len(faces), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = c[np.array(faces)]
    path.write_bytes(b"\0" * 80 + len(faces).to_bytes(4, "little") + rec.tobytes())


@pytest.mark.parametrize("kind", ["mesh", "box"])
def test_a_foot_links_mesh_or_box_is_its_contact_sphere(tmp_path, kind: str) -> None:  # type: ignore[no-untyped-def]
    # go2 gives its feet as a convex mesh on the foot link: kept as a body shape, the foot
    # touching the ground was a fall at t = 0.
    from fistool.robot.collision import robot_collisions

    text = make_urdf(QUAD, abduction=True)
    _binary_stl(tmp_path / "foot.stl", (-0.025, -0.02, -0.03), (0.015, 0.02, 0.01))
    geom = '<mesh filename="foot.stl"/>' if kind == "mesh" else '<box size="0.04 0.04 0.04"/>'
    origin = "0 0 0" if kind == "mesh" else "-0.005 0 -0.01"  # the box: the mesh's bounds
    feet = [f"{p}_foot" for p, _, _ in QUAD]
    robot = load_robot(_with_collisions(tmp_path, text, feet, origin, geom))
    col = robot_collisions(robot)
    assert not [s for s in col.shapes if s.link.endswith("_foot")]
    d = robot.model.createData()
    pin.forwardKinematics(robot.model, d, robot.q_standing)
    for leg in robot.legs:
        # A 0.04 m cube on a shank pitched by theta standing is 0.04 (|cos| + |sin|) high: the
        # sphere spans that height about the cube's centre (0.21 m down the calf).
        R = d.oMi[robot.model.getJointId(leg.joint_names[-1])].rotation
        theta = np.arctan2(R[0, 2], R[2, 2])
        assert abs(theta) > 0.1  # the knee is bent, so the rule is tested off the axes
        h = 0.04 * (abs(np.cos(theta)) + abs(np.sin(theta)))
        assert col.foot_radius_m[leg.name] == pytest.approx(h / 2, abs=1e-7)
        assert np.allclose(col.foot_center[leg.name], [-0.005, 0.0, -0.21], atol=1e-7)
    assert any("a sphere as high as it is standing" in d for d in col.dropped)

"""Robot loading: bundled robots, leg discovery and naming, limits, IK and sweeps."""

from __future__ import annotations

import re
from types import MappingProxyType

import numpy as np
import pinocchio as pin
import pytest

from fistool import (
    ParameterError,
    RobotModelError,
    bundled_names,
    leg_sweep,
    load_override,
    load_robot,
    restrict_leg_motion,
)
from fistool.robot import LegIK
from tests.conftest import QUAD, make_urdf


@pytest.mark.parametrize("name", bundled_names())
def test_every_bundled_robot_loads_with_four_named_legs(name: str) -> None:
    r = load_robot(name)
    assert r.leg_names == ("LF", "RF", "LH", "RH")
    assert r.mass_kg > 1 and 0.1 < r.hip_height_m < 1.0
    for leg in r.legs:
        assert leg.hip_base[0] > 0 if leg.name.endswith("F") else leg.hip_base[0] < 0
        assert leg.hip_base[1] > 0 if leg.name.startswith("L") else leg.hip_base[1] < 0
        assert np.all(leg.torque_upper > 0) and np.all(leg.torque_lower < 0)
    assert r.leg("RF").neighbours == ("LF", "RH")  # footnote 4


def test_standing_posture_puts_feet_under_hips_at_nominal_height(go1) -> None:  # type: ignore[no-untyped-def]
    data = go1.model.createData()
    pin.framesForwardKinematics(go1.model, data, go1.q_standing)
    for leg in go1.legs:
        foot = data.oMf[go1.model.getFrameId(leg.foot_frame)].translation
        hip = data.oMi[go1.model.getJointId(leg.joint_names[0])].translation
        assert hip[2] - foot[2] == pytest.approx(go1.hip_height_m, abs=1e-5)
        assert foot[0] - hip[0] == pytest.approx(0.0, abs=1e-5)
        assert foot[2] == pytest.approx(0.0, abs=1e-5)  # base height puts the feet on the ground


def test_ik_reaches_random_reachable_targets_and_rejects_far_ones(go1) -> None:  # type: ignore[no-untyped-def]
    leg = go1.leg("LH")
    ik = LegIK(go1.model, leg)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(leg.q_lower, leg.q_upper)
        target = ik.foot_rel_hip(q)
        sol, ok = ik.solve(target, leg.q_standing)
        if ok:
            assert np.allclose(ik.foot_rel_hip(sol), target, atol=1e-5)
            assert np.all(sol >= leg.q_lower) and np.all(sol <= leg.q_upper)
    _, ok = ik.solve(np.array([0.0, 0.0, -2.0]), leg.q_standing)
    assert not ok


def test_sweep_nodes_are_at_constant_height_and_jacobian_matches_finite_differences(go1) -> None:  # type: ignore[no-untyped-def]
    leg = go1.leg("LF")
    s = leg_sweep(go1, leg, 12)
    ik = LegIK(go1.model, leg)
    assert np.all(np.diff(s.x) > 0) and s.spacing_m == pytest.approx(s.x[1] - s.x[0])
    for k in (0, 5, 11):
        p = ik.foot_rel_hip(s.q[k])
        assert p == pytest.approx([s.x[k], s.y, -s.height_m], abs=1e-5)
        eps = 1e-6
        fd = np.column_stack(
            [
                (ik.foot_rel_hip(s.q[k] + eps * e) - ik.foot_rel_hip(s.q[k] - eps * e)) / (2 * eps)
                for e in np.eye(len(s.q[k]))
            ]
        )
        assert np.allclose(s.jacobian[k], fd, atol=1e-6)


def test_sweep_limit_caps_the_range_and_keeps_nodes_on_the_ik(go1) -> None:  # type: ignore[no-untyped-def]
    leg = go1.leg("LF")
    full = leg_sweep(go1, leg, 12)
    s = leg_sweep(go1, leg, 12, x_limit_m=0.2)
    assert full.x[0] < -0.2 and full.x[-1] > 0.2  # go1 reaches further than the cap
    assert s.x[0] == pytest.approx(-0.2) and s.x[-1] == pytest.approx(0.2)
    ik = LegIK(go1.model, leg)
    for k in (0, 6, 11):
        assert ik.foot_rel_hip(s.q[k]) == pytest.approx([s.x[k], s.y, -s.height_m], abs=1e-5)
    # A cap beyond the reach changes nothing; a non-positive cap is an error.
    assert leg_sweep(go1, leg, 12, x_limit_m=5.0).x == pytest.approx(full.x)
    with pytest.raises(ParameterError):
        leg_sweep(go1, leg, 12, x_limit_m=0.0)


def test_injured_leg_has_a_shorter_sweep(go1) -> None:  # type: ignore[no-untyped-def]
    hurt = restrict_leg_motion(go1, "RH", 0.25)
    full = leg_sweep(go1, go1.leg("RH"), 10)
    short = leg_sweep(hurt, hurt.leg("RH"), 10)
    assert short.x[-1] - short.x[0] < 0.6 * (full.x[-1] - full.x[0])
    assert hurt.fingerprint != go1.fingerprint
    assert leg_sweep(hurt, hurt.leg("LF"), 10).x == pytest.approx(
        leg_sweep(go1, go1.leg("LF"), 10).x
    )


def test_custom_urdf_leaf_feet_and_geometric_names(quad_urdf) -> None:  # type: ignore[no-untyped-def]
    r = load_robot(quad_urdf, hip_height_m=0.3)
    assert r.leg_names == ("LF", "RF", "LH", "RH")
    assert r.leg("LF").foot_frame == "FL_foot" and r.leg("RH").foot_frame == "HR_foot"
    assert len(r.leg("LF").joint_names) == 3


def test_hexapod_names_and_neighbours(write_urdf) -> None:  # type: ignore[no-untyped-def]
    hips = [
        (f"{s}{i}", x, y)
        for i, x in enumerate((0.3, 0.0, -0.3))
        for s, y in (("a", 0.1), ("b", -0.1))
    ]
    r = load_robot(write_urdf(make_urdf(hips)), hip_height_m=0.3)
    assert sorted(r.leg_names) == ["L1", "L2", "L3", "R1", "R2", "R3"]
    assert r.leg("L2").neighbours == ("L1", "L3", "R2")


def test_feet_option_and_override_file(write_urdf, tmp_path) -> None:  # type: ignore[no-untyped-def]
    urdf = write_urdf(make_urdf(QUAD, foot_suffix="_tip_link"))
    feet = ("FL_tip_link", "FR_tip_link", "HL_tip_link", "HR_tip_link")
    ov = tmp_path / "ov.toml"
    ov.write_text("mu = 0.8\n[torque_limits_Nm]\nFL_kfe = [-5.0, 9.0]\n")
    r = load_robot(urdf, feet=feet, override=load_override(ov), hip_height_m=0.3)
    assert r.mu == 0.8
    kfe = r.leg("LF").joint_names.index("FL_kfe")
    assert r.leg("LF").torque_lower[kfe] == -5.0 and r.leg("LF").torque_upper[kfe] == 9.0


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("not xml at all", "not a URDF"),
        ("<sdf/>", "root element is <sdf>"),
        (make_urdf(QUAD, foot_suffix="_shin_end"), "no detectable feet"),
        (make_urdf(QUAD, effort=None), "no or zero effort"),
        (make_urdf(QUAD, effort='effort="0"'), "no or zero effort"),
    ],
)
def test_bad_urdfs_are_named_errors(write_urdf, text: str, match: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(RobotModelError, match=match):
        load_robot(write_urdf(text), hip_height_m=0.3)


def test_unknown_robot_and_unreachable_height(quad_urdf) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(RobotModelError, match="bundled: a1, anymal_b"):
        load_robot("go3")
    with pytest.raises(RobotModelError, match="cannot reach a hip height"):
        load_robot(quad_urdf, hip_height_m=0.5)


def test_bad_override_files(tmp_path) -> None:  # type: ignore[no-untyped-def]
    p = tmp_path / "o.toml"
    for text, match in (
        ("mu = -1", "positive finite number"),
        ("mu = nan", "positive finite number"),
        ("hip_height_m = inf", "positive finite number"),
        ("speed = 3", "unknown key"),
        ("[torque_limits_Nm]\nj = [3, 1]", "lo < hi"),
        ("[torque_limits_Nm]\nj = nan", "a positive number or"),
        ("[torque_limits_Nm]\nj = -5", "a positive number or"),
        ("[joint_limits_rad]\nj = [nan, 1]", "lower < upper"),
        ("mu = ", "TOML syntax error"),
    ):
        p.write_text(text)
        with pytest.raises(RobotModelError, match=match):
            load_override(p)


def _continuous(text: str) -> str:
    """The same robot with every leg joint declared continuous (no lower/upper), as many
    vendor URDFs do."""
    import re

    text = text.replace('type="revolute"', 'type="continuous"')
    return re.sub(r'lower="[^"]*" upper="[^"]*" ', "", text)


def test_continuous_joints_are_revolute_over_one_turn(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import math

    from fistool import RobotOverride
    from tests.conftest import QUAD, make_urdf

    rev = tmp_path / "rev.urdf"
    rev.write_text(make_urdf(QUAD, abduction=True))
    cont = tmp_path / "cont.urdf"
    cont.write_text(_continuous(rev.read_text()))
    a, b = load_robot(rev), load_robot(cont)
    assert b.model.nq == a.model.nq  # one angle per joint, not (cos, sin)
    for leg in b.legs:
        assert np.allclose(leg.q_lower, -math.pi) and np.allclose(leg.q_upper, math.pi)
    assert b.hip_height_m == pytest.approx(a.hip_height_m, abs=1e-3)
    # An override bounds a continuous joint like any other.
    c = load_robot(
        cont, override=RobotOverride(joint_limits_rad=MappingProxyType({"FL_kfe": (-2.0, -0.2)}))
    )
    assert tuple(c.leg("LF").q_lower)[2] == -2.0 and tuple(c.leg("LF").q_upper)[2] == -0.2


def test_placeholder_efforts_are_noted_with_the_override_line(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from fistool import RobotOverride, bundled_names

    urdf = tmp_path / "big.urdf"
    urdf.write_text(make_urdf(QUAD, abduction=True, effort='effort="1000"'))
    (note,) = load_robot(urdf).notes
    assert note.startswith("joint FL_haa (and 11 more joints): effort limit 1000 N m is 28 times")
    assert note.endswith("[torque_limits_Nm] FL_haa = ...")
    limits = {f"{p}_{j}": (-30.0, 30.0) for p, _, _ in QUAD for j in ("haa", "hfe", "kfe")}
    assert (
        load_robot(urdf, override=RobotOverride(torque_limits_Nm=MappingProxyType(limits))).notes
        == ()
    )
    assert all(load_robot(n).notes == () for n in bundled_names())  # Solo's override included


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (
            lambda t: t.replace('name="FR_haa"', 'name="FL_haa"'),
            "two <joint> elements are named 'FL_haa'",
        ),
        (
            lambda t: t.replace('<link name="FR_calf">', '<link name="FL_calf">'),
            "two <link> elements are named 'FL_calf'",
        ),
        (
            lambda t: t.replace('<child link="FR_hip"/>', '<child link="FR_hipp"/>'),
            "child link 'FR_hipp' is not a <link>",
        ),
        (
            lambda t: t.replace(
                "</robot>",
                '<joint name="loop" type="fixed"><parent link="FR_calf"/><child link="FL_calf"/></joint></robot>',
            ),
            "link 'FL_calf' is the child of joints 'FL_kfe' and 'loop': a closed kinematic loop",
        ),
        (
            lambda t: t.replace("</robot>", '<link name="stray"/></robot>'),
            "2 links have no parent joint (base, stray)",
        ),
    ],
)
def test_a_urdf_that_is_not_one_tree_is_named(tmp_path, edit, match) -> None:  # type: ignore[no-untyped-def]
    p = tmp_path / "t.urdf"
    p.write_text(edit(make_urdf(QUAD, abduction=True)))
    with pytest.raises(RobotModelError, match=re.escape(match)):
        load_robot(p)


def test_transmission_joints_are_not_robot_joints(tmp_path) -> None:  # type: ignore[no-untyped-def]
    t = make_urdf(QUAD, abduction=True).replace(
        "</robot>",
        '<transmission name="t"><joint name="FL_haa"><hardwareInterface>E</hardwareInterface>'
        "</joint></transmission></robot>",
    )
    p = tmp_path / "t.urdf"
    p.write_text(t)
    assert len(load_robot(p).legs) == 4

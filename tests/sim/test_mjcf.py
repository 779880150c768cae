"""Planner and simulator are one robot: Pinocchio and MuJoCo agree on mass, CoM and feet."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from fistool.robot import bundled_names, load_robot
from fistool.sim.mjcf import (
    actuated_q_indices,
    collision_notes,
    compile_spec,
    pin_to_qpos,
    robot_spec,
    sim_index,
    valid_inertia,
)


def _random_q(robot, rng):
    model = robot.model
    q = robot.q_standing.copy()
    q[:3] = rng.uniform(-1, 1, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    for leg in robot.legs:
        q[list(leg.q_idx)] = rng.uniform(leg.q_lower, leg.q_upper)
    assert model.nq == len(q)
    return q


@pytest.mark.parametrize("name", bundled_names())
def test_pinocchio_and_mujoco_agree(name):
    robot = load_robot(name)
    rs = robot_spec(robot)
    m = compile_spec(rs)
    d = mujoco.MjData(m)
    idx = sim_index(rs, m)
    model, data = robot.model, robot.model.createData()
    assert abs(m.body_subtreemass[idx.base_body_id] - pin.computeTotalMass(model)) < 1e-6
    rng = np.random.default_rng(7)
    qj = actuated_q_indices(robot)
    vj = [model.joints[model.getJointId(n)].idx_v for n in rs.joint_names]
    for _ in range(5):
        q = _random_q(robot, rng)
        d.qpos[:] = pin_to_qpos(q, robot, idx, m.nq)
        mujoco.mj_forward(m, d)
        com = pin.centerOfMass(model, data, q)
        np.testing.assert_allclose(d.subtree_com[idx.base_body_id], com, atol=1e-6)
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        R = data.oMi[1].rotation
        for k, leg in enumerate(robot.legs):
            fid = model.getFrameId(leg.foot_frame)
            p = data.oMf[fid].translation
            np.testing.assert_allclose(d.site_xpos[idx.foot_site_ids[k]], p, atol=1e-6)
            Jp = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
            jacp = np.zeros((3, m.nv))
            mujoco.mj_jac(m, d, jacp, None, p, idx.foot_body_ids[k])
            # Free joint: MuJoCo's linear dofs are world-frame, Pinocchio's are base-frame.
            np.testing.assert_allclose(jacp[:, :3], Jp[:, :3] @ R.T, atol=1e-6)
            np.testing.assert_allclose(jacp[:, 3:6], Jp[:, 3:6], atol=1e-6)
            np.testing.assert_allclose(jacp[:, idx.dof_adr], Jp[:, vj], atol=1e-6)
        assert len(qj) == len(idx.qpos_adr)


def test_joint_limits_and_actuators_follow_the_leg():
    robot = load_robot("go1")
    rs = robot_spec(robot)
    m = compile_spec(rs)
    idx = sim_index(rs, m)
    k = 0
    for leg in robot.legs:
        for i, jn in enumerate(leg.joint_names):
            j = m.joint(jn).id
            np.testing.assert_allclose(m.jnt_range[j], [leg.q_lower[i], leg.q_upper[i]])
            a = idx.actuator_ids[rs.joint_names.index(jn)]
            np.testing.assert_allclose(
                m.actuator_ctrlrange[a], [leg.torque_lower[i], leg.torque_upper[i]]
            )
            k += 1
    assert k == m.nu == 12


def test_inertia_repair_keeps_valid_tensors_and_fixes_bad_ones():
    good = np.diag([0.1, 0.2, 0.25])
    fixed, changed = valid_inertia(good)
    assert not changed
    np.testing.assert_allclose(fixed, good)
    bad = np.diag([0.0, 0.01, 0.5])  # rod-like: breaks the triangle inequality
    fixed, changed = valid_inertia(bad)
    w = np.linalg.eigvalsh(fixed)
    assert changed and w[0] > 0 and w[0] + w[1] >= w[2] - 1e-12
    assert np.isclose(w[2], 0.5)


def test_collada_meshes_become_boxes_not_silence():
    robot = load_robot("hyq")
    rs = robot_spec(robot)
    compile_spec(rs)
    trunk = [s for s in rs.collisions.shapes if s.link == "trunk"]
    assert trunk and trunk[0].kind == "box"
    assert 0.5 < trunk[0].size[0] < 2.0  # metres, not the file's millimetres
    assert any("bounding box" in n for n in rs.notes)


def test_absent_meshes_are_one_note_naming_the_links(tmp_path):
    from tests.conftest import QUAD, make_urdf

    text = make_urdf(QUAD, abduction=True)
    for p, _, _ in QUAD:  # every calf and thigh with a mesh nobody shipped
        for part in ("calf", "thigh"):
            text = text.replace(
                f'<link name="{p}_{part}">',
                f'<link name="{p}_{part}"><collision><geometry><mesh filename="package://nowhere/{p}_{part}.stl"/></geometry></collision>',
            )
    urdf = tmp_path / "q.urdf"
    urdf.write_text(text)
    notes = robot_spec(load_robot(urdf)).notes
    mesh_notes = [n for n in notes if "mesh" in n]
    assert len(mesh_notes) == 1
    assert mesh_notes[0].startswith(
        "8 collision mesh file(s) not found, so links FL_calf, FL_thigh"
    )
    assert "and 2 more" in mesh_notes[0]
    assert collision_notes(("base: unsupported geometry <capsule>",)) == [
        "collision shape: base: unsupported geometry <capsule>"
    ]


def test_joint_armature_and_damping_scale_with_each_joints_inertia() -> None:
    # 0.15 of the inertia each joint moves standing, and that over sqrt(h / g): a fixed
    # 0.01 kg m^2 was four times Solo-12's hip inertia (it fell); go1's hips keep their tuned
    # 0.1 N m s of damping.
    from fistool.sim.params import SimParams

    go1, solo = load_robot("go1"), load_robot("solo12")
    for robot in (go1, solo):
        m = robot_spec(robot).spec.compile()
        M = np.diag(pin.crba(robot.model, robot.model.createData(), robot.q_standing))
        for leg in robot.legs:
            for j in leg.joint_names:
                dof = m.joint(j).dofadr[0]
                own = M[robot.model.joints[robot.model.getJointId(j)].idx_v]
                assert m.dof_armature[dof] == pytest.approx(0.15 * own, rel=1e-9)
                w = (9.81 / robot.hip_height_m) ** 0.5
                assert np.ravel(m.dof_damping[dof])[0] == pytest.approx(own * w, rel=1e-9)
    hip = robot_spec(go1).spec.compile().joint(go1.legs[0].joint_names[1]).dofadr[0]
    assert np.ravel(robot_spec(go1).spec.compile().dof_damping[hip])[0] == pytest.approx(
        0.1, rel=0.05
    )
    assert robot_spec(solo).spec.compile().dof_armature[6:].max() < 0.001
    m = robot_spec(solo, SimParams(joint_armature_kgm2=0.02, joint_damping_Nms=0.0)).spec.compile()
    assert np.allclose(m.dof_armature[6:], 0.02) and np.allclose(m.dof_damping[6:], 0.0)

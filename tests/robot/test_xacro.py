"""xacro robot descriptions: expanded with the xacro package, $(find PKG) and package:// meshes
resolved from FISTOOL_PACKAGE_PATH, ROS_PACKAGE_PATH or the file's own folders."""

from __future__ import annotations

from pathlib import Path

import pytest

from fistool import load_robot
from fistool.errors import RobotModelError
from tests.conftest import QUAD, make_urdf

LEG_MACRO = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="l" value="0.2"/>
  <xacro:macro name="inertial" params="m">
    <inertial><mass value="${m}"/><origin xyz="0 0 0"/>
      <inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>
  </xacro:macro>
  <xacro:macro name="leg" params="p x y">
    <joint name="${p}_haa" type="revolute"><parent link="base"/><child link="${p}_hip"/>
      <origin xyz="${x} ${y} 0"/><axis xyz="1 0 0"/>
      <limit lower="-0.8" upper="0.8" velocity="10" effort="${effort}"/></joint>
    <link name="${p}_hip"><xacro:inertial m="0.3"/></link>
    <joint name="${p}_hfe" type="revolute"><parent link="${p}_hip"/><child link="${p}_thigh"/>
      <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
      <limit lower="-1.5" upper="1.5" velocity="10" effort="${effort}"/></joint>
    <link name="${p}_thigh"><xacro:inertial m="0.5"/></link>
    <joint name="${p}_kfe" type="revolute"><parent link="${p}_thigh"/><child link="${p}_calf"/>
      <origin xyz="0 0 ${-l}"/><axis xyz="0 1 0"/>
      <limit lower="-2.6" upper="-0.1" velocity="10" effort="${effort}"/></joint>
    <link name="${p}_calf"><xacro:inertial m="0.2"/>
      <collision><geometry><mesh filename="package://box_description/meshes/calf.stl"/></geometry></collision></link>
    <joint name="${p}_foot_fixed" type="fixed"><parent link="${p}_calf"/><child link="${p}_foot"/>
      <origin xyz="0 0 ${-l}"/></joint>
    <link name="${p}_foot"><xacro:inertial m="0.01"/></link>
  </xacro:macro>
</robot>
"""

ROBOT = """<?xml version="1.0"?>
<robot name="box" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="effort" default="20"/>
  <xacro:property name="effort" value="$(arg effort)"/>
  <xacro:include filename="$(find box_description)/xacro/leg.xacro"/>
  <link name="base"><xacro:inertial m="5.0"/></link>
  <xacro:leg p="FL" x="0.2" y="0.1"/>
  <xacro:leg p="FR" x="0.2" y="-0.1"/>
  <xacro:leg p="HL" x="-0.2" y="0.1"/>
  <xacro:leg p="HR" x="-0.2" y="-0.1"/>
</robot>
"""

# An ASCII STL tetrahedron (MuJoCo reads binary STL only; fistool hands it the triangles).
_TET = [(0, 0, 0), (0.02, 0, 0), (0, 0.02, 0), (0, 0, 0.02)]
STL = (
    "solid t\n"
    + "".join(
        "facet normal 0 0 0\nouter loop\n"
        + "".join(f"vertex {x} {y} {z}\n" for x, y, z in (_TET[a], _TET[b], _TET[c]))
        + "endloop\nendfacet\n"
        for a, b, c in ((0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3))
    )
    + "endsolid t\n"
)


def _package(root: Path) -> Path:
    pkg = root / "box_description"
    (pkg / "xacro").mkdir(parents=True)
    (pkg / "urdf").mkdir()
    (pkg / "meshes").mkdir()
    (pkg / "package.xml").write_text("<package><name>box_description</name></package>")
    (pkg / "xacro" / "leg.xacro").write_text(LEG_MACRO)
    (pkg / "urdf" / "box.urdf.xacro").write_text(ROBOT)
    (pkg / "meshes" / "calf.stl").write_text(STL)
    return pkg / "urdf" / "box.urdf.xacro"


def test_a_xacro_robot_loads_as_its_expanded_urdf(tmp_path, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("FISTOOL_PACKAGE_PATH", raising=False)
    xacro_file = _package(tmp_path / "ws" / "src")  # found from the file's own folders
    urdf = tmp_path / "box.urdf"
    urdf.write_text(make_urdf(QUAD, abduction=True))
    a, b = load_robot(urdf), load_robot(xacro_file)
    assert b.name == "box" and b.leg_names == a.leg_names
    assert b.mass_kg == pytest.approx(a.mass_kg) and b.hip_height_m == pytest.approx(a.hip_height_m)
    assert "xacro:" not in b.urdf_text and "<robot" in b.urdf_text
    # package:// meshes resolve through the same package lookup.
    from fistool.robot.collision import robot_collisions

    meshes = [s for s in robot_collisions(b).shapes if s.kind == "mesh"]
    assert len(meshes) == 4 and all(Path(s.mesh_file).name == "calf.stl" for s in meshes)
    # ... and the simulator takes them (ASCII STL included) with the URDF's mass.
    import mujoco

    from fistool.sim.mjcf import robot_spec

    m = robot_spec(b).spec.compile()
    assert sum(m.geom_type == mujoco.mjtGeom.mjGEOM_MESH) == 4
    assert float(m.body_mass.sum()) == pytest.approx(b.mass_kg, rel=1e-6)


def test_a_package_elsewhere_is_found_through_the_package_path(tmp_path, monkeypatch):
    xacro_file = _package(tmp_path / "ws" / "src")
    moved = tmp_path / "elsewhere" / "box.urdf.xacro"  # the robot file outside its package
    moved.parent.mkdir()
    moved.write_text(xacro_file.read_text())
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("FISTOOL_PACKAGE_PATH", raising=False)
    with pytest.raises(
        RobotModelError, match="package 'box_description' not found; add the folder"
    ):
        load_robot(moved)
    monkeypatch.setenv("FISTOOL_PACKAGE_PATH", str(tmp_path / "ws" / "src"))
    assert len(load_robot(moved).legs) == 4


def test_a_broken_xacro_is_one_error_naming_the_file(tmp_path):
    bad = tmp_path / "bad.urdf.xacro"
    bad.write_text(
        '<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:nosuch/></robot>'
    )
    with pytest.raises(RobotModelError) as err:
        load_robot(bad)
    assert str(bad) in str(err.value) and "xacro cannot expand it" in str(err.value)
    assert "\n" not in str(err.value)

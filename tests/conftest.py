"""Fixtures: tiny robots written as URDF text, so tests do not depend on a vendor's model."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# Property-based tests (marked ``fuzz``): a short, derandomised run in every pytest call (CI
# stays deterministic), a long random one on demand with ``pytest -m fuzz``.
settings.register_profile(
    "ci",
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
settings.register_profile(
    "fuzz",
    max_examples=1000,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


#: The session's FIS table cache, made by the first process (the xdist controller, or a plain
#: run) and inherited by its workers and their subprocesses through the environment.
_SESSION_CACHE_ENV = "FISTOOL_TEST_SESSION_CACHE"


def pytest_configure(config: pytest.Config) -> None:
    marks = config.getoption("markexpr", "") or ""
    settings.load_profile("fuzz" if "fuzz" in marks and "not fuzz" not in marks else "ci")
    # FIS tables cached for this session only (subprocesses inherit it): tests neither read
    # nor fill the user's cache, and each session starts cold. One cache for the whole session:
    # workers built the same tables each for itself.
    import os
    import tempfile

    # Every kernel call site bound to its entry point checks its argument types on each call
    # (fistool.kernel_entry): a call site whose types drift fails here, not in silence.
    os.environ["FISTOOL_CHECK_KERNEL_TYPES"] = "1"
    if os.environ.get(_SESSION_CACHE_ENV):  # an xdist worker: its controller's cache
        os.environ["FISTOOL_CACHE_DIR"] = os.environ[_SESSION_CACHE_ENV]
        return
    config._fistool_cache_dir = tempfile.mkdtemp(prefix="fistool-test-cache-")  # type: ignore[attr-defined]
    os.environ["FISTOOL_CACHE_DIR"] = config._fistool_cache_dir  # type: ignore[attr-defined]
    os.environ[_SESSION_CACHE_ENV] = config._fistool_cache_dir  # type: ignore[attr-defined]


def pytest_unconfigure(config: pytest.Config) -> None:
    # The process that made the session's cache removes it (the controller, after its workers),
    # so a test session leaves nothing behind in the temporary directory.
    import shutil

    cache = getattr(config, "_fistool_cache_dir", None)
    if cache is not None:
        shutil.rmtree(cache, ignore_errors=True)


def _inertial(mass: float) -> str:
    return (
        f'<inertial><mass value="{mass}"/><origin xyz="0 0 0"/>'
        '<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def make_urdf(
    hips: list[tuple[str, float, float]],
    l1: float = 0.2,
    l2: float = 0.2,
    effort: str | None = 'effort="20"',
    knee_limits: tuple[float, float] = (-2.6, -0.1),
    abduction: bool = False,
    foot_suffix: str = "_foot",
    name: str = "box",
) -> str:
    """A box base with one leg per ``(prefix, x, y)``: [abduction], hip pitch, knee, foot frame.

    Leg in the sagittal plane: at zero angles it hangs straight down; knee bends backward for
    negative angles (like a quadruped's front leg).
    """
    eff = f" {effort}" if effort else ""
    parts = [f'<robot name="{name}"><link name="base">{_inertial(5.0)}</link>']
    for p, x, y in hips:
        parent = "base"
        if abduction:
            parts.append(
                f'<joint name="{p}_haa" type="revolute"><parent link="base"/><child link="{p}_hip"/>'
                f'<origin xyz="{x} {y} 0"/><axis xyz="1 0 0"/>'
                f'<limit lower="-0.8" upper="0.8" velocity="10"{eff}/></joint>'
                f'<link name="{p}_hip">{_inertial(0.3)}</link>'
            )
            parent, origin = f"{p}_hip", "0 0 0"
        else:
            origin = f"{x} {y} 0"
        parts.append(
            f'<joint name="{p}_hfe" type="revolute"><parent link="{parent}"/>'
            f'<child link="{p}_thigh"/><origin xyz="{origin}"/><axis xyz="0 1 0"/>'
            f'<limit lower="-1.5" upper="1.5" velocity="10"{eff}/></joint>'
            f'<link name="{p}_thigh">{_inertial(0.5)}</link>'
            f'<joint name="{p}_kfe" type="revolute"><parent link="{p}_thigh"/>'
            f'<child link="{p}_calf"/><origin xyz="0 0 {-l1}"/><axis xyz="0 1 0"/>'
            f'<limit lower="{knee_limits[0]}" upper="{knee_limits[1]}" velocity="10"{eff}/></joint>'
            f'<link name="{p}_calf">{_inertial(0.2)}</link>'
            f'<joint name="{p}_foot_fixed" type="fixed"><parent link="{p}_calf"/>'
            f'<child link="{p}{foot_suffix}"/><origin xyz="0 0 {-l2}"/></joint>'
            f'<link name="{p}{foot_suffix}">{_inertial(0.01)}</link>'
        )
    parts.append("</robot>")
    return "".join(parts)


QUAD = [("FL", 0.2, 0.1), ("FR", 0.2, -0.1), ("HL", -0.2, 0.1), ("HR", -0.2, -0.1)]


@pytest.fixture
def write_urdf(tmp_path: Path):  # type: ignore[no-untyped-def]
    def write(text: str, name: str = "robot.urdf") -> Path:
        p = tmp_path / name
        p.write_text(text)
        return p

    return write


@pytest.fixture
def quad_urdf(write_urdf):  # type: ignore[no-untyped-def]
    return write_urdf(make_urdf(QUAD, abduction=True), "quad.urdf")


@pytest.fixture
def planar_leg_urdf(write_urdf):  # type: ignore[no-untyped-def]
    return write_urdf(make_urdf([("L", 0.0, 0.0)], name="leg"), "leg.urdf")


@pytest.fixture(scope="session")
def go1():  # type: ignore[no-untyped-def]
    from fistool import load_robot

    return load_robot("go1")


@pytest.fixture(scope="session")
def go1_tables(go1):  # type: ignore[no-untyped-def]
    from fistool import FISParams, precompute

    return precompute(go1, FISParams(n_nodes=30))


@pytest.fixture(scope="session")
def explicit_pfis():  # type: ignore[no-untyped-def]
    """``f(tables, l, x, d)``: leg l's pFIS at foot x by explicit Minkowski sums, interpolated
    between the bracketing nodes (the reference the table queries are checked against)."""
    import numpy as np

    from fistool import combined_fis

    def f(tables, l: int, x: float, d: int) -> np.ndarray:  # type: ignore[no-untyped-def]
        P = tables.pfis(tables.legs[l], d)
        u = np.clip((x - tables.x[l, 0]) / tables.spacing_m[l], 0, tables.n_nodes - 1)
        i = min(int(u), tables.n_nodes - 2)
        t = u - i
        return combined_fis([P[i], P[i + 1]], [1 - t, t])

    return f

"""The FIS table cache: a second run loads what the first built, bit for bit; anything that
changes the tables changes the key; a damaged or unwritable cache never breaks a run."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fistool import FISParams, RobotOverride, load_robot, restrict_leg_motion
from fistool.fis.cache import cache_key, cached_precompute


@pytest.fixture
def cache(tmp_path, monkeypatch):  # type: ignore[no-untyped-def]
    monkeypatch.setenv("FISTOOL_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _arrays(t):  # type: ignore[no-untyped-def]
    return {
        f.name: getattr(t, f.name)
        for f in dataclasses.fields(t)
        if isinstance(getattr(t, f.name), np.ndarray)
    }


def test_the_second_call_loads_the_tables_the_first_built(cache):
    robot = load_robot("go1")
    params = FISParams(n_nodes=8)
    built, how = cached_precompute(robot, params)
    assert how.startswith("built in") and "cached at" in how
    loaded, how2 = cached_precompute(robot, params)
    assert how2.startswith("loaded from the cache")
    a, b = _arrays(built), _arrays(loaded)
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    assert loaded.params == built.params and loaded.fingerprint == built.fingerprint
    assert len(list(cache.glob("*.npz"))) == 1


def test_what_changes_the_tables_changes_the_key(cache):
    robot = load_robot("go1")
    p = FISParams(n_nodes=8).resolved(robot)
    keys = {
        cache_key(robot, p),
        cache_key(robot, dataclasses.replace(p, n_nodes=9)),
        cache_key(robot, dataclasses.replace(p, mu=0.5)),
        cache_key(restrict_leg_motion(robot, "RH", 0.3), p),  # an injured leg
        cache_key(load_robot("go1", override=RobotOverride(mu=0.5)), p),  # an override
        cache_key(load_robot("go1", hip_height_m=0.24), p),  # hip height: in p, so the same
    }
    assert len(keys) == 5  # the last is the first again


def test_a_damaged_cache_file_is_rebuilt(cache):
    robot = load_robot("a1")
    params = FISParams(n_nodes=6)
    cached_precompute(robot, params)
    (f,) = cache.glob("*.npz")
    f.write_bytes(b"PK\x03\x04 damaged")
    tables, how = cached_precompute(robot, params)
    assert how.startswith("built in") and tables.n_nodes == 6
    assert cached_precompute(robot, params)[1].startswith("loaded")


def test_an_unwritable_or_disabled_cache_still_gives_tables(tmp_path, monkeypatch):
    robot = load_robot("a1")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("FISTOOL_CACHE_DIR", str(blocker / "cache"))
    tables, how = cached_precompute(robot, FISParams(n_nodes=6))
    assert tables.n_nodes == 6 and "not cached" in how
    monkeypatch.setenv("FISTOOL_CACHE_DIR", "off")
    assert cached_precompute(robot, FISParams(n_nodes=6))[1].endswith("(cache off)")


def test_a_utility_run_says_whether_its_tables_were_built_or_loaded(cache):
    from fistool.sim.runner import ScenarioRun
    from fistool.sim.scenario import load_scenario

    sc, _, _ = load_scenario("stand", ["controller.kind=utility", "duration_s=0.1"], robot="a1")
    first = [n for n in ScenarioRun(sc).notes if n.startswith("FIS tables")]
    second = [n for n in ScenarioRun(sc).notes if n.startswith("FIS tables")]
    # The 2D tables (touchdown, recovery) and the default model's 3D ones (U, U*).
    assert [n.split(":")[0] for n in first] == [
        "FIS tables (2D, 30 nodes)",
        "FIS tables (3D, 16 nodes)",
    ]
    assert all("built in" in n for n in first)
    assert len(second) == 2 and all("loaded from the cache" in n for n in second)

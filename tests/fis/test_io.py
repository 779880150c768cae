"""Table files: round trip, refusal on mismatch, corruption."""

from __future__ import annotations

import numpy as np
import pytest

from fistool import FISParams, TableFileError, load_tables, save_tables


def test_round_trip_without_recomputation(go1_tables, tmp_path) -> None:  # type: ignore[no-untyped-def]
    p = save_tables(go1_tables, tmp_path / "t")
    assert p.suffix == ".npz"
    T = load_tables(p, robot="go1", fingerprint=go1_tables.fingerprint, params=go1_tables.params)
    for k in ("x", "mixed", "support", "volume", "ffs_vertices"):
        assert np.array_equal(getattr(T, k), getattr(go1_tables, k))
    assert T.meta["packages"]["numpy"] == np.__version__


def test_refused_for_other_robot_or_parameters(go1_tables, tmp_path) -> None:  # type: ignore[no-untyped-def]
    p = save_tables(go1_tables, tmp_path / "t.npz")
    with pytest.raises(TableFileError, match="made for robot 'go1', not 'a1'"):
        load_tables(p, robot="a1")
    with pytest.raises(TableFileError, match="another URDF"):
        load_tables(p, fingerprint="0" * 16)
    other = FISParams(**(go1_tables.params.as_dict() | {"n_nodes": 20}))
    with pytest.raises(TableFileError, match="n_nodes: file 30 vs 20"):
        load_tables(p, params=other)


@pytest.mark.parametrize("content", [b"", b"garbage", b"PK\x03\x04broken zip"])
def test_corrupted_file(tmp_path, content: bytes) -> None:  # type: ignore[no-untyped-def]
    p = tmp_path / "bad.npz"
    p.write_bytes(content)
    with pytest.raises(TableFileError, match="corrupted or not a fistool table file"):
        load_tables(p)


def test_truncated_and_foreign_npz(go1_tables, tmp_path) -> None:  # type: ignore[no-untyped-def]
    p = save_tables(go1_tables, tmp_path / "t.npz")
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(TableFileError):
        load_tables(p)
    q = tmp_path / "foreign.npz"
    np.savez(q, meta=np.array('{"format": "other"}'))
    with pytest.raises(TableFileError, match="not a fistool table file"):
        load_tables(q)
    with pytest.raises(TableFileError, match="no such file"):
        load_tables(tmp_path / "missing.npz")


def test_3d_round_trip_keeps_the_mixed_volumes_and_a_wrong_tensor_is_refused(go1, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from fistool import FISQuery, precompute

    T = precompute(go1, FISParams(n_nodes=5, dims=3))
    assert T.mixed.shape == (20, 20, 20)
    p = save_tables(T, tmp_path / "t3.npz")
    back = load_tables(p, robot="go1", params=T.params)
    assert np.array_equal(back.mixed, T.mixed)
    x = T.x[:, 2]
    assert FISQuery(back).evaluate(np.ones(4, bool), x, T.x[:, -1], 0, 0.01).combined_volume > 0
    # A tensor of the wrong shape (a hand-edited or mixed-up file) is a table-file error.
    with np.load(p) as z:
        arrays = dict(z)
    arrays["mixed"] = arrays["mixed"][:10, :10, :10]
    bad = tmp_path / "bad3.npz"
    np.savez(bad, **arrays)
    with pytest.raises(TableFileError):
        load_tables(bad)

"""Numba caches of fistool's kernels are dropped when any kernel source changes (numba keys a
cache by the kernel's own file only, so an inlined kernel from another module went stale)."""

from __future__ import annotations

import os

from fistool import kernel_cache


def test_a_changed_source_drops_every_kernel_cache(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    for sub in ("fis", "control/utility"):
        (tmp_path / sub / "__pycache__").mkdir(parents=True)
        (tmp_path / sub / "k.py").write_text("x = 1\n")
    monkeypatch.setattr(kernel_cache, "PACKAGE", tmp_path)
    monkeypatch.setattr(kernel_cache, "STAMP", tmp_path / "__pycache__" / "stamp")
    onset = tmp_path / "control/utility/__pycache__/onset._tick-1.py311.nbi"

    def cache() -> None:
        onset.write_bytes(b"index")
        (tmp_path / "fis/__pycache__/query.k-1.py311.1.nbc").write_bytes(b"code")

    cache()
    assert kernel_cache.drop_stale_kernel_caches()  # no stamp yet: nothing is trusted
    assert not onset.exists()
    cache()
    assert not kernel_cache.drop_stale_kernel_caches() and onset.exists()
    # Editing the other package's source (query.py's role) drops the onset kernel's cache.
    src = tmp_path / "fis" / "k.py"
    src.write_text("x = 22\n")
    os.utime(src, ns=(1, 2))
    assert kernel_cache.drop_stale_kernel_caches()
    assert not onset.exists() and not list(tmp_path.rglob("*.nbc"))
    assert not kernel_cache.drop_stale_kernel_caches()

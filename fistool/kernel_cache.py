"""Numba's on-disk caches of fistool's compiled kernels, dropped when any source they may
inline has changed.

Numba keys a cached kernel by its own file's time stamp and size only: a kernel that calls one
from another module keeps the old code when that module changes (numba issue #1833). The onset
kernel in ``control/utility/onset.py`` inlines ``fis/query.py``'s utility kernels, so editing
``query.py`` left runs on the old code until ``onset.py`` changed too. At import, the stamps of
every source in the kernels' packages are compared with those recorded with the caches; on any
difference fistool's cache files (``__pycache__/*.nbi``, ``*.nbc``) are removed and recompile
on first use. A read-only installation is left as it is.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
KERNEL_PACKAGES = ("fis", "control/utility")
STAMP = PACKAGE / "__pycache__" / "kernel-sources.stamp"


def source_stamp() -> str:
    """One line per source file of the kernels' packages: path, mtime (ns), size."""
    lines = []
    for sub in KERNEL_PACKAGES:
        for p in sorted((PACKAGE / sub).glob("*.py")):
            st = p.stat()
            lines.append(f"{p.relative_to(PACKAGE)} {st.st_mtime_ns} {st.st_size}")
    return "\n".join(lines)


def drop_stale_kernel_caches() -> bool:
    """Remove fistool's numba cache files if a kernel source changed since they were made;
    whether any were removed."""
    try:
        now = source_stamp()
        if STAMP.exists() and STAMP.read_text() == now:
            return False
        removed = False
        for sub in KERNEL_PACKAGES:
            for f in (PACKAGE / sub / "__pycache__").glob("*.nb[ic]"):
                f.unlink(missing_ok=True)
                removed = True
        STAMP.parent.mkdir(exist_ok=True)
        STAMP.write_text(now)
        return removed
    except OSError:  # a read-only installation: its sources do not change either
        return False

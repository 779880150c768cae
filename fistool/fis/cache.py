"""FIS tables cached on disk, so a second run of the same robot and parameters starts at once.

A controller that needs tables (the utility scheduler) asks :func:`cached_precompute`. The
tables are kept as ordinary table files (:mod:`fistool.fis.io`) under the user's cache folder
(``platformdirs.user_cache_dir("fistool")/fis-tables``; ``FISTOOL_CACHE_DIR`` moves it, and an
empty value or ``off`` turns the cache off). A file is used only when its name's key matches:
the robot's fingerprint (URDF, override, feet, injury), the resolved :class:`FISParams`, the
versions of the packages the sets are computed with, and a hash of fistool's own FIS and
geometry source, so neither a new robot description nor an edited kernel ever meets stale
tables. ``load_tables`` checks robot, fingerprint and parameters once more on load. The cache is
best effort: a damaged file is rebuilt, an unwritable folder only means tables are not kept.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import time
from dataclasses import asdict
from pathlib import Path

from fistool.errors import FistoolError
from fistool.fis.io import load_tables, package_versions, save_tables
from fistool.fis.tables import FISParams, FISTables, precompute
from fistool.robot.model import RobotModel

CACHE_ENV = "FISTOOL_CACHE_DIR"


def cache_dir() -> Path | None:
    """The folder cached tables live in, or None when the cache is off."""
    value = os.environ.get(CACHE_ENV)
    if value is not None:
        return None if value.strip() in ("", "off") else Path(value)
    import platformdirs

    return Path(platformdirs.user_cache_dir("fistool")) / "fis-tables"


@functools.cache
def _code_hash() -> str:
    """Hash of the source the tables are computed by (fistool's fis and geometry packages)."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for sub in ("fis", "geometry", "robot"):
        for f in sorted((root / sub).glob("*.py")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def cache_key(robot: RobotModel, params: FISParams) -> str:
    """What the tables of ``robot`` under ``params`` depend on, as a short hash."""
    what = {
        "fingerprint": robot.fingerprint,
        "params": asdict(params),
        "packages": package_versions(),
        "code": _code_hash(),
    }
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:20]


def cached_precompute(robot: RobotModel, params: FISParams) -> tuple[FISTables, str]:
    """The tables of ``robot`` under ``params``, and how they were had (for the run's notes):
    loaded from the cache, or built (and then kept in it)."""
    params = params.resolved(robot)  # what the tables record: the robot's mu and Fz cap filled in
    folder = cache_dir()
    if folder is None:
        t0 = time.perf_counter()
        return precompute(robot, params), f"built in {time.perf_counter() - t0:.1f} s (cache off)"
    path = folder / f"{robot.name}-{params.dims}d-{cache_key(robot, params)}.npz"
    if path.is_file():
        try:
            tables = load_tables(
                path, robot=robot.name, fingerprint=robot.fingerprint, params=params
            )
            return tables, f"loaded from the cache ({path})"
        except FistoolError:
            pass  # damaged or stale under a matching key: build it again
    t0 = time.perf_counter()
    tables = precompute(robot, params)
    built = f"built in {time.perf_counter() - t0:.1f} s"
    try:
        save_tables(tables, path)
    except (FistoolError, OSError) as err:
        return tables, f"{built}; not cached ({err})"
    return tables, f"{built}, cached at {path}"

"""Warm a test session's shared caches before its workers start: numba's compiled kernels (in
the package's ``__pycache__``) and the session's FIS tables (``FISTOOL_CACHE_DIR``).

Run by ``tests/conftest.py`` as two processes side by side, one per core:
``python tests/_warm.py utility`` (a 1.5 s go1 trot with leg utility: every utility kernel up to
its first touchdown, and go1's tables) and ``python tests/_warm.py baseline`` (a clocked trot:
the kernels both controllers share; then the tables of the other bundled robots the tests run
with leg utility). Without it each xdist worker, and each ``fistool`` subprocess a test starts
before the kernels are on disk, compiled the same kernels for itself: a fresh clone's session
spent 45 s more than a warm one (162 against 117 s on 2 cores).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path


def main(which: str) -> None:
    from fistool.log.record import run_and_log

    with tempfile.TemporaryDirectory() as tmp:
        if which == "utility":
            run_and_log("trot", ["duration_s=1.5"], controller="utility", out=Path(tmp) / "w.mcap")
            return
        run_and_log("trot", ["duration_s=0.6"], out=Path(tmp) / "w.mcap")
    # Tables only: a utility controller's construction builds them (its kernels compile at its
    # first tick, in the other process).
    from fistool.control.controller import Controller
    from fistool.control.params import ControllerParams
    from fistool.robot.model import load_robot

    for name in ("anymal_c", "a1"):
        Controller(load_robot(name), ControllerParams(kind="utility"))


if __name__ == "__main__":
    main(sys.argv[1])

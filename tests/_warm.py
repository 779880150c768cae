"""Compile the kernels a test session needs once, split between two xdist workers (see
``tests/conftest.py``): numba compiles in one thread per process, and every worker (and every
``fistool`` subprocess a test starts before the kernels are on disk) compiled all of them for
itself, 30 s of each fresh clone's session on 2 cores. The halves are the utility scheduler's
onset kernel (``onset``) and everything else a utility and a clocked run use (``rest``); each
is compiled from its argument types, without running it, and lands in numba's on-disk cache.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np


def _utility_scheduler() -> Any:
    from fistool.control.controller import Controller
    from fistool.control.params import ControllerParams
    from fistool.robot.model import load_robot

    return Controller(load_robot("go1"), ControllerParams(kind="utility")).scheduler


def _compile(kernel: Any, *args: Any) -> None:
    import numba

    kernel.compile(tuple(numba.typeof(a) for a in args))


def warm(half: str) -> None:
    """Compile one half (``"onset"`` or ``"rest"``) into numba's cache (and go1's tables into
    the session's): about 20 s each from a fresh clone, side by side, against 35-40 s for all
    of them in one process."""
    n = 4
    f3, b = np.zeros((n, 3)), np.zeros(n, dtype=bool)
    v3, t = np.zeros(3), np.zeros(n)
    if half == "onset":
        from fistool.control.utility.onset import liftoffs_tick

        sched = _utility_scheduler()  # go1's tables, into the session's cache
        _compile(
            liftoffs_tick, sched._kd, 0.0, np.eye(3), v3, f3, f3, v3, v3, v3, b, b, t, sched._out
        )
        return
    from fistool.log.record import run_and_log

    with tempfile.TemporaryDirectory() as tmp:  # the kernels a clocked trot runs
        run_and_log("trot", ["duration_s=0.8"], out=Path(tmp) / "w.mcap")
    from fistool.control.utility.touchdown import touchdown_legs

    sched = _utility_scheduler()  # by now the other half has built the tables: loaded
    _compile(touchdown_legs, sched._kd, b, b, 0.0, t, f3, v3, f3, v3, b, f3)

"""DAQP's C entry point ``daqp_quadprog``, called on fixed arrays without its Python wrapper.

The balance QP has one shape for a whole run and lives in arrays allocated once
(:class:`~fistool.control.balance.ForceQP`). ``daqp.solve`` re-reads its 20 keyword settings,
acquires six buffers, allocates ``x`` and the multipliers and builds an ``info`` dict on every
call: 4.3 us on a one-variable problem. On a go1 trot's recorded problems this path takes 11.5
against 13.4 us a solve (``benchmarks/bench_qp.py``, ``daqp-c``). Here the problem, settings and result
structs are built once, pointing at those arrays, and each solve is one ``ctypes`` call into
the same compiled library, with the same default settings (``daqp_default_settings``, which
are the wrapper's): the same arithmetic, so the same result to the bit
(``tests/control/test_daqp_c.py``).

The structs' layout is DAQP's C ABI (``csrc/include/types.h`` and ``api.h``), which is not a
public promise: it is used only on the versions in :data:`KNOWN_ABI`, whose headers were read;
any other version gets ``daqp.solve`` (:func:`daqp_library` returns ``None``).
"""

from __future__ import annotations

import ctypes
from importlib import metadata

import numpy as np
from numpy.typing import NDArray

#: DAQP releases whose ``DAQPProblem`` and ``DAQPResult`` are the structs below.
KNOWN_ABI = frozenset({"0.11.0"})

_dbl_p = ctypes.POINTER(ctypes.c_double)
_int_p = ctypes.POINTER(ctypes.c_int)


class _Problem(ctypes.Structure):
    _fields_ = [
        ("n", ctypes.c_int),
        ("m", ctypes.c_int),
        ("ms", ctypes.c_int),
        ("H", _dbl_p),
        ("f", _dbl_p),
        ("A", _dbl_p),
        ("bupper", _dbl_p),
        ("blower", _dbl_p),
        ("sense", _int_p),
        ("break_points", _int_p),
        ("nh", ctypes.c_int),
        ("problem_type", ctypes.c_int),
    ]


class _Result(ctypes.Structure):
    _fields_ = [
        ("x", _dbl_p),
        ("lam", _dbl_p),
        ("fval", ctypes.c_double),
        ("soft_slack", ctypes.c_double),
        ("exitflag", ctypes.c_int),
        ("iter", ctypes.c_int),
        ("nodes", ctypes.c_int),
        ("solve_time", ctypes.c_double),
        ("setup_time", ctypes.c_double),
    ]


#: Bytes reserved for ``DAQPSettings`` (0.11.0's is 152): filled by DAQP's own defaults.
_SETTINGS_BYTES = 1024


class DirectQP:
    """``daqp.solve(H, f, A, bupper, blower, sense)`` on arrays fixed for its lifetime.

    ``H`` ``(n, n)``, ``A`` ``(m - n, n)`` (C order, float64), ``bupper``/``blower`` ``(m,)``
    (the first ``n`` simple bounds), ``sense`` ``(m,)`` int32: the caller refills them in place
    between solves. :meth:`solve` writes the solution into :attr:`x`."""

    def __init__(
        self,
        lib: ctypes.CDLL,
        H: NDArray[np.float64],
        f: NDArray[np.float64],
        A: NDArray[np.float64],
        bupper: NDArray[np.float64],
        blower: NDArray[np.float64],
        sense: NDArray[np.int32],
    ) -> None:
        for name, a, dtype in (
            ("H", H, np.float64),
            ("f", f, np.float64),
            ("A", A, np.float64),
            ("bupper", bupper, np.float64),
            ("blower", blower, np.float64),
            ("sense", sense, np.intc),
        ):
            if a.dtype != dtype or not a.flags.c_contiguous:
                raise ValueError(f"{name} must be a C-contiguous {np.dtype(dtype)} array")
        n, m = H.shape[0], bupper.shape[0]
        # The arrays whose memory the structs point at: kept alive with them.
        self._keep = (H, f, A, bupper, blower, sense)
        self.x = np.zeros(n)
        self.lam = np.zeros(m)
        self._problem = _Problem(
            n, m, m - A.shape[0],
            H.ctypes.data_as(_dbl_p), f.ctypes.data_as(_dbl_p), A.ctypes.data_as(_dbl_p),
            bupper.ctypes.data_as(_dbl_p), blower.ctypes.data_as(_dbl_p),
            sense.ctypes.data_as(_int_p), None, 0, 0,
        )  # fmt: skip
        self._settings = ctypes.create_string_buffer(_SETTINGS_BYTES)
        lib.daqp_default_settings(self._settings)
        self._result = _Result(self.x.ctypes.data_as(_dbl_p), self.lam.ctypes.data_as(_dbl_p))
        quadprog = lib.daqp_quadprog
        quadprog.restype = None
        quadprog.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        self._args = (
            ctypes.addressof(self._result),
            ctypes.addressof(self._problem),
            ctypes.addressof(self._settings),
        )
        self._quadprog = quadprog

    def solve(self) -> tuple[int, int]:
        """Solves the problem as the arrays now hold it: ``(exitflag, iterations)``."""
        self._quadprog(*self._args)
        res = self._result
        return res.exitflag, res.iter


def daqp_library() -> ctypes.CDLL | None:
    """The installed DAQP's compiled library, for :class:`DirectQP`; ``None`` where its ABI is
    not one this module knows (then use ``daqp.solve``)."""
    try:
        version = metadata.version("daqp")
    except metadata.PackageNotFoundError:
        return None
    if version not in KNOWN_ABI:
        return None
    import daqp

    return ctypes.CDLL(daqp.__file__)

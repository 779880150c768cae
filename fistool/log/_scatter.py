"""The tick encoder's compiled scatter (:class:`fistool.log.encoding.TickEncoder`), in a module
of its own so that reading a log never imports numba."""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True)
def scatter_values(
    values: NDArray[np.float64],
    is_int: NDArray[np.bool_],
    starts: NDArray[np.intp],
    scratch: NDArray[np.float32],
    buf: NDArray[np.uint8],
) -> None:
    """Each value as a little-endian float32 (int32 where ``is_int``) at its byte offset in
    the message ``buf``."""
    ints = scratch.view(np.int32)
    for i in range(values.shape[0]):
        if is_int[i]:
            ints[i] = np.int32(values[i])
        else:
            scratch[i] = np.float32(values[i])
    raw = scratch.view(np.uint8)
    for i in range(values.shape[0]):
        o = starts[i]
        r = 4 * i
        buf[o] = raw[r]
        buf[o + 1] = raw[r + 1]
        buf[o + 2] = raw[r + 2]
        buf[o + 3] = raw[r + 3]


@numba.njit(cache=True)
def scatter_rows(
    values: NDArray[np.float64],
    is_int: NDArray[np.bool_],
    starts: NDArray[np.intp],
    scratch: NDArray[np.float32],
    block: NDArray[np.uint8],
) -> None:
    """:func:`scatter_values` of each row of ``values`` ``(N, size)`` into the same row of
    ``block`` ``(N, length)``, in one call."""
    for k in range(values.shape[0]):
        scatter_values(values[k], is_int, starts, scratch, block[k])

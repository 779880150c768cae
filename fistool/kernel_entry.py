"""Compiled kernels called at their machine-code entry point, without numba's per-call dispatch.

Each call of a numba dispatcher types every argument and looks the overload up before it
reaches machine code: about 0.05 us an argument (a kernel of 20 arrays: 2.8 us a call, 1.8 us
at its entry point). A control tick passes some 170 arguments to a dozen kernels. A call site
made with :func:`entry_on_first_call` types its arguments on the first call only, and from then
on calls the overload's entry point, numba's own wrapper, which unboxes the arguments as that
first call's types say and checks none of them.

So a call site bound this way must pass arguments of the same numba types on every call (the
owner's own buffers, state vectors that are float64 arrays of one layout). With the
environment variable ``FISTOOL_CHECK_KERNEL_TYPES=1`` (the test suite sets it) every bound call
checks its arguments' types again (by numba's C fingerprints) and raises :class:`TypeError`
when one no longer matches, so a call site whose types drift fails in the tests rather than
reading memory the wrong way.
"""

from __future__ import annotations

import operator
import os
from collections.abc import Callable
from typing import Any

from numba import types
from numba._dispatcher import compute_fingerprint

CHECK_ENV = "FISTOOL_CHECK_KERNEL_TYPES"


def _accepts(bound: types.Type, got: types.Type) -> bool:
    """Whether an argument of type ``got`` may go where the entry point unboxes ``bound``: the
    same type, or an array of the same dtype and dimensions whose layout the bound one covers
    (``A`` covers any), writable where the bound one is (a read-only slot takes either)."""
    if bound == got:
        return True
    return (
        isinstance(bound, types.Array)
        and isinstance(got, types.Array)
        and (bound.dtype, bound.ndim) == (got.dtype, got.ndim)
        and bound.layout in ("A", got.layout)
        and (got.mutable or not bound.mutable)
    )


def _any_layout(t: types.Type) -> types.Type:
    return t.copy(layout="A") if isinstance(t, types.Array) else t


def entry_point(kernel: Any, *args: Any, any_layout: bool = False) -> Callable[..., Any]:
    """``kernel``'s (a numba dispatcher) compiled entry point for the types of ``args``
    (compiled, or loaded from numba's cache, if it is not yet; the function itself when numba
    compiles nothing); with ``FISTOOL_CHECK_KERNEL_TYPES=1``, a wrapper that checks each
    call's types first.

    ``any_layout``: compile for arrays of any layout (strided), for call sites whose arrays
    are sometimes contiguous and sometimes not (numba types a strided view of one element as
    contiguous: code compiled for that would read the next call's strided view wrongly)."""
    if not hasattr(kernel, "typeof_pyval"):  # the Python source (NUMBA_DISABLE_JIT=1)
        return kernel
    sig = tuple(kernel.typeof_pyval(a) for a in args)
    if any_layout:
        sig = tuple(_any_layout(t) for t in sig)
    entry: Callable[..., Any] = kernel.compile(sig)
    if os.environ.get(CHECK_ENV) != "1":
        return entry
    return _checked(kernel, entry, sig, args)


def _checked(
    kernel: Any, entry: Callable[..., Any], sig: tuple[types.Type, ...], args: tuple[Any, ...]
) -> Callable[..., Any]:
    """``entry`` behind a check of each call's argument types against ``sig``. numba's
    ``typeof`` costs about 13 us an argument from Python; its C fingerprint (dtype, dimensions,
    layout, writability; scalars' kind) 0.1 us, so each call compares fingerprints and types
    only those it has not seen. Arguments without a fingerprint (structure references) are
    compared by Python class."""
    name = kernel.py_func.__qualname__
    printable, by_class = [], []
    for i, a in enumerate(args):
        try:
            compute_fingerprint(a)
            printable.append(i)
        except NotImplementedError:
            by_class.append((i, type(a)))
    # itemgetter gives a tuple from two indices up (one index twice for one).
    pick: Callable[[tuple[Any, ...]], tuple[Any, ...]] = (
        operator.itemgetter(*(printable * 2 if len(printable) == 1 else printable))
        if printable
        else (lambda a: ())
    )
    seen: set[tuple[bytes, ...]] = set()

    def checked(*a: Any) -> Any:
        try:
            key = tuple(map(compute_fingerprint, pick(a)))
        except NotImplementedError:
            key = None
        if key not in seen or any(type(a[i]) is not c for i, c in by_class):
            for i, (b, x) in enumerate(zip(sig, a, strict=True)):
                got = kernel.typeof_pyval(x)
                if not _accepts(b, got):
                    raise TypeError(f"{name}: argument {i} is {got}, bound as {b}")
            if key is not None:
                seen.add(key)
        return entry(*a)

    return checked


def entry_on_first_call(
    owner: object, attr: str, kernel: Any, any_layout: bool = False
) -> Callable[..., Any]:
    """A stand-in for ``kernel`` to store as ``owner.<attr>`` and call through that attribute:
    its first call binds :func:`entry_point` for that call's argument types (``any_layout``
    as there), puts it in ``owner.<attr>`` in its place, and returns its result."""

    def first(*args: Any) -> Any:
        entry = entry_point(kernel, *args, any_layout=any_layout)
        setattr(owner, attr, entry)
        return entry(*args)

    return first

"""Kernels called at their entry point: same results as through numba's dispatcher, and a call
whose argument types drift from the first call's raises in checked mode (the tests' mode)."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from fistool.kernel_entry import CHECK_ENV, entry_on_first_call, entry_point


@numba.njit(cache=False)
def _weighted_sum(x, w, out):  # type: ignore[no-untyped-def]
    acc = 0.0
    for i in range(x.shape[0]):
        acc += x[i] * w
    out[0] = acc
    return x.shape[0]


class _Owner:
    def __init__(self, any_layout: bool = False) -> None:
        self.k = entry_on_first_call(self, "k", _weighted_sum, any_layout)


def test_the_entry_point_gives_the_dispatchers_result_and_replaces_the_stand_in() -> None:
    o = _Owner()
    first = o.k
    x, out, ref = np.arange(5.0), np.zeros(1), np.zeros(1)
    assert o.k(x, 0.5, out) == _weighted_sum(x, 0.5, ref) == 5
    assert o.k is not first  # the entry point itself from now on
    assert out[0] == ref[0] == 5.0
    x2 = np.linspace(-1, 3, 7)
    o.k(x2, 2.0, out)
    _weighted_sum(x2, 2.0, ref)
    assert out[0] == ref[0]


def test_checked_calls_refuse_a_type_the_first_call_did_not_have(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv(CHECK_ENV, "1")
    o = _Owner()
    out = np.zeros(1)
    o.k(np.zeros(3), 1.0, out)
    with pytest.raises(TypeError, match="argument 0 is array\\(int64"):
        o.k(np.zeros(3, dtype=np.int64), 1.0, out)
    with pytest.raises(TypeError, match="argument 0 is array\\(float64, 1d, A"):
        o.k(np.zeros(6)[::2], 1.0, out)  # strided where the first call was contiguous
    o.k(np.zeros(4), 1.0, out)  # the first call's types still pass


def test_any_layout_reads_a_strided_view_after_a_one_element_one(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # numba types a strided view of one element as contiguous (MuJoCo's contact fields with
    # one contact); bound for any layout, the next, longer view is read by its strides.
    monkeypatch.setenv(CHECK_ENV, "1")
    o = _Owner(any_layout=True)
    rows = np.arange(12.0).reshape(6, 2)
    out = np.zeros(1)
    o.k(rows[:1, 0], 1.0, out)
    assert out[0] == 0.0
    o.k(rows[:, 0], 1.0, out)  # 0 + 2 + ... + 10
    assert out[0] == 30.0


def test_without_numba_the_function_itself_is_called() -> None:
    assert entry_point(_weighted_sum.py_func, np.zeros(2), 1.0, np.zeros(1)) is (
        _weighted_sum.py_func
    )

"""compiled/prefetch.py: the prefetch intrinsics compile to llvm.prefetch and change no result."""
from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from ballistic_sim.physics.compiled.prefetch import prefetch, prefetch_row


@njit
def _sum_prefetched(a, order):
    total = 0.0
    for k in range(order.shape[0]):
        if k + 4 < order.shape[0]:
            prefetch(a, order[k + 4])
        total += a[order[k]]
    return total


@njit
def _rows_prefetched(F, order):
    out = np.empty(order.shape[0])
    for k in range(order.shape[0]):
        if k + 2 < order.shape[0]:
            prefetch_row(F, order[k + 2], 0)
            prefetch_row(F, order[k + 2], F.shape[1] - 1)
        out[k] = F[order[k], 0] * F[order[k], F.shape[1] - 1]
    return out


def test_prefetch_is_a_no_op_for_results():
    rng = np.random.default_rng(3)
    a = rng.normal(size=1000)
    order = rng.permutation(1000)
    total = 0.0
    for x in a[order].tolist():  # the same additions in the same order (not sum(): it compensates)
        total += x
    assert _sum_prefetched(a, order) == total
    F = rng.normal(size=(500, 10))
    rows = rng.integers(0, 500, 300)
    np.testing.assert_array_equal(_rows_prefetched(F, rows), F[rows, 0] * F[rows, 9])


def test_prefetch_emits_llvm_prefetch():
    a, order = np.arange(8.0), np.arange(8)
    _sum_prefetched(a, order)
    _rows_prefetched(a.reshape(4, 2), order[:4])
    for fn in (_sum_prefetched, _rows_prefetched):
        ir = next(iter(fn.inspect_llvm().values()))
        assert "llvm.prefetch" in ir


def test_prefetch_rejects_wrong_arguments():
    from numba.core.errors import TypingError

    @njit
    def row_of_1d(a):
        prefetch_row(a, 0, 0)

    with pytest.raises(TypingError):
        row_of_1d(np.arange(3.0))

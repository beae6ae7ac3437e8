"""planner.jit: ``borrowed`` arrays are the arrays they come from, without an owner."""

from __future__ import annotations

import numpy as np

from planner.jit import borrowed, jit


@jit
def _double_row_through_borrowed(grid, b):
    row = borrowed(grid[b])  # a strided view of a 3-D array: rows of the last axis' first column
    total = 0.0
    for i in range(row.shape[0]):
        for j in range(row.shape[1]):
            row[i, j] *= 2.0
            total += row[i, j]
    return total, row.shape[0], row.shape[1], row.strides[0], row.strides[1]


def test_borrowed_is_a_view_of_the_same_memory() -> None:
    grid = np.arange(2 * 3 * 4 * 2, dtype=np.float64).reshape(2, 3, 4, 2)
    view = grid[..., 0]
    before = view.copy()
    total, rows, cols, stride_i, stride_j = _double_row_through_borrowed(view, 1)
    assert (rows, cols) == view.shape[1:]
    assert (stride_i, stride_j) == view[1].strides  # shape and strides carried over
    np.testing.assert_array_equal(view[1], 2.0 * before[1])  # written through to the caller's array
    np.testing.assert_array_equal(view[0], before[0])  # and nowhere else
    np.testing.assert_array_equal(grid[..., 1], np.arange(1, 48, 2, dtype=np.float64).reshape(2, 3, 4))
    assert total == float(np.sum(2.0 * before[1]))

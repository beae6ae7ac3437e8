"""planner.jit: ``borrowed`` arrays are the arrays they come from, without an owner; ``claim_next``
hands every item of a parallel loop to exactly one thread."""

from __future__ import annotations

import numba
import numpy as np

from planner.jit import borrowed, claim_next, jit, jit_parallel, prange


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


@jit_parallel
def _claim_items(n_workers, counter, taken_by, work):
    for w in prange(n_workers):
        item = claim_next(counter)
        while item < taken_by.shape[0]:
            taken_by[item] += 1 << w  # two workers' claims of one item would add two bits
            total = 0.0
            for k in range(work[item]):
                total += np.sin(0.001 * k)
            item = claim_next(counter)


def test_claim_next_hands_every_item_to_one_worker_and_counts_the_claims() -> None:
    n_items, n_workers = 200, max(2, numba.get_num_threads())
    counter = np.zeros(1, dtype=np.int64)
    taken_by = np.zeros(n_items, dtype=np.int64)
    work = np.where(np.arange(n_items) % 7 == 0, 20000, 200).astype(np.int64)  # uneven items
    _claim_items(n_workers, counter, taken_by, work)
    assert set(taken_by.tolist()) <= {1 << w for w in range(n_workers)}  # each item once, by one worker
    assert counter[0] == n_items + n_workers  # every worker's last claim found nothing left


def test_the_compile_marks_live_in_the_cache_folder_and_need_both_kernels(tmp_path, monkeypatch) -> None:
    import planner.jit as jit_module

    monkeypatch.setattr(jit_module, "_dir", tmp_path)
    monkeypatch.setattr(jit_module, "_CACHE", True)
    monkeypatch.setattr(jit_module, "_marked", set())
    assert not jit_module.kernels_compiled()
    jit_module.mark_kernels_compiled("serial")
    assert not jit_module.kernels_compiled()  # a batch would still compile the parallel kernel
    jit_module.mark_kernels_compiled("parallel")
    assert jit_module.kernels_compiled()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["compiled-parallel", "compiled-serial"]
    monkeypatch.setattr(jit_module, "_CACHE", False)
    assert not jit_module.kernels_compiled()  # no cache folder: every process compiles

"""Heading plots break where the heading crosses north instead of drawing a line across the plot."""

from __future__ import annotations

import numpy as np

from server.analysis.plots import break_at_wrap


def test_a_crossing_of_north_is_a_gap_not_a_line() -> None:
    heading = np.array([350.0, 355.0, 359.5, 2.0, 6.0, 4.0, 358.0, 180.0, 181.0])
    out = break_at_wrap(heading)
    gaps = np.flatnonzero(np.isnan(out))
    assert gaps.tolist() == [3, 6]  # 359.5 -> 2 and 4 -> 358 cross north; 358 -> 180 is a real 178 deg turn
    kept = ~np.isnan(out)
    assert np.array_equal(out[kept], heading[kept])
    assert not np.isnan(heading).any()  # the input stays as it was

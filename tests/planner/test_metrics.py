"""Distance series of the metrics against a brute-force numpy oracle (``point_segment_distances``)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.geometry import point_segment_distances
from planner.metrics import clearance_series, polyline_distance_series


def _brute_force(north: np.ndarray, east: np.ndarray, segments: np.ndarray) -> np.ndarray:
    if segments.shape[0] == 0:
        return np.full(north.shape, np.inf)
    return point_segment_distances(np.stack([north, east], axis=1), segments).min(axis=1)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_segments=st.integers(0, 40),
       spread_m=st.sampled_from([5.0, 80.0, 600.0]))
def test_nearest_distances_match_a_full_scan(seed: int, n_segments: int, spread_m: float) -> None:
    """Points near, far (beyond the search reach) and outside the indexed box: the indexed search
    returns exactly the minimum over all segments."""
    rng = np.random.default_rng(seed)
    starts = rng.uniform(-spread_m, spread_m, (n_segments, 2))
    segments = np.concatenate([starts, starts + rng.normal(0.0, 10.0, (n_segments, 2))], axis=1)
    points = rng.uniform(-3.0 * spread_m, 3.0 * spread_m, (200, 2))
    north, east = np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1])
    expected = _brute_force(north, east, segments)
    got = polyline_distance_series(north, east, segments)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    times = np.zeros_like(north)
    circle = np.array([[0.0, 0.0, 2.0, 0.0, 0.0]])
    with_circle = clearance_series(times, north, east, segments, circle)
    np.testing.assert_allclose(with_circle, np.minimum(expected, np.hypot(north, east) - 2.0), rtol=1e-12,
                               atol=1e-12)

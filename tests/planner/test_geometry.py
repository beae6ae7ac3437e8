"""Ray casting, point-segment distance and the bucket index (planner.geometry) against
hand-computed cases, brute force and the index's completeness property."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planner.geometry import (
    SegmentIndex,
    build_segment_index,
    candidate_range,
    point_segment_distance,
    point_segment_distances,
    ray_circle,
    ray_segment,
)

FAST = settings(max_examples=200, deadline=None)
COORD = st.floats(-100.0, 100.0)
ANGLE = st.floats(-math.pi, math.pi)


@pytest.mark.parametrize(
    ("origin", "direction_deg", "segment", "expected"),
    [
        ((0.0, 0.0), 0.0, (5.0, -1.0, 5.0, 1.0), 5.0),  # straight ahead
        ((0.0, 0.0), 90.0, (-1.0, 3.0, 1.0, 3.0), 3.0),  # east
        ((1.0, 1.0), 45.0, (3.0, 1.0, 1.0, 3.0), math.sqrt(2.0)),  # diagonal onto (2, 2)
        ((0.0, 0.0), 0.0, (5.0, 0.0, 5.0, 2.0), 5.0),  # through an end point
        ((0.0, 0.0), 180.0, (5.0, -1.0, 5.0, 1.0), math.inf),  # behind
        ((0.0, 0.0), 0.0, (5.0, 0.5, 5.0, 2.0), math.inf),  # passes beside the end
        ((0.0, 0.0), 0.0, (-1.0, 1.0, 9.0, 1.0), math.inf),  # parallel
        ((0.0, 0.0), 0.0, (2.0, 0.0, 9.0, 0.0), math.inf),  # collinear counts as parallel
    ],
)
def test_ray_segment_cases(origin: tuple[float, float], direction_deg: float,
                           segment: tuple[float, float, float, float], expected: float) -> None:
    d = math.radians(direction_deg)
    t = ray_segment(origin[0], origin[1], math.cos(d), math.sin(d), *segment)
    assert t == pytest.approx(expected, abs=1e-12)


@FAST
@given(COORD, COORD, ANGLE, COORD, COORD, COORD, COORD)
def test_ray_segment_against_a_linear_solve(o_n: float, o_e: float, angle: float, n0: float, e0: float,
                                            n1: float, e1: float) -> None:
    """Solve origin + t d = p0 + u (p1 - p0) with numpy; a hit iff t >= 0 and 0 <= u <= 1."""
    d = np.array([math.cos(angle), math.sin(angle)])
    seg = np.array([n1 - n0, e1 - e0])
    matrix = np.column_stack([d, -seg])
    t = ray_segment(o_n, o_e, d[0], d[1], n0, e0, n1, e1)
    if abs(np.linalg.det(matrix)) < 1e-6:  # (near) parallel: the kernel may call it either way
        return
    t_ref, u_ref = np.linalg.solve(matrix, [n0 - o_n, e0 - o_e])
    margin = 1e-7
    if t_ref > margin and margin < u_ref < 1.0 - margin:
        assert t == pytest.approx(t_ref, rel=1e-6, abs=1e-6)
    elif t_ref < -margin or u_ref < -margin or u_ref > 1.0 + margin:
        assert t == math.inf


@pytest.mark.parametrize(
    ("origin", "direction_deg", "circle", "expected"),
    [
        ((0.0, 0.0), 0.0, (10.0, 3.0, 5.0), 6.0),  # along 10, off-axis 3: 10 - sqrt(25 - 9)
        ((0.0, 0.0), 0.0, (10.0, 0.0, 2.0), 8.0),
        ((0.0, 0.0), 0.0, (10.0, 5.0, 5.0), 10.0),  # tangent
        ((0.0, 0.0), 0.0, (10.0, 6.0, 5.0), math.inf),  # miss
        ((0.0, 0.0), 0.0, (-10.0, 0.0, 5.0), math.inf),  # behind
        ((0.0, 0.0), 0.0, (1.0, 1.0, 5.0), 0.0),  # origin inside
        ((0.0, 0.0), 180.0, (3.0, 4.0, 5.0), 0.0),  # origin on the circle
        ((2.0, 2.0), 90.0, (2.0, 10.0, 1.0), 7.0),
    ],
)
def test_ray_circle_cases(origin: tuple[float, float], direction_deg: float,
                          circle: tuple[float, float, float], expected: float) -> None:
    d = math.radians(direction_deg)
    t = ray_circle(origin[0], origin[1], math.cos(d), math.sin(d), *circle)
    assert t == pytest.approx(expected, abs=1e-9)


@FAST
@given(COORD, COORD, ANGLE, COORD, COORD, st.floats(0.1, 50.0))
def test_ray_circle_hit_lies_on_the_circle(o_n: float, o_e: float, angle: float, c_n: float, c_e: float,
                                           radius: float) -> None:
    d_n, d_e = math.cos(angle), math.sin(angle)
    t = ray_circle(o_n, o_e, d_n, d_e, c_n, c_e, radius)
    distance = math.hypot(c_n - o_n, c_e - o_e)
    if abs(distance - radius) <= 1e-9 * radius:
        # on the circle to rounding (hypot and the kernel's squared distance disagree there, e.g.
        # 0.1 m from a 0.1 m circle's centre and 1e-9 m aside): inside or not, either answer holds
        assume(False)
    if distance < radius:
        assert t == 0.0
    elif math.isinf(t):
        # a miss: the ray's closest approach (t >= 0) stays outside the circle
        along = max((c_n - o_n) * d_n + (c_e - o_e) * d_e, 0.0)
        closest = math.hypot(o_n + along * d_n - c_n, o_e + along * d_e - c_e)
        assert closest >= radius - 1e-9
    else:
        assert t > 0.0
        assert math.hypot(o_n + t * d_n - c_n, o_e + t * d_e - c_e) == pytest.approx(radius, abs=1e-6)


@pytest.mark.parametrize(
    ("point", "segment", "expected"),
    [
        ((0.0, 5.0), (0.0, 0.0, 10.0, 0.0), 5.0),  # perpendicular foot at the start
        ((4.0, -3.0), (0.0, 0.0, 10.0, 0.0), 3.0),  # foot inside
        ((13.0, 4.0), (0.0, 0.0, 10.0, 0.0), 5.0),  # beyond the end: 3-4-5
        ((-3.0, -4.0), (0.0, 0.0, 10.0, 0.0), 5.0),  # before the start
        ((3.0, 4.0), (0.0, 0.0, 0.0, 0.0), 5.0),  # degenerate segment: distance to the point
        ((1.0, 1.0), (0.0, 2.0, 2.0, 0.0), 0.0),  # on the segment
    ],
)
def test_point_segment_distance_cases(point: tuple[float, float], segment: tuple[float, float, float, float],
                                      expected: float) -> None:
    assert point_segment_distance(*point, *segment) == pytest.approx(expected, abs=1e-12)


@FAST
@given(COORD, COORD, COORD, COORD, COORD, COORD)
def test_point_segment_distance_against_dense_sampling(p_n: float, p_e: float, n0: float, e0: float,
                                                       n1: float, e1: float) -> None:
    samples = 20_001
    u = np.linspace(0.0, 1.0, samples)
    brute = float(np.min(np.hypot(n0 + u * (n1 - n0) - p_n, e0 + u * (e1 - e0) - p_e)))
    exact = point_segment_distance(p_n, p_e, n0, e0, n1, e1)
    spacing = math.hypot(n1 - n0, e1 - e0) / (samples - 1)
    assert exact <= brute + 1e-9
    assert brute <= exact + 0.5 * spacing + 1e-9


@FAST
@given(st.integers(0, 2**32 - 1))
def test_point_segment_distances_match_scalar(seed: int) -> None:
    rng = np.random.default_rng(seed)
    points = rng.uniform(-50.0, 50.0, size=(7, 2))
    segments = rng.uniform(-50.0, 50.0, size=(5, 4))
    segments[0, 2:] = segments[0, :2]  # one degenerate segment
    distances = point_segment_distances(points, segments)
    assert distances.shape == (7, 5)
    expected = [[point_segment_distance(*p, *s) for s in segments] for p in points]
    np.testing.assert_allclose(distances, expected, rtol=1e-12, atol=1e-12)


def _candidates(index: SegmentIndex, n_segments: int, north_m: float, east_m: float) -> tuple[set[int], bool]:
    first, last, use_items = candidate_range(index.meta, index.starts, n_segments, north_m, east_m)
    if not use_items:
        return set(range(first, last)), False
    return {int(s) for s in index.items[first:last]}, True


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(1.0, 20.0), st.sampled_from([None, 2.0, 7.5, 40.0]))
def test_index_finds_every_segment_within_reach(seed: int, reach_m: float, bucket_m: float | None) -> None:
    """The index's correctness property: no segment within reach of a query point is left out."""
    rng = np.random.default_rng(seed)
    starts = rng.uniform(-100.0, 100.0, size=(25, 2))
    ends = starts + rng.uniform(-30.0, 30.0, size=(25, 2))
    segments = np.hstack([starts, ends])
    index = build_segment_index(segments, reach_m, bucket_m=bucket_m)
    queries = rng.uniform(-150.0, 150.0, size=(300, 2))
    distances = point_segment_distances(queries, segments)
    for q, row in zip(queries, distances, strict=True):
        found, _ = _candidates(index, segments.shape[0], q[0], q[1])
        near = set(np.flatnonzero(row <= reach_m).tolist())
        assert near <= found, (q, near - found)


def test_index_buckets_are_selective() -> None:
    """Far apart segments do not share buckets: a query sees only its neighbourhood."""
    segments = np.array([[0.0, 0.0, 0.0, 10.0], [500.0, 500.0, 510.0, 500.0]])
    index = build_segment_index(segments, reach_m=5.0)
    assert _candidates(index, 2, 2.0, 5.0) == ({0}, True)
    assert _candidates(index, 2, 505.0, 503.0) == ({1}, True)
    assert _candidates(index, 2, 250.0, 250.0) == (set(), True)


@pytest.mark.parametrize("point", [(-1000.0, 0.0), (0.0, 1e5), (1e9, -1e9), (-20.1, 5.0)])
def test_points_outside_the_index_scan_all_segments(point: tuple[float, float]) -> None:
    segments = np.array([[0.0, 0.0, 0.0, 10.0], [30.0, 30.0, 40.0, 30.0], [5.0, 5.0, 6.0, 6.0]])
    index = build_segment_index(segments, reach_m=5.0, pad_m=15.0)  # box: north [-20, 60]
    assert _candidates(index, 3, *point) == ({0, 1, 2}, False)


def test_empty_index() -> None:
    index = build_segment_index(np.empty((0, 4)), reach_m=5.0)
    assert _candidates(index, 0, 0.0, 0.0)[0] == set()
    assert _candidates(index, 0, 1e6, -1e6)[0] == set()

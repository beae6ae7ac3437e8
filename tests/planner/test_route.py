"""Coverage lanes and A* legs (planner.route) against analytic facts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import ArrayLike

from planner.errors import PlannerError
from planner.route import MAX_LANES, a_star_waypoints, coverage_waypoints

NO_SEGMENTS = np.empty((0, 4))
NO_CIRCLES = np.empty((0, 3))
RECTANGLE_M = np.array([[0.0, 0.0], [0.0, 100.0], [30.0, 100.0], [30.0, 0.0]])  # 30 m north x 100 m east


def _rotate_m(points: np.ndarray, angle_rad: float, about_m: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    rotated: np.ndarray = (np.asarray(points) - about_m) @ np.array([[c, s], [-s, c]]) + about_m
    return rotated


def _inside_convex(points: np.ndarray, polygon: np.ndarray, tol_m: float = 1e-6) -> np.ndarray:
    edges = np.roll(polygon, -1, axis=0) - polygon
    rel = points[:, None, :] - polygon[None, :, :]
    cross = edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0]
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    signed = cross / lengths  # signed distance to each edge line
    inside: np.ndarray = np.all(signed >= -tol_m, axis=1) | np.all(signed <= tol_m, axis=1)
    return inside


def _lanes(route: np.ndarray) -> np.ndarray:
    return route.reshape(-1, 2, 2)


def _swept_from(offsets_m: np.ndarray, edge_offset_m: float, spacing_m: float) -> bool:
    """Lanes start half a spacing off the edge and step one spacing (the last step may be shorter:
    that lane is pulled inside the far side)."""
    distances = np.sort(np.abs(offsets_m - edge_offset_m))
    gaps = np.diff(distances)
    return bool(np.isclose(distances[0], 0.5 * spacing_m) and np.allclose(gaps[:-1], spacing_m)
                and (gaps.size == 0 or 0.0 < gaps[-1] <= spacing_m + 1e-9))


def _check_lawnmower(route: np.ndarray, polygon: np.ndarray, spacing_m: float, width_m: float,
                     edges: list[tuple[int, int]]) -> None:
    """``edges``: the polygon's longest edge(s) as vertex index pairs (ties: either may be swept from)."""
    lanes = _lanes(route)
    assert lanes.shape[0] == math.ceil(width_m / spacing_m)
    assert np.all(_inside_convex(route, polygon))
    along = polygon[edges[0][1]] - polygon[edges[0][0]]
    along /= np.linalg.norm(along)
    across = np.array([-along[1], along[0]])
    vectors = lanes[:, 1] - lanes[:, 0]
    np.testing.assert_allclose(vectors @ across, 0.0, atol=1e-9)  # parallel to the longest edge
    assert np.all((vectors[1:] @ along) * (vectors[:-1] @ along) < 0.0)  # alternating
    offsets = lanes[:, 0] @ across
    assert np.all(np.diff(offsets) * (offsets[-1] - offsets[0]) > 0.0)  # one sweep, in order
    assert any(_swept_from(offsets, float(polygon[i] @ across), spacing_m) for i, _ in edges)


@pytest.mark.parametrize("spacing_m", [10.0, 7.0, 4.0, 29.0])
@pytest.mark.parametrize("angle_deg", [0.0, 30.0, -115.0])
def test_coverage_of_rectangle(spacing_m: float, angle_deg: float) -> None:
    polygon = _rotate_m(RECTANGLE_M, math.radians(angle_deg), (15.0, 50.0))
    route = coverage_waypoints(polygon, spacing_m, polygon[0])
    _check_lawnmower(route, polygon, spacing_m, 30.0, [(0, 1), (2, 3)])


@pytest.mark.parametrize("corner", range(4))
def test_coverage_starts_at_lane_end_nearest_start(corner: int) -> None:
    start = RECTANGLE_M[corner] + np.array([-3.0, 2.0])
    route = coverage_waypoints(RECTANGLE_M, 10.0, start)
    lanes = _lanes(route)
    outer_ends = np.concatenate([lanes[0], lanes[-1]])
    nearest_m = np.min(np.linalg.norm(outer_ends - start, axis=1))
    assert np.linalg.norm(route[0] - start) == pytest.approx(nearest_m)
    # 3 lanes at north 5, 15, 25; corner start -> nearest lane end is that corner's lane end
    expected = np.array([np.clip(RECTANGLE_M[corner, 0], 5.0, 25.0), RECTANGLE_M[corner, 1]])
    np.testing.assert_allclose(route[0], expected)


def test_coverage_of_triangle() -> None:
    triangle = np.array([[0.0, 0.0], [0.0, 50.0], [40.0, 10.0]])
    longest = triangle[2] - triangle[1]  # 56.6 m; the opposite vertex is (0, 0)
    height_m = 2.0 * 1000.0 / float(np.linalg.norm(longest))  # twice the area over the base
    route = coverage_waypoints(triangle[::-1], 5.0, [0.0, 0.0])  # clockwise ring: same lanes
    _check_lawnmower(route, triangle, 5.0, height_m, [(1, 2)])
    lengths = np.linalg.norm(route[1::2] - route[::2], axis=1)
    assert np.all(np.diff(lengths) > 0.0)  # starts by the apex (0, 0), lanes grow towards the long edge
    np.testing.assert_allclose(lengths[0], np.linalg.norm(longest) * 2.5 / height_m, rtol=1e-9)
    np.testing.assert_allclose(lengths[-1], np.linalg.norm(longest) * (height_m - 2.5) / height_m, rtol=1e-9)


def test_coverage_closed_ring_equals_open_ring() -> None:
    closed = np.concatenate([RECTANGLE_M, RECTANGLE_M[:1]])
    np.testing.assert_array_equal(coverage_waypoints(closed, 7.0, [1.0, 1.0]),
                                  coverage_waypoints(RECTANGLE_M, 7.0, [1.0, 1.0]))


def test_coverage_of_non_convex_area_spans_outermost_crossings() -> None:
    # U shape open to the north: lanes (east-west, parallel to the 40 m south edge) cross the notch
    u_shape = np.array([[0, 0], [0, 40], [30, 40], [30, 30], [10, 30], [10, 10], [30, 10], [30, 0]], float)
    route = coverage_waypoints(u_shape, 5.0, [0.0, 0.0])
    lanes = _lanes(route)
    assert lanes.shape[0] == 6
    np.testing.assert_allclose(np.sort(lanes[:, :, 1], axis=1), np.tile([0.0, 40.0], (6, 1)))


@pytest.mark.parametrize(
    ("area", "spacing", "start", "match"),
    [
        (RECTANGLE_M, 0.0, [0, 0], "task.lane_spacing_m must be > 0"),
        (RECTANGLE_M, -2.0, [0, 0], "task.lane_spacing_m must be > 0"),
        (RECTANGLE_M, math.nan, [0, 0], "task.lane_spacing_m must be > 0"),
        (RECTANGLE_M, 30.0 / (MAX_LANES + 1), [0, 0], "task.lane_spacing_m"),
        (RECTANGLE_M[:2], 5.0, [0, 0], "task.area_m"),
        ([[0, 0], [1, 1], [2, 2], [3, 3]], 5.0, [0, 0], "task.area_m needs >= 3 non-collinear points"),
        ([[1, 1], [1, 1], [1, 1]], 5.0, [0, 0], "task.area_m needs >= 3 non-collinear points"),
        (np.zeros((4, 3)), 5.0, [0, 0], "task.area_m"),
        ([[0, 0], [0, 1], [math.inf, 0]], 5.0, [0, 0], "task.area_m must be finite"),
        (RECTANGLE_M, 5.0, [0, 0, 0], "start_m"),
    ],
)
def test_coverage_rejects_bad_inputs(area: ArrayLike, spacing: float, start: ArrayLike, match: str) -> None:
    with pytest.raises(PlannerError, match=match):
        coverage_waypoints(area, spacing, start)


def test_coverage_allows_exactly_max_lanes() -> None:
    assert _lanes(coverage_waypoints(RECTANGLE_M, 30.0 / MAX_LANES, [0, 0])).shape[0] == MAX_LANES


# --- A* ------------------------------------------------------------------------------------------

LEG_M = np.array([[0.0, 0.0], [40.0, 0.0]])
WALL_M = np.array([[20.0, -30.0, 20.0, 6.0]])  # across the leg; its east end is the way round


def _distance_to_segment_m(points: np.ndarray, segment: np.ndarray) -> np.ndarray:
    a, b = segment[:2], segment[2:]
    t = np.clip((points - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    distance: np.ndarray = np.linalg.norm(points - (a + t[:, None] * (b - a)), axis=1)
    return distance


def _sample_m(route: np.ndarray, step_m: float = 0.05) -> np.ndarray:
    parts = [np.linspace(p, q, max(2, math.ceil(np.linalg.norm(q - p) / step_m) + 1))
             for p, q in zip(route[:-1], route[1:], strict=True)]
    return np.concatenate(parts)


def _length_m(route: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(route, axis=0), axis=1)))


def _taut_length_m(a: np.ndarray, b: np.ndarray, centre: np.ndarray, radius_m: float, *,
                   long_way: bool) -> float:
    """Shortest path a -> b wrapped round the disc (tangent, arc, tangent); ``long_way`` wraps the
    reflex side of the angle a-centre-b."""
    to_a, to_b = a - centre, b - centre
    d_a, d_b = np.linalg.norm(to_a), np.linalg.norm(to_b)
    angle = math.acos(np.clip(to_a @ to_b / (d_a * d_b), -1.0, 1.0))
    if long_way:
        angle = 2.0 * math.pi - angle
    arc = angle - math.acos(radius_m / d_a) - math.acos(radius_m / d_b)
    assert arc > 0.0
    return math.sqrt(d_a**2 - radius_m**2) + math.sqrt(d_b**2 - radius_m**2) + radius_m * arc


def test_a_star_keeps_clear_legs_unchanged() -> None:
    waypoints = np.array([[0.0, 0.0], [40.0, 0.0], [40.0, 30.0], [0.0, 30.0]])
    far_wall = np.array([[100.0, 0.0, 100.0, 50.0]])
    for segments in (NO_SEGMENTS, far_wall):
        np.testing.assert_array_equal(a_star_waypoints(waypoints, segments, [[20.0, 15.0, 3.0]], 0.5, 2.0),
                                      waypoints)


@pytest.mark.parametrize(("cell_m", "clearance_m"), [(0.5, 2.0), (0.25, 1.0), (1.0, 3.0)])
def test_a_star_goes_round_a_wall_end(cell_m: float, clearance_m: float) -> None:
    route = a_star_waypoints(LEG_M, WALL_M, NO_CIRCLES, cell_m, clearance_m)
    np.testing.assert_array_equal(route[[0, -1]], LEG_M)
    assert route.shape[0] > 2
    assert _distance_to_segment_m(_sample_m(route), WALL_M[0]).min() >= clearance_m - 0.75 * cell_m
    shortest = _taut_length_m(LEG_M[0], LEG_M[1], WALL_M[0, 2:], clearance_m, long_way=True)
    assert shortest - cell_m <= _length_m(route) <= 1.10 * shortest


def test_a_star_goes_round_a_circle() -> None:
    circle = np.array([[20.0, 0.5, 3.0]])
    route = a_star_waypoints(LEG_M, NO_SEGMENTS, circle, 0.5, 1.0)
    distance = np.linalg.norm(_sample_m(route) - circle[0, :2], axis=1) - circle[0, 2]
    assert distance.min() >= 1.0 - 0.75 * 0.5
    assert np.all(route[1:-1, 1] < 0.5)  # round the west side, away from the centre's offset
    shortest = _taut_length_m(LEG_M[0], LEG_M[1], circle[0, :2], 4.0, long_way=False)
    assert shortest - 0.5 <= _length_m(route) <= 1.10 * shortest


def test_a_star_starts_from_a_waypoint_inside_the_clearance() -> None:
    start_near_wall = np.array([[19.0, 0.0], [40.0, 0.0]])  # 1 m south of the wall, clearance 2 m
    route = a_star_waypoints(start_near_wall, WALL_M, NO_CIRCLES, 0.5, 2.0)
    np.testing.assert_array_equal(route[[0, -1]], start_near_wall)
    later = _sample_m(route[1:])
    assert _distance_to_segment_m(later, WALL_M[0]).min() >= 2.0 - 0.75 * 0.5


def test_a_star_raises_for_an_enclosed_goal() -> None:
    box = np.array([[15, -5, 15, 5], [15, 5, 25, 5], [25, 5, 25, -5], [25, -5, 15, -5]], float)
    waypoints = np.array([[0.0, 0.0], [-10.0, 0.0], [20.0, 0.0]])
    with pytest.raises(PlannerError, match="route: no path from waypoint 1 to 2 around charted obstacles"):
        a_star_waypoints(waypoints, box, NO_CIRCLES, 0.5, 1.0)


def test_a_star_is_deterministic() -> None:
    waypoints = np.array([[0.0, 0.0], [40.0, 0.0], [0.0, 10.0]])
    circles = np.array([[30.0, 4.0, 2.0], [10.0, 6.0, 1.5]])
    first = a_star_waypoints(waypoints, WALL_M, circles, 0.5, 1.5)
    second = a_star_waypoints(waypoints.copy(), WALL_M.copy(), circles.copy(), 0.5, 1.5)
    np.testing.assert_array_equal(first, second)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"cell_m": 0.0}, "route.a_star.cell_m must be > 0"),
        ({"cell_m": 0.01}, "route.a_star.cell_m"),  # far more than max_cells
        ({"clearance_m": -1.0}, "route.a_star.clearance_m must be >= 0"),
        ({"waypoints_m": [[0.0, 0.0, 0.0]]}, "route.waypoints_m"),
        ({"segments": [[0.0, 1.0, 2.0]]}, "route.a_star.segments"),
        ({"circles": [[0.0, 1.0, -2.0]]}, "route.a_star.circles radius must be >= 0"),
        ({"max_cells": 0}, "route.a_star.max_cells"),
    ],
)
def test_a_star_rejects_bad_inputs(kwargs: dict[str, object], match: str) -> None:
    arguments: dict[str, object] = {"waypoints_m": LEG_M, "segments": WALL_M, "circles": NO_CIRCLES,
                                    "cell_m": 0.5, "clearance_m": 2.0, **kwargs}
    with pytest.raises(PlannerError, match=match):
        a_star_waypoints(**arguments)  # type: ignore[arg-type]

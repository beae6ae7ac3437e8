"""Global route (SPEC 4.8): boustrophedon coverage lanes and A* legs around charted obstacles.

All points are ``[north_m, east_m]`` in the NED plane.

Coverage (Choset & Pignon 1997, "Coverage path planning: the boustrophedon cellular decomposition";
Choset 2001, "Coverage for robotics - a survey"): lanes run parallel to the area's longest edge,
``lane_spacing_m`` apart, the first half a spacing inside that edge, so each lane covers a strip one
spacing wide. ``n = ceil(width / spacing)`` lanes; the last one is pulled in to half a spacing inside
the far side (its gap to the previous lane is then <= the spacing). Lanes alternate direction and the
route starts at whichever of the four outer lane ends (first/last lane, either end) is nearest
``start_m``. Convex areas are exact. A non-convex area is *not* decomposed into cells: each lane
spans the outermost crossings of its line with the boundary, so across a concavity a lane (or the
step to the next lane) passes outside the area; split such areas into convex parts upstream.

A* (Hart, Nilsson & Raphael 1968, "A formal basis for the heuristic determination of minimum cost
paths"): a leg whose straight line keeps ``clearance_m`` from every segment ``(S, 4)
[n0, e0, n1, e1]`` (walls, polygon edges) and circle ``(C, 3) [n, e, radius]`` is kept as is.
Otherwise it is searched on a raster of the leg's bounding box grown to hold the obstacles near it
(plus a free margin); should that fail, the box is grown until it holds every obstacle that reaches
it, so a failure then means no path exists. A cell is blocked when its centre is nearer than
``max(clearance_m, cell_m / sqrt 2)`` to an obstacle (so a thin wall stays closed at any cell size).
8-connected moves (no cutting past a blocked corner), unit/sqrt(2) costs, the octile heuristic
(admissible and consistent). A waypoint inside a blocked cell searches from the nearest free cell.
The cell path is shortened by line-of-sight pruning (string pulling), each shortcut checked exactly
against ``clearance_m``, and spliced between the leg's waypoints.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.errors import PlannerError

__all__ = ["MAX_LANES", "coverage_waypoints", "a_star_waypoints"]

MAX_LANES = 2000
_SQRT2 = math.sqrt(2.0)
_CHUNK_DISTANCES = 1 << 21  # point-obstacle distances per rasterisation chunk


def _as_rows(value: ArrayLike, columns: int, field: str, min_rows: int) -> NDArray[np.float64]:
    """``value`` as a finite ``(k, columns)`` float array with ``k >= min_rows``."""
    try:
        rows = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise PlannerError(f"{field} must be a (k, {columns}) array of numbers") from exc
    if rows.size == 0 and min_rows == 0:
        return rows.reshape(0, columns)
    if rows.ndim != 2 or rows.shape[1] != columns or rows.shape[0] < min_rows:
        raise PlannerError(f"{field} must be a (k, {columns}) array with k >= {min_rows}, got {rows.shape}")
    if not np.all(np.isfinite(rows)):
        raise PlannerError(f"{field} must be finite")
    return rows


def _as_positive(value: float, field: str, *, allow_zero: bool = False) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise PlannerError(f"{field} must be a number") from exc
    if not math.isfinite(number) or number < 0.0 or (number == 0.0 and not allow_zero):
        raise PlannerError(f"{field} must be {'>= 0' if allow_zero else '> 0'} and finite")
    return number


# --- coverage -----------------------------------------------------------------------------------


def coverage_waypoints(area_m: ArrayLike, lane_spacing_m: float, start_m: ArrayLike) -> NDArray[np.float64]:
    """Lawnmower route over the polygon ``area_m (k, 2)`` (open or closed ring, either winding).

    Returns ``(2 n, 2)``: lane ``i`` runs from row ``2 i`` to row ``2 i + 1``; its ends lie on the
    boundary. Raises ``PlannerError`` for a bad spacing, a degenerate area, bad ``start_m (2,)`` or
    more than ``MAX_LANES`` lanes.
    """
    area = _as_rows(area_m, 2, "task.area_m", 3)
    if area.shape[0] > 3 and np.array_equal(area[0], area[-1]):
        area = area[:-1]
    spacing = _as_positive(lane_spacing_m, "task.lane_spacing_m")
    start = np.array(start_m, dtype=np.float64)
    if start.shape != (2,) or not np.all(np.isfinite(start)):
        raise PlannerError("start_m must be a finite [north_m, east_m] point")

    edges = np.roll(area, -1, axis=0) - area
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    longest = int(np.argmax(lengths))
    if not lengths[longest] > 0.0:
        raise PlannerError("task.area_m needs >= 3 non-collinear points")
    along = edges[longest] / lengths[longest]
    across = np.array([-along[1], along[0]])  # left of the edge: inside for a counter-clockwise ring
    twice_area = float(np.sum(area[:, 0] * np.roll(area[:, 1], -1) - np.roll(area[:, 0], -1) * area[:, 1]))
    if twice_area < 0.0:
        across = -across
    along_m, across_m = area @ along, area @ across
    low_m, high_m = float(across_m.min()), float(across_m.max())
    width_m = high_m - low_m
    if not width_m > 1e-9 * float(lengths[longest]):
        raise PlannerError("task.area_m needs >= 3 non-collinear points")

    ratio = width_m / spacing
    if ratio - 1e-9 > MAX_LANES:
        raise PlannerError(
            f"task.lane_spacing_m = {spacing} m gives more than {MAX_LANES} lanes over a {width_m:.1f} m "
            "wide area; use a larger spacing"
        )
    n_lanes = max(1, math.ceil(ratio - 1e-9))
    if n_lanes == 1:
        offsets_m = np.array([low_m + 0.5 * width_m])
    else:
        offsets_m = low_m + spacing * (0.5 + np.arange(n_lanes))
        offsets_m[-1] = min(offsets_m[-1], high_m - 0.5 * spacing)

    # crossings of every lane line with every edge: (n, k); outermost two per lane
    rel_a = across_m[None, :] - offsets_m[:, None]
    rel_b = np.roll(across_m, -1)[None, :] - offsets_m[:, None]
    crosses = (rel_a * rel_b <= 0.0) & (rel_a != rel_b)
    fraction = np.divide(rel_a, rel_a - rel_b, out=np.zeros_like(rel_a), where=crosses)
    at_m = along_m[None, :] + (np.roll(along_m, -1) - along_m)[None, :] * fraction
    lane_start_m = np.where(crosses, at_m, np.inf).min(axis=1)
    lane_end_m = np.where(crosses, at_m, -np.inf).max(axis=1)

    # four ways in: (last lane first?, first lane run against ``along``?), first listed wins ties
    ways = [(False, False), (False, True), (True, False), (True, True)]
    entry_along_m = np.array([lane_start_m[0], lane_end_m[0], lane_start_m[-1], lane_end_m[-1]])
    entry_across_m = offsets_m[[0, 0, -1, -1]]
    entries = entry_along_m[:, None] * along + entry_across_m[:, None] * across
    reverse_lanes, first_backward = ways[int(np.argmin(np.hypot(*(entries - start).T)))]
    order = np.arange(n_lanes)[::-1] if reverse_lanes else np.arange(n_lanes)
    backward = (np.arange(n_lanes) % 2 == 1) ^ first_backward
    first_m = np.where(backward, lane_end_m[order], lane_start_m[order])
    second_m = np.where(backward, lane_start_m[order], lane_end_m[order])
    t_m = np.stack([first_m, second_m], axis=1).reshape(-1)
    c_m = np.repeat(offsets_m[order], 2)
    route_m: NDArray[np.float64] = t_m[:, None] * along[None, :] + c_m[:, None] * across[None, :]
    return route_m


# --- geometry -----------------------------------------------------------------------------------


def _distance_to_segments_m(points: NDArray[np.float64], starts: NDArray[np.float64],
                            ends: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance from ``points`` to segments ``starts -> ends``; all ``(..., 2)``, broadcast."""
    direction = ends - starts
    length2 = np.sum(direction * direction, axis=-1)
    t = np.sum((points - starts) * direction, axis=-1) / np.where(length2 > 0.0, length2, 1.0)
    closest = starts + np.clip(t, 0.0, 1.0)[..., None] * direction
    offset = points - closest
    distance_m: NDArray[np.float64] = np.hypot(offset[..., 0], offset[..., 1])
    return distance_m


def _point_clearance_m(points: NDArray[np.float64], segments: NDArray[np.float64],
                       circles: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance ``(P,)`` from ``points (P, 2)`` to the nearest obstacle (inf if there is none)."""
    clearance = np.full(points.shape[0], np.inf)
    if segments.shape[0]:
        near = _distance_to_segments_m(points[:, None, :], segments[None, :, :2], segments[None, :, 2:])
        clearance = np.minimum(clearance, near.min(axis=1))
    if circles.shape[0]:
        offset = points[:, None, :] - circles[None, :, :2]
        near = np.hypot(offset[..., 0], offset[..., 1]) - circles[None, :, 2]
        clearance = np.minimum(clearance, near.min(axis=1))
    return clearance


def _cross(a: NDArray[np.float64], b: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    """z of ``(b - a) x (p - a)``: which side of the line ``a -> b`` the point ``p`` is on."""
    ab, ap = b - a, p - a
    return ab[..., 0] * ap[..., 1] - ab[..., 1] * ap[..., 0]


def _leg_clearance_m(start: NDArray[np.float64], end: NDArray[np.float64], segments: NDArray[np.float64],
                     circles: NDArray[np.float64]) -> float:
    """Exact distance from the segment ``start -> end`` to the nearest obstacle (0 if it crosses one)."""
    clearance = math.inf
    if segments.shape[0]:
        q0, q1 = segments[:, :2], segments[:, 2:]
        near = np.minimum.reduce([
            _distance_to_segments_m(start, q0, q1), _distance_to_segments_m(end, q0, q1),
            _distance_to_segments_m(q0, start, end), _distance_to_segments_m(q1, start, end),
        ])

        crossing = ((_cross(start, end, q0) * _cross(start, end, q1) < 0.0)
                    & (_cross(q0, q1, start) * _cross(q0, q1, end) < 0.0))
        clearance = float(np.where(crossing, 0.0, near).min())
    if circles.shape[0]:
        near = _distance_to_segments_m(circles[:, :2], start, end) - circles[:, 2]
        clearance = min(clearance, float(near.min()))
    return clearance


def _obstacle_boxes_m(segments: NDArray[np.float64], circles: NDArray[np.float64]) -> NDArray[np.float64]:
    """Bounding boxes ``(S + C, 4) [n_min, e_min, n_max, e_max]``, segments first."""
    segment_boxes = np.concatenate([np.minimum(segments[:, :2], segments[:, 2:]),
                                    np.maximum(segments[:, :2], segments[:, 2:])], axis=1)
    radius = circles[:, 2:3]
    circle_boxes = np.concatenate([circles[:, :2] - radius, circles[:, :2] + radius], axis=1)
    return np.concatenate([segment_boxes, circle_boxes], axis=0)


def _overlapping(boxes: NDArray[np.float64], box: NDArray[np.float64], reach_m: float) -> NDArray[np.bool_]:
    """Which ``boxes (B, 4)`` come within ``reach_m`` of ``box (4,)``."""
    below = np.all(boxes[:, :2] - reach_m <= box[2:], axis=1)
    reached: NDArray[np.bool_] = below & np.all(boxes[:, 2:] + reach_m >= box[:2], axis=1)
    return reached


def _grow_box_m(box: NDArray[np.float64], boxes: NDArray[np.float64], reach_m: float, margin_m: float,
                *, until_stable: bool) -> NDArray[np.float64]:
    """Grow ``box`` to hold (with ``margin_m``) every obstacle within ``reach_m`` of it: once, or until
    no more are reached."""
    for _ in range(boxes.shape[0] + 1):
        near = boxes[_overlapping(boxes, box, reach_m)]
        grown = box.copy()
        if near.shape[0]:
            grown[:2] = np.minimum(box[:2], near[:, :2].min(axis=0) - margin_m)
            grown[2:] = np.maximum(box[2:], near[:, 2:].max(axis=0) + margin_m)
        if np.array_equal(grown, box) or not until_stable:
            return grown
        box = grown
    return box


# --- A* -----------------------------------------------------------------------------------------


def _search_cells(free: bytes, cols: int, start: int, goal: int) -> list[int] | None:
    """A* over the flat, padded raster ``free`` (row-major, ``cols`` wide, border blocked)."""
    moves = [(1, 1.0, 0, 0), (-1, 1.0, 0, 0), (cols, 1.0, 0, 0), (-cols, 1.0, 0, 0)]
    moves += [(dr * cols + dc, _SQRT2, dr * cols, dc) for dr in (-1, 1) for dc in (-1, 1)]
    goal_row, goal_col = divmod(goal, cols)
    g = {start: 0.0}
    parent = {start: -1}
    closed = bytearray(len(free))
    heap = [(0.0, 0.0, start)]
    while heap:
        _, _, cell = heapq.heappop(heap)
        if closed[cell]:
            continue
        if cell == goal:
            path = [cell]
            while parent[path[-1]] >= 0:
                path.append(parent[path[-1]])
            return path[::-1]
        closed[cell] = 1
        g_cell = g[cell]
        for offset, cost, side_row, side_col in moves:
            neighbour = cell + offset
            if not free[neighbour] or closed[neighbour]:
                continue
            if side_row and not (free[cell + side_row] and free[cell + side_col]):
                continue  # no cutting past a blocked corner
            g_new = g_cell + cost
            if g_new < g.get(neighbour, math.inf):
                g[neighbour] = g_new
                parent[neighbour] = cell
                row, col = divmod(neighbour, cols)
                d_row, d_col = abs(row - goal_row), abs(col - goal_col)
                h = d_row + d_col + (_SQRT2 - 2.0) * min(d_row, d_col)  # octile distance
                heapq.heappush(heap, (g_new + h, h, neighbour))
    return None


def _search_leg_m(start: NDArray[np.float64], end: NDArray[np.float64], box: NDArray[np.float64],
                  segments: NDArray[np.float64], circles: NDArray[np.float64], cell_m: float,
                  blocked_within_m: float) -> NDArray[np.float64] | None:
    """Cell-centre path ``(P, 2)`` from the cell of ``start`` to that of ``end`` inside ``box``."""
    rows = max(1, math.ceil(float(box[2] - box[0]) / cell_m))
    cols = max(1, math.ceil(float(box[3] - box[1]) / cell_m))
    north_m = box[0] + cell_m * (0.5 + np.arange(rows))
    east_m = box[1] + cell_m * (0.5 + np.arange(cols))
    centres = np.stack(np.meshgrid(north_m, east_m, indexing="ij"), axis=-1).reshape(-1, 2)
    boxes = _obstacle_boxes_m(segments, circles)
    near = _overlapping(boxes, box, blocked_within_m)
    near_segments, near_circles = segments[near[: segments.shape[0]]], circles[near[segments.shape[0]:]]
    chunk = max(1, _CHUNK_DISTANCES // max(1, near_segments.shape[0] + near_circles.shape[0]))
    free_inner = np.empty(centres.shape[0], dtype=bool)
    for first in range(0, centres.shape[0], chunk):
        clearance = _point_clearance_m(centres[first:first + chunk], near_segments, near_circles)
        free_inner[first:first + chunk] = clearance >= blocked_within_m
    free = np.zeros((rows + 2, cols + 2), dtype=bool)
    free[1:-1, 1:-1] = free_inner.reshape(rows, cols)
    if not free.any():
        return None

    def cell_of(point: NDArray[np.float64]) -> int:
        row = min(rows - 1, max(0, int((point[0] - box[0]) // cell_m)))
        col = min(cols - 1, max(0, int((point[1] - box[1]) // cell_m)))
        flat: int = (row + 1) * (cols + 2) + col + 1
        if free.flat[flat]:
            return flat
        candidates = np.flatnonzero(free)  # snap to the nearest free cell centre
        cand_rows, cand_cols = np.divmod(candidates, cols + 2)
        offsets = np.stack([north_m[cand_rows - 1], east_m[cand_cols - 1]], axis=1) - point
        return int(candidates[np.argmin(np.hypot(offsets[:, 0], offsets[:, 1]))])

    path = _search_cells(free.tobytes(), cols + 2, cell_of(start), cell_of(end))
    if path is None:
        return None
    path_rows, path_cols = np.divmod(np.array(path), cols + 2)
    return np.stack([north_m[path_rows - 1], east_m[path_cols - 1]], axis=1)


def _prune_m(points: NDArray[np.float64], segments: NDArray[np.float64], circles: NDArray[np.float64],
             clearance_m: float) -> NDArray[np.float64]:
    """String pulling: keep ``points[i]`` only if the line from the last kept point to ``points[i+1]``
    is not clear; the ends are always kept."""
    kept = [0]
    for i in range(1, points.shape[0] - 1):
        clearance = _leg_clearance_m(points[kept[-1]], points[i + 1], segments, circles)
        if not (clearance >= clearance_m and clearance > 0.0):
            kept.append(i)
    kept.append(points.shape[0] - 1)
    return points[kept]


def a_star_waypoints(waypoints_m: ArrayLike, segments: ArrayLike, circles: ArrayLike, cell_m: float,
                     clearance_m: float, *, max_cells: int = 2_000_000,
                     max_total_cells: int = 1_000_000) -> NDArray[np.float64]:
    """Route through ``waypoints_m (W, 2)`` around ``segments (S, 4)`` and ``circles (C, 3)``.

    Returns ``(W', 2)``, ``W' >= W``: the waypoints in order with detour points spliced into the legs
    that pass nearer than ``clearance_m`` to an obstacle (a leg touching one counts as blocked even at
    ``clearance_m = 0``). Raises ``PlannerError`` for bad inputs, a leg needing more than
    ``max_cells`` raster cells, legs needing more than ``max_total_cells`` together (the search
    takes about 5 s per million cells on a laptop core: a mission of many legs stays bounded), or a
    leg with no path.
    """
    points = _as_rows(waypoints_m, 2, "route.waypoints_m", 1)
    walls = _as_rows(segments, 4, "route.a_star.segments", 0)
    discs = _as_rows(circles, 3, "route.a_star.circles", 0)
    if np.any(discs[:, 2] < 0.0):
        raise PlannerError("route.a_star.circles radius must be >= 0")
    cell = _as_positive(cell_m, "route.a_star.cell_m")
    clearance_m = _as_positive(clearance_m, "route.a_star.clearance_m", allow_zero=True)
    if not (isinstance(max_cells, int | np.integer) and max_cells > 0):
        raise PlannerError("route.a_star.max_cells must be a positive integer")

    blocked_within_m = max(clearance_m, cell / _SQRT2)
    margin_m = blocked_within_m + 3.0 * cell  # leaves a free ring of >= 2 cells inside the box
    boxes = _obstacle_boxes_m(walls, discs)
    route = [points[:1]]
    searched = 0  # cells over every leg: a mission of many short legs is bounded too
    for i in range(points.shape[0] - 1):
        start, end = points[i], points[i + 1]
        clearance = _leg_clearance_m(start, end, walls, discs)
        if clearance >= clearance_m and clearance > 0.0:
            route.append(points[i + 1:i + 2])
            continue
        leg_box = np.concatenate([np.minimum(start, end) - margin_m, np.maximum(start, end) + margin_m])
        near_box = _grow_box_m(leg_box, boxes, blocked_within_m, margin_m, until_stable=False)
        all_box = _grow_box_m(near_box, boxes, blocked_within_m, margin_m, until_stable=True)
        path = None
        for box in [near_box] if np.array_equal(near_box, all_box) else [near_box, all_box]:
            n_cells = math.ceil((box[2] - box[0]) / cell) * math.ceil((box[3] - box[1]) / cell)
            if n_cells > max_cells:
                raise PlannerError(
                    f"route.a_star.cell_m = {cell} m needs {n_cells} cells for waypoint {i} to {i + 1}, "
                    f"more than max_cells = {max_cells}; use a larger cell"
                )
            searched += n_cells
            if searched > max_total_cells:
                raise PlannerError(
                    f"route.a_star.cell_m = {cell} m needs more than {max_total_cells} cells over the legs "
                    f"up to waypoint {i + 1}; use a larger cell or fewer legs round charted obstacles"
                )
            path = _search_leg_m(start, end, box, walls, discs, cell, blocked_within_m)
            if path is not None:
                break
        if path is None:
            raise PlannerError(f"route: no path from waypoint {i} to {i + 1} around charted obstacles")
        leg = _prune_m(np.concatenate([start[None], path, end[None]]), walls, discs, clearance_m)
        route.append(leg[1:])
    return np.concatenate(route, axis=0)

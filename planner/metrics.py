"""Run metrics of SPEC section 3, computed from ground truth (never from what the planner believed).

All keys are always present; a key that does not apply to the task is ``None``. No NaN leaves here.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.geometry import SegmentIndex, build_segment_index, candidate_range, point_segment_distance
from planner.jit import jit, jit_parallel, prange

__all__ = ["METRIC_KEYS", "clearance_series", "polyline_distance_series", "batch_series", "collision_entries",
           "grid_iou", "true_occupancy", "inside_polygons"]

METRIC_KEYS = (
    "reached_goal", "collisions", "min_clearance_m", "duration_s", "path_length_m",
    "wall_distance_rmse_m", "wall_distance_mae_m", "wall_distance_max_err_m", "wall_band_frac",
    "target_distance_rmse_m", "target_distance_min_m", "target_distance_max_m", "target_band_frac",
    "track_losses", "heading_rate_rms_dps", "grid_iou", "mean_speed_mps", "nav_error_rmse_m",
    "nav_error_max_m", "current_error_rmse_mps", "target_track_switches", "goal_miss_m",
)


# Distances are searched among the segments the bucket index lists within this reach first (exact:
# a segment closer than the reach is always listed); farther than that, among all segments.
NEAREST_SEARCH_REACH_M = 20.0


@lru_cache(maxsize=32)
def _index_of(segment_bytes: bytes) -> SegmentIndex:
    return build_segment_index(np.frombuffer(segment_bytes).reshape(-1, 4), NEAREST_SEARCH_REACH_M)


def _segment_index(segments: NDArray[np.float64]) -> SegmentIndex:
    """The (memoised) nearest-search index of ``segments (S, 4)``: every episode of an optimisation
    scores against the same walls."""
    return _index_of(np.ascontiguousarray(segments, dtype=np.float64).tobytes())


@jit
def _nearest_segment_distance(p_n, p_e, segments, meta, starts, items, reach_m):
    """Distance from a point to the nearest of ``segments`` (inf if there are none)."""
    best = math.inf
    first, last, use_items = candidate_range(meta, starts, segments.shape[0], p_n, p_e)
    if use_items:
        for q in range(first, last):
            s = items[q]
            d = point_segment_distance(p_n, p_e, segments[s, 0], segments[s, 1], segments[s, 2],
                                       segments[s, 3])
            if d < best:
                best = d
        if best <= reach_m:
            return best
    for s in range(segments.shape[0]):
        d = point_segment_distance(p_n, p_e, segments[s, 0], segments[s, 1], segments[s, 2], segments[s, 3])
        if d < best:
            best = d
    return best


@jit
def _clearance_at(t_s, p_n, p_e, segments, circles, meta, starts, items, reach_m):
    """Distance from a point at time ``t_s`` to the nearest wall or (moving) circle."""
    best = _nearest_segment_distance(p_n, p_e, segments, meta, starts, items, reach_m)
    for c in range(circles.shape[0]):
        if t_s < circles[c, 5] or t_s >= circles[c, 6]:
            continue  # not there at t_s (a mission's timed changes)
        c_n = circles[c, 0] + circles[c, 3] * t_s
        c_e = circles[c, 1] + circles[c, 4] * t_s
        d = math.hypot(p_n - c_n, p_e - c_e) - circles[c, 2]
        if d < best:
            best = d
    return best


@jit
def _clearance_kernel(times, north, east, segments, circles, meta, starts, items, reach_m):
    n_rows = times.shape[0]
    out = np.full(n_rows, math.inf)
    for k in range(n_rows):
        out[k] = _clearance_at(times[k], north[k], east[k], segments, circles, meta, starts, items, reach_m)
    return out


@jit_parallel
def _batch_series_kernel(times, north, east, n_rows, segments, circles, meta, starts, items, wall_segments,
                         wall_meta, wall_starts, wall_items, reach_m, clearance, wall_distance):
    for b in prange(times.shape[0]):
        for k in range(n_rows[b]):
            clearance[b, k] = _clearance_at(times[b, k], north[b, k], east[b, k], segments, circles, meta,
                                            starts, items, reach_m)
            if wall_distance.shape[0] > 0:
                wall_distance[b, k] = _nearest_segment_distance(north[b, k], east[b, k], wall_segments,
                                                                wall_meta, wall_starts, wall_items, reach_m)


@jit
def _polyline_kernel(north, east, segments, meta, starts, items, reach_m):
    n_rows = north.shape[0]
    out = np.full(n_rows, math.inf)
    for k in range(n_rows):
        out[k] = _nearest_segment_distance(north[k], east[k], segments, meta, starts, items, reach_m)
    return out


def clearance_series(times: NDArray[np.float64], north: NDArray[np.float64], east: NDArray[np.float64],
                     segments: NDArray[np.float64], circles: NDArray[np.float64]) -> NDArray[np.float64]:
    """True distance ``(T,)`` from the hull centre to the nearest wall or obstacle (inf if none)."""
    index = _segment_index(segments)
    return _clearance_kernel(times, north, east, np.ascontiguousarray(segments, dtype=np.float64), circles,
                             index.meta, index.starts, index.items, NEAREST_SEARCH_REACH_M)


def polyline_distance_series(north: NDArray[np.float64], east: NDArray[np.float64],
                             segments: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance ``(T,)`` of each position to a polyline given as segments ``(S, 4)``."""
    index = _segment_index(segments)
    return _polyline_kernel(north, east, np.ascontiguousarray(segments, dtype=np.float64), index.meta,
                            index.starts, index.items, NEAREST_SEARCH_REACH_M)


def batch_series(times: NDArray[np.float64], north: NDArray[np.float64], east: NDArray[np.float64],
                 n_rows: NDArray[np.int64], segments: NDArray[np.float64], circles: NDArray[np.float64],
                 wall_segments: NDArray[np.float64] | None,
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """``clearance_series`` and, given ``wall_segments``, ``polyline_distance_series`` of a batch at
    once, the vehicles over numba's threads: ``times, north, east (B, T)`` valid for the first
    ``n_rows[b]`` rows; returns ``(B, T)`` arrays (inf past a vehicle's rows), equal to the
    per-vehicle series."""
    index = _segment_index(segments)
    clearance = np.full(times.shape, math.inf)
    if wall_segments is None:
        wall_distance: NDArray[np.float64] = np.empty((0, 0))
        wall_index = index
        walls = np.zeros((0, 4))
    else:
        walls = np.ascontiguousarray(wall_segments, dtype=np.float64)
        wall_index = _segment_index(walls)
        wall_distance = np.full(times.shape, math.inf)
    _batch_series_kernel(times, north, east, np.asarray(n_rows, dtype=np.int64),
                         np.ascontiguousarray(segments, dtype=np.float64), circles, index.meta, index.starts,
                         index.items, walls, wall_index.meta, wall_index.starts, wall_index.items,
                         NEAREST_SEARCH_REACH_M, clearance, wall_distance)
    return clearance, (wall_distance if wall_segments is not None else None)


def inside_polygons(north: NDArray[np.float64], east: NDArray[np.float64], segments: NDArray[np.float64],
                    segment_body: NDArray[np.int64], first_body: int) -> NDArray[np.bool_]:
    """Whether each position ``(T,)`` lies inside one of the closed polygons whose edges are the
    ``segments (S, 4)`` of bodies ``first_body`` and on (``World.segment_body``; walls come first and
    are open), by the even-odd rule: a ray eastwards from the point crosses an odd number of edges.
    """
    north = np.asarray(north, dtype=np.float64)
    east = np.asarray(east, dtype=np.float64)
    inside = np.zeros(north.shape, dtype=bool)
    for body in np.unique(segment_body[segment_body >= first_body]):
        n0, e0, n1, e1 = segments[segment_body == body].T
        straddles = (n0 > north[:, None]) != (n1 > north[:, None])  # (T, k)
        span = np.where(n1 == n0, 1.0, n1 - n0)
        crossing_e = e0 + (north[:, None] - n0) * (e1 - e0) / span
        inside ^= np.count_nonzero(straddles & (east[:, None] < crossing_e), axis=1) % 2 == 1
    return inside


def collision_entries(clearance_m: NDArray[np.float64], safety_radius_m: float) -> int:
    """Number of entries into the safety radius (a run starting inside counts once)."""
    inside = clearance_m < safety_radius_m
    if inside.size == 0:
        return 0
    return int(inside[0]) + int(np.count_nonzero(inside[1:] & ~inside[:-1]))


@jit
def _occupancy_kernel(north_c, east_c, cell_m, segments, circles, mask, out):
    half_diag = cell_m * math.sqrt(0.5)
    for i in range(north_c.shape[0]):
        for j in range(east_c.shape[0]):
            if not mask[i, j]:
                continue
            p_n = north_c[i]
            p_e = east_c[j]
            hit = False
            for s in range(segments.shape[0]):
                if point_segment_distance(p_n, p_e, segments[s, 0], segments[s, 1], segments[s, 2],
                                          segments[s, 3]) <= half_diag:
                    hit = True
                    break
            if not hit:
                for c in range(circles.shape[0]):
                    if circles[c, 3] == 0.0 and circles[c, 4] == 0.0 and circles[c, 5] == -math.inf \
                            and circles[c, 6] == math.inf:  # static and there all along
                        if math.hypot(p_n - circles[c, 0], p_e - circles[c, 1]) <= circles[c, 2] + half_diag:
                            hit = True
                            break
            out[i, j] = hit


def true_occupancy(north_c: NDArray[np.float64], east_c: NDArray[np.float64], cell_m: float,
                   segments: NDArray[np.float64], circles: NDArray[np.float64],
                   mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Cells ``(H, W)`` (where ``mask``) that a static wall or obstacle touches: a boundary within
    half a cell diagonal of the centre, or the centre inside a static circle."""
    out = np.zeros(mask.shape, dtype=np.bool_)
    _occupancy_kernel(north_c, east_c, cell_m, segments, circles, mask, out)
    return out


def grid_iou(believed: NDArray[np.bool_], truth: NDArray[np.bool_],
             observed: NDArray[np.bool_]) -> float | None:
    """IoU of believed-occupied vs truly occupied cells, over observed cells (None if both empty)."""
    b = believed & observed
    t = truth & observed
    union = int(np.count_nonzero(b | t))
    if union == 0:
        return None
    return float(np.count_nonzero(b & t)) / union


def finite_or_none(value: float) -> float | None:
    """JSON-safe float: NaN/inf become None."""
    return float(value) if math.isfinite(value) else None


def summary_dict(values: dict[str, Any]) -> dict[str, Any]:
    """Order metric values as :data:`METRIC_KEYS` (missing ones None)."""
    return {key: values.get(key) for key in METRIC_KEYS}

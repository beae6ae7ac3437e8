"""SPEC section 3 metrics of one vehicle of a :class:`planner.sim_result.SimResult`."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner import target_tracker as T
from planner.evidence import evidence_layers
from planner.metrics import (
    batch_series,
    clearance_series,
    collision_entries,
    finite_or_none,
    grid_iou,
    inside_polygons,
    polyline_distance_series,
    summary_dict,
    true_occupancy,
)
from planner.sim_result import SimResult
from planner.state import (
    H_CUR_E,
    H_CUR_EST_E,
    H_CUR_EST_N,
    H_CUR_N,
    H_E,
    H_N,
    H_NAV_E,
    H_NAV_N,
    H_RATE,
    H_T,
    H_TRACK,
    H_TRACK_SOURCE,
)
from planner.tasks import TARGET_BAND_ABOVE_M, TARGET_BAND_BELOW_M, TargetFollowingTask, WallFollowingTask

__all__ = ["compute_metrics", "compute_batch_metrics", "WALL_BAND_M", "TARGET_BAND_BELOW_M",
           "TARGET_BAND_ABOVE_M"]

WALL_BAND_M = 1.0


def compute_metrics(result: SimResult, b: int = 0, *, with_grid: bool = True) -> dict[str, Any]:
    """Metrics of vehicle ``b``, from ground truth; keys as :data:`planner.metrics.METRIC_KEYS`.

    ``with_grid=False`` skips ``grid_iou`` (None), the one metric that scans the whole grid.
    """
    rows = result.trajectory(b)
    times = np.ascontiguousarray(rows[:, H_T])
    north = np.ascontiguousarray(rows[:, H_N])
    east = np.ascontiguousarray(rows[:, H_E])
    world = result.scenario.world
    clearance = clearance_series(times, north, east, world.segments, world.circles)
    walls = _scored_wall_segments(result)
    wall_distance = None if walls is None else polyline_distance_series(north, east, walls)
    return _metrics_of(result, b, clearance, wall_distance, with_grid)


def compute_batch_metrics(result: SimResult, *, with_grid: bool = False) -> list[dict[str, Any]]:
    """``compute_metrics`` of every vehicle of a batch (equal values), the distance series of all of
    them computed at once over numba's threads: what the rule optimiser scores 60 episodes with."""
    history = result.history
    world = result.scenario.world
    clearance, wall_distance = batch_series(history[:, :, H_T], history[:, :, H_N], history[:, :, H_E],
                                            result.n_rows, world.segments, world.circles,
                                            _scored_wall_segments(result))
    return [_metrics_of(result, b, clearance[b, : result.n_rows[b]],
                        None if wall_distance is None else wall_distance[b, : result.n_rows[b]], with_grid)
            for b in range(result.batch_size)]


def _scored_wall_segments(result: SimResult) -> NDArray[np.float64] | None:
    """Segments ``(k, 4)`` of the wall a wall-following run is scored against (None otherwise)."""
    from planner.simulator import followed_wall_index

    scenario = result.scenario
    task = scenario.task
    if not isinstance(task, WallFollowingTask):
        return None
    wall = followed_wall_index(scenario.world, task, np.asarray(scenario.start.position_m, dtype=np.float64),
                               scenario.start.yaw_rad)
    return np.ascontiguousarray(scenario.world.wall_segments(wall))


def _metrics_of(result: SimResult, b: int, clearance: NDArray[np.float64],
                wall_distance: NDArray[np.float64] | None, with_grid: bool) -> dict[str, Any]:
    """The metrics of vehicle ``b`` given its clearance and followed-wall distance series ``(T,)``."""
    scenario = result.scenario
    world = scenario.world
    rows = result.trajectory(b)
    times = rows[:, H_T]
    north = rows[:, H_N]
    east = rows[:, H_E]
    values: dict[str, Any] = {}
    values["reached_goal"] = bool(result.reached_goal[b])
    # inside a polygon obstacle the distance to its edges is a depth: the clearance is negative
    inside = inside_polygons(north, east, world.segments, world.segment_body, world.n_walls)
    clearance = np.where(inside, -np.abs(clearance), clearance)
    values["collisions"] = collision_entries(clearance, scenario.vehicle.safety_radius_m)
    values["min_clearance_m"] = finite_or_none(float(clearance.min())) if clearance.size else None
    values["duration_s"] = float(times[-1])
    steps = np.hypot(np.diff(north), np.diff(east))
    values["path_length_m"] = float(steps.sum())
    values["heading_rate_rms_dps"] = float(np.degrees(np.sqrt(np.mean(rows[:, H_RATE] ** 2))))
    values["mean_speed_mps"] = values["path_length_m"] / values["duration_s"] if times[-1] > 0.0 else None
    values.update(_navigation_errors(rows))
    values["track_losses"] = None
    values["goal_miss_m"] = None
    if not isinstance(scenario.task, TargetFollowingTask):  # how far from the goal it truly ended
        goal = scenario.route.waypoints_m[-1]
        values["goal_miss_m"] = float(math.hypot(north[-1] - goal[0], east[-1] - goal[1]))

    task = scenario.task
    if isinstance(task, WallFollowingTask) and wall_distance is not None:
        in_range = wall_distance <= scenario.sonar.range_m
        err = wall_distance[in_range] - task.wall_distance_m
        if err.size:
            values["wall_distance_rmse_m"] = float(np.sqrt(np.mean(err**2)))
            values["wall_distance_mae_m"] = float(np.mean(np.abs(err)))
            values["wall_distance_max_err_m"] = float(np.max(np.abs(err)))
            values["wall_band_frac"] = float(np.mean(np.abs(err) <= WALL_BAND_M))
    if isinstance(task, TargetFollowingTask):
        values["track_losses"] = int(result.track_losses[b])
        values["target_track_switches"] = track_switches(rows[:, H_TRACK_SOURCE])
        acquired = np.nonzero(rows[:, H_TRACK] != T.STATUS_NONE)[0]
        if acquired.size:
            k0 = int(acquired[0])
            truth = task.target.position_at(times[k0:])
            dist = np.hypot(truth[:, 0] - north[k0:], truth[:, 1] - east[k0:])
            follow = task.follow_distance_m
            values["target_distance_rmse_m"] = float(np.sqrt(np.mean((dist - follow) ** 2)))
            values["target_distance_min_m"] = float(dist.min())
            values["target_distance_max_m"] = float(dist.max())
            band = (dist >= follow - TARGET_BAND_BELOW_M) & (dist <= follow + TARGET_BAND_ABOVE_M)
            values["target_band_frac"] = float(np.mean(band))

    if not with_grid:
        return summary_dict(_finite(values))
    layout = result.grid_layout
    occ = result.grid_occupied[b]
    emp = result.grid_empty[b]
    observed = evidence_layers(occ, emp)["unknown"] < 1.0 - 1e-12
    believed = (occ >= scenario.grid.occupied_belief) & (occ > emp)
    north_c, east_c = layout.cell_centres_m()
    truth_cells = true_occupancy(north_c, east_c, layout.cell_m, world.segments, world.circles, observed)
    values["grid_iou"] = grid_iou(believed, truth_cells, observed)
    return summary_dict(_finite(values))


def track_switches(source: NDArray[np.float64]) -> int:
    """Times the followed track went over to something other than the target: steps whose track
    source (``target_tracker.SOURCE_*``, the simulator's truth) is another object's after one that
    was not (the target's, or no track)."""
    other = source == T.SOURCE_OTHER
    return int(np.count_nonzero(other[1:] & ~other[:-1]) + (1 if other.size and other[0] else 0))


def _navigation_errors(rows: NDArray[np.float64]) -> dict[str, float]:
    """How far the vehicle's belief was from the truth: its horizontal position (RMS and worst, over
    every row) and the current it corrected for (RMS of the vector error, over the steps)."""
    position = np.hypot(rows[:, H_NAV_N] - rows[:, H_N], rows[:, H_NAV_E] - rows[:, H_E])
    current = np.hypot(rows[1:, H_CUR_EST_N] - rows[1:, H_CUR_N], rows[1:, H_CUR_EST_E] - rows[1:, H_CUR_E])
    return {"nav_error_rmse_m": float(np.sqrt(np.mean(position**2))),
            "nav_error_max_m": float(position.max()),
            "current_error_rmse_mps": float(np.sqrt(np.mean(current**2))) if current.size else math.nan}


def _finite(values: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in values.items()}

"""Distance series of the metrics against a brute-force numpy oracle (``point_segment_distances``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.geometry import point_segment_distances
from planner.metrics import clearance_series, inside_polygons, polyline_distance_series
from planner.run_metrics import compute_batch_metrics, compute_metrics
from planner.scenario import PlannerConfig, Route, Scenario, SimParams
from planner.simulator import simulate
from planner.tasks import WaypointsTask
from planner.vehicle import StartState
from planner.world import build_world
from tests.planner.canal_cases import unseen_canal_scenarios
from tests.planner.target_cases import unseen_track_scenarios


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
    circle = np.array([[0.0, 0.0, 2.0, 0.0, 0.0, -np.inf, np.inf]])  # there the whole time
    with_circle = clearance_series(times, north, east, segments, circle)
    np.testing.assert_allclose(with_circle, np.minimum(expected, np.hypot(north, east) - 2.0), rtol=1e-12,
                               atol=1e-12)


@pytest.mark.parametrize("case", ["moored boat starboard", "s_bends port", "track"])
def test_batch_metrics_equal_the_per_vehicle_metrics(case: str) -> None:
    """The optimiser's batched scoring (all distance series at once, over threads) gives exactly the
    metrics of ``compute_metrics`` vehicle by vehicle: runs of different lengths, an obstacle, either
    wall, a target."""
    if case == "track":
        scenario = next(iter(unseen_track_scenarios().values()))
    else:
        scenario = unseen_canal_scenarios()[case]
    scenario = replace(scenario, sim=replace(scenario.sim, max_time_s=min(scenario.sim.max_time_s, 150.0)))
    result = simulate(scenario, rngs=[np.random.default_rng(seed) for seed in (0, 1, 2)], record_pings=False)
    batched = compute_batch_metrics(result, with_grid=False)
    assert batched == [compute_metrics(result, b, with_grid=False) for b in range(3)]
    assert len({m["path_length_m"] for m in batched}) == 3  # three different runs were scored
    key = "target_distance_rmse_m" if case == "track" else "wall_distance_rmse_m"
    assert all(m[key] is not None for m in batched)


def test_inside_polygons_by_the_even_odd_rule() -> None:
    """A 10 m square and a triangle after a wall: points inside either are inside, points
    outside (also beside the wall, which is open) are not, whatever the edges' direction."""
    square = [(0.0, 0.0), (0.0, 10.0), (10.0, 10.0), (10.0, 0.0)]
    triangle = [(20.0, 0.0), (30.0, 5.0), (20.0, 10.0)][::-1]
    world = build_world([[(-5.0, -5.0), (40.0, -5.0)]], polygons=[square, triangle])
    north = np.array([5.0, 0.5, 9.9, 10.5, 5.0, 22.0, 28.0, 28.0, 15.0, -4.0])
    east = np.array([5.0, 9.5, 0.1, 5.0, -1.0, 5.0, 5.0, 8.0, 5.0, -4.9])
    expected = [True, True, True, False, False, True, True, False, False, False]
    inside = inside_polygons(north, east, world.segments, world.segment_body, world.n_walls)
    assert inside.tolist() == expected


def test_a_run_through_a_polygon_obstacle_is_a_collision_with_negative_clearance() -> None:
    """LOS has no obstacle avoidance: on a straight route through a 20 m square block it sails
    through. The clearance to the block's edges is positive inside it, so before the run counted
    two grazes (in and out, 0 m clearance) and a minimum clearance near 0; it is one collision,
    and the minimum clearance is minus the half width (10 m) less the vehicle's offset."""
    block = [(40.0, -10.0), (40.0, 10.0), (60.0, 10.0), (60.0, -10.0)]
    scenario = Scenario(world=build_world([], polygons=[block]), route=Route(np.array([[100.0, 0.0]]), 5.0),
                        task=WaypointsTask(), start=StartState((0.0, 0.0), 5.0, 0.0, 1.5),
                        planner=PlannerConfig(kind="los"), sim=SimParams(0.2, 200.0, 0))
    result = simulate(scenario, rngs=[np.random.default_rng(0)], record_pings=False)
    metrics = compute_metrics(result, 0, with_grid=False)
    assert metrics["reached_goal"]
    assert metrics["collisions"] == 1
    assert -10.0 <= metrics["min_clearance_m"] < -9.0
    assert compute_batch_metrics(result)[0]["collisions"] == 1

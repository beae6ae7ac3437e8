"""The shipped examples meet the figures issue 2 asks for (paper Figs 5 and 7 as missions)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from missions import load_mission
from missions.compile import compile_mission
from planner.run_metrics import compute_metrics
from planner.simulator import simulate

EXAMPLES = Path(__file__).resolve().parents[1] / "missions" / "examples"
SEEDS = (0, 1, 2)


def _metrics(name: str, planner: str, seed: int) -> dict:
    scenario = compile_mission(load_mission(EXAMPLES / name), planner_kind=planner, seed=seed)
    return compute_metrics(simulate(scenario, rngs=[np.random.default_rng(seed)]))


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(("planner", "rmse_limit_m"), [("los", 1.0), ("fixed_fuzzy", 1.5), ("apf", None)])
def test_canal_wall_following(planner: str, rmse_limit_m: float | None, seed: int) -> None:
    metrics = _metrics("canal_wall_following.json", planner, seed)
    assert metrics["reached_goal"]
    assert metrics["collisions"] == 0
    if rmse_limit_m is not None:
        assert metrics["wall_distance_rmse_m"] <= rmse_limit_m


@pytest.mark.parametrize("seed", SEEDS)
def test_target_following_keeps_the_band(seed: int) -> None:
    metrics = _metrics("target_following.json", "fixed_fuzzy", seed)
    assert metrics["target_band_frac"] >= 0.7
    assert metrics["track_losses"] == 0


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("planner", ["fixed_fuzzy", "apf"])
def test_cluttered_transit_keeps_clear_of_every_obstacle(planner: str, seed: int) -> None:
    # before the collision guard, fixed_fuzzy drove through the reef on seeds 1 and 2 (minimum
    # clearance -9.3 and -10.6 m) and grazed a boat on seed 0
    metrics = _metrics("cluttered_transit.json", planner, seed)
    assert metrics["collisions"] == 0
    assert metrics["min_clearance_m"] >= 1.5  # the vehicle's safety radius
    assert metrics["reached_goal"]


@pytest.mark.parametrize("planner", ["fixed_fuzzy", "apf"])
def test_a_reef_across_the_route_is_gone_round_not_circled_in_front_of(planner: str) -> None:
    # at a cruise of 1 m/s the decider's side flips in front of the reef, which lies across the
    # route's line; with the guard alone the vehicle circled there, clear of it, for the rest of the
    # 600 s (seeds 0-2, both planners); detours on the grid take it round
    data = json.loads((EXAMPLES / "cluttered_transit.json").read_text())
    data["vehicle"] = {"cruise_speed_mps": 1.0}
    for seed in (0, 1):
        scenario = compile_mission(load_mission(data), planner_kind=planner, seed=seed)
        metrics = compute_metrics(simulate(scenario, rngs=[np.random.default_rng(seed)]))
        assert metrics["reached_goal"]
        assert metrics["collisions"] == 0


@pytest.mark.parametrize("name", ["cluttered_transit.json", "coverage_survey.json"])
def test_route_examples_reach_their_goal(name: str) -> None:
    scenario = compile_mission(load_mission(EXAMPLES / name))
    metrics = compute_metrics(simulate(scenario))
    assert metrics["reached_goal"]
    if name == "coverage_survey.json":  # the lawnmower is flown: every lane's length is covered
        lanes = scenario.route.waypoints_m
        lane_length = float(np.sum(np.linalg.norm(np.diff(lanes, axis=0), axis=1)))
        assert metrics["path_length_m"] >= 0.95 * lane_length


@pytest.mark.parametrize("planner", ["fixed_fuzzy", "apf", "los"])
def test_a_lawnmower_with_lanes_closer_than_the_turning_diameter_is_flown_to_its_end(planner: str) -> None:
    """The coverage survey with the vehicle's yaw rate cut to 5 deg/s: at 1.5 m/s it turns on a
    17 m radius, so it cannot turn from one lane into the next (30 m apart) inside a lane end's
    5 m acceptance circle. A waypoint passed (the line square to its leg crossed) now counts as
    reached; before, APF and LOS circled the first lane end until the time ran out, and the
    hand-written rules took 1239 s instead of 689 s."""
    data = json.loads((EXAMPLES / "coverage_survey.json").read_text())
    data.setdefault("vehicle", {})["max_yaw_rate_dps"] = 5.0
    scenario = compile_mission(load_mission(data), planner_kind=planner)
    assert 2.0 * scenario.vehicle.cruise_speed_mps / scenario.vehicle.max_yaw_rate_rad_s > 30.0
    metrics = compute_metrics(simulate(scenario))
    assert metrics["reached_goal"]
    lanes = scenario.route.waypoints_m
    lane_length = float(np.sum(np.linalg.norm(np.diff(lanes, axis=0), axis=1)))
    assert metrics["path_length_m"] >= 0.95 * lane_length
    # no longer than a quarter more than the lanes take at the cruise speed (the wide turns)
    assert metrics["duration_s"] <= 1.25 * lane_length / scenario.vehicle.cruise_speed_mps

"""Valid and invalid ``auv-mission/1`` documents: every error names its JSON path."""

from __future__ import annotations

import math
import re
from typing import Any

import pytest
from pydantic import ValidationError

from missions.compile import compile_mission
from missions.errors import MissionError, validation_errors
from missions.schema import Mission, estimated_grid_cells, load_mission
from planner.fuzzy import fixed_rules
from planner.scenario import Scenario

DELETE = object()
_TOKEN = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def _put(doc: dict[str, Any], path: str, value: Any) -> None:
    """Set (or with ``DELETE`` remove) ``doc[path]``, creating objects on the way."""
    keys: list[str | int] = [name if name else int(index) for name, index in _TOKEN.findall(path)]
    node: Any = doc
    for key in keys[:-1]:
        if isinstance(key, str) and key not in node:
            node[key] = {}
        node = node[key]
    if value is DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value


def _patched(doc: dict[str, Any], patch: dict[str, Any]) -> dict[str, Any]:
    for path, value in patch.items():
        _put(doc, path, value)
    return doc


def _errors(doc: dict[str, Any]) -> list[dict[str, str]]:
    with pytest.raises(MissionError) as info:
        load_mission(doc)
    return [{"path": e["path"], "message": e["message"]} for e in info.value.errors]


WALL: dict[str, Any] = {"name": "quay", "points_m": [[0, 10], [200, 10]]}
WALL_TASK: dict[str, Any] = {"kind": "wall_following", "wall_side": "starboard", "wall_distance_m": 4.0}
GRID_CURRENT: dict[str, Any] = {"kind": "grid", "origin_m": [0, 0], "cell_m": 50,
                                "u_north_mps": [[0.1, 0.2], [0.1, 0.2]],
                                "v_east_mps": [[0.0, 0.0], [0.0, 0.1]]}
RULES: dict[str, Any] = {"centres": [[0.5] * 9] * 8, "widths": [[0.3] * 9] * 8,
                         "consequents": [[1, 10, 4, 0.3, 0.5, 1]] * 8}


VALID = [
    pytest.param({}, id="minimal"),
    pytest.param({"origin": {"lat_deg": 37.8, "lon_deg": 120.75}, "description": "x" * 10_000}, id="origin"),
    pytest.param({"route": DELETE, "task": {"kind": "coverage", "area_m": [[0, 0], [100, 0], [100, 50]],
                                            "lane_spacing_m": 10}}, id="coverage-without-route"),
    pytest.param({"environment.walls": [WALL], "task": {**WALL_TASK, "wall_name": "quay"}}, id="wall-named"),
    pytest.param({"environment.current": GRID_CURRENT}, id="grid-current-2d"),
    pytest.param({"environment.current": {**GRID_CURRENT, "times_s": [0, 60],
                                          "u_north_mps": [[[0.1]], [[0.2]]], "v_east_mps": [[[0.0]], [[0.1]]],
                                          "gust": {"sigma_mps": 0.1}}}, id="grid-current-3d"),
    pytest.param({"environment.current": {"kind": "time_series", "samples": [
        {"t_s": 0, "velocity_mps": [0.1, 0]}, {"t_s": 10, "velocity_mps": [0.2, 0]}]}}, id="time-series"),
    pytest.param({"environment.obstacles": [
        {"shape": "circle", "center_m": [50, 5], "radius_m": 2, "velocity_mps": [0.3, 0], "name": "boat"},
        {"shape": "polygon", "points_m": [[60, 0], [65, 0], [65, 5]], "charted": True}]}, id="obstacles"),
    pytest.param({"planner": {"kind": "pso_fuzzy", "rules": RULES, "firing": "interval_type2"}},
                 id="inline-rules"),
    pytest.param({"planner": {"kind": "aco_pso_fuzzy", "rules": "rules-2024-01"}}, id="rule-id"),
    pytest.param({"planner": {"kind": "apf", "apf": {"k_rep": 3, "attraction_form": "as_printed"},
                              "q_learning": {"enabled": False, "alpha": 0.2}}}, id="apf"),
    pytest.param({"route.a_star": {}, "sim": {"dt_s": 0.005, "max_time_s": 1000}}, id="a-star-and-steps"),
    pytest.param({"start.heading_deg": 359.99, "sonar.sector_deg": 360}, id="angle-limits"),
    pytest.param({"sim.seed": 2**32 - 1}, id="largest-seed"),
]


@pytest.mark.parametrize("patch", VALID)
def test_valid_missions_load_round_trip_and_compile(minimal: dict[str, Any], patch: dict[str, Any]) -> None:
    mission = load_mission(_patched(minimal, patch))
    assert mission.format == "auv-mission/1"
    assert Mission.model_validate(mission.model_dump()) == mission
    assert load_mission(mission.model_dump_json()) == mission
    assert isinstance(compile_mission(mission, rules=fixed_rules()), Scenario)


INVALID = [
    # unknown keys, at any depth, through tagged unions too
    ({"colour": "red"}, "colour", "unknown key"),
    ({"environment.walls": [{**WALL, "colour": "red"}]}, "environment.walls[0].colour", "unknown key"),
    ({"environment.current": {"kind": "uniform", "speed": 1}}, "environment.current.speed", "unknown key"),
    ({"environment.obstacles": [{"shape": "circle", "center_m": [1, 1], "radius_m": 1},
                                {"shape": "polygon", "points_m": [[0, 0], [1, 0], [1, 1]], "hue": 1}]},
     "environment.obstacles[1].hue", "unknown key"),
    ({"task.speed": 1}, "task.speed", "unknown key"),
    ({"planner.apf.k_repulse": 1}, "planner.apf.k_repulse", "unknown key"),
    # format and required fields
    ({"format": "auv-mission/2"}, "format", "auv-mission/1"),
    ({"format": DELETE}, "format", "required"),
    ({"start": DELETE}, "start", "required"),
    ({"start.position_m": DELETE}, "start.position_m", "required"),
    ({"name": ""}, "name", "at least 1"),
    ({"name": "n" * 201}, "name", "at most 200"),
    ({"description": "d" * 10_001}, "description", "at most 10000"),
    # bad discriminators
    ({"environment.current": {"kind": "tidal"}}, "environment.current", "must be one of 'uniform'"),
    ({"task": {"kind": "loiter"}}, "task", "must be one of 'wall_following'"),
    ({"environment.obstacles": [{"shape": "square"}]}, "environment.obstacles[0]", "'circle', 'polygon'"),
    ({"environment.obstacles": [{"radius_m": 1}]}, "environment.obstacles[0]", "'shape' is missing"),
    ({"planner.kind": "genetic"}, "planner.kind", "fixed_fuzzy"),
    # types: no strings, booleans or NaN for numbers
    ({"vehicle.length_m": "5"}, "vehicle.length_m", "number"),
    ({"vehicle.length_m": True}, "vehicle.length_m", "number"),
    ({"start.position_m": [0, math.nan]}, "start.position_m[1]", "finite"),
    ({"sim.seed": 1.5}, "sim.seed", "integer"),
    # ranges
    ({"vehicle.max_speed_mps": 25}, "vehicle.max_speed_mps", "20"),
    ({"vehicle.max_speed_mps": 0}, "vehicle.max_speed_mps", "greater than 0"),
    ({"vehicle.cruise_speed_mps": 2.6}, "vehicle.cruise_speed_mps", "max_speed_mps"),
    ({"start.speed_mps": 3.0}, "start.speed_mps", "max_speed_mps"),
    ({"start.heading_deg": 360}, "start.heading_deg", "less than 360"),
    ({"start.heading_deg": -1}, "start.heading_deg", "greater than or equal to 0"),
    ({"start.position_m": [0, 2e5]}, "start.position_m[1]", "100000"),
    ({"start.position_m": [0, 0, 0]}, "start.position_m", "2 items"),
    ({"sonar.range_m": 0.5}, "sonar.range_m", "1"),
    ({"sonar.range_m": 501}, "sonar.range_m", "500"),
    ({"sonar.sector_deg": 0}, "sonar.sector_deg", "greater than 0"),
    ({"sonar.sector_deg": 361}, "sonar.sector_deg", "360"),
    ({"sonar.step_deg": 10, "sonar.sector_deg": 5}, "sonar.step_deg", "sector_deg"),
    ({"sonar.rays_per_beam": 17}, "sonar.rays_per_beam", "16"),
    ({"sonar.dropout_prob": 1.0}, "sonar.dropout_prob", "less than 1"),
    ({"grid.discount": 0.6}, "grid.discount", "0.5"),
    ({"grid.cell_m": 0.01}, "grid.cell_m", "0.05"),
    ({"sim.dt_s": 0.001}, "sim.dt_s", "0.005"),
    ({"sim.max_time_s": 20_001}, "sim.max_time_s", "20000"),
    ({"sim.dt_s": 0.005, "sim.max_time_s": 2000}, "sim.max_time_s", "200000"),
    ({"sim.seed": -1}, "sim.seed", "greater than or equal to 0"),
    ({"sim.seed": 2**32}, "sim.seed", "4294967295"),
    ({"origin": {"lat_deg": 91, "lon_deg": 0}}, "origin.lat_deg", "90"),
    ({"environment.current": {"kind": "uniform", "gust": {"sigma_mps": 3}}},
     "environment.current.gust.sigma_mps", "2"),
    ({"planner.apf.lambda_goal": 1.5}, "planner.apf.lambda_goal", "1"),
    # sizes
    ({"environment.walls": [{"points_m": [[i, 0] for i in range(2001)]}]}, "environment.walls[0].points_m",
     "at most 2000"),
    ({"environment.walls": [{"points_m": [[0, 0]]}]}, "environment.walls[0].points_m", "at least 2"),
    ({"environment.walls": [{"points_m": [[0, i], [1, i]]} for i in range(51)]}, "environment.walls",
     "at most 50"),
    ({"environment.obstacles": [{"shape": "circle", "center_m": [0, 0], "radius_m": 0.1}] * 501},
     "environment.obstacles", "at most 500"),
    ({"route.waypoints_m": [[i, 0] for i in range(2001)]}, "route.waypoints_m", "at most 2000"),
    ({"route.waypoints_m": []}, "route.waypoints_m", "at least 1"),
    ({"environment.current": {"kind": "time_series", "samples": [{"t_s": i, "velocity_mps": [0, 0]}
                                                                 for i in range(5001)]}},
     "environment.current.samples", "at most 5000"),
    ({"environment.current": {**GRID_CURRENT, "u_north_mps": [[0.0] * 257] * 2,
                              "v_east_mps": [[0.0] * 257] * 2}},
     "environment.current.u_north_mps[0]", "at most 256"),
    # cross-field checks
    ({"environment.current": {"kind": "time_series", "samples": [
        {"t_s": 0, "velocity_mps": [0, 0]}, {"t_s": 10, "velocity_mps": [0, 0]},
        {"t_s": 10, "velocity_mps": [0, 0]}]}}, "environment.current.samples[2].t_s", "strictly increasing"),
    ({"environment.current": {**GRID_CURRENT, "u_north_mps": [[0.1, 0.2], [0.1]]}},
     "environment.current.u_north_mps[1]", "rectangular"),
    ({"environment.current": {**GRID_CURRENT, "v_east_mps": [[0.0, 0.0]]}}, "environment.current.v_east_mps",
     "must match"),
    ({"environment.current": {**GRID_CURRENT, "u_north_mps": [[[0.1]]], "v_east_mps": [[[0.1]]]}},
     "environment.current.times_s", "required"),
    ({"environment.current": {**GRID_CURRENT, "times_s": [0, 10]}}, "environment.current.u_north_mps", "3-D"),
    ({"environment.current": {**GRID_CURRENT, "times_s": [0, 10], "u_north_mps": [[[0.1]]],
                              "v_east_mps": [[[0.1]]]}}, "environment.current.times_s", "2 times"),
    ({"environment.current": {**GRID_CURRENT, "times_s": [5, 5], "u_north_mps": [[[0.1]], [[0.1]]],
                              "v_east_mps": [[[0.1]], [[0.1]]]}},
     "environment.current.times_s[1]", "increasing"),
    ({"route.waypoints_m": [[0, 0]], "task": {"kind": "target_following", "follow_distance_m": 8.5,
                                              "target": {"track": [{"t_s": 5, "position_m": [10, 0]},
                                                                   {"t_s": 4, "position_m": [12, 0]}]}}},
     "task.target.track[1].t_s", "strictly increasing"),
    ({"task": {"kind": "coverage", "area_m": [[0, 0], [10, 0]], "lane_spacing_m": 5}}, "task.area_m",
     "at least 3"),
    ({"task": {"kind": "coverage", "area_m": [[0, 0], [10, 0], [20, 0]], "lane_spacing_m": 5}}, "task.area_m",
     "no area"),
    ({"task": {"kind": "coverage", "area_m": [[0, 0], [9000, 0], [0, 900]], "lane_spacing_m": 0.5}},
     "task.lane_spacing_m", "lanes"),
    ({"environment.obstacles": [{"shape": "polygon", "points_m": [[0, 0], [1, 1]]}]},
     "environment.obstacles[0].points_m", "at least 3"),
    ({"task": WALL_TASK}, "environment.walls", "at least one wall"),
    ({"environment.walls": [WALL], "task": {**WALL_TASK, "wall_name": "pier"}}, "task.wall_name",
     "names no wall"),
    ({"environment.walls": [WALL, WALL]}, "environment.walls[1].name", "unique"),
    ({"route": DELETE}, "route.waypoints_m", "required"),
    ({"planner.rules": {**RULES, "centres": [[0.5] * 9] * 7}}, "planner.rules.centres", "at least 8"),
    ({"planner.rules": {**RULES, "consequents": [[1, 10, 4, 0.3, 1.5, 1]] + [[1, 10, 4, 0.3, 0.5, 1]] * 7}},
     "planner.rules.consequents[0][4]", "lambda"),
    ({"planner.rules": ""}, "planner.rules", "at least 1"),
    ({"planner.guard": {"clearance_m": 0}}, "planner.guard.clearance_m", "greater than 0"),
    ({"planner.guard": {"enabled": "yes"}}, "planner.guard.enabled", "boolean"),
    # the occupancy grid estimate
    ({"route.waypoints_m": [[0, 0], [1000, 1000]], "grid.cell_m": 0.05}, "grid.cell_m", "grid cells"),
]


@pytest.mark.parametrize(("patch", "path", "message"), INVALID,
                         ids=[f"{i:02d}-{case[1]}" for i, case in enumerate(INVALID)])
def test_invalid_missions_name_the_path(minimal: dict[str, Any], patch: dict[str, Any], path: str,
                                        message: str) -> None:
    errors = _errors(_patched(minimal, patch))
    matching = [e for e in errors if e["path"] == path]
    assert matching, f"no error at {path!r}: {errors}"
    assert any(message in e["message"] for e in matching), matching


def test_errors_never_echo_the_input(minimal: dict[str, Any]) -> None:
    secret = "s3cr3t-value"
    _put(minimal, "vehicle.length_m", secret)
    _put(minimal, "task.kind", secret + "x")
    errors = _errors(minimal)
    assert all(set(e) == {"path", "message"} for e in errors)
    assert len(errors) == 2 and secret not in str(errors)


def test_validation_errors_of_a_raw_pydantic_error(minimal: dict[str, Any]) -> None:
    _put(minimal, "environment.current", {"kind": "uniform", "velocity_mps": [math.inf, 0]})
    with pytest.raises(ValidationError) as info:
        Mission.model_validate(minimal)
    assert validation_errors(info.value) == [
        {"path": "environment.current.velocity_mps[0]",
         "message": "must be a finite number (NaN and Infinity are not allowed)"}]


def test_mission_error_is_a_value_error_and_lists_every_problem(minimal: dict[str, Any]) -> None:
    _patched(minimal, {"vehicle.length_m": -1, "sonar.range_m": 0})
    with pytest.raises(ValueError, match=r"vehicle\.length_m") as info:
        load_mission(minimal)
    assert isinstance(info.value, MissionError)
    assert {e["path"] for e in info.value.errors} == {"vehicle.length_m", "sonar.range_m"}


def test_defaults_match_the_contract(minimal: dict[str, Any]) -> None:
    mission = load_mission(minimal)
    assert mission.vehicle.model_dump() == {
        "length_m": 5.5, "max_speed_mps": 2.57, "cruise_speed_mps": 1.5, "max_yaw_rate_dps": 8.0,
        "speed_time_constant_s": 4.0, "yaw_time_constant_s": 1.5, "safety_radius_m": 1.5}
    assert (mission.start.depth_m, mission.start.heading_deg, mission.start.speed_mps) == (5.0, 0.0, 1.0)
    assert mission.sonar.model_dump() == {
        "range_m": 60.0, "horizontal_beam_deg": 3.0, "vertical_beam_deg": 20.0, "sector_deg": 180.0,
        "step_deg": 1.8, "range_noise_m": 0.1, "dropout_prob": 0.02, "rays_per_beam": 3,
        "target_scan": "auto", "returns": {
            "model": "unlabelled", "figure_of_merit_db": 110.0, "absorption_db_per_m": 0.2,
            "wall_strength_db": -10.0, "obstacle_strength_db": 0.0, "clutter_prob": 0.02,
            "clutter_mean_db": 3.0, "multipath_prob": 0.05, "multipath_loss_db": 6.0}}
    assert (mission.grid.cell_m, mission.grid.discount) == (1.0, 0.02)
    assert mission.environment.current.kind == "uniform"
    assert mission.environment.current.velocity_mps == (0.0, 0.0)
    assert mission.route.goal_tolerance_m == 5.0 and mission.route.a_star is None
    assert mission.planner.kind == "fixed_fuzzy" and mission.planner.firing == "type1"
    assert mission.planner.q_learning.enabled is False
    assert (mission.sim.dt_s, mission.sim.max_time_s, mission.sim.seed) == (0.2, 1500.0, 0)
    assert mission.description == "" and mission.origin is None


def test_a_star_defaults(minimal: dict[str, Any]) -> None:
    mission = load_mission(_patched(minimal, {"route.a_star": {}}))
    assert mission.route.a_star is not None
    assert (mission.route.a_star.cell_m, mission.route.a_star.clearance_m) == (2.0, 3.0)


@pytest.mark.parametrize(("cell_m", "expected"), [(1.0, (100 + 60 + 1) * (20 + 60 + 1)), (2.0, 81 * 41)])
def test_grid_estimate_pads_the_bounding_box(minimal: dict[str, Any], cell_m: float, expected: int) -> None:
    mission = load_mission(_patched(minimal, {"grid.cell_m": cell_m}))
    assert estimated_grid_cells(mission) == expected


def test_target_radius_defaults_to_one_metre(minimal: dict[str, Any]) -> None:
    _put(minimal, "task", {"kind": "target_following", "follow_distance_m": 8.5,
                           "target": {"track": [{"t_s": 0, "position_m": [10, 0]}]}})
    mission = load_mission(minimal)
    assert mission.task.kind == "target_following"
    assert mission.task.target.radius_m == 1.0

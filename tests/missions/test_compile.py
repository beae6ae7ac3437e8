"""``compile_mission``: degrees to radians, lists to arrays, mission order kept, errors at paths."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from missions import compile as compile_module
from missions.compile import charted_obstacles, compile_mission
from missions.errors import MissionError
from missions.schema import load_mission
from missions.units import yaw_rad_from_heading_deg
from planner.errors import PlannerError
from planner.fuzzy import FuzzyRules, fixed_rules
from planner.tasks import CoverageTask, TargetFollowingTask, WallFollowingTask, WaypointsTask

RULES = {"name": "mine", "centres": [[0.5] * 9] * 8, "widths": [[0.3] * 9] * 8,
         "consequents": [[1, 10, 4, 0.3, 0.5, 1]] * 8}
TARGET_TASK = {"kind": "target_following", "follow_distance_m": 8.5, "tracker_timeout_s": 20,
               "target": {"radius_m": 1.5, "track": [{"t_s": 0, "position_m": [10, 0]},
                                                     {"t_s": 10, "position_m": [20, 1]}]}}


def _compile(doc: dict[str, Any], **overrides: Any) -> Any:
    return compile_mission(load_mission(doc), **overrides)


@pytest.mark.parametrize(("heading_deg", "yaw_rad"), [
    (0.0, 0.0), (90.0, math.pi / 2), (180.0, -math.pi), (270.0, -math.pi / 2), (359.0, math.radians(-1.0)),
    (45.5, math.radians(45.5)),
])
def test_heading_becomes_yaw(minimal: dict[str, Any], heading_deg: float, yaw_rad: float) -> None:
    assert yaw_rad_from_heading_deg(heading_deg) == pytest.approx(yaw_rad, abs=1e-12)
    minimal["start"]["heading_deg"] = heading_deg
    assert _compile(minimal).start.yaw_rad == pytest.approx(yaw_rad, abs=1e-12)
    assert -math.pi <= yaw_rad_from_heading_deg(heading_deg) < math.pi


def test_units_and_values(minimal: dict[str, Any]) -> None:
    minimal["start"].update({"position_m": [3, -4], "depth_m": 12, "speed_mps": 0.5})
    minimal["vehicle"] = {"max_yaw_rate_dps": 8.0, "cruise_speed_mps": 1.2}
    minimal["sonar"] = {"range_m": 30, "sector_deg": 120, "step_deg": 1.8, "rays_per_beam": 5}
    minimal["grid"] = {"cell_m": 0.5, "discount": 0.1}
    minimal["sim"] = {"dt_s": 0.1, "max_time_s": 60, "seed": 7}
    scenario = _compile(minimal)
    assert scenario.sonar.step_rad == pytest.approx(0.0314159, abs=1e-6)
    assert scenario.sonar.sector_rad == pytest.approx(math.radians(120))
    assert scenario.sonar.horizontal_beam_rad == pytest.approx(math.radians(3))
    assert scenario.sonar.vertical_beam_rad == pytest.approx(math.radians(20))
    assert (scenario.sonar.range_m, scenario.sonar.rays_per_beam) == (30.0, 5)
    assert scenario.vehicle.max_yaw_rate_rad_s == pytest.approx(math.radians(8.0))
    assert scenario.vehicle.cruise_speed_mps == 1.2
    assert scenario.start.position_m == (3.0, -4.0)
    assert (scenario.start.depth_m, scenario.start.speed_mps) == (12.0, 0.5)
    assert (scenario.grid.cell_m, scenario.grid.discount) == (0.5, 0.1)
    assert (scenario.sim.dt_s, scenario.sim.max_time_s, scenario.sim.seed) == (0.1, 60.0, 7)
    assert scenario.sim.n_steps == 600
    assert isinstance(scenario.task, WaypointsTask)
    np.testing.assert_array_equal(scenario.route.waypoints_m, [[0, 0], [100, 20]])
    assert scenario.route.goal_tolerance_m == 5.0


@pytest.mark.parametrize(("current", "shape"), [
    ({"kind": "uniform", "velocity_mps": [0.1, -0.2]}, (1, 1, 1)),
    ({"kind": "time_series", "samples": [{"t_s": 0, "velocity_mps": [0.1, -0.2]},
                                         {"t_s": 5, "velocity_mps": [0.3, 0.0]},
                                         {"t_s": 9, "velocity_mps": [0.1, -0.2]}]}, (3, 1, 1)),
    ({"kind": "grid", "origin_m": [-10, -20], "cell_m": 25, "u_north_mps": [[0.1, 0.2, 0.3], [0.1, 0.2, 0.3]],
      "v_east_mps": [[-0.2, 0, 0], [0, 0, 0]]}, (1, 2, 3)),
    ({"kind": "grid", "origin_m": [-10, -20], "cell_m": 25, "times_s": [0, 30],
      "u_north_mps": [[[0.1, 0.2]], [[0.3, 0.4]]], "v_east_mps": [[[-0.2, 0]], [[0, 0]]]}, (2, 1, 2)),
])
def test_current_kinds(minimal: dict[str, Any], current: dict[str, Any], shape: tuple[int, ...]) -> None:
    minimal["environment"] = {"current": {**current, "gust": {"sigma_mps": 0.05, "time_constant_s": 20}}}
    field = _compile(minimal).current
    assert field.north_mps.shape == field.east_mps.shape == shape
    assert field.times_s.shape == (shape[0],)
    assert field.north_mps.flat[0] == pytest.approx(0.1) and field.east_mps.flat[0] == pytest.approx(-0.2)
    assert (field.gust.sigma_mps, field.gust.time_constant_s) == (0.05, 20.0)
    if current["kind"] == "grid":
        np.testing.assert_array_equal(field.origin_m, [-10, -20])
        assert field.cell_m == 25.0


def test_no_current_and_no_gust(minimal: dict[str, Any]) -> None:
    field = _compile(minimal).current
    assert np.all(field.north_mps == 0.0) and np.all(field.east_mps == 0.0)
    assert field.gust.sigma_mps == 0.0


def test_world_keeps_mission_order(minimal: dict[str, Any]) -> None:
    minimal["environment"] = {
        "walls": [{"name": "a", "points_m": [[0, 30], [50, 30], [100, 30]]},
                  {"points_m": [[0, -30], [100, -30]]}],
        "obstacles": [
            {"shape": "polygon", "points_m": [[40, 0], [45, 0], [45, 5], [40, 5]]},
            {"shape": "circle", "center_m": [60, 5], "radius_m": 2, "velocity_mps": [0.3, -0.1]},
            {"shape": "circle", "center_m": [80, -5], "radius_m": 1},
        ]}
    world = _compile(minimal).world
    assert world.n_walls == 2 and world.wall_names == ("a", "wall 1")
    np.testing.assert_array_equal(world.segment_body, [0, 0, 1, 2, 2, 2, 2])
    np.testing.assert_array_equal(world.segments[-1], [40, 5, 40, 0])  # polygon closed
    np.testing.assert_array_equal(world.circle_body, [3, 4])
    # [n, e, radius, v_n, v_e, t_on_s, t_off_s]: there from the start to the end (no changes)
    np.testing.assert_array_equal(world.circles, [[60, 5, 2, 0.3, -0.1, -np.inf, np.inf],
                                                  [80, -5, 1, 0, 0, -np.inf, np.inf]])
    assert world.target is None


@pytest.mark.parametrize(("wall_name", "index"), [(None, None), ("a", 0), ("b", 1)])
def test_wall_following_task(minimal: dict[str, Any], wall_name: str | None, index: int | None) -> None:
    minimal["environment"] = {"walls": [{"name": "a", "points_m": [[0, 5], [100, 5]]},
                                        {"name": "b", "points_m": [[0, -5], [100, -5]]}]}
    minimal["task"] = {"kind": "wall_following", "wall_side": "port", "wall_distance_m": 3.0}
    if wall_name is not None:
        minimal["task"]["wall_name"] = wall_name
    task = _compile(minimal).task
    assert isinstance(task, WallFollowingTask)
    assert (task.wall_side, task.wall_distance_m, task.wall_index) == ("port", 3.0, index)


def test_target_following_task(minimal: dict[str, Any]) -> None:
    minimal["task"] = TARGET_TASK
    scenario = _compile(minimal)
    assert isinstance(scenario.task, TargetFollowingTask)
    target = scenario.task.target
    assert scenario.world.target is target
    np.testing.assert_array_equal(target.times_s, [0, 10])
    np.testing.assert_array_equal(target.positions_m, [[10, 0], [20, 1]])
    assert (target.radius_m, scenario.task.follow_distance_m) == (1.5, 8.5)
    assert scenario.planner.tracker.timeout_s == 20.0


def test_coverage_route_follows_transit_waypoints(minimal: dict[str, Any]) -> None:
    minimal["task"] = {"kind": "coverage", "area_m": [[0, 0], [100, 0], [100, 40], [0, 40]],
                       "lane_spacing_m": 10}
    minimal["route"] = {"waypoints_m": [[-20, -20]]}
    scenario = _compile(minimal)
    assert isinstance(scenario.task, CoverageTask)
    np.testing.assert_array_equal(scenario.task.area_m, [[0, 0], [100, 0], [100, 40], [0, 40]])
    waypoints = scenario.route.waypoints_m
    np.testing.assert_array_equal(waypoints[0], [-20, -20])
    assert waypoints.shape == (1 + 2 * 4, 2)
    np.testing.assert_allclose(waypoints[1], [0, 5])  # lanes start at the corner nearest the transit


def test_planner_settings(minimal: dict[str, Any]) -> None:
    minimal["planner"] = {"kind": "pso_fuzzy", "rules": RULES, "firing": "interval_type2",
                          "apf": {"k_rep": 3, "attraction_form": "as_printed"},
                          "q_learning": {"enabled": False, "epsilon": 0.2}, "los": {"lookahead_m": 12}}
    config = _compile(minimal).planner
    assert config.kind == "pso_fuzzy" and config.fuzzy.firing == "interval_type2"
    assert isinstance(config.rules, FuzzyRules) and config.rules.name == "mine"
    assert config.rules.centres.shape == (8, 9) and config.rules.consequents.shape == (8, 6)
    assert (config.apf.k_rep, config.apf.k_att, config.apf.attraction_form) == (3.0, 1.0, "as_printed")
    assert not config.q_learning.enabled and config.q_learning.epsilon == 0.2
    assert (config.los.lookahead_m, config.los.integral_gain) == (12.0, 0.2)
    assert config.apf.gamma_target_m is None  # unset: the follow band's outer edge (planner)
    minimal["planner"]["apf"]["gamma_target_m"] = 12.5
    assert _compile(minimal).planner.apf.gamma_target_m == 12.5
    minimal["planner"]["apf"]["gamma_target_m"] = None
    assert _compile(minimal).planner.apf.gamma_target_m is None
    assert _compile(minimal).planner.echo_bearing == "axis"  # the default
    minimal["planner"]["echo_bearing"] = "range_slope"
    assert _compile(minimal).planner.echo_bearing == "range_slope"
    minimal["planner"]["echo_bearing"] = "sideways"
    with pytest.raises(MissionError) as refused:
        _compile(minimal)
    assert [e["path"] for e in refused.value.errors] == ["planner.echo_bearing"]


def test_overrides(minimal: dict[str, Any]) -> None:
    minimal["planner"] = {"kind": "fixed_fuzzy", "rules": RULES}
    rules = fixed_rules()
    scenario = _compile(minimal, planner_kind="apf", seed=99, rules=rules)
    assert scenario.planner.kind == "apf" and scenario.sim.seed == 99 and scenario.planner.rules is rules


def test_rule_set_id_needs_rules_from_the_caller(minimal: dict[str, Any]) -> None:
    minimal["planner"] = {"kind": "aco_pso_fuzzy", "rules": "best-2024"}
    with pytest.raises(MissionError) as info:
        _compile(minimal)
    assert info.value.errors[0]["path"] == "planner.rules"
    rules = fixed_rules()
    assert _compile(minimal, rules=rules).planner.rules is rules
    assert _compile(minimal, planner_kind="los").planner.rules is None  # not a fuzzy planner


@pytest.mark.parametrize(("overrides", "path"), [
    ({"planner_kind": "genetic"}, "planner.kind"), ({"seed": -1}, "sim.seed"), ({"seed": 2**32}, "sim.seed"),
    ({"seed": True}, "sim.seed"),
])
def test_bad_overrides(minimal: dict[str, Any], overrides: dict[str, Any], path: str) -> None:
    with pytest.raises(MissionError) as info:
        _compile(minimal, **overrides)
    assert [e["path"] for e in info.value.errors] == [path]


CHARTED_WALL = {"name": "breakwater", "charted": True, "points_m": [[50, -30], [50, 30]]}


@pytest.mark.parametrize("charted", [True, False])
def test_a_star_plans_around_charted_walls_only(minimal: dict[str, Any], charted: bool) -> None:
    minimal["route"] = {"waypoints_m": [[100, 0]], "a_star": {"cell_m": 2.0, "clearance_m": 3.0}}
    minimal["environment"] = {"walls": [{**CHARTED_WALL, "charted": charted}]}
    waypoints = _compile(minimal).route.waypoints_m
    np.testing.assert_array_equal(waypoints[-1], [100, 0])
    if charted:  # detours round an end of the wall, keeping the clearance all along
        route = np.concatenate([[[0.0, 0.0]], waypoints])
        along = np.linspace(0.0, 1.0, 201)[:, None, None]
        points = (route[:-1] + along * (route[1:] - route[:-1])).reshape(-1, 2)
        wall_north, wall_east = 50.0, np.clip(points[:, 1], -30.0, 30.0)
        assert np.min(np.hypot(points[:, 0] - wall_north, points[:, 1] - wall_east)) >= 3.0 - 1e-9
        assert waypoints.shape[0] > 1
    else:
        np.testing.assert_array_equal(waypoints, [[100, 0]])


def test_charted_obstacles(minimal: dict[str, Any]) -> None:
    minimal["environment"] = {"walls": [CHARTED_WALL, {"points_m": [[0, 0], [1, 1]]}], "obstacles": [
        {"shape": "circle", "center_m": [10, 10], "radius_m": 2, "charted": True},
        {"shape": "circle", "center_m": [20, 10], "radius_m": 2, "charted": True, "velocity_mps": [0.2, 0]},
        {"shape": "circle", "center_m": [30, 10], "radius_m": 2},
        {"shape": "polygon", "points_m": [[0, 0], [4, 0], [4, 4]], "charted": True}]}
    segments, circles = charted_obstacles(load_mission(minimal).environment)
    np.testing.assert_array_equal(circles, [[10, 10, 2]])
    np.testing.assert_array_equal(segments, [[50, -30, 50, 30], [0, 0, 4, 0], [4, 0, 4, 4], [4, 4, 0, 0]])


def test_unreachable_goal_is_a_route_error(minimal: dict[str, Any]) -> None:
    box = [[90, -10], [110, -10], [110, 10], [90, 10], [90, -10]]
    minimal["route"] = {"waypoints_m": [[100, 0]], "a_star": {"cell_m": 2.0, "clearance_m": 1.0}}
    minimal["environment"] = {"walls": [{"charted": True, "points_m": box}]}
    with pytest.raises(MissionError) as info:
        _compile(minimal)
    assert info.value.errors[0]["path"].startswith("route")
    assert "no path" in info.value.errors[0]["message"]


@pytest.mark.parametrize(("message", "path"), [
    ("sonar.range_m must be > 0", "sonar.range_m"), ("beam too wide", "sonar"),
    ("planner.kind is odd", "planner.kind"), ("range_m.x weird", "sonar"),
])
def test_planner_errors_become_mission_errors(minimal: dict[str, Any], monkeypatch: pytest.MonkeyPatch,
                                              message: str, path: str) -> None:
    def reject(**_kwargs: Any) -> None:
        raise PlannerError(message)

    monkeypatch.setattr(compile_module, "SonarParams", reject)
    with pytest.raises(MissionError) as info:
        _compile(minimal)
    assert info.value.errors == [{"path": path, "message": message}]
    assert isinstance(info.value.__cause__, PlannerError)


def test_q_learning_switch_reaches_the_planner() -> None:
    import json
    from pathlib import Path

    from missions import load_mission
    from missions.compile import compile_mission

    example = Path(__file__).resolve().parents[2] / "missions" / "examples" / "canal_wall_following.json"
    doc = json.loads(example.read_text())
    doc["planner"]["q_learning"] = {"enabled": True, "epsilon": 0.05}
    config = compile_mission(load_mission(doc)).planner.q_learning
    assert config.enabled and config.epsilon == 0.05


def test_the_collision_guard_s_settings_reach_the_planner() -> None:
    import json
    from pathlib import Path

    from missions import load_mission
    from missions.compile import compile_mission

    example = Path(__file__).resolve().parents[2] / "missions" / "examples" / "cluttered_transit.json"
    doc = json.loads(example.read_text())
    assert compile_mission(load_mission(doc)).planner.guard.enabled  # on unless switched off
    doc["planner"]["guard"] = {"enabled": False, "clearance_m": 4.5, "detour": False}
    config = compile_mission(load_mission(doc)).planner.guard
    assert not config.enabled and config.clearance_m == 4.5 and not config.detour


def test_a_target_mission_needs_no_route() -> None:
    """The target leads: without a route the mission flies as it did with the start as a route of one
    (the dummy waypoint the example used to carry)."""
    import json as _json
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "missions" / "examples" / "target_following.json"
    with_dummy = _json.loads(path.read_text())  # its route: the start alone
    assert with_dummy["route"] == {"waypoints_m": [with_dummy["start"]["position_m"]]}
    doc = {k: v for k, v in with_dummy.items() if k != "route"}
    without, with_dummy = compile_mission(load_mission(doc)), compile_mission(load_mission(with_dummy))
    assert np.array_equal(without.route.waypoints_m, with_dummy.route.waypoints_m)
    wall = _json.loads((path.parent / "canal_wall_following.json").read_text())
    del wall["route"]
    with pytest.raises(MissionError) as caught:
        load_mission(wall)
    assert caught.value.errors[0]["path"] == "route.waypoints_m"

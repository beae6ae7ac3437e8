"""Timed changes in a mission (``environment.changes``): the truth they make, checked against plane
geometry and the current field sampled before and after, the closed loop flown with them, and bad
changes named at their path."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from missions.compile import compile_mission
from missions.errors import MissionError
from missions.schema import load_mission
from planner.current import sample_current
from planner.metrics import clearance_series
from planner.run_metrics import compute_metrics
from planner.simulator import simulate

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"


def _transit(changes: list[dict[str, Any]], **environment: Any) -> dict[str, Any]:
    return {"format": "auv-mission/1", "name": "changes", "start": {"position_m": [0, 0], "speed_mps": 1.0},
            "route": {"waypoints_m": [[0, 0], [200, 0]]}, "task": {"kind": "waypoints"},
            "planner": {"kind": "los"}, "sim": {"max_time_s": 120},
            "environment": {"obstacles": [{"shape": "circle", "center_m": [60, 20], "radius_m": 2}],
                            **environment, "changes": changes}}


def test_an_added_obstacle_is_there_from_its_time_on() -> None:
    mission = load_mission(_transit([{"kind": "add_obstacle", "t_s": 30.0,
                                      "obstacle": {"shape": "circle", "center_m": [50, 0], "radius_m": 3}}]))
    world = compile_mission(mission).world
    assert world.circles.shape == (2, 7)
    np.testing.assert_array_equal(world.circles[1], [50, 0, 3, 0, 0, 30.0, math.inf])
    times = np.array([0.0, 29.8, 30.0, 60.0])
    point = np.zeros(4)
    clearance = clearance_series(times, point + 40.0, point, world.segments, world.circles)
    far = math.hypot(60 - 40, 20) - 2  # only the first obstacle: before the change
    np.testing.assert_allclose(clearance, [far, far, 10 - 3, 10 - 3])


def test_a_moved_obstacle_is_one_body_in_two_places() -> None:
    changes = [{"kind": "move_obstacle", "t_s": 40.0, "index": 0, "center_m": [100, 5]}]
    world = compile_mission(load_mission(_transit(changes))).world
    np.testing.assert_array_equal(world.circles[:, 5:], [[-math.inf, 40.0], [40.0, math.inf]])
    np.testing.assert_array_equal(world.circles[:, :3], [[60, 20, 2], [100, 5, 2]])
    assert world.circle_body[0] == world.circle_body[1]
    clearance = clearance_series(np.array([39.8, 40.0]), np.array([100.0, 100.0]), np.array([0.0, 0.0]),
                                 world.segments, world.circles)
    np.testing.assert_allclose(clearance, [math.hypot(40, 20) - 2, 5 - 2])


def test_a_moving_obstacle_moved_goes_on_from_where_it_was_put() -> None:
    obstacle = {"shape": "circle", "center_m": [0, 50], "radius_m": 1, "velocity_mps": [1.0, 0.0]}
    changes = [{"kind": "move_obstacle", "t_s": 10.0, "index": 0, "center_m": [0, 80]}]
    doc = _transit(changes)
    doc["environment"]["obstacles"] = [obstacle]
    world = compile_mission(load_mission(doc)).world
    row = world.circles[1]
    assert row[0] + row[3] * 10.0 == 0.0 and row[1] + row[4] * 10.0 == 80.0  # at (0, 80) when moved
    assert row[0] + row[3] * 15.0 == 5.0  # and moving on north at 1 m/s


def test_a_current_change_is_a_step_at_its_time() -> None:
    changes = [{"kind": "current", "t_s": 50.0, "velocity_mps": [0.0, -0.4]}]
    for current in ({"kind": "uniform", "velocity_mps": [0.2, 0.1]},
                    {"kind": "time_series", "samples": [{"t_s": 0, "velocity_mps": [0.2, 0.1]},
                                                        {"t_s": 100, "velocity_mps": [0.0, 0.3]}]}):
        before = compile_mission(load_mission(_transit([], current=current))).current
        after = compile_mission(load_mission(_transit(changes, current=current))).current
        for t_s in (0.0, 25.0, 49.8):
            old = sample_current(before.times_s, before.origin_m, before.cell_m, before.north_mps,
                                 before.east_mps, t_s, 10.0, 10.0)
            new = sample_current(after.times_s, after.origin_m, after.cell_m, after.north_mps,
                                 after.east_mps, t_s, 10.0, 10.0)
            np.testing.assert_allclose(new, old, atol=1e-12)
        for t_s in (50.0, 80.0, 500.0):
            new = sample_current(after.times_s, after.origin_m, after.cell_m, after.north_mps,
                                 after.east_mps, t_s, 10.0, 10.0)
            assert new == (0.0, -0.4)


def test_changes_act_in_the_closed_loop_from_their_time() -> None:
    """The canal flown with a cross current from 60 s: step for step the run without it until then,
    then pushed aside; an obstacle added on its track at 30 s is one it must pass."""
    doc = json.loads((EXAMPLES / "canal_wall_following.json").read_text())
    doc["sim"]["max_time_s"] = 150
    plain = simulate(compile_mission(load_mission(doc)), rngs=[np.random.default_rng(0)], record_pings=False)
    doc["environment"]["changes"] = [{"kind": "current", "t_s": 60.0, "velocity_mps": [0.0, 0.5]}]
    pushed = simulate(compile_mission(load_mission(doc)), rngs=[np.random.default_rng(0)], record_pings=False)
    steps_before = int(60.0 / doc["sim"]["dt_s"])
    np.testing.assert_array_equal(plain.history[0, :steps_before], pushed.history[0, :steps_before])
    assert not np.array_equal(plain.history[0, steps_before + 10], pushed.history[0, steps_before + 10])
    doc["environment"]["changes"] = [{"kind": "add_obstacle", "t_s": 30.0, "obstacle": {
        "shape": "circle", "center_m": [80, 0], "radius_m": 1.5}}]
    blocked = simulate(compile_mission(load_mission(doc)), rngs=[np.random.default_rng(0)],
                       record_pings=False)
    metrics = compute_metrics(blocked, 0)
    assert metrics["min_clearance_m"] < compute_metrics(plain, 0)["min_clearance_m"]


@pytest.mark.parametrize(("changes", "path"), [
    ([{"kind": "current", "t_s": 20, "velocity_mps": [0, 0]},
      {"kind": "current", "t_s": 10, "velocity_mps": [0, 0]}], "environment.changes[1].t_s"),
    ([{"kind": "move_obstacle", "t_s": 5, "index": 3, "center_m": [0, 0]}], "environment.changes[0].index"),
    ([{"kind": "teleport", "t_s": 5}], "environment.changes[0]"),
    ([{"kind": "current", "t_s": -1, "velocity_mps": [0, 0]}], "environment.changes[0].t_s"),
    ([{"kind": "add_obstacle", "t_s": 5, "obstacle": {"shape": "circle", "center_m": [0, 0],
                                                      "radius_m": -1}}],
     "environment.changes[0].obstacle.radius_m"),
])
def test_bad_changes_are_named_at_their_path(changes: list[dict[str, Any]], path: str) -> None:
    with pytest.raises(MissionError) as caught:
        load_mission(_transit(changes))
    assert path in [e["path"] for e in caught.value.errors], caught.value.errors


def test_only_a_circle_is_moved() -> None:
    doc = _transit([{"kind": "move_obstacle", "t_s": 5, "index": 0, "center_m": [0, 0]}])
    doc["environment"]["obstacles"] = [{"shape": "polygon", "points_m": [[0, 0], [5, 0], [5, 5]]}]
    with pytest.raises(MissionError) as caught:
        load_mission(doc)
    assert caught.value.errors[0]["message"] == "only a circle obstacle can be moved"

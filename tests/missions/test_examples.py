"""The shipped examples: each validates, round-trips, compiles, and has the geometry it promises."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from missions.compile import compile_mission
from missions.schema import Mission, load_mission
from planner.scenario import Scenario
from planner.tasks import CoverageTask, TargetFollowingTask, WallFollowingTask, WaypointsTask

EXAMPLES_DIR = Path(__file__).resolve().parents[2] / "missions" / "examples"
EXAMPLES = {
    "canal_wall_following": WallFollowingTask,
    "target_following": TargetFollowingTask,
    "cluttered_transit": WaypointsTask,
    "coverage_survey": CoverageTask,
}


def test_exactly_the_documented_examples_ship() -> None:
    assert sorted(p.stem for p in EXAMPLES_DIR.glob("*.json")) == sorted(EXAMPLES)


@pytest.mark.parametrize("stem", sorted(EXAMPLES))
def test_example_validates_round_trips_and_compiles(stem: str) -> None:
    mission = load_mission(EXAMPLES_DIR / f"{stem}.json")
    assert Mission.model_validate(mission.model_dump()) == mission
    assert Mission.model_validate_json(mission.model_dump_json()) == mission
    assert load_mission(mission.model_dump_json(exclude_none=True)) == mission
    scenario = compile_mission(mission)
    assert isinstance(scenario, Scenario)
    assert isinstance(scenario.task, EXAMPLES[stem])
    assert scenario.name == mission.name
    assert scenario.route.waypoints_m.dtype == np.float64 and scenario.route.waypoints_m.shape[1] == 2


def _polyline_distance(point: tuple[float, float], polyline: list[list[float]]) -> float:
    p, line = np.asarray(point, dtype=float), np.asarray(polyline, dtype=float)
    a, b = line[:-1], line[1:]
    t = np.clip(np.sum((p - a) * (b - a), axis=1) / np.sum((b - a) ** 2, axis=1), 0.0, 1.0)
    return float(np.min(np.hypot(*(p - (a + t[:, None] * (b - a))).T)))


def _headings_deg(polyline: list[list[float]]) -> np.ndarray:
    steps = np.diff(np.asarray(polyline, dtype=float), axis=0)
    return np.degrees(np.arctan2(steps[:, 1], steps[:, 0]))


def test_canal_geometry(example: Callable[[str], dict[str, Any]]) -> None:
    doc = example("canal_wall_following")
    walls = {wall["name"]: wall["points_m"] for wall in doc["environment"]["walls"]}
    east, west = walls["east bank"], walls["west bank"]
    assert 40 <= len(east) <= 60 and 40 <= len(west) <= 60
    assert doc["task"] == {"kind": "wall_following", "wall_side": "starboard", "wall_distance_m": 4.0,
                           "wall_name": "east bank"}
    assert doc["route"]["waypoints_m"][-1] == [1000, -120] and doc["route"]["goal_tolerance_m"] == 8
    for point in [(0.0, 0.0), (1000.0, -120.0)]:  # 4 m inside the east bank, 16 m from the west bank
        assert _polyline_distance(point, east) == pytest.approx(4.0, abs=0.05)
        assert _polyline_distance(point, west) == pytest.approx(16.0, abs=0.05)
    assert east[0][0] <= -29 and east[-1][0] >= 1029  # banks run ~30 m past start and goal
    for bank in (east, west):
        headings = _headings_deg(bank)
        lengths = np.hypot(*np.diff(np.asarray(bank, dtype=float), axis=0).T)
        turn_rad = np.radians(np.abs(np.diff(headings)))
        radius_m = 0.5 * (lengths[1:] + lengths[:-1]) / np.maximum(turn_rad, 1e-12)
        assert np.min(radius_m) >= 60.0  # smooth, gentle bends
        assert 15.0 < np.max(np.abs(headings)) <= 30.0  # but real ones
    assert doc["environment"]["obstacles"] == []
    assert doc["environment"]["current"] == {"kind": "uniform", "velocity_mps": [0.1, -0.1],
                                             "gust": {"sigma_mps": 0.05, "time_constant_s": 30}}


def test_target_track(example: Callable[[str], dict[str, Any]]) -> None:
    doc = example("target_following")
    track = doc["task"]["target"]["track"]
    assert track[0] == {"t_s": 0, "position_m": [10, 0]}
    times = np.array([s["t_s"] for s in track])
    assert np.all(np.diff(times) == 5) and times[-1] == 400
    steps = np.diff(np.array([s["position_m"] for s in track]), axis=0)
    assert np.allclose(np.hypot(*steps.T) / 5.0, 1.0, atol=0.02)  # ~1 m/s
    samples = doc["environment"]["current"]["samples"]
    assert [s["t_s"] for s in samples] == list(range(0, 451, 10))
    speeds = [math.hypot(*s["velocity_mps"]) for s in samples]
    assert 0.05 <= min(speeds) and max(speeds) <= 0.25
    assert doc["task"]["follow_distance_m"] == 8.5 and doc["sim"]["max_time_s"] == 420


def test_cluttered_transit_gaps(example: Callable[[str], dict[str, Any]]) -> None:
    mission = load_mission(example("cluttered_transit"))
    obstacles = mission.environment.obstacles
    moving = [o for o in obstacles if o.shape == "circle" and o.velocity_mps is not None]
    static = [o for o in obstacles if o not in moving]
    assert len(static) == 10 and len(moving) == 2

    def outline(obstacle: Any) -> np.ndarray:
        if obstacle.shape == "circle":
            angles = np.linspace(0.0, 2.0 * np.pi, 72, endpoint=False)
            return np.asarray(obstacle.center_m) + obstacle.radius_m * np.stack(
                [np.cos(angles), np.sin(angles)], axis=1)
        return np.asarray(obstacle.points_m, dtype=float)

    def gap(a: Any, b: Any) -> float:
        pa, pb = outline(a), outline(b)
        closed_b, closed_a = np.vstack([pb, pb[:1]]).tolist(), np.vstack([pa, pa[:1]]).tolist()
        return min(min(_polyline_distance(tuple(p), closed_b) for p in pa),
                   min(_polyline_distance(tuple(p), closed_a) for p in pb))

    assert min(gap(a, b) for i, a in enumerate(static) for b in static[i + 1:]) >= 15.0
    assert all(0.25 <= math.hypot(*(o.velocity_mps or (0.0, 0.0))) <= 0.35 for o in moving)
    assert mission.route.waypoints_m is not None and mission.route.waypoints_m[-1] == (400.0, 50.0)


def test_coverage_survey_route_is_generated(example: Callable[[str], dict[str, Any]]) -> None:
    doc = example("coverage_survey")
    assert "waypoints_m" not in doc["route"] and doc["planner"]["kind"] == "los"
    scenario = compile_mission(load_mission(doc))
    lanes = scenario.route.waypoints_m
    assert lanes.shape[0] >= 8 and lanes.shape[0] % 2 == 0
    assert np.min(np.hypot(*(lanes[0] - np.array(doc["start"]["position_m"])))) < 30.0  # starts at a corner


def test_examples_are_tidy_json() -> None:
    for path in EXAMPLES_DIR.glob("*.json"):
        text = path.read_text(encoding="utf-8")
        assert text.endswith("\n") and "NaN" not in text and "Infinity" not in text
        assert json.loads(text)["format"] == "auv-mission/1"

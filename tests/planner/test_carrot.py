"""The ``carrot`` baseline planner: the goal geometry's carrot flown straight, at the reference speed.

It is what the fuzzy planner's rules start from (issue 26: every comparison shows what the rules add
over it), so it is checked against the other implementation of the same steering law (LOS without
its integral, on a route) and on the examples against the acceptance figures the other planners meet.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from missions import load_mission
from missions.compile import compile_mission
from planner.run_metrics import compute_metrics
from planner.simulator import simulate

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"


def _fly(data: dict, planner: str, seed: int = 0):
    scenario = compile_mission(load_mission(data), planner_kind=planner, seed=seed)
    return simulate(scenario, rngs=[np.random.default_rng(seed)])


def test_on_a_route_without_the_guard_it_flies_what_los_without_its_integral_flies() -> None:
    """On a route both aim at the leg's carrot at cruise speed; LOS adds only the integral (ILOS)
    and the carrot planner only the guard: with both off the histories are the same, bit for bit."""
    data = json.loads((EXAMPLES / "coverage_survey.json").read_text())
    planner = data.setdefault("planner", {})
    planner["los"] = {**planner.get("los", {}), "integral_gain": 0.0}
    planner["guard"] = {**planner.get("guard", {}), "enabled": False}
    carrot, los = _fly(data, "carrot"), _fly(data, "los")
    assert np.array_equal(carrot.trajectory(0), los.trajectory(0), equal_nan=True)
    # and the integral is what tells LOS apart: with it (the default) the two differ
    data["planner"]["los"].pop("integral_gain")
    assert not np.array_equal(carrot.trajectory(0), _fly(data, "los").trajectory(0), equal_nan=True)


def test_it_is_not_the_fuzzy_planner() -> None:
    data = json.loads((EXAMPLES / "canal_wall_following.json").read_text())
    carrot, fuzzy = _fly(data, "carrot"), _fly(data, "fixed_fuzzy")
    rows = min(carrot.trajectory(0).shape[0], fuzzy.trajectory(0).shape[0])
    assert not np.array_equal(carrot.trajectory(0)[:rows], fuzzy.trajectory(0)[:rows])


@pytest.mark.parametrize("seed", [0, 1])
def test_it_follows_the_canal_wall_as_los_must(seed: int) -> None:
    """The canal example's acceptance figures for LOS (tests/test_examples_acceptance.py)."""
    metrics = compute_metrics(_fly(json.loads((EXAMPLES / "canal_wall_following.json").read_text()),
                                   "carrot", seed))
    assert metrics["reached_goal"] and metrics["collisions"] == 0
    assert metrics["wall_distance_rmse_m"] <= 1.0


@pytest.mark.parametrize("seed", [0, 1])
def test_it_follows_the_target_from_its_station_point(seed: int) -> None:
    """Aiming at the lead station point, the range law keeps the target in the 7.5-10 m band."""
    metrics = compute_metrics(_fly(json.loads((EXAMPLES / "target_following.json").read_text()),
                                   "carrot", seed))
    assert metrics["target_band_frac"] >= 0.7
    assert metrics["track_losses"] == 0


@pytest.mark.parametrize("seed", [0, 1])
def test_the_guard_keeps_it_off_the_obstacles_and_the_field_keeps_fuzzy_further(seed: int) -> None:
    """The carrot ignores obstacles: LOS (no guard) flies through the reef; the collision guard and
    the detours on the grid keep the carrot off every obstacle (clearance > 0) but inside the
    vehicle's 1.5 m safety radius; the fuzzy planner's repulsive layer keeps it outside."""
    data = json.loads((EXAMPLES / "cluttered_transit.json").read_text())
    clearance = {kind: compute_metrics(_fly(data, kind, seed))["min_clearance_m"]
                 for kind in ("los", "carrot", "fixed_fuzzy")}
    assert clearance["los"] < 0.0 < clearance["carrot"] < 1.5 <= clearance["fixed_fuzzy"]

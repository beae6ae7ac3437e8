"""The ILOS integral on a wall for every planner (``LosParams.every_planner_on_wall``).

Integral action leaves no steady-state error (the final value theorem: a constant offset of the
loop integrates without bound unless it is zero). On a straight canal the carrot on the wall's
offset line, flown by the fuzzy rules, the APF or straight, holds the sensed wall about 0.14 m too
far (the wall estimate lags, and the carrot aims along it); with the integral the mean sensed
distance is the standoff. LOS has always had the integral: the switch does not touch its runs.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from missions import load_mission
from missions.compile import compile_mission
from planner.scenario import Scenario
from planner.simulator import simulate
from planner.state import H_T, H_WALL_SENSED
from tests.planner.canal_cases import canal_scenario

STRAIGHT = np.array([[0.0, 0.0], [400.0, 0.0]])
SEEDS = (0, 1)
ROOT = Path(__file__).resolve().parents[2]


def _with_integral(scenario: Scenario, on: bool) -> Scenario:
    planner = scenario.planner
    los = dataclasses.replace(planner.los, every_planner_on_wall=on)
    return dataclasses.replace(scenario, planner=dataclasses.replace(planner, los=los))


def _mean_offsets_m(scenario: Scenario) -> list[float]:
    """Mean sensed wall distance less the standoff per seed, once settled (after 80 s, before the
    last 20 s)."""
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in SEEDS], record_pings=False)
    offsets = []
    for b in range(len(SEEDS)):
        rows = result.trajectory(b)
        settled = (rows[:, H_T] > 80.0) & (rows[:, H_T] < rows[-1, H_T] - 20.0)
        offsets.append(float(np.nanmean(rows[settled, H_WALL_SENSED])) - scenario.task.wall_distance_m)
    return offsets


@pytest.mark.parametrize("kind", ["fixed_fuzzy", "apf", "carrot"])
@pytest.mark.parametrize("current_mps", [(0.0, 0.0), (0.1, -0.2)])
def test_the_integral_removes_the_steady_offset_on_a_straight_wall(kind: str,
                                                                   current_mps: tuple[float, float]) -> None:
    scenario = canal_scenario(STRAIGHT, 20.0, "starboard", current_mps=current_mps, kind=kind)
    without = _mean_offsets_m(_with_integral(scenario, False))
    with_integral = _mean_offsets_m(_with_integral(scenario, True))
    assert min(without) > 0.1  # the offset the integral is there to cancel
    assert max(abs(x) for x in with_integral) < 0.06


def test_los_flies_the_same_runs_with_or_without_the_switch() -> None:
    scenario = canal_scenario(STRAIGHT, 20.0, "starboard", current_mps=(0.0, 0.2), kind="los")
    runs = [simulate(_with_integral(scenario, on), rngs=[np.random.default_rng(0)], record_pings=False)
            for on in (False, True)]
    np.testing.assert_array_equal(runs[0].trajectory(0), runs[1].trajectory(0))


def test_the_mission_switches_it_off(tmp_path: Path) -> None:
    document = json.loads((ROOT / "missions" / "examples" / "canal_wall_following.json").read_text())
    assert compile_mission(load_mission(document)).planner.los.every_planner_on_wall
    document.setdefault("planner", {}).setdefault("los", {})["every_planner_on_wall"] = False
    path = tmp_path / "mission.json"
    path.write_text(json.dumps(document))
    assert not compile_mission(load_mission(path)).planner.los.every_planner_on_wall

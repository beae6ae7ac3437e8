"""Where a wall follower's error comes from: the sensing's share and the guidance's.

The wall error a run is scored on is the true distance to the followed bank less the standoff. It is
the error the planner acts on (the distance it senses less the standoff) less the sensed distance's
own error (the distance it senses less the true one). Per mission and planner, with either echo
bearing (``planner.echo_bearing``), the RMSE of each over the steps with the bank within sonar
range (the metric's) and a distance sensed: where the sensed distance's error is small beside the
whole, the error is the guidance's. (Round a corner the sensed distance is to the line the planner
follows, the corner's next wall among them, the scored one to the nearest point of the bank: there
the difference is the wall model's as much as the sonar's.) A second table sweeps the carrot's lookahead
(``planner.los.lookahead_m``, which LOS, the carrot and the fuzzy planner's carrot share).

Missions: the development and training canals of docs/experiments/paper/missions (``dev_canal_*``,
``train_canal_*``), never an evaluation one. ``aco_pso_fuzzy`` flies the bundled rule set. Means and
95 % bootstrap intervals over the seeds; it asserts nothing.

    .venv/bin/python bench/wall_error_budget.py [--seeds 8] [--doc]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.doc_table import mean_interval, write_seeded_table  # noqa: E402
from missions import load_mission  # noqa: E402
from planner.metrics import polyline_distance_series  # noqa: E402
from planner.simulator import followed_wall_index  # noqa: E402
from planner.state import H_E, H_N, H_WALL_SENSED  # noqa: E402
from planner.tasks import WallFollowingTask  # noqa: E402
from server.flight import compile_flight, fly  # noqa: E402

DOC = ROOT / "docs" / "experiments.md"
DOC_BEGIN, DOC_END = "<!-- table: bench/wall_error_budget.py --doc -->", "<!-- end of table -->"
LOOK_BEGIN = "<!-- table: bench/wall_error_budget.py --doc (lookahead) -->"
LOOK_END = "<!-- end of lookahead table -->"
MISSIONS = ROOT / "docs" / "experiments" / "paper" / "missions"
PLANNERS = ("fixed_fuzzy", "aco_pso_fuzzy", "apf", "carrot", "los")
BEARINGS = ("axis", "range_slope")
LOOKAHEADS_M = (4.0, 8.0, 12.0)
LOOKAHEAD_PLANNERS = ("fixed_fuzzy", "carrot", "los")


def _paths() -> list[Path]:
    return sorted(MISSIONS.glob("dev_canal_*.json")) + sorted(MISSIONS.glob("train_canal_*.json"))


def _mission(path: Path, bearing: str, lookahead_m: float | None = None) -> Any:
    data = json.loads(path.read_text())
    planner = data.setdefault("planner", {})
    planner["echo_bearing"] = bearing
    if lookahead_m is not None:
        planner.setdefault("los", {})["lookahead_m"] = lookahead_m
    return load_mission(data)


def error_parts(mission: Any, planner: str, seeds: range) -> dict[str, np.ndarray]:
    """Per seed: the RMSE of the scored wall error, of the error the planner acts on, and of the
    sensing's error (m); and the collisions."""
    scenario = compile_flight(mission, planner_kind=planner)
    result = fly(scenario, list(seeds), record_pings=False)
    task = scenario.task
    assert isinstance(task, WallFollowingTask)
    wall = followed_wall_index(scenario.world, task, np.asarray(scenario.start.position_m, dtype=np.float64),
                               scenario.start.yaw_rad)
    segments = np.ascontiguousarray(scenario.world.wall_segments(wall))
    parts: dict[str, list[float]] = {"whole": [], "acted_on": [], "sensing": []}
    for b in range(len(seeds)):
        rows = result.trajectory(b)
        true_m = polyline_distance_series(rows[:, H_N], rows[:, H_E], segments)
        sensed_m = rows[:, H_WALL_SENSED]
        scored = (true_m <= scenario.sonar.range_m) & np.isfinite(sensed_m)  # the metric's, and sensed
        rms = lambda x: float(np.sqrt(np.mean(x**2)))  # noqa: E731
        parts["whole"].append(rms(true_m[scored] - task.wall_distance_m))
        parts["acted_on"].append(rms(sensed_m[scored] - task.wall_distance_m))
        parts["sensing"].append(rms(sensed_m[scored] - true_m[scored]))
    return {k: np.array(v) for k, v in parts.items()}


def budget_rows(seeds: range) -> list[str]:
    lines = ["| mission | planner | wall error RMSE (m), axis | range_slope | sensed less true (m), axis | "
             "range_slope | error acted on (m), range_slope |", "|---|---|---|---|---|---|---|"]
    for path in _paths():
        for planner in PLANNERS:
            parts = {bearing: error_parts(_mission(path, bearing), planner, seeds) for bearing in BEARINGS}
            axis, slope = parts["axis"], parts["range_slope"]
            lines.append(f"| {path.stem} | {planner} | {mean_interval(axis['whole'])} | "
                         f"{mean_interval(slope['whole'])} | {mean_interval(axis['sensing'])} | "
                         f"{mean_interval(slope['sensing'])} | {mean_interval(slope['acted_on'])} |")
    return lines


def lookahead_rows(seeds: range) -> list[str]:
    head = " | ".join(f"lookahead {look:g} m" for look in LOOKAHEADS_M)
    lines = [f"| planner | {head} |", "|---|" + "---|" * len(LOOKAHEADS_M)]
    for planner in LOOKAHEAD_PLANNERS:
        cells = []
        for look in LOOKAHEADS_M:
            # the mean over the missions of each seed's wall RMSE: a seed's value per lookahead
            per_seed = np.mean([error_parts(_mission(p, "range_slope", look), planner, seeds)["whole"]
                                for p in _paths()], axis=0)
            cells.append(mean_interval(per_seed))
        lines.append(f"| {planner} | " + " | ".join(cells) + " |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--doc", action="store_true", help="rewrite the tables in docs/experiments.md")
    args = parser.parse_args()
    seeds = range(args.seeds)
    budget = budget_rows(seeds)
    sys.stdout.write("\n".join(budget) + "\n\n")
    look = lookahead_rows(seeds)
    sys.stdout.write("\n".join(look) + "\n")
    if args.doc:
        write_seeded_table(DOC, DOC_BEGIN, DOC_END, "bench/wall_error_budget.py", seeds, budget)
        write_seeded_table(DOC, LOOK_BEGIN, LOOK_END, "bench/wall_error_budget.py", seeds, look)


if __name__ == "__main__":
    main()

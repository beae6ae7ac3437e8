"""Every planner under ideal and realistic sensing, on the examples and on missions never tuned on
(``--doc`` rewrites the table in docs/sensing.md).

Ideal sensing: the true pose and current (``navigation.model = "ideal"``) and echoes labelled by the
simulator (``sonar.returns.model = "labelled"``). Realistic: dead reckoning from the DVL and AHRS at
their datasheet defaults (docs/navigation.md) and unlabelled echoes with clutter and multipath
(docs/sonar_returns.md). Missions: the canal, target and cluttered-transit examples, and, never
tuned on, two unseen canals (``tests/planner/canal_cases``) and two boats crossing near a target
(``tests/planner/target_cases.CROSSING_CASES``). The fuzzy planners fly their bundled rule sets
(``missions/rules``), trained under the default, realistic sensing on the examples (which these
tables therefore report as training missions, beside the unseen ones). Seeds 1000.. (no rule set was
trained on them); the headline's mean and 95 % bootstrap interval over the seeds. Asserts nothing.

    .venv/bin/python bench/sensing.py [--seeds 10] [--doc]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.doc_table import mean_interval, write_seeded_table  # noqa: E402
from missions import load_mission  # noqa: E402
from missions.bundled_rules import bundled_rules  # noqa: E402
from missions.compile import compile_mission  # noqa: E402
from planner.echo_model import EchoParams  # noqa: E402
from planner.navigation import NavigationParams  # noqa: E402
from planner.run_metrics import compute_metrics  # noqa: E402
from planner.scenario import Scenario  # noqa: E402
from planner.simulator import rules_for, simulate  # noqa: E402
from tests.planner.canal_cases import unseen_canal_scenarios  # noqa: E402
from tests.planner.target_cases import crossing_scenarios  # noqa: E402

DOC = ROOT / "docs" / "sensing.md"
DOC_BEGIN, DOC_END = "<!-- table: bench/sensing.py --doc -->", "<!-- end of table -->"
PLANNERS = ("fixed_fuzzy", "pso_fuzzy", "aco_pso_fuzzy", "apf", "los", "carrot")
BUNDLED = ("pso_fuzzy", "aco_pso_fuzzy")  # fly the bundled rule set of the task
HEADLINE = {"wall_following": "wall_distance_rmse_m", "target_following": "target_band_frac",
            "waypoints": "min_clearance_m"}
SENSING = {"ideal": (NavigationParams(model="ideal"), EchoParams(model="labelled")),
           "realistic": (NavigationParams(model="dead_reckoning"), EchoParams(model="unlabelled"))}


def _example(name: str, kind: str) -> tuple[Scenario, str]:
    mission = load_mission(ROOT / "missions" / "examples" / f"{name}.json")
    return compile_mission(mission, planner_kind=kind), mission.task.kind


def _unseen(scenario: Scenario, kind: str, task: str) -> tuple[Scenario, str]:
    planner = dataclasses.replace(scenario.planner, kind=kind)
    if kind in BUNDLED:
        planner = dataclasses.replace(planner, rules=bundled_rules(kind, task))
    return dataclasses.replace(scenario, planner=planner), task


def missions(kind: str) -> dict[str, tuple[Scenario, str]]:
    out = {}
    for name in ("canal_wall_following", "target_following", "cluttered_transit"):
        out[name] = _example(name, kind)
    canals = unseen_canal_scenarios()
    for name in ("zigzag port", "moored boat starboard"):
        out[f"unseen canal: {name}"] = _unseen(canals[name], kind, "wall_following")
    crossings = crossing_scenarios()
    for name in ("open, boat 1.0 m/s 4 m ahead", "canal, boat 0.8 m/s 5 m ahead"):
        out[f"unseen crossing: {name}"] = _unseen(crossings[name], kind, "target_following")
    return out


def row(name: str, scenario: Scenario, task: str, kind: str, sensing: str, seeds: range) -> str:
    navigation, echo = SENSING[sensing]
    flown = dataclasses.replace(scenario, navigation=navigation,
                                sonar=dataclasses.replace(scenario.sonar, echo=echo))
    rules = rules_for(flown)
    result = simulate(flown, rngs=[np.random.default_rng(s) for s in seeds],
                      rules=None if rules is None else [rules] * len(seeds))
    metrics = [compute_metrics(result, b) for b in range(len(seeds))]
    key = HEADLINE[task]
    values = np.array([m[key] for m in metrics if m[key] is not None], dtype=float)
    pick = lambda k: np.array([m[k] for m in metrics], dtype=float)  # noqa: E731
    switches = int(pick("target_track_switches").sum()) if task == "target_following" else "-"
    collisions = int(pick("collisions").sum())
    return (f"| {name} | {kind} | {sensing} | {key} {mean_interval(values)} | {collisions} | "
            f"{pick('reached_goal').mean():.0%} | {switches} | {np.median(pick('nav_error_rmse_m')):.2f} | "
            f"{pick('mean_speed_mps').mean():.3f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--doc", action="store_true", help="rewrite the table in docs/sensing.md")
    args = parser.parse_args()
    seeds = range(1000, 1000 + args.seeds)
    lines = ["| mission | planner | sensing | headline, mean [95 % CI] | collisions | goal | track switches "
             "| nav error RMS (m, median) | mean speed (m/s) |", "|---|---|---|---|---|---|---|---|---|"]
    by_mission: dict[str, list[str]] = {}
    for kind in PLANNERS:
        for name, (scenario, task) in missions(kind).items():
            if kind in BUNDLED and task == "waypoints":
                continue  # no rule set ships for a transit
            for sensing in SENSING:
                line = row(name, scenario, task, kind, sensing, seeds)
                by_mission.setdefault(name, []).append(line)
                print(line, flush=True)
    for name_lines in by_mission.values():
        lines += name_lines
    if args.doc:
        write_seeded_table(DOC, DOC_BEGIN, DOC_END, "bench/sensing.py", seeds, lines)
        print(f"wrote {DOC.relative_to(ROOT)}")


if __name__ == "__main__":
    main()

"""Rule sets against the hand-written rules on the shipped examples and on missions never trained on.

Every rule set flies every case on the same seeds as ``fixed_fuzzy`` (paired): canals of other
shapes (S-bends, 90-degree corners either way, narrowing, a wide gentle bend, a zigzag, a moored
boat hiding the bank, smaller moored boats under a current onto the bank; either wall; cross
currents) and target tracks (S-curve, fast, turning back either way, slow and tight, straight;
with and without a cross current), plus the two shipped
examples on seeds 100-109. Prints per case the
median wall RMSE (or target range RMSE and band fraction), collisions and goals, and over all
pairs the wins and a Wilcoxon signed-rank test.

    .venv/bin/python bench/rules_generalisation.py --rules missions/rules/wall_following.aco_pso.json
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.stats import wilcoxon

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the unseen cases are the test suite's builders

from missions import load_mission  # noqa: E402
from missions.compile import compile_mission  # noqa: E402
from missions.rules_file import load_rules  # noqa: E402
from planner.fuzzy import FuzzyRules, fixed_rules  # noqa: E402
from planner.run_metrics import compute_metrics  # noqa: E402
from planner.scenario import Scenario  # noqa: E402
from planner.simulator import simulate  # noqa: E402
from planner.tasks import WallFollowingTask  # noqa: E402
from tests.planner.canal_cases import MOORED_BOAT_LAYOUTS, moored_boats_scenario, unseen_canal_scenarios  # noqa: E402
from tests.planner.target_cases import unseen_track_scenarios  # noqa: E402

EXAMPLES = ROOT / "missions" / "examples"


@dataclass(frozen=True)
class Case:
    name: str
    scenario: Scenario
    seeds: tuple[int, ...]


def wall_cases(seeds: tuple[int, ...]) -> list[Case]:
    """The shipped canal (seeds 100-109) and canals it was never trained on."""
    example = compile_mission(load_mission(EXAMPLES / "canal_wall_following.json"),
                              planner_kind="fixed_fuzzy")
    cases = [Case("example canal", example, tuple(range(100, 110)))]
    cases += [Case(name, scenario, seeds) for name, scenario in unseen_canal_scenarios().items()]
    cases += [Case(f"moored boats ({layout}) {side}", moored_boats_scenario(side, layout), seeds)
              for layout in MOORED_BOAT_LAYOUTS for side in ("starboard", "port")]
    return cases


def target_cases(seeds: tuple[int, ...]) -> list[Case]:
    """The shipped target mission (seeds 100-109) and tracks it was never trained on."""
    example = compile_mission(load_mission(EXAMPLES / "target_following.json"), planner_kind="fixed_fuzzy")
    cases = [Case("example target", example, tuple(range(100, 110)))]
    cases += [Case(name, scenario, seeds) for name, scenario in unseen_track_scenarios().items()]
    return cases


def fly(case: Case, rules: FuzzyRules) -> list[dict]:
    scenario = replace(case.scenario, planner=replace(case.scenario.planner, kind="fixed_fuzzy", rules=None))
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in case.seeds],
                      rules=[rules] * len(case.seeds), record_pings=False)
    return [compute_metrics(result, b) for b in range(len(case.seeds))]


def error_of(metrics: dict, wall: bool) -> float:
    key = "wall_distance_rmse_m" if wall else "target_distance_rmse_m"
    value = metrics.get(key)
    return float(value) if value is not None else float("inf")


def compare(cases: list[Case], named: dict[str, FuzzyRules]) -> None:
    wall = isinstance(cases[0].scenario.task, WallFollowingTask)
    base = fixed_rules()
    pairs: dict[str, list[tuple[float, float]]] = {name: [] for name in named}
    header = "case".ljust(28) + "fixed".rjust(16) + "".join(name.rjust(22) for name in named)
    print(header)
    for case in cases:
        ref = fly(case, base)
        cells = [_cell(ref, wall)]
        for name, rules in named.items():
            got = fly(case, rules)
            cells.append(_cell(got, wall))
            pairs[name].extend((error_of(a, wall), error_of(b, wall)) for a, b in zip(ref, got, strict=True))
        print(case.name.ljust(28) + cells[0].rjust(16) + "".join(c.rjust(22) for c in cells[1:]))
    for name, values in pairs.items():
        arr = np.array(values)
        finite = np.all(np.isfinite(arr), axis=1)
        wins = int(np.sum(arr[:, 1] < arr[:, 0]))
        p = wilcoxon(arr[finite, 0], arr[finite, 1]).pvalue if finite.sum() > 5 else float("nan")
        print(f"{name}: better on {wins}/{len(arr)} paired episodes; median error "
              f"{np.median(arr[:, 0]):.3f} -> {np.median(arr[:, 1]):.3f} m; Wilcoxon p = {p:.2g}")


def _cell(metrics: list[dict], wall: bool) -> str:
    err = np.median([error_of(m, wall) for m in metrics])
    collisions = sum(int(m["collisions"]) for m in metrics)
    goals = sum(bool(m["reached_goal"]) for m in metrics)
    if wall:
        return f"{err:.3f} c{collisions} g{goals}"
    band = np.median([m.get("target_band_frac") or 0.0 for m in metrics])
    losses = sum(int(m.get("track_losses") or 0) for m in metrics)
    return f"{err:.3f} b{band:.3f} l{losses} c{collisions}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rules", type=Path, action="append", required=True, help="auv-rules/1 file")
    parser.add_argument("--seeds", type=int, default=3, help="seeds per unseen case (from 0)")
    args = parser.parse_args()
    seeds = tuple(range(args.seeds))
    loaded = {path.stem: load_rules(str(path)) for path in args.rules}
    by_task: dict[str, dict[str, FuzzyRules]] = {"wall": {}, "target": {}}
    for name, (rules, document) in loaded.items():
        task = "target" if "target" in document.provenance.mission_name.lower() else "wall"
        by_task[task][name] = rules
    if by_task["wall"]:
        compare(wall_cases(seeds), by_task["wall"])
    if by_task["target"]:
        compare(target_cases(seeds), by_task["target"])


if __name__ == "__main__":
    main()

"""Rule sets against the hand-written rules on the shipped examples and on missions never trained on.

Every rule set flies every case on the same seeds as ``fixed_fuzzy`` (paired): canals of other
shapes (S-bends, 90-degree corners either way, narrowing, a wide gentle bend, a zigzag, a moored
boat hiding the bank; either wall; cross currents) and target tracks (S-curve, fast, turning back
either way, slow and tight, straight; with and without a cross current), plus the two shipped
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
from planner.scenario import Scenario  # noqa: E402
from planner.simulator import simulate  # noqa: E402
from planner.tasks import WallFollowingTask  # noqa: E402
from tests.planner.canal_cases import canal_scenario, smooth_centre  # noqa: E402
from tests.planner.target_cases import curving_track, target_scenario  # noqa: E402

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
    canals = {
        "s_bends": (smooth_centre(800.0, [(100.0, 40.0, 80.0), (300.0, -80.0, 120.0), (550.0, 50.0, 80.0)]),
                    20.0),
        "corner_right": (np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 300.0]]), 24.0),
        "corner_left": (np.array([[0.0, 0.0], [300.0, 0.0], [300.0, -300.0]]), 24.0),
        "narrowing": (smooth_centre(600.0, [(200.0, 20.0, 100.0)]), np.linspace(30.0, 12.0, 61)),
        "wide_gentle": (smooth_centre(900.0, [(200.0, 30.0, 300.0), (600.0, -45.0, 250.0)]), 40.0),
        "zigzag": (np.array([[0.0, 0.0], [150.0, 60.0], [300.0, 0.0], [450.0, 60.0], [600.0, 0.0]]), 26.0),
    }
    cases = [Case("example canal", example, tuple(range(100, 110)))]
    for name, (centre, width) in canals.items():
        for side in ("starboard", "port"):
            current = (0.0, 0.3) if side == "port" else (0.2, -0.2)
            cases.append(Case(f"{name} {side}", canal_scenario(centre, width, side, current_mps=current,
                                                               gust_sigma_mps=0.05), seeds))
    for side in ("starboard", "port"):  # a moored boat 4 m out from the followed bank hides it
        sign = 1.0 if side == "starboard" else -1.0
        boat = ((150.0, sign * 8.5), 2.5)
        scenario = canal_scenario(smooth_centre(500.0, [(200.0, 25.0, 100.0)]), 20.0, side,
                                  current_mps=(0.0, 0.3 * sign), gust_sigma_mps=0.05, obstacles=[boat])
        cases.append(Case(f"moored boat {side}", scenario, seeds))
    return cases


def target_cases(seeds: tuple[int, ...]) -> list[Case]:
    """The shipped target mission (seeds 100-109) and tracks it was never trained on."""
    example = compile_mission(load_mission(EXAMPLES / "target_following.json"), planner_kind="fixed_fuzzy")
    tracks = {
        "s_curve_1.0": curving_track(1.0, 400.0, [(60.0, 1.5), (150.0, -1.5), (260.0, 1.0)]),
        "fast_1.5": curving_track(1.5, 300.0, [(50.0, 2.0), (120.0, -2.0)]),
        "turn_back_1.5": curving_track(1.5, 300.0, [(80.0, 6.0), (110.0, 0.0)]),
        "turn_back_left_1.0": curving_track(1.0, 300.0, [(60.0, -4.0), (105.0, 0.0), (180.0, 3.0)]),
        "slow_tight_0.6": curving_track(0.6, 400.0, [(40.0, 3.0), (160.0, -3.0), (280.0, 2.0)]),
        "straight_1.2": curving_track(1.2, 300.0, []),
    }
    cases = [Case("example target", example, tuple(range(100, 110)))]
    for name, (times, positions) in tracks.items():
        for cross in (0.0, 0.3):
            scenario = target_scenario(times, positions, current_mps=(0.0, cross))
            cases.append(Case(f"{name} cross {cross}", scenario, seeds))
    return cases


def fly(case: Case, rules: FuzzyRules) -> list[dict]:
    scenario = replace(case.scenario, planner=replace(case.scenario.planner, kind="fixed_fuzzy", rules=None))
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in case.seeds],
                      rules=[rules] * len(case.seeds), record_pings=False)
    return [result.metrics(b) for b in range(len(case.seeds))]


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

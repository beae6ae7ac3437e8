"""Wall following beyond the unseen canals' defaults: other sonars, and canal shapes of other kinds.

``--sonars``: the unseen canals of ``tests/planner/canal_cases.py`` (14 cases, both sides, their
cross currents) with the sonar replaced (slower sector scans, full circles, a narrow sector), the
hand-written rules and the bundled ACO-PSO wall set on the same seeds; per sonar the runs with a
contact and the median wall RMSE. ``--shapes``: canals of shapes the unseen set does not have
(hairpins, acute and shallow corners, a narrow canal with bends, tight bends, a double corner, a
widening canal, a long straight), the same planners; per case contacts and median RMSE, and how many
pairs the tuned set wins. Prints figures only (docs/RESULTS.md section 3 quotes them).

    .venv/bin/python bench/wall_robustness.py [--sonars] [--shapes] [--seeds 3]
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the canal builders are the test suite's

from missions.bundled_rules import bundled_rules  # noqa: E402
from planner.fuzzy import FuzzyRules, fixed_rules  # noqa: E402
from planner.run_metrics import compute_metrics  # noqa: E402
from planner.scenario import Scenario  # noqa: E402
from planner.simulator import simulate  # noqa: E402
from tests.planner.canal_cases import canal_scenario, smooth_centre, unseen_canal_scenarios  # noqa: E402

SONARS = {
    "0.9-degree steps": {"step_rad": math.radians(0.9)},
    "270 deg at 80 m": {"sector_rad": math.radians(270.0), "range_m": 80.0},
    "180 deg at 150 m": {"range_m": 150.0},
    "360 deg at 60 m": {"sector_rad": 2.0 * math.pi, "range_m": 60.0},
    "360 deg at 100 m": {"sector_rad": 2.0 * math.pi, "range_m": 100.0},
    "120 deg at 40 m": {"sector_rad": math.radians(120.0), "range_m": 40.0},
}


def _corner(turn_deg: float) -> np.ndarray:
    turn = math.radians(turn_deg)
    return np.array([[0.0, 0.0], [250.0, 0.0], [250.0 * (1.0 + math.cos(turn)), 250.0 * math.sin(turn)]])


SHAPES = {
    "hairpin, 30 m radius": (smooth_centre(600.0, [(200.0, 180.0, 94.0)]), 20.0),
    "hairpin left, 20 m radius": (smooth_centre(600.0, [(200.0, -180.0, 63.0)]), 20.0),
    "120-degree corner right": (_corner(120.0), 24.0),
    "120-degree corner left": (_corner(-120.0), 24.0),
    "45-degree corner right": (_corner(45.0), 20.0),
    "12 m canal with bends": (smooth_centre(600.0, [(100.0, 40.0, 60.0), (300.0, -60.0, 80.0)]), 12.0),
    "tight bends, 16 m": (smooth_centre(600.0, [(100.0, 70.0, 50.0), (250.0, -100.0, 70.0),
                                                (420.0, 60.0, 50.0)]), 16.0),
    "double corner": (np.array([[0.0, 0.0], [200.0, 0.0], [200.0, 150.0], [400.0, 150.0]]), 24.0),
    "widening 12 -> 40 m": (smooth_centre(500.0, [(150.0, 25.0, 100.0)]), np.linspace(12.0, 40.0, 51)),
    "long straight": (np.array([[0.0, 0.0], [900.0, 0.0]]), 30.0),
}


def _fly(scenario: Scenario, rules: FuzzyRules, seeds: tuple[int, ...]) -> list[dict]:
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in seeds], rules=[rules] * len(seeds),
                      record_pings=False)
    return [compute_metrics(result, b) for b in range(len(seeds))]


def _rule_sets() -> dict[str, FuzzyRules]:
    tuned = bundled_rules("aco_pso_fuzzy", "wall_following")
    assert tuned is not None
    return {"fixed": fixed_rules(), "aco_pso": tuned}


def sonars(seeds: tuple[int, ...]) -> None:
    print("sonar                 | runs with a contact, fixed / aco_pso | median wall RMSE m")
    cases = unseen_canal_scenarios()
    for name, change in SONARS.items():
        contacts = {k: 0 for k in _rule_sets()}
        errors: dict[str, list[float]] = {k: [] for k in _rule_sets()}
        for scenario in cases.values():
            scenario = replace(scenario, sonar=replace(scenario.sonar, **change))
            for label, rules in _rule_sets().items():
                for m in _fly(scenario, rules, seeds):
                    contacts[label] += int(m["collisions"] > 0)
                    errors[label].append(m["wall_distance_rmse_m"])
        runs = len(cases) * len(seeds)
        print(f"{name:21s} | {contacts['fixed']} / {contacts['aco_pso']} of {runs} | "
              f"{np.median(errors['fixed']):.3f} / {np.median(errors['aco_pso']):.3f}")


def shapes(seeds: tuple[int, ...]) -> None:
    print("canal, side                        | fixed: contacts, median RMSE | aco_pso: the same")
    wins = pairs = 0
    for name, (centre, width) in SHAPES.items():
        for side in ("starboard", "port"):
            current = (0.0, 0.3) if side == "port" else (0.2, -0.2)
            scenario = canal_scenario(centre, width, side, current_mps=current, gust_sigma_mps=0.05)
            flown = {label: _fly(scenario, rules, seeds) for label, rules in _rule_sets().items()}
            row = f"{name + ', ' + side:36s}"
            for ms in flown.values():
                row += (f" | c{sum(int(m['collisions'] > 0) for m in ms)} "
                        f"{np.median([m['wall_distance_rmse_m'] for m in ms]):.3f}")
            print(row)
            fixed = np.array([m["wall_distance_rmse_m"] for m in flown["fixed"]])
            tuned = np.array([m["wall_distance_rmse_m"] for m in flown["aco_pso"]])
            wins += int(np.sum(tuned < fixed))
            pairs += len(seeds)
    print(f"aco_pso better on {wins} of {pairs} pairs")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sonars", action="store_true")
    parser.add_argument("--shapes", action="store_true")
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    seeds = tuple(range(args.seeds))
    if args.sonars or not args.shapes:
        sonars(seeds)
    if args.shapes or not args.sonars:
        shapes(seeds)


if __name__ == "__main__":
    main()

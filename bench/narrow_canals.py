"""Wall following in 12 m canals: the unseen 90-degree corners and a straight canal, narrowed.

Every case of ``tests/planner/canal_cases.py``'s corner canals flown 12 m wide instead of 24 m,
either side, two cross currents each (the unseen cases' and its mirror image), and a straight 150 m
canal, on ``--seeds`` seeds, with the hand-written rules and each ``--rules`` set. Prints per case
the median wall RMSE, the contacts and the runs with one, and the goals reached, then per rule set
the runs that touched something (docs/RESULTS.md section 3, "Narrow canals").

    .venv/bin/python bench/narrow_canals.py --rules missions/rules/wall_following.aco_pso.json \\
        --rules missions/rules/wall_following.pso.json [--seeds 8]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the canal builders are the test suite's
sys.path.insert(0, str(ROOT / "bench"))

from rules_generalisation import Case, error_of, fly  # noqa: E402

from missions.rules_file import load_rules  # noqa: E402
from planner.fuzzy import FuzzyRules, fixed_rules  # noqa: E402
from tests.planner.canal_cases import UNSEEN_CANALS, canal_scenario  # noqa: E402

WIDTH_M = 12.0
STRAIGHT = np.array([[0.0, 0.0], [150.0, 0.0]])
# (canal, side, cross current north, east): the unseen cases' current and its mirror image
CORNERS = [("corner_left", "port", (0.0, 0.3)), ("corner_right", "starboard", (0.0, -0.3)),
           ("corner_right", "starboard", (0.2, -0.2)), ("corner_left", "port", (-0.2, 0.2)),
           ("corner_left", "starboard", (0.2, -0.2)), ("corner_right", "port", (0.0, 0.3))]
STRAIGHTS = [("straight", "starboard", (0.0, -0.3)), ("straight", "starboard", (0.2, -0.2)),
             ("straight", "port", (0.0, 0.3)), ("straight", "port", (-0.2, 0.2))]


def cases(seeds: tuple[int, ...]) -> list[Case]:
    out = []
    for canal, side, current in CORNERS + STRAIGHTS:
        centre = STRAIGHT if canal == "straight" else UNSEEN_CANALS[canal][0]
        scenario = canal_scenario(centre, WIDTH_M, side, current_mps=current, gust_sigma_mps=0.05)
        out.append(Case(f"{canal} {side} {current}", scenario, seeds))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rules", type=Path, action="append", default=[], help="auv-rules/1 file")
    parser.add_argument("--seeds", type=int, default=8, help="seeds per case (from 0)")
    args = parser.parse_args()
    named: dict[str, FuzzyRules] = {"fixed": fixed_rules()}
    named.update({path.stem: load_rules(str(path))[0] for path in args.rules})
    touched = {name: [0, 0, 0, 0] for name in named}  # corner runs touched, corner runs, same straight
    print(f"{WIDTH_M:.0f} m canals, {args.seeds} seeds; per rule set: median wall RMSE m, contacts "
          "(runs with one), goals")
    for case in cases(tuple(range(args.seeds))):
        cells = []
        for name, rules in named.items():
            metrics = fly(case, rules)
            runs = sum(int(m["collisions"]) > 0 for m in metrics)
            column = 2 if case.name.startswith("straight") else 0
            touched[name][column] += runs
            touched[name][column + 1] += len(metrics)
            rmse = np.median([error_of(m, True) for m in metrics])
            contacts = sum(int(m["collisions"]) for m in metrics)
            goals = sum(bool(m["reached_goal"]) for m in metrics)
            cells.append(f"{name} {rmse:.3f} c{contacts} ({runs}) g{goals}")
        print(f"{case.name:38s} " + "   ".join(cells), flush=True)
    for name, (corner, n_corner, straight, n_straight) in touched.items():
        print(f"{name}: runs touching something: 90-degree corners {corner}/{n_corner}, straight "
              f"{straight}/{n_straight}")


if __name__ == "__main__":
    main()

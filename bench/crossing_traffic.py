"""Boats crossing a transit's route: how often the planners touch one, against the same boats still.

The fields are ``tests/planner/clutter_cases.py``'s random obstacle fields (the sonar at its
defaults: 180 degrees, 60 m), each with boats crossing the route, timed to meet the vehicle
(``crossing_scenario``). The baseline is measured in the same run: the same boats lying still
where the moving ones would cross the line. The collision guard and the detours take what the
sonar has seen as still (docs/RESULTS.md section 3, "Obstacles"), so the figures show what that
costs as the boats get faster. Figures only, never a pass/fail.

    .venv/bin/python bench/crossing_traffic.py [--fields 20] [--seeds 2] [--speeds 0.3 0.6 1.0]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner.run_metrics import compute_metrics
from planner.simulator import simulate  # noqa: E402
from tests.planner.clutter_cases import crossing_scenario  # noqa: E402

KINDS = ("fixed_fuzzy", "apf")


def fly(speed_mps: float, kind: str, fields: int, seeds: int) -> tuple[int, int, int, float]:
    """Runs with a contact, goals reached, runs, and the lowest clearance (m) over ``fields`` fields."""
    contacts = goals = runs = 0
    lowest = np.inf
    for field_seed in range(fields):
        result = simulate(crossing_scenario(field_seed, speed_mps, kind=kind),
                          rngs=[np.random.default_rng(s) for s in range(seeds)], record_pings=False)
        for b in range(seeds):
            metrics = compute_metrics(result, b)
            runs += 1
            contacts += int(metrics["collisions"] > 0)
            goals += int(bool(metrics["reached_goal"]))
            lowest = min(lowest, float(metrics["min_clearance_m"]))
    return contacts, goals, runs, lowest


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fields", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--speeds", type=float, nargs="+", default=[0.3, 0.6, 1.0])
    args = parser.parse_args()
    if args.fields < 1 or args.seeds < 1 or min(args.speeds) <= 0.0:
        parser.error("--fields and --seeds must be >= 1, --speeds > 0")
    print(f"{args.fields} random fields, 2 boats crossing each, {args.seeds} seeds; "
          "runs with a contact / goals reached / lowest clearance (m)")
    print(f"{'boats':<16}" + "".join(f"{kind:>26}" for kind in KINDS))
    for speed in [0.0, *args.speeds]:
        label = "still (baseline)" if speed == 0.0 else f"{speed:g} m/s"
        cells = []
        for kind in KINDS:
            contacts, goals, runs, lowest = fly(speed, kind, args.fields, args.seeds)
            cells.append(f"{contacts:>3}/{runs} {goals:>3}/{runs} {lowest:>7.2f}")
        print(f"{label:<16}" + "".join(f"{c:>26}" for c in cells), flush=True)


if __name__ == "__main__":
    main()

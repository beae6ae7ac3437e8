"""The ILOS integral on a wall for every planner, with and without (``--doc`` rewrites the table in
docs/experiments.md, "The integral on the wall").

Missions: the development and training canals of docs/experiments/paper/missions (``dev_*``,
``train_canal_*``), never the evaluation ones: this is the check the design was made on. Per
mission and planner: the wall RMSE (mean and 95 % bootstrap interval over the seeds) without the
integral (``planner.los.every_planner_on_wall`` false) and with it (the default), collisions
summed over the seeds, and the mean speed. ``aco_pso_fuzzy`` flies the bundled rule set (trained
on the canal example before the integral). LOS integrates either way. It asserts nothing.

    .venv/bin/python bench/wall_integral.py [--seeds 10] [--doc]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.doc_table import mean_interval, write_seeded_table  # noqa: E402
from missions import load_mission  # noqa: E402
from server.analysis.comparison import fly_seeds  # noqa: E402

DOC = ROOT / "docs" / "experiments.md"
DOC_BEGIN, DOC_END = "<!-- table: bench/wall_integral.py --doc -->", "<!-- end of table -->"
MISSIONS = ROOT / "docs" / "experiments" / "paper" / "missions"
PLANNERS = ("fixed_fuzzy", "aco_pso_fuzzy", "apf", "carrot", "los")


def _mission(path: Path, integral: bool) -> dict:
    data = json.loads(path.read_text())
    los = data.setdefault("planner", {}).setdefault("los", {})
    los["every_planner_on_wall"] = integral
    return data


def rows(seeds: range) -> list[str]:
    lines = ["| mission | planner | wall RMSE without (m) | with (m) | collisions without / with | "
             "mean speed with (m/s) |", "|---|---|---|---|---|---|"]
    paths = sorted(MISSIONS.glob("dev_canal_*.json")) + sorted(MISSIONS.glob("train_canal_*.json"))
    for path in paths:
        flown = {on: {kind: fly_seeds(load_mission(_mission(path, on)), kind, list(seeds))
                      for kind in PLANNERS} for on in (False, True)}
        for kind in PLANNERS:
            without, with_integral = flown[False][kind], flown[True][kind]
            rmse = [np.array([m["wall_distance_rmse_m"] for m in runs], dtype=float)
                    for runs in (without, with_integral)]
            collisions = [sum(m["collisions"] for m in runs) for runs in (without, with_integral)]
            speed = np.mean([m["mean_speed_mps"] for m in with_integral])
            lines.append(f"| {path.stem} | {kind} | {mean_interval(rmse[0])} | {mean_interval(rmse[1])} | "
                         f"{collisions[0]} / {collisions[1]} | {speed:.2f} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--doc", action="store_true", help="rewrite the table in docs/experiments.md")
    args = parser.parse_args()
    seeds = range(args.seeds)
    lines = rows(seeds)
    if args.doc:
        write_seeded_table(DOC, DOC_BEGIN, DOC_END, "bench/wall_integral.py", seeds, lines)
    sys.stdout.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

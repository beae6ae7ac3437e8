"""Where on its beam an echo came from: every planner with ``planner.echo_bearing`` ``axis`` (the
default) and ``range_slope`` (``--doc`` rewrites the table in docs/sensing.md, "Where on the beam
an echo came from").

Missions: the shipped canal, target and transit examples and the development and training canals
of docs/experiments/paper/missions (``dev_canal_*``, ``train_canal_*``), never the evaluation ones.
Per mission and planner, paired over the seeds: the task's headline metric (mean and 95 % bootstrap
interval) with either bearing, the collisions summed over the seeds and the mean speed with
``range_slope``. ``aco_pso_fuzzy`` flies the bundled rule set (trained with ``axis``); it has none
for a transit. It asserts nothing.

    .venv/bin/python bench/echo_bearing.py [--seeds 8] [--doc]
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

DOC = ROOT / "docs" / "sensing.md"
DOC_BEGIN, DOC_END = "<!-- table: bench/echo_bearing.py --doc -->", "<!-- end of table -->"
MISSIONS = ROOT / "docs" / "experiments" / "paper" / "missions"
EXAMPLES = ROOT / "missions" / "examples"
PLANNERS = ("fixed_fuzzy", "aco_pso_fuzzy", "apf", "carrot", "los")
HEADLINE = {"wall_following": "wall_distance_rmse_m", "target_following": "target_distance_rmse_m",
            "waypoints": "min_clearance_m"}
BEARINGS = ("axis", "range_slope")


def _mission(path: Path, bearing: str) -> dict:
    data = json.loads(path.read_text())
    data.setdefault("planner", {})["echo_bearing"] = bearing
    return data


def _paths() -> list[Path]:
    examples = [EXAMPLES / f"{name}.json" for name in ("canal_wall_following", "target_following",
                                                       "cluttered_transit")]
    return examples + sorted(MISSIONS.glob("dev_canal_*.json")) + sorted(MISSIONS.glob("train_canal_*.json"))


def rows(seeds: range) -> list[str]:
    lines = ["| mission | planner | metric | axis | range_slope | collisions axis / range_slope | "
             "mean speed range_slope (m/s) |", "|---|---|---|---|---|---|---|"]
    for path in _paths():
        kind = json.loads(path.read_text())["task"]["kind"]
        metric = HEADLINE[kind]
        for planner in PLANNERS:
            if planner == "aco_pso_fuzzy" and kind == "waypoints":
                continue  # no bundled rule set for a transit
            flown = {b: fly_seeds(load_mission(_mission(path, b)), planner, list(seeds)) for b in BEARINGS}
            values = [np.array([m[metric] for m in flown[b]], dtype=float) for b in BEARINGS]
            collisions = [sum(m["collisions"] for m in flown[b]) for b in BEARINGS]
            speed = np.mean([m["mean_speed_mps"] for m in flown["range_slope"]])
            lines.append(f"| {path.stem} | {planner} | {metric} | {mean_interval(values[0])} | "
                         f"{mean_interval(values[1])} | {collisions[0]} / {collisions[1]} | {speed:.2f} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--doc", action="store_true", help="rewrite the table in docs/sensing.md")
    args = parser.parse_args()
    seeds = range(args.seeds)
    lines = rows(seeds)
    if args.doc:
        write_seeded_table(DOC, DOC_BEGIN, DOC_END, "bench/echo_bearing.py", seeds, lines)
    sys.stdout.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

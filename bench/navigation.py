"""Every example flown with ideal navigation and with dead reckoning, many seeds each
(``--doc`` rewrites the table in docs/navigation.md).

Per example and navigation model: the task's headline metric (mean and 95 % bootstrap interval over
the seeds), collisions (total), the goal reached (share of seeds), the navigation error (median of
each run's RMS and worst) and the current estimate's RMS error. Seeds 1000.. are used: no rule set
was trained on them. It asserts nothing.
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
from missions.compile import compile_mission  # noqa: E402
from planner.navigation import NavigationParams  # noqa: E402
from planner.run_metrics import compute_metrics  # noqa: E402
from planner.simulator import simulate  # noqa: E402

DOC = ROOT / "docs" / "navigation.md"
DOC_BEGIN, DOC_END = "<!-- table: bench/navigation.py --doc -->", "<!-- end of table -->"
HEADLINE = {"wall_following": "wall_distance_rmse_m", "target_following": "target_band_frac",
            "waypoints": "min_clearance_m", "coverage": "path_length_m"}


def _row(name: str, model: str, seeds: range) -> str:
    mission = load_mission(ROOT / "missions" / "examples" / f"{name}.json")
    scenario = compile_mission(mission)
    navigation = NavigationParams(model=model)  # the datasheet defaults of docs/navigation.md
    result = simulate(dataclasses.replace(scenario, navigation=navigation),
                      rngs=[np.random.default_rng(s) for s in seeds])
    metrics = [compute_metrics(result, b) for b in range(len(seeds))]
    key = HEADLINE[mission.task.kind]
    headline = np.array([m[key] for m in metrics if m[key] is not None], dtype=float)
    pick = lambda k: np.array([m[k] for m in metrics], dtype=float)  # noqa: E731
    return (f"| {name} | {model} | {key} {mean_interval(headline)} | {int(pick('collisions').sum())} | "
            f"{pick('reached_goal').mean():.0%} | {np.median(pick('nav_error_rmse_m')):.2f} / "
            f"{np.median(pick('nav_error_max_m')):.2f} | {np.median(pick('current_error_rmse_mps')):.3f} | "
            f"{pick('mean_speed_mps').mean():.3f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--doc", action="store_true", help="rewrite the table in docs/navigation.md")
    args = parser.parse_args()
    seeds = range(1000, 1000 + args.seeds)
    lines = ["| example | navigation | headline, mean [95 % CI] | collisions | goal "
             "| nav error RMS / max (m, median) | current error RMS (m/s, median) | mean speed (m/s) |",
             "|---|---|---|---|---|---|---|---|"]
    for name in ("canal_wall_following", "target_following", "cluttered_transit", "coverage_survey"):
        for model in ("ideal", "dead_reckoning"):
            lines.append(_row(name, model, seeds))
            print(lines[-1], flush=True)
    if args.doc:
        write_seeded_table(DOC, DOC_BEGIN, DOC_END, "bench/navigation.py", seeds, lines)
        print(f"wrote {DOC.relative_to(ROOT)}")


if __name__ == "__main__":
    main()

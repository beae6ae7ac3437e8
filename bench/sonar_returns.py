"""Labelled against unlabelled echoes, many seeds each (``--doc`` rewrites the table in
docs/sonar_returns.md).

Missions: the shipped examples, and missions no setting was tuned on: a boat crossing near the
target (``tests/planner/target_cases.CROSSING_CASES``), and a canal with the target out of range
(whatever is followed there is a false track: walls, clutter, multipath). Per mission and echo
model: the task's headline metric (mean and 95 % bootstrap interval over the seeds), collisions,
target track switches, the share of runs with a false track (no target in range), the median time
to the first track, and the mean speed. Seeds 1000.. are used. It asserts nothing.

    .venv/bin/python bench/sonar_returns.py [--seeds 20] [--doc]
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
from planner import target_tracker as T  # noqa: E402
from planner.echo_model import EchoParams  # noqa: E402
from planner.run_metrics import compute_metrics  # noqa: E402
from planner.scenario import Scenario  # noqa: E402
from planner.simulator import simulate  # noqa: E402
from planner.state import H_T, H_TRACK  # noqa: E402
from planner.world import TargetTrack, build_world  # noqa: E402
from tests.planner.target_cases import crossing_scenarios, target_scenario  # noqa: E402

DOC = ROOT / "docs" / "sonar_returns.md"
DOC_BEGIN, DOC_END = "<!-- table: bench/sonar_returns.py --doc -->", "<!-- end of table -->"
HEADLINE = {"wall_following": "wall_distance_rmse_m", "target_following": "target_band_frac",
            "waypoints": "min_clearance_m", "coverage": "path_length_m"}


def no_target_canal(multipath_prob: float) -> Scenario:
    """A canal 30 m wide, the target behind the start and never in view."""
    times = np.array([0.0, 200.0])
    track = TargetTrack(times, np.array([[-300.0, 0.0], [-300.0, 0.0]]), 1.0)
    base = target_scenario(times, track.positions_m)
    walls = [np.array([[-50.0, -15.0], [600.0, -15.0]]), np.array([[-50.0, 15.0], [600.0, 15.0]])]
    scenario = dataclasses.replace(base, world=build_world(walls, target=track),
                                   task=dataclasses.replace(base.task, target=track),
                                   start=dataclasses.replace(base.start, yaw_rad=0.0), name="no target")
    echo = EchoParams(multipath_prob=multipath_prob)
    return dataclasses.replace(scenario, sonar=dataclasses.replace(scenario.sonar, echo=echo))


def missions() -> dict[str, tuple[Scenario, str]]:
    """Each mission and its task kind (for the headline)."""
    out: dict[str, tuple[Scenario, str]] = {}
    for name in ("canal_wall_following", "target_following", "cluttered_transit", "coverage_survey"):
        mission = load_mission(ROOT / "missions" / "examples" / f"{name}.json")
        out[name] = (compile_mission(mission), mission.task.kind)
    for name, scenario in crossing_scenarios().items():
        out[f"unseen: {name}"] = (scenario, "target_following")
    out["unseen: no target, canal"] = (no_target_canal(0.05), "target_following")
    out["unseen: no target, canal, multipath x5"] = (no_target_canal(0.25), "target_following")
    return out


def _with_model(scenario: Scenario, model: str) -> Scenario:
    echo = dataclasses.replace(scenario.sonar.echo, model=model)
    return dataclasses.replace(scenario, sonar=dataclasses.replace(scenario.sonar, echo=echo))


def row(name: str, scenario: Scenario, kind: str, model: str, seeds: range) -> str:
    result = simulate(_with_model(scenario, model), rngs=[np.random.default_rng(s) for s in seeds])
    metrics = [compute_metrics(result, b) for b in range(len(seeds))]
    no_target = name.startswith("unseen: no target")
    key = "-" if no_target else HEADLINE[kind]
    values = np.array([m[key] for m in metrics if not no_target and m[key] is not None], dtype=float)
    collisions = sum(int(m["collisions"]) for m in metrics)
    line = f"| {name} | {model} | {key} {mean_interval(values)} | {collisions} |"
    if kind != "target_following":
        return line + " - | - | - | " + f"{np.mean([m['mean_speed_mps'] for m in metrics]):.3f} |"
    switches = sum(int(m["target_track_switches"]) for m in metrics)
    found = []
    for b in range(len(seeds)):
        rows = result.trajectory(b)
        held = np.nonzero(rows[:, H_TRACK] != T.STATUS_NONE)[0]
        found.append(rows[held[0], H_T] if held.size else np.nan)
    false_tracks = f"{np.mean(np.isfinite(found)):.0%}" if no_target else "-"
    first = "-" if no_target else f"{np.nanmedian(found):.1f}"
    return (line + f" {switches} | {false_tracks} | {first} | "
            f"{np.mean([m['mean_speed_mps'] for m in metrics]):.3f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--doc", action="store_true", help="rewrite the table in docs/sonar_returns.md")
    args = parser.parse_args()
    seeds = range(1000, 1000 + args.seeds)
    lines = ["| mission | echoes | headline, mean [95 % CI] | collisions | track switches "
             "| runs with a false track | first track (s, median) | mean speed (m/s) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, (scenario, kind) in missions().items():
        for model in ("labelled", "unlabelled"):
            lines.append(row(name, scenario, kind, model, seeds))
            print(lines[-1], flush=True)
    if args.doc:
        write_seeded_table(DOC, DOC_BEGIN, DOC_END, "bench/sonar_returns.py", seeds, lines)
        print(f"wrote {DOC.relative_to(ROOT)}")


if __name__ == "__main__":
    main()

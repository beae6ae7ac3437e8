"""Bundled rule sets against the hand-written rules on randomly drawn canals and target tracks.

Missions no check was built around: canals of 500-900 m with one to four bends (15-80 degrees
either way, over 50-200 m), 16-40 m wide, either wall, a standoff of 3-6 m (at most 0.3 of the
width), a current of up to ``--current`` m/s from any direction with 0.05 m/s gusts; target tracks
at 0.5-1.8 m/s for 250-450 s whose turn rate changes every 20-120 s (up to 5 deg/s either way, or
straight), under the same kind of current, followed at 8.5 m (or 6-12 m with ``--vary-follow``)
with the shipped target mission's sonar (120 degrees, 30 m; ``--sector``, ``--range``; its
``target_scan`` with ``--target-scan``).
The draws come from ``--draw-seed`` (a stream each for canals and tracks); every rule set flies
every mission on episode seeds 0-2 (paired). Prints per rule set the runs with a contact, the
goals, track losses, the median error, the mean band and the pairs won against the hand-written
rules.

    .venv/bin/python bench/random_missions.py --canals 30 --tracks 60 --draw-seed 1 --current 0.5
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the mission builders are the test suite's

from missions.bundled_rules import bundled_rules  # noqa: E402
from planner.fuzzy import FuzzyRules, fixed_rules  # noqa: E402
from planner.run_metrics import compute_metrics  # noqa: E402
from planner.scenario import Scenario  # noqa: E402
from planner.simulator import simulate  # noqa: E402
from planner.sonar import TARGET_SCANS  # noqa: E402
from tests.planner.canal_cases import canal_scenario, smooth_centre  # noqa: E402
from tests.planner.target_cases import curving_track, target_scenario  # noqa: E402

EPISODE_SEEDS = (0, 1, 2)


def draw_canal(rng: np.random.Generator, current_max_mps: float) -> Scenario:
    """One random canal (see the module docstring)."""
    length_m = rng.uniform(500.0, 900.0)
    bends = []
    at_m = rng.uniform(60.0, 150.0)
    for _ in range(int(rng.integers(1, 5))):
        over_m = rng.uniform(50.0, 200.0)
        turn_deg = rng.choice([-1.0, 1.0]) * rng.uniform(15.0, 80.0)
        if at_m + over_m > length_m - 50.0:
            break
        bends.append((at_m, float(turn_deg), over_m))
        at_m += over_m + rng.uniform(30.0, 150.0)
    width_m = rng.uniform(16.0, 40.0)
    side = str(rng.choice(["starboard", "port"]))
    standoff_m = rng.uniform(3.0, min(6.0, 0.3 * width_m))
    set_rad = rng.uniform(0.0, 2.0 * math.pi)
    current = rng.uniform(0.0, current_max_mps)
    return canal_scenario(smooth_centre(length_m, bends), width_m, side, standoff_m=standoff_m,
                          current_mps=(current * math.cos(set_rad), current * math.sin(set_rad)),
                          gust_sigma_mps=0.05, kind="aco_pso_fuzzy")


def draw_track(rng: np.random.Generator, current_max_mps: float, vary_follow: bool, sector_deg: float,
               range_m: float, target_scan: str = "auto") -> Scenario:
    """One random target track (see the module docstring), followed with a sonar of ``sector_deg``
    and ``range_m`` (and ``SonarParams.target_scan``)."""
    speed_mps = rng.uniform(0.5, 1.8)
    duration_s = rng.uniform(250.0, 450.0)
    turns = []
    t_s = rng.uniform(20.0, 80.0)
    while t_s < duration_s - 30.0:
        rate_dps = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.0, 5.0)) if rng.uniform() < 0.8 else 0.0
        turns.append((t_s, rate_dps))
        t_s += rng.uniform(20.0, 120.0)
    times, positions = curving_track(speed_mps, duration_s, turns)
    set_rad = rng.uniform(0.0, 2.0 * math.pi)
    current = rng.uniform(0.0, current_max_mps)
    follow_m = rng.uniform(6.0, 12.0) if vary_follow else 8.5
    current_mps = (current * math.cos(set_rad), current * math.sin(set_rad))
    scenario = target_scenario(times, positions, follow_m=follow_m, kind="aco_pso_fuzzy",
                               sector_deg=sector_deg, range_m=range_m, current_mps=current_mps)
    return dataclasses.replace(scenario, sonar=dataclasses.replace(scenario.sonar, target_scan=target_scan))


def fly(scenario: Scenario, rules: FuzzyRules) -> list[dict]:
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in EPISODE_SEEDS],
                      rules=[rules] * len(EPISODE_SEEDS), record_pings=False)
    return [compute_metrics(result, b) for b in range(len(EPISODE_SEEDS))]


def report(title: str, runs: dict[str, list[dict]], error_key: str, band: bool) -> None:
    print(f"{title}: {len(runs['fixed'])} runs per rule set")
    base = np.array([m[error_key] for m in runs["fixed"]])
    for name, metrics in runs.items():
        error = np.array([m[error_key] for m in metrics])
        line = (f"  {name:8s} contact in {sum(m['collisions'] > 0 for m in metrics):3d}"
                f"  goals {sum(bool(m['reached_goal']) for m in metrics):3d}"
                f"  median {error_key} {np.median(error):.3f}")
        if band:
            line += (f"  mean band {np.mean([m['target_band_frac'] for m in metrics]):.4f}"
                     f"  track losses {sum(m['track_losses'] or 0 for m in metrics)}")
        if name != "fixed":
            line += f"  better than fixed on {int(np.sum(error < base))}/{len(error)}"
        print(line)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--canals", type=int, default=30)
    parser.add_argument("--tracks", type=int, default=60)
    parser.add_argument("--draw-seed", type=int, default=1)
    parser.add_argument("--current", type=float, default=0.5, help="largest current drawn, m/s")
    parser.add_argument("--vary-follow", action="store_true", help="follow distances of 6-12 m")
    parser.add_argument("--target-scan", choices=TARGET_SCANS, default="auto",
                        help="the target missions' sonar.target_scan (auto: on where a sweep is slow)")
    parser.add_argument("--sector", type=float, default=120.0,
                        help="the target missions' sonar sector, deg (the shipped mission's: 120)")
    parser.add_argument("--range", type=float, default=30.0,
                        help="the target missions' sonar range, m (the shipped mission's: 30)")
    args = parser.parse_args()
    if args.canals < 0 or args.tracks < 0 or args.draw_seed < 0 or not 0.0 <= args.current <= 1.0:
        parser.error("--canals, --tracks and --draw-seed must be >= 0 and --current within [0, 1] m/s")
    if not (0.0 < args.sector <= 360.0 and 1.0 <= args.range <= 300.0):
        parser.error("--sector must be within (0, 360] deg and --range within [1, 300] m")
    # canals and tracks draw from streams of their own: the tracks do not depend on --canals
    canal_rng = np.random.default_rng((args.draw_seed, 0))
    track_rng = np.random.default_rng((args.draw_seed, 1))
    for task, count, draw, error_key in (
            ("wall_following", args.canals, lambda: draw_canal(canal_rng, args.current),
             "wall_distance_rmse_m"),
            ("target_following", args.tracks,
             lambda: draw_track(track_rng, args.current, args.vary_follow, args.sector, args.range,
                                args.target_scan),
             "target_distance_rmse_m")):
        if count == 0:
            continue
        sets = {"fixed": fixed_rules(), "aco_pso": bundled_rules("aco_pso_fuzzy", task),
                "pso": bundled_rules("pso_fuzzy", task)}
        runs: dict[str, list[dict]] = {name: [] for name in sets}
        for _ in range(count):
            scenario = draw()
            for name, rules in sets.items():
                runs[name] += fly(scenario, rules)
        title = f"{task}, {count} random missions (draw seed {args.draw_seed}, current <= {args.current} m/s)"
        report(title, runs, error_key, band=task == "target_following")


if __name__ == "__main__":
    main()

"""What the repulsive layer does at a canal's corners: the wall ahead left to the arc, and what lies
astern left behind (`planner.wall_ahead_repels`, `planner.astern_repels`), on development canals.

Draws canals no experiment evaluates: one bend of 25-95 degrees either way, 20-40 m wide, 90-130 m
before it and 70-110 m after, either bank followed at 4 m, a uniform current of up to 0.25 m/s from
any direction; ``--boats`` canals also have one or two boats (1.5-2.5 m radius) moored on the
followed line within 45 m of the bend. Every planner flies every canal with episode seeds
0..``--seeds``-1 under each setting: the hand-written rules, the APF, the first ``--sets`` cautious
ACO-PSO rule sets of ``docs/experiments/obstacles_cautious`` (trained on other canals), and LOS and
the carrot (no repulsive layer: flown once). Prints, per planner and setting, the mean wall RMSE at
corners turning towards the followed bank (the wall ahead) and away from it, and, on the canals
with boats, the episodes with a contact and those that missed the goal.

    .venv/bin/python bench/corner_repulsion.py [--canals 30] [--boat-canals 70] [--seeds 5] [--doc]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.doc_table import replace_between  # noqa: E402
from missions.rules_file import inline_rules  # noqa: E402
from planner.fuzzy import fixed_rules  # noqa: E402
from server.jobs.tasks import fly_experiment_batch  # noqa: E402

CAUTIOUS_RESULTS = ROOT / "docs" / "experiments" / "obstacles_cautious" / "results.json"
DOC = ROOT / "docs" / "experiments.md"
BEGIN, END = "<!-- table: bench/corner_repulsion.py --doc -->", "<!-- end of corner table -->"
# each setting names both switches, so that a table stays what it says when a default changes
DEFAULT_SETTING = "both repel (the default)"
SETTINGS = {
    DEFAULT_SETTING: {"wall_ahead_repels": True, "astern_repels": True},
    "wall ahead left to the arc": {"wall_ahead_repels": False, "astern_repels": True},
    "astern left behind": {"wall_ahead_repels": True, "astern_repels": False},
    "both left out": {"wall_ahead_repels": False, "astern_repels": False},
}
STANDOFF_M = 4.0
CORNER_DRAW_SEED, BOAT_DRAW_SEED = 777, 424242


def _offset_polyline(points_m: np.ndarray, starboard_m: float) -> np.ndarray:
    """``points_m (k, 2)`` (north, east) moved ``starboard_m`` to starboard of the direction of travel
    (mitred at the bends)."""
    tangents = np.diff(points_m, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1)[:, None]
    starboard = np.stack([-tangents[:, 1], tangents[:, 0]], axis=1)
    out = [points_m[0] + starboard_m * starboard[0]]
    for k in range(1, len(points_m) - 1):
        mitre = starboard[k - 1] + starboard[k]
        out.append(points_m[k] + starboard_m * mitre / np.dot(mitre, starboard[k]))
    out.append(points_m[-1] + starboard_m * starboard[-1])
    return np.array(out)


def _rounded(points_m: np.ndarray) -> list[list[float]]:
    return [[round(float(n), 2), round(float(e), 2)] for n, e in points_m]


def draw_canal(rng: np.random.Generator, index: int, boats: bool) -> dict[str, Any]:
    """One development canal (module docstring) as an ``auv-mission/1`` document; its description
    says whether the bend turns towards the followed bank."""
    turn_deg = float(rng.uniform(25.0, 95.0)) * (1.0 if rng.random() < 0.5 else -1.0)  # + to starboard
    side = "starboard" if rng.random() < 0.5 else "port"
    width_m = float(rng.uniform(20.0, 40.0))
    before_m, after_m = float(rng.uniform(90.0, 130.0)), float(rng.uniform(70.0, 110.0))
    turn_rad = math.radians(turn_deg)
    leg_2 = np.array([math.cos(turn_rad), math.sin(turn_rad)])
    route = np.array([[0.0, 0.0], [before_m, 0.0], [before_m, 0.0] + after_m * leg_2])
    banks_line = route.copy()
    banks_line[0, 0] -= 30.0
    banks_line[2] += 25.0 * leg_2
    side_sign = 1.0 if side == "starboard" else -1.0
    obstacles = []
    for k in range(int(rng.integers(1, 3)) if boats else 0):
        along_m = float(rng.uniform(-45.0, 45.0))
        centre = route[1] + (along_m * np.array([1.0, 0.0]) if along_m < 0.0 else along_m * leg_2)
        obstacles.append({"shape": "circle", "center_m": _rounded(centre[None])[0],
                          "radius_m": round(float(rng.uniform(1.5, 2.5)), 2), "name": f"boat {k}"})
    current_mps, current_dir = float(rng.uniform(0.0, 0.25)), float(rng.uniform(-math.pi, math.pi))
    towards_bank = (turn_deg > 0.0) != (side == "starboard")
    followed_bank = _rounded(_offset_polyline(banks_line, side_sign * STANDOFF_M))
    other_bank = _rounded(_offset_polyline(banks_line, side_sign * (STANDOFF_M - width_m)))
    return {
        "format": "auv-mission/1", "name": f"dev-corner-{index}",
        "description": f"development only: a {abs(turn_deg):.0f} degree bend "
                       f"{'towards' if towards_bank else 'away from'} the followed {side} bank",
        "vehicle": {"max_speed_mps": 2.57, "cruise_speed_mps": 1.5},
        "start": {"position_m": [0.0, 0.0], "heading_deg": 0.0, "speed_mps": 1.0},
        "environment": {
            "walls": [{"name": "followed bank", "points_m": followed_bank},
                      {"name": "other bank", "points_m": other_bank}],
            "current": {"kind": "uniform", "velocity_mps": [round(current_mps * math.cos(current_dir), 3),
                                                            round(current_mps * math.sin(current_dir), 3)]},
            "obstacles": obstacles},
        "route": {"waypoints_m": _rounded(route), "goal_tolerance_m": 8.0},
        "task": {"kind": "wall_following", "wall_side": side, "wall_distance_m": STANDOFF_M,
                 "wall_name": "followed bank"},
        "sim": {"dt_s": 0.2, "max_time_s": round((before_m + after_m) / 1.5 * 2.2 + 60.0, 1), "seed": 0},
    }


def planners(n_sets: int) -> list[tuple[str, str, dict[str, Any] | None]]:
    """``(label, planner kind, inline rules)`` of every planner flown."""
    runs = json.loads(CAUTIOUS_RESULTS.read_text())["optimiser_runs"]
    out: list[tuple[str, str, dict[str, Any] | None]] = [
        ("hand-written rules", "fixed_fuzzy", inline_rules(fixed_rules())), ("APF", "apf", None)]
    out += [(f"cautious ACO-PSO ({n_sets} sets)", "aco_pso_fuzzy", run["rules"]) for run in runs[:n_sets]]
    return out + [("LOS", "los", None), ("carrot", "carrot", None)]


def fly(mission: dict[str, Any], kind: str, rules: dict[str, Any] | None, setting: dict[str, Any],
        seeds: list[int]) -> list[dict[str, Any]]:
    """The metrics of ``kind`` on ``mission`` under ``setting`` (planner fields), one per seed."""
    flown = json.loads(json.dumps(mission))
    flown["planner"] = {"kind": kind, **setting, **({"rules": rules} if rules is not None else {})}
    return [e["metrics"] for e in fly_experiment_batch(json.dumps(flown), kind, seeds, [])]


def tally(missions: list[dict[str, Any]], n_sets: int, seeds: list[int]) -> dict[tuple[str, str], dict]:
    """Per (planner, setting): wall RMSEs by corner kind, contact episodes, missed goals, episodes."""
    out: dict[tuple[str, str], dict] = {}
    for label, kind, rules in planners(n_sets):
        for name, setting in SETTINGS.items():
            if kind in ("los", "carrot") and name != DEFAULT_SETTING:
                continue  # no repulsive layer: the settings change nothing
            row = out.setdefault((label, name),
                                 {"towards": [], "away": [], "contacts": 0, "missed": 0, "n": 0})
            for mission in missions:
                metrics = fly(mission, kind, rules, setting, seeds)
                corner = "towards" if " towards " in mission["description"] else "away"
                row[corner] += [m["wall_distance_rmse_m"] for m in metrics]
                row["contacts"] += sum(1 for m in metrics if m["collisions"] > 0)
                row["missed"] += sum(1 for m in metrics if not m["reached_goal"])
                row["n"] += len(metrics)
    return out


def table(corners: dict, boats: dict, n_corner: int, n_boat: int, n_seeds: int) -> list[str]:
    lines = [f"| planner | setting | wall RMSE (m), bend towards the bank | away from it | contacts, "
             f"with boats (of {n_boat * n_seeds}) | missed goals, with boats |", "|---|---|---|---|---|---|"]
    for (label, name), row in corners.items():
        boat = boats[(label, name)]
        lines.append(f"| {label} | {name} | {np.mean(row['towards']):.3f} | {np.mean(row['away']):.3f} | "
                     f"{boat['contacts'] / (boat['n'] // (n_boat * n_seeds)):.1f} | "
                     f"{boat['missed'] / (boat['n'] // (n_boat * n_seeds)):.1f} |")
    return [f"Measured by `bench/corner_repulsion.py --doc`: {n_corner} canals without boats and {n_boat} "
            f"with, {n_seeds} episode seeds each (draws {CORNER_DRAW_SEED} and {BOAT_DRAW_SEED}; a rule set "
            "group's contacts and missed goals are per rule set).", "", *lines]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--canals", type=int, default=30, help="canals without boats")
    ap.add_argument("--boat-canals", type=int, default=70, help="canals with boats near the bend")
    ap.add_argument("--seeds", type=int, default=5, help="episode seeds per canal")
    ap.add_argument("--sets", type=int, default=3, help="cautious ACO-PSO rule sets")
    ap.add_argument("--doc", action="store_true", help=f"write the table into {DOC.relative_to(ROOT)}")
    args = ap.parse_args()
    corner_rng, boat_rng = np.random.default_rng(CORNER_DRAW_SEED), np.random.default_rng(BOAT_DRAW_SEED)
    corner_canals = [draw_canal(corner_rng, k, boats=False) for k in range(args.canals)]
    boat_canals = [draw_canal(boat_rng, k, boats=True) for k in range(args.boat_canals)]
    seeds = list(range(args.seeds))
    lines = table(tally(corner_canals, args.sets, seeds), tally(boat_canals, args.sets, seeds), args.canals,
                  args.boat_canals, args.seeds)
    if args.doc:
        replace_between(DOC, BEGIN, END, lines)
    print("\n".join(lines))


if __name__ == "__main__":
    main()

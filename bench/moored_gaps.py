"""Every planner on canals with boats moored close together along the followed bank.

Missions no planner was built around or trained on: ``--canals`` straight or gently bent canals
(``auv-studio new canal``'s builder) of 180-230 m, 18-26 m wide, heading up to 17 degrees either way
of north, a uniform current of up to 0.2 m/s per axis, with two or three boats of 1.8-3.2 m radius
moored at the starboard bank (from 0.5 m inside it to 0.6 m off it), spread over the middle of the
canal, so that some gaps between boats are shorter than a vehicle turning on 10 m arcs needs to go
in and out again. The draws come from ``--draw-seed``; every planner flies every canal on episode
seeds 0..``--seeds``-1 (paired). ``--rules FILE`` adds an ``auv-rules/1`` set;
``--experiment RESULTS`` adds the wall rule sets of an experiment's optimiser runs, each method's
sets pooled. Prints, per planner: contacts per episode, runs with a contact, mean wall RMSE (m), mean
speed (m/s), closest clearance (m).

    .venv/bin/python bench/moored_gaps.py [--canals 12] [--seeds 8] [--draw-seed 2025] [--doc]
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

from bench.doc_table import write_seeded_table  # noqa: E402
from missions import load_mission  # noqa: E402
from missions.builders import CanalSpec, build_canal  # noqa: E402
from missions.compile import compile_mission  # noqa: E402
from missions.rules_file import load_rules  # noqa: E402
from planner.fuzzy import FuzzyRules  # noqa: E402
from planner.run_metrics import compute_metrics  # noqa: E402
from planner.simulator import simulate  # noqa: E402

DOC = ROOT / "docs" / "RESULTS.md"
DOC_BEGIN, DOC_END = "<!-- table: bench/moored_gaps.py --doc -->", "<!-- end of table -->"
PLANNERS = ("fixed_fuzzy", "aco_pso_fuzzy", "pso_fuzzy", "apf", "los", "carrot")


def _boats_along(bank: np.ndarray, length_m: float, rng: np.random.Generator) -> list[dict[str, Any]]:
    """Two or three boats moored at the bank ``(k, 2)`` (into the water: to port of its direction)."""
    seg = np.diff(bank, axis=0)
    seg_len = np.hypot(*seg.T)
    cum = np.r_[0.0, np.cumsum(seg_len)]
    n_boats = int(rng.integers(2, 4))
    boats = []
    for b in range(n_boats):
        along_m = 30.0 + 0.2 * length_m + (0.7 * length_m - 30.0) * (b + rng.uniform(0.2, 0.8)) / n_boats
        k = min(int(np.searchsorted(cum, along_m)) - 1, len(seg) - 1)
        tangent = seg[k] / seg_len[k]
        at = bank[k] + (along_m - cum[k]) * tangent
        inward = np.array([tangent[1], -tangent[0]])
        radius_m = rng.uniform(1.8, 3.2)
        centre = at + inward * (radius_m - rng.uniform(-0.5, 0.6))
        boats.append({"shape": "circle",
                      "center_m": [round(float(centre[0]), 2), round(float(centre[1]), 2)],
                      "radius_m": round(float(radius_m), 2), "name": f"moored boat {b + 1}"})
    return boats


def draw_canal(rng: np.random.Generator, k: int) -> Any:
    """Canal ``k`` of the draw (see the module docstring), as an ``auv-mission/1`` Mission."""
    length_m = rng.uniform(180.0, 230.0)
    heading_rad = rng.uniform(-0.3, 0.3)
    width_m = rng.uniform(18.0, 26.0)
    bend_m = rng.uniform(-4.0, 4.0) if k % 2 else 0.0
    middle = (0.5 * length_m * math.cos(heading_rad), 0.5 * length_m * math.sin(heading_rad) + bend_m)
    centre = [(0.0, 0.0), middle, (length_m * math.cos(heading_rad), length_m * math.sin(heading_rad))]
    current = (round(rng.uniform(-0.2, 0.2), 2), round(rng.uniform(-0.2, 0.2), 2))
    mission = build_canal(CanalSpec(name=f"moored-gaps-{k}",
                                    centreline_m=[(round(n, 2), round(e, 2)) for n, e in centre],
                                    width_m=round(width_m, 1), current_mps=current))
    data = mission.model_dump(mode="json", exclude_none=True)
    bank = np.array(data["environment"]["walls"][0]["points_m"], dtype=np.float64)  # the starboard bank
    data["environment"]["obstacles"] = _boats_along(bank, length_m, rng)
    return load_mission(data)


def _experiment_sets(path: Path) -> dict[str, list[FuzzyRules]]:
    """The wall rule sets of an experiment's optimiser runs, by method."""
    sets: dict[str, list[FuzzyRules]] = {}
    for run in json.loads(path.read_text())["optimiser_runs"]:
        if run["task_kind"] != "wall_following":
            continue
        r = run["rules"]
        rules = FuzzyRules(np.array(r["centres"]), np.array(r["widths"]), np.array(r["consequents"]),
                           name=r["name"])
        sets.setdefault(f"{run['method']}_fuzzy (experiment)", []).append(rules)
    return sets


def fly_all(missions: list[Any], kind: str, rule_sets: list[FuzzyRules | None],
            seeds: int) -> dict[str, float]:
    """Fly every mission with every rule set (None: the kind's own) on seeds 0..seeds-1."""
    contacts = touching = runs = 0
    rmse, speed, clearance = [], [], []
    for mission in missions:
        for rules in rule_sets:
            scenario = compile_mission(mission, planner_kind=kind, rules=rules)
            result = simulate(scenario, rngs=[np.random.default_rng(s) for s in range(seeds)],
                              record_pings=False)
            for b in range(seeds):
                m = compute_metrics(result, b, with_grid=False)
                contacts += int(m["collisions"])
                touching += int(m["collisions"] > 0)
                runs += 1
                rmse.append(m["wall_distance_rmse_m"])
                speed.append(m["mean_speed_mps"])
                clearance.append(m["min_clearance_m"])
    return {"contacts_per_episode": contacts / runs, "runs_touching": touching, "runs": runs,
            "rmse_m": float(np.mean(rmse)), "speed_mps": float(np.mean(speed)),
            "clearance_m": float(np.min(clearance))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--canals", type=int, default=12)
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--draw-seed", type=int, default=2025)
    parser.add_argument("--rules", action="append", default=[], help="an auv-rules/1 file (repeatable)")
    parser.add_argument("--experiment", type=Path, help="an experiment's results.json: its wall rule sets")
    parser.add_argument("--doc", action="store_true", help=f"write the table into {DOC.relative_to(ROOT)}")
    args = parser.parse_args()
    rng = np.random.default_rng(args.draw_seed)
    missions = [draw_canal(rng, k) for k in range(args.canals)]
    rows: list[tuple[str, list[FuzzyRules | None], str]] = [(kind, [None], kind) for kind in PLANNERS]
    for path in args.rules:
        rows.append((Path(path).name, [load_rules(path)[0]], "aco_pso_fuzzy"))  # a fuzzy kind flying it
    if args.experiment is not None:
        for label, sets in _experiment_sets(args.experiment).items():
            rows.append((f"{label}, {len(sets)} sets", list(sets), "aco_pso_fuzzy"))
    lines = ["| planner | contacts per episode | runs with a contact | wall RMSE (m) | mean speed (m/s) "
             "| closest clearance (m) |", "|---|---|---|---|---|---|"]
    for label, rule_sets, kind in rows:
        f = fly_all(missions, kind, rule_sets, args.seeds)
        lines.append(f"| {label} | {f['contacts_per_episode']:.3f} | {f['runs_touching']} / {f['runs']} "
                     f"| {f['rmse_m']:.3f} | {f['speed_mps']:.3f} | {f['clearance_m']:.2f} |")
        print(lines[-1], flush=True)
    if args.doc:
        write_seeded_table(DOC, DOC_BEGIN, DOC_END, f"bench/moored_gaps.py --canals {args.canals} "
                           f"--draw-seed {args.draw_seed}", range(args.seeds), lines)


if __name__ == "__main__":
    main()

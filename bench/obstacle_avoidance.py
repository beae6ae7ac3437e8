"""What the collision guard and the detours cost: the shipped cluttered transit flown with neither
(the baseline, measured in the same run), with the guard alone and with both.

Each configuration flies the same ``--seeds`` seeds as one batch on two threads, ``--rounds``
times, the configurations interleaved so that each sees the same host phases; the figure is
vehicle-steps per second (median over the rounds), with the collisions and the median duration
beside it. A detour search on its own is timed too (a face across the leg, the shipped window).

    .venv/bin/python bench/obstacle_avoidance.py [--seeds 10] [--rounds 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from missions import load_mission
from missions.compile import compile_mission
from planner.collision_guard import GuardParams
from planner.detour import HEAP_PER_CELL, MAX_SIDE, WINDOW_LOOKAHEADS, plan_detour
from planner.run_metrics import compute_metrics
from planner.simulator import simulate

CLUTTERED = Path(__file__).resolve().parents[1] / "missions" / "examples" / "cluttered_transit.json"
CONFIGS = {"neither (baseline)": GuardParams(enabled=False), "guard": GuardParams(detour=False),
           "guard and detours": GuardParams()}


def _search_ms(repeats: int = 300) -> float:
    """Milliseconds per detour search: a 21 m face 20 m ahead across a leg, on a 1 m grid."""
    occ = np.zeros((200, 200))
    emp = np.zeros((200, 200))
    occ[120, 88:109] = 0.9  # the grid's corner at (-100, -100): north 20 m, east -12 to 8 m
    cells = MAX_SIDE * MAX_SIDE
    scratch = (np.zeros(cells, dtype=np.uint8), np.zeros(cells), np.zeros(cells, dtype=np.int64),
               np.zeros(HEAP_PER_CELL * cells), np.zeros(HEAP_PER_CELL * cells, dtype=np.int64))
    half_m = WINDOW_LOOKAHEADS * 8.0

    def search() -> None:
        plan_detour(occ, emp, -100.0, -100.0, 1.0, 0.4, 0.0, 0.0, 400.0, 0.0, 3.0, half_m, 24.0, 0.0,
                    *scratch)

    search()
    started = time.perf_counter()
    for _ in range(repeats):
        search()
    return (time.perf_counter() - started) / repeats * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    base = compile_mission(load_mission(CLUTTERED), planner_kind="fixed_fuzzy")
    scenarios = {name: dataclasses.replace(base, planner=dataclasses.replace(base.planner, guard=guard))
                 for name, guard in CONFIGS.items()}
    for scenario in scenarios.values():  # compile / load the kernels
        simulate(scenario, rngs=[np.random.default_rng(0)], record_pings=False)
    rates: dict[str, list[float]] = {name: [] for name in scenarios}
    outcome: dict[str, tuple[int, float]] = {}
    for _ in range(args.rounds):
        for name, scenario in scenarios.items():
            started = time.perf_counter()
            result = simulate(scenario, rngs=[np.random.default_rng(s) for s in range(args.seeds)],
                              record_pings=False)
            elapsed = time.perf_counter() - started
            metrics = [compute_metrics(result, b) for b in range(args.seeds)]
            steps = sum(round(m["duration_s"] / scenario.sim.dt_s) for m in metrics)
            rates[name].append(steps / elapsed)
            outcome[name] = (sum(int(m["collisions"]) for m in metrics),
                             float(np.median([m["duration_s"] for m in metrics])))
    print(f"Cluttered transit, fixed_fuzzy, {args.seeds} seeds as one batch on two threads, "
          f"{args.rounds} rounds interleaved")
    baseline = float(np.median(rates["neither (baseline)"]))
    print(f"{'configuration':22s} {'steps/s':>9s} {'vs baseline':>12s} {'collisions':>11s} {'median s':>9s}")
    for name, values in rates.items():
        median = float(np.median(values))
        collisions, duration = outcome[name]
        print(f"{name:22s} {median:9.0f} {median / baseline:11.2f}x {collisions:11d} {duration:9.1f}")
    print(f"one detour search (80 x 80 m window, 1 m cells): {_search_ms():.3f} ms")


if __name__ == "__main__":
    main()

"""Paper-scale rule optimisation: batched candidates vs the same job evaluated candidate by candidate.

The job is issue 3's: ACO-PSO with 60 candidates per iteration on the canal example, one episode
(the full mission) per candidate. By default it times ``--iterations`` (5) batched iterations and
one unbatched iteration (60 single-vehicle runs) and extrapolates both to 150 iterations (9000
episodes); ``--full`` runs all 150 batched iterations instead.

    .venv/bin/python bench/optimise.py [--iterations N] [--full]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from missions import load_mission
from missions.compile import compile_mission
from planner.fitness import episode_fitness
from planner.optimise import AcoPsoParams, minimise
from planner.rule_encoding import RuleEncoding
from planner.rule_optimisation import rule_cost
from planner.run_metrics import compute_metrics
from planner.simulator import simulate

CANAL = Path(__file__).resolve().parents[1] / "missions" / "examples" / "canal_wall_following.json"
PAPER_ITERATIONS = 150
POPULATION = 60


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--full", action="store_true")
    args = parser.parse_args()
    iterations = PAPER_ITERATIONS if args.full else max(args.iterations, 2)

    scenario = compile_mission(load_mission(CANAL), planner_kind="fixed_fuzzy")
    encoding = RuleEncoding.default()
    cost = rule_cost(scenario, encoding, seeds=(0,))
    rng = np.random.default_rng(0)
    box = encoding.bounds()
    cost(rng.uniform(box[:, 0], box[:, 1], (2, box.shape[0])))  # compile / load kernels

    started = time.perf_counter()
    result = minimise(cost, box, method="aco_pso", params=AcoPsoParams(population=POPULATION),
                      iterations=iterations, rng=np.random.default_rng(1))
    batched_s = time.perf_counter() - started
    per_iteration_batched = batched_s / iterations

    candidates = rng.uniform(box[:, 0], box[:, 1], (POPULATION, box.shape[0]))
    started = time.perf_counter()
    for vector in candidates:  # the same job, one candidate at a time
        run = simulate(scenario, rngs=[np.random.default_rng(0)], rules=[encoding.decode(vector)],
                       record_pings=False)
        episode_fitness(scenario.task, compute_metrics(run, 0, with_grid=False),
                        scenario.vehicle.cruise_speed_mps)
    per_iteration_unbatched = time.perf_counter() - started

    print("Rule optimisation, canal example, ACO-PSO, 60 candidates x 1 episode per iteration")
    print(f"machine: {os.cpu_count()} cores; best fitness after {result.evaluations} evaluations: "
          f"{result.cost:.3f}")
    print(f"{'figure':<46}{'batched':>12}{'unbatched':>12}{'ratio':>8}")
    print(f"{'one iteration (60 episodes), s':<46}{per_iteration_batched:>12.2f}"
          f"{per_iteration_unbatched:>12.2f}{per_iteration_unbatched / per_iteration_batched:>7.1f}x")
    label = "150 iterations (9000 episodes), s" + ("" if args.full else " (extrapolated)")
    full_batched = batched_s if args.full else per_iteration_batched * PAPER_ITERATIONS
    print(f"{label:<46}{full_batched:>12.0f}{per_iteration_unbatched * PAPER_ITERATIONS:>12.0f}")
    print(f"measured: {iterations} batched iterations in {batched_s:.1f} s; 1 unbatched iteration")


if __name__ == "__main__":
    main()

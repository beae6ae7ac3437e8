"""Paper-scale rule optimisation: batched candidates vs the same job evaluated candidate by candidate.

The job is issue 3's: ACO-PSO with 60 candidates per iteration on the canal example, one episode
(the full mission) per candidate. By default it times ``--iterations`` (5) batched iterations and
extrapolates to 150 iterations (9000 episodes); ``--full`` runs all 150. The first, middle and last
iterations' candidates are then flown again one simulate call each (the unbatched evaluation of
the same work), which gives the batched/unbatched ratio on identical candidates.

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
    batched_cost = rule_cost(scenario, encoding, seeds=(0,))
    box = encoding.bounds()
    rng = np.random.default_rng(0)
    batched_cost(rng.uniform(box[:, 0], box[:, 1], (2, box.shape[0])))  # compile / load kernels
    sampled = {0, iterations // 2, iterations - 1}  # iterations whose candidates also fly one by one
    populations: dict[int, tuple[np.ndarray, float]] = {}

    def cost(population: np.ndarray) -> np.ndarray:
        started = time.perf_counter()
        values = batched_cost(population)
        k = len(timings)
        timings.append(time.perf_counter() - started)
        if k in sampled:
            populations[k] = (population.copy(), timings[-1])
        return values

    timings: list[float] = []
    cpu_before = _cpu_jiffies()
    started = time.perf_counter()
    result = minimise(cost, box, method="aco_pso", params=AcoPsoParams(population=POPULATION),
                      iterations=iterations, rng=np.random.default_rng(1))
    batched_s = time.perf_counter() - started
    host = _host_share(cpu_before, _cpu_jiffies())
    per_iteration_batched = batched_s / iterations

    unbatched = []
    same_batched = []
    for population, batch_s in populations.values():
        started = time.perf_counter()
        for vector in population:  # the same candidates, one simulate call each
            run = simulate(scenario, rngs=[np.random.default_rng(0)], rules=[encoding.decode(vector)],
                           record_pings=False)
            episode_fitness(scenario.task, compute_metrics(run, 0, with_grid=False),
                            scenario.vehicle.cruise_speed_mps)
        unbatched.append(time.perf_counter() - started)
        same_batched.append(batch_s)
    per_iteration_unbatched = float(np.mean(unbatched))
    ratio = float(np.sum(unbatched) / np.sum(same_batched))

    print("Rule optimisation, canal example, ACO-PSO, 60 candidates x 1 episode per iteration")
    print(f"machine: {os.cpu_count()} cores; best fitness after {result.evaluations} evaluations: "
          f"{result.cost:.3f}")
    print(f"{'figure':<50}{'batched':>10}{'unbatched':>11}{'ratio':>8}")
    print(f"{'one iteration (60 episodes), s':<50}{per_iteration_batched:>10.2f}"
          f"{per_iteration_unbatched:>11.2f}{ratio:>7.1f}x")
    label = "150 iterations (9000 episodes), s" + ("" if args.full else " (extrapolated)")
    full_batched = batched_s if args.full else per_iteration_batched * PAPER_ITERATIONS
    print(f"{label:<50}{full_batched:>10.0f}{ratio * full_batched:>11.0f}")
    print(f"measured: {iterations} batched iterations in {batched_s:.1f} s (slowest iteration "
          f"{max(timings):.2f} s, fastest {min(timings):.2f} s); iterations {sorted(populations)} flown "
          f"again one candidate at a time ({sum(unbatched):.1f} s vs {sum(same_batched):.1f} s batched: "
          f"the ratio); unbatched total = ratio x batched total")
    median_s = float(np.median(timings))
    print(f"host: the median iteration took {median_s:.2f} s ({median_s * PAPER_ITERATIONS:.0f} s at that "
          f"pace); {host}")


def _cpu_jiffies() -> list[int] | None:
    """The machine's cumulative CPU time by state (``/proc/stat``: user nice system idle iowait irq
    softirq steal ...), or None where there is no such file."""
    try:
        with open("/proc/stat") as stat:
            return [int(v) for v in stat.readline().split()[1:]]
    except (OSError, ValueError):
        return None


def _host_share(before: list[int] | None, after: list[int] | None) -> str:
    """What the hypervisor took during the run (the steal column): the run's figures depend on it."""
    if before is None or after is None or len(before) < 8:
        return "steal time unknown"
    delta = [a - b for a, b in zip(after, before, strict=True)]
    total = sum(delta[:8])
    return f"steal {100.0 * delta[7] / max(total, 1):.1f} % of CPU time during the batched run"


if __name__ == "__main__":
    main()

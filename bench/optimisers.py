"""The optimisers on standard functions beside two outside ones, at one budget: docs/RESULTS.md section 6.

Budget 60 x 150 = 9000 evaluations, the optimum shifted off the box centre by 0.17 of the half-width,
median of 5 seeds: our PSO, ACO-PSO and ACO_R; pyswarms' GlobalBestPSO with the same constants
(w = chi = 0.7298, c1 = c2 = 1.49618); scipy's differential evolution best1bin with polishing off and
the same evaluation budget.

    .venv/bin/python bench/optimisers.py          # prints the tables (~3 min on 2 cores)
    .venv/bin/python bench/optimisers.py --doc    # and writes them into docs/RESULTS.md
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyswarms
from scipy.optimize import differential_evolution

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.doc_table import write_seeded_table  # noqa: E402
from planner.optimise import AcoParams, AcoPsoParams, PsoParams, minimise  # noqa: E402

Function = Callable[[np.ndarray], np.ndarray]
DOC = Path(__file__).resolve().parents[1] / "docs" / "RESULTS.md"
BEGIN, END = "<!-- bench/optimisers.py begin -->", "<!-- bench/optimisers.py end -->"
SEEDS = range(5)
POPULATION, ITERATIONS = 60, 150


def sphere(x: np.ndarray) -> np.ndarray:
    return np.sum(x**2, axis=1)


def rosenbrock(x: np.ndarray) -> np.ndarray:
    return np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=1)


def rastrigin(x: np.ndarray) -> np.ndarray:
    return 10.0 * x.shape[1] + np.sum(x**2 - 10.0 * np.cos(2.0 * np.pi * x), axis=1)


def ackley(x: np.ndarray) -> np.ndarray:
    n = x.shape[1]
    return (-20.0 * np.exp(-0.2 * np.sqrt(np.sum(x**2, axis=1) / n))
            - np.exp(np.sum(np.cos(2.0 * np.pi * x), axis=1) / n) + 20.0 + math.e)


FUNCTIONS: dict[str, tuple[Function, float]] = {
    "Sphere": (sphere, 100.0), "Rosenbrock": (rosenbrock, 30.0), "Rastrigin": (rastrigin, 5.12),
    "Ackley": (ackley, 32.768)}
OURS = {"PSO (ours)": ("pso", PsoParams()), "PSO, eq 15 as printed": ("pso", PsoParams(constants="paper")),
        "ACO-PSO": ("aco_pso", AcoPsoParams()),
        "ACO-PSO, eq 15 as printed": ("aco_pso", AcoPsoParams(constants="paper")),
        "ACO_R (Socha)": ("aco", AcoParams())}


def _shifted(f: Function, bound: float) -> Function:
    shift = 0.17 * bound
    return lambda x: f(np.atleast_2d(x) - shift)


def run_ours(method: str, params: object, f: Function, bound: float, dim: int, seed: int) -> float:
    return minimise(f, [[-bound, bound]] * dim, method=method, params=params,  # type: ignore[arg-type]
                    iterations=ITERATIONS, rng=np.random.default_rng(seed)).cost


def run_pyswarms(f: Function, bound: float, dim: int, seed: int) -> float:
    np.random.seed(seed)  # noqa: NPY002 - pyswarms has no Generator argument: its global stream, seeded
    swarm = pyswarms.single.GlobalBestPSO(
        n_particles=POPULATION, dimensions=dim, options={"c1": 1.49618, "c2": 1.49618, "w": 0.7298},
        bounds=(np.full(dim, -bound), np.full(dim, bound)))
    cost, _ = swarm.optimize(f, iters=ITERATIONS, verbose=False)
    return float(cost)


def run_de(f: Function, bound: float, dim: int, seed: int) -> float:
    # popsize is per dimension; maxiter so that (maxiter + 1) * popsize * dim ~ 9000 evaluations
    popsize = max(1, POPULATION // dim)
    maxiter = POPULATION * ITERATIONS // (popsize * dim) - 1
    result = differential_evolution(lambda x: float(f(x[None, :])[0]), [(-bound, bound)] * dim,
                                    strategy="best1bin", popsize=popsize, maxiter=maxiter, polish=False,
                                    tol=0.0, rng=np.random.default_rng(seed))
    return float(result.fun)


def table(dim: int) -> list[str]:
    columns = [*OURS, "pyswarms", "DE"]
    lines = [f"| D = {dim} | " + " | ".join(columns) + " |", "|---" * (len(columns) + 1) + "|"]
    for name, (f, bound) in FUNCTIONS.items():
        g = _shifted(f, bound)
        cells = []
        for method, params in OURS.values():
            cells.append(np.median([run_ours(method, params, g, bound, dim, s) for s in SEEDS]))
        cells.append(np.median([run_pyswarms(g, bound, dim, s) for s in SEEDS]))
        cells.append(np.median([run_de(g, bound, dim, s) for s in SEEDS]))
        lines.append(f"| {name} | " + " | ".join(f"{c:.2g}" for c in cells) + " |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--doc", action="store_true", help="write the tables into docs/RESULTS.md")
    args = parser.parse_args()
    lines = [*table(10), "", *table(30)]
    print("\n".join(lines))  # noqa: T201 (a benchmark prints its figures)
    if args.doc:
        write_seeded_table(DOC, BEGIN, END, "bench/optimisers.py", SEEDS, lines)


if __name__ == "__main__":
    main()

"""The front door: ``minimise(cost, bounds, *, method, params, iterations, rng, callback, state)``.

Every iteration evaluates exactly ``population`` candidates in one call of the vectorised cost
``(S, N) -> (S,)``; iteration 0 samples the box uniformly. The result carries the best vector, the
best-so-far cost after every evaluation, and the evaluation count. ``callback(progress)`` sees each
iteration and stops the run by returning False; ``state`` (in the result, and in each progress)
resumes a run exactly where it stopped, random stream included.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.errors import PlannerError
from planner.optimise.aco import AcoParams, rank_weights, sample_ants, spread
from planner.optimise.hybrid import AcoPsoParams, ant_count, elite_count
from planner.optimise.pso import PsoParams, pso_velocity_step

__all__ = ["minimise", "OptimiseResult", "OptimiseState", "OptimiseProgress", "METHODS"]

METHODS = ("aco_pso", "pso", "aco")
Method = Literal["aco_pso", "pso", "aco"]
Cost = Callable[[NDArray[np.float64]], ArrayLike]


@dataclass
class OptimiseState:
    """Everything needed to resume: swarm, archive, pheromone, history and the random stream."""

    method: str
    iteration: int
    iterations: int
    evaluations: int
    rng_state: dict[str, Any]
    arrays: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    history: list[float] = field(default_factory=list)


@dataclass(frozen=True)
class OptimiseProgress:
    """What the callback sees after each iteration."""

    iteration: int
    iterations: int
    evaluations: int
    best_cost: float
    state: OptimiseState


@dataclass(frozen=True)
class OptimiseResult:
    """``x (N,)`` best vector, ``cost`` its cost, ``history (evaluations,)`` best so far."""

    x: NDArray[np.float64]
    cost: float
    evaluations: int
    iterations: int
    history: NDArray[np.float64]
    success: bool
    message: str
    state: OptimiseState


def _evaluate(cost: Cost, x: NDArray[np.float64]) -> NDArray[np.float64]:
    values = np.asarray(cost(np.ascontiguousarray(x)), dtype=np.float64).reshape(-1)
    if values.shape[0] != x.shape[0]:
        raise PlannerError(f"cost returned {values.shape[0]} values for {x.shape[0]} candidates")
    return np.where(np.isnan(values), np.inf, values)


def _population(method: str, params: Any) -> int:
    return int(params.population if method != "aco" else params.ants)


def _merge_archive(arrays: dict[str, NDArray[np.float64]], x: NDArray[np.float64], f: NDArray[np.float64],
                   size: int) -> None:
    """Keep the ``size`` best of the archive and ``x``; a solution's pheromone (ACO-PSO) goes with it,
    a new one starts with none."""
    allx = np.concatenate([arrays["archive"], x]) if "archive" in arrays else x
    allf = np.concatenate([arrays["archive_cost"], f]) if "archive_cost" in arrays else f
    order = np.argsort(allf, kind="stable")[:size]
    arrays["archive"] = allx[order]
    arrays["archive_cost"] = allf[order]
    if "pheromone" in arrays:
        kept = arrays["pheromone"][: allx.shape[0] - x.shape[0]]
        arrays["pheromone"] = np.concatenate([kept, np.zeros(x.shape[0])])[order]


def _initial(method: str, params: Any, x: NDArray[np.float64], f: NDArray[np.float64],
             arrays: dict[str, NDArray[np.float64]]) -> None:
    if method in ("pso", "aco_pso"):
        arrays["x"] = x.copy()
        arrays["v"] = np.zeros_like(x)
        arrays["personal"] = x.copy()
        arrays["personal_cost"] = f.copy()
    if method == "aco":
        _merge_archive(arrays, x, f, params.archive_size)
    if method == "aco_pso":
        arrays["pheromone"] = np.zeros(0)  # per archived solution, kept in step by _merge_archive
        _merge_archive(arrays, x, f, params.population)


def _step(method: str, params: Any, cost: Cost, arrays: dict[str, NDArray[np.float64]], iteration: int,
          iterations: int, lo: NDArray[np.float64], hi: NDArray[np.float64],
          rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One iteration; returns the candidates evaluated and their costs (in evaluation order)."""
    if method == "pso":
        best = arrays["personal"][int(np.argmin(arrays["personal_cost"]))]
        x, v = pso_velocity_step(arrays["x"], arrays["v"], arrays["personal"], best, lo, hi, params, rng)
        f = _evaluate(cost, x)
        better = f < arrays["personal_cost"]
        arrays["personal"][better] = x[better]
        arrays["personal_cost"][better] = f[better]
        arrays["x"], arrays["v"] = x, v
        return x, f
    if method == "aco":
        k = arrays["archive"].shape[0]
        w = rank_weights(k, params.q)
        x = sample_ants(arrays["archive"], w / w.sum(), params.ants, params.xi,
                        params.guide == "per_dimension", lo, hi, rng)
        f = _evaluate(cost, x)
        _merge_archive(arrays, x, f, params.archive_size)
        return x, f
    # aco_pso
    n_ants = ant_count(params, iteration, iterations)
    n_particles = params.population - n_ants
    keep = np.argsort(arrays["personal_cost"], kind="stable")[:n_particles]
    for name in ("x", "v", "personal", "personal_cost"):
        arrays[name] = arrays[name][keep]
    archive = arrays["archive"]
    best = archive[0]
    xp, vp = pso_velocity_step(arrays["x"], arrays["v"], arrays["personal"], best, lo, hi, params, rng)
    k = archive.shape[0]
    # eq 17 on each archived solution: its pheromone evaporates by rho and gains its rank's weight,
    # so a solution that stays among the best gathers more than one just found at the same rank
    tau = params.rho * arrays["pheromone"] + rank_weights(k, params.q)
    arrays["pheromone"] = tau
    elite = elite_count(n_ants, iteration, iterations, k)  # eq 18
    if n_ants > 0:
        p = tau[:elite] / tau[:elite].sum()
        means = archive[rng.choice(elite, size=n_ants, p=p)]
        sigma = spread(archive, means, params.zeta)  # eq 19
        xa = means + sigma * rng.standard_normal(means.shape)
        xa = xa + params.refine * rng.random(xa.shape) * (best[None, :] - xa)  # eq 20
        xa = np.clip(xa, lo, hi)
    else:
        xa = np.zeros((0, lo.shape[0]))
    x = np.concatenate([xp, xa])
    f = _evaluate(cost, x)
    fp = f[:n_particles]
    better = fp < arrays["personal_cost"]
    arrays["personal"][better] = xp[better]
    arrays["personal_cost"][better] = fp[better]
    arrays["x"], arrays["v"] = xp, vp
    _merge_archive(arrays, x, f, params.population)
    return x, f


def _default_params(method: str) -> Any:
    return {"pso": PsoParams(), "aco": AcoParams(), "aco_pso": AcoPsoParams()}[method]


def minimise(cost: Cost, bounds: ArrayLike, *, method: Method = "aco_pso", params: Any = None,
             iterations: int = 150, rng: np.random.Generator | None = None,
             callback: Callable[[OptimiseProgress], bool | None] | None = None,
             state: OptimiseState | None = None, initial: ArrayLike | None = None) -> OptimiseResult:
    """Minimise ``cost`` over the box ``bounds (N, 2)`` with exactly ``population * iterations``
    evaluations (``params.population``; ACO_R: ``params.ants``).

    Args:
        cost: vectorised objective, ``(S, N) -> (S,)``; NaN counts as +inf.
        method: ``aco_pso`` (the paper's hybrid), ``pso`` (constriction PSO) or ``aco`` (ACO_R).
        params: ``AcoPsoParams`` / ``PsoParams`` / ``AcoParams`` (defaults: population 60).
        rng: the random stream (required unless resuming from ``state``).
        callback: called after every iteration; return False to stop (the result says so).
        state: resume a stopped run (same method; params must be the same).
        initial: candidates ``(M, N)`` (``M <= population``, inside the box) that take the first rows
            of iteration 0 instead of uniform samples (e.g. a hand-made solution to improve on).
    """
    if method not in METHODS:
        raise PlannerError(f"optimise method must be one of {', '.join(METHODS)}")
    params = params if params is not None else _default_params(method)
    box = np.asarray(bounds, dtype=np.float64)
    if box.ndim != 2 or box.shape[1] != 2 or box.shape[0] < 1 or np.any(~np.isfinite(box)) \
            or np.any(box[:, 1] <= box[:, 0]):
        raise PlannerError("bounds must be (N, 2) finite [low, high] rows with low < high")
    if iterations < 1:
        raise PlannerError("iterations must be >= 1")
    lo, hi = box[:, 0], box[:, 1]
    population = _population(method, params)
    if state is None:
        if rng is None:
            raise PlannerError("minimise needs rng (a numpy Generator) or a state to resume")
        state = OptimiseState(method, 0, iterations, 0, dict(copy.deepcopy(rng.bit_generator.state)))
    elif state.method != method:
        raise PlannerError(f"state is from method {state.method!r}, not {method!r}")
    else:
        state = copy.deepcopy(state)
        iterations = state.iterations
    stream = np.random.Generator(np.random.PCG64())
    stream.bit_generator.state = copy.deepcopy(state.rng_state)
    message = f"budget of {population * iterations} evaluations used"
    success = True
    while state.iteration < iterations:
        if state.iteration == 0:
            x = lo + (hi - lo) * stream.random((population, lo.shape[0]))
            if initial is not None:
                seeds = np.atleast_2d(np.asarray(initial, dtype=np.float64))
                if seeds.shape[1] != lo.shape[0] or seeds.shape[0] > population:
                    raise PlannerError("initial must be (M <= population, N) candidates")
                x[: seeds.shape[0]] = np.clip(seeds, lo, hi)
            f = _evaluate(cost, x)
            _initial(method, params, x, f, state.arrays)
        else:
            _, f = _step(method, params, cost, state.arrays, state.iteration, iterations, lo, hi, stream)
        start = state.history[-1] if state.history else np.inf
        state.history.extend(np.minimum.accumulate(np.concatenate([[start], f]))[1:].tolist())
        state.evaluations += f.shape[0]
        state.iteration += 1
        state.rng_state = dict(copy.deepcopy(stream.bit_generator.state))
        _remember_best(state, method)
        if callback is not None:
            progress = OptimiseProgress(state.iteration, iterations, state.evaluations, state.history[-1],
                                        copy.deepcopy(state))
            if callback(progress) is False and state.iteration < iterations:
                success = False
                message = f"stopped by the callback after {state.evaluations} evaluations"
                break
    best_x = state.arrays["best_x"]
    return OptimiseResult(x=best_x.copy(), cost=float(state.arrays["best_cost"][0]),
                          evaluations=state.evaluations, iterations=state.iteration,
                          history=np.asarray(state.history), success=success, message=message,
                          state=state)


def _remember_best(state: OptimiseState, method: str) -> None:
    arrays = state.arrays
    if method in ("aco", "aco_pso"):
        candidate, candidate_cost = arrays["archive"][0], arrays["archive_cost"][0]
    else:
        i = int(np.argmin(arrays["personal_cost"]))
        candidate, candidate_cost = arrays["personal"][i], arrays["personal_cost"][i]
    if "best_cost" not in arrays or candidate_cost < arrays["best_cost"][0]:
        arrays["best_x"] = candidate.copy()
        arrays["best_cost"] = np.array([candidate_cost])

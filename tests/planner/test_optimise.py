"""The minimisers: exact budgets, determinism, resume, and quality on standard functions against
the reference figures of NOTES section 2 (60 x 150 = 9000 evaluations; median of seeds)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.errors import PlannerError
from planner.optimise import AcoParams, AcoPsoParams, PsoParams, constriction_factor, minimise
from planner.optimise.aco import rank_weights
from planner.optimise.hybrid import ant_count, elite_count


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


FUNCTIONS = {"sphere": (sphere, 100.0), "rosenbrock": (rosenbrock, 30.0), "rastrigin": (rastrigin, 5.12),
             "ackley": (ackley, 32.768)}
# NOTES 2, D = 10: PSO (pyswarms, w .7298 c 1.49618) and ACO_R with Socha's q = 1e-4, xi = .85
REFERENCE_D10 = {
    ("pso", "sphere"): 5.1e-05, ("pso", "rosenbrock"): 7.1, ("pso", "rastrigin"): 8.8,
    ("pso", "ackley"): 2.4e-03,
    ("aco", "sphere"): 2.0e-09, ("aco", "rosenbrock"): 7.6, ("aco", "rastrigin"): 35.0,
    ("aco", "ackley"): 2.3e-05,
}
METHOD_PARAMS = {"pso": PsoParams(), "aco": AcoParams(), "aco_pso": AcoPsoParams()}


def _median_cost(function: str, method: str, dim: int = 10, seeds: int = 5, shift: float = 0.0) -> float:
    f, bound = FUNCTIONS[function]
    costs = [minimise(lambda x: f(x - shift), [[-bound, bound]] * dim, method=method,
                      params=METHOD_PARAMS[method], iterations=150, rng=np.random.default_rng(s)).cost
             for s in range(seeds)]
    return float(np.median(costs))


@pytest.mark.parametrize(("method", "function"), sorted(REFERENCE_D10))
def test_within_an_order_of_magnitude_of_the_reference(method: str, function: str) -> None:
    assert _median_cost(function, method) <= 10.0 * REFERENCE_D10[(method, function)]


@pytest.mark.parametrize("method", ["pso", "aco", "aco_pso"])
def test_no_leakage_from_the_box_centre(method: str) -> None:
    """Far better than the reference could be the optimum sitting at the box centre: shift it."""
    centred = _median_cost("sphere", method, seeds=3)
    shifted = _median_cost("sphere", method, seeds=3, shift=37.0)
    assert shifted <= 1e-2
    assert math.log10(max(shifted, 1e-300)) <= math.log10(max(centred, 1e-300)) + 3.0


@pytest.mark.parametrize("method", ["pso", "aco", "aco_pso"])
def test_hybrid_and_baselines_beat_random_search_at_d30(method: str) -> None:
    best_random = float(sphere(np.random.default_rng(0).uniform(-100, 100, (9000, 30))).min())
    assert _median_cost("sphere", method, dim=30, seeds=3) < 0.1 * best_random


@pytest.mark.parametrize("method", ["pso", "aco", "aco_pso"])
def test_budget_is_exact_and_bounds_hold(method: str) -> None:
    calls: list[int] = []
    lo, hi = -3.0, 5.0

    def cost(x: np.ndarray) -> np.ndarray:
        assert np.all(x >= lo) and np.all(x <= hi)
        calls.append(x.shape[0])
        return sphere(x)

    result = minimise(cost, [[lo, hi]] * 7, method=method, params=METHOD_PARAMS[method], iterations=40,
                      rng=np.random.default_rng(1))
    assert calls == [60] * 40
    assert result.evaluations == 2400 == result.history.shape[0]
    assert np.all(np.diff(result.history) <= 0.0)
    assert result.cost == result.history[-1] == pytest.approx(float(sphere(result.x[None, :])[0]))
    assert result.success


@pytest.mark.parametrize("method", ["pso", "aco", "aco_pso"])
def test_same_seed_same_run_and_resume_is_seamless(method: str) -> None:
    bounds = [[-5.0, 5.0]] * 6
    params = METHOD_PARAMS[method]
    full = minimise(rastrigin, bounds, method=method, params=params, iterations=30,
                    rng=np.random.default_rng(9))
    again = minimise(rastrigin, bounds, method=method, params=params, iterations=30,
                     rng=np.random.default_rng(9))
    np.testing.assert_array_equal(full.history, again.history)

    stopped = minimise(rastrigin, bounds, method=method, params=params, iterations=30,
                       rng=np.random.default_rng(9), callback=lambda p: p.iteration < 12)
    assert not stopped.success and stopped.evaluations == 12 * 60
    resumed = minimise(rastrigin, bounds, method=method, params=params, state=stopped.state)
    np.testing.assert_array_equal(resumed.history, full.history)
    np.testing.assert_array_equal(resumed.x, full.x)


def test_constriction_factor_matches_clerc_kennedy() -> None:
    assert constriction_factor(4.1) == pytest.approx(0.7298, abs=1e-4)
    # the paper's chi = 0.7 corresponds to phi ~ 4.128
    assert constriction_factor(4.128) == pytest.approx(0.70, abs=2e-3)
    with pytest.raises(PlannerError):
        constriction_factor(4.0)


def test_rank_weights_are_socha_gaussians() -> None:
    w = rank_weights(50, 0.1)
    assert w[0] == pytest.approx(1.0 / (0.1 * 50 * math.sqrt(2.0 * math.pi)))
    assert w[5] / w[0] == pytest.approx(math.exp(-25.0 / (2.0 * 0.01 * 2500.0)))
    assert np.all(np.diff(w) < 0.0)


@pytest.mark.parametrize(("iteration", "ants"), [(0, 10), (75, 30), (149, 49), (150, 50)])
def test_ant_count_rises_linearly_per_eq_14(iteration: int, ants: int) -> None:
    assert ant_count(AcoPsoParams(), iteration, 150) == ants


def test_elite_grows_per_eq_18() -> None:
    assert elite_count(10, 0, 150, 60) == 1
    assert elite_count(30, 75, 150, 60) == 15
    assert elite_count(50, 150, 150, 60) == 50


@pytest.mark.parametrize("kwargs", [
    {"bounds": [[1.0, 0.0]]}, {"bounds": [[0.0, math.inf]]}, {"bounds": [0.0, 1.0]},
    {"iterations": 0}, {"method": "ga"},
])
def test_bad_arguments_are_clear_errors(kwargs: dict) -> None:
    args = {"bounds": [[0.0, 1.0]], "iterations": 2, "method": "pso"} | kwargs
    with pytest.raises(PlannerError):
        minimise(sphere, args.pop("bounds"), rng=np.random.default_rng(0), **args)


def test_cost_of_wrong_shape_is_a_clear_error() -> None:
    with pytest.raises(PlannerError, match="cost returned"):
        minimise(lambda x: np.zeros(x.shape[0] + 1), [[0.0, 1.0]] * 2, method="pso", iterations=2,
                 rng=np.random.default_rng(0))


def test_initial_candidates_open_the_first_population() -> None:
    seen: list[np.ndarray] = []

    def cost(x: np.ndarray) -> np.ndarray:
        seen.append(x.copy())
        return sphere(x)

    start = np.array([[0.5, -0.25, 0.125]])
    result = minimise(cost, [[-1.0, 1.0]] * 3, method="aco_pso", iterations=3, initial=start,
                      rng=np.random.default_rng(0))
    np.testing.assert_array_equal(seen[0][0], start[0])
    assert result.history[0] == pytest.approx(float(sphere(start)[0]))
    with pytest.raises(PlannerError, match="initial"):
        minimise(sphere, [[-1.0, 1.0]] * 3, method="pso", iterations=2, initial=np.zeros((1, 2)),
                 rng=np.random.default_rng(0))


@pytest.mark.parametrize(("method", "function"), [("pso", "rosenbrock"), ("aco_pso", "rosenbrock"),
                                                  ("pso", "rastrigin"), ("aco_pso", "rastrigin")])
def test_beside_scipy_differential_evolution_at_the_same_budget(method: str, function: str) -> None:
    """The oracle in the same run: scipy's DE (best1bin, polish off), 60 evaluations per generation
    (popsize 6 x D 10) for 150 generations = 9000 evaluations, same seeds; ours within 10x."""
    from scipy.optimize import differential_evolution

    f, bound = FUNCTIONS[function]
    dim = 10
    de = []
    for seed in range(3):
        result = differential_evolution(lambda x: float(f(x[None, :])[0]), [(-bound, bound)] * dim,
                                        strategy="best1bin", popsize=6, maxiter=149, tol=0.0, polish=False,
                                        seed=seed, init="random")
        assert result.nfev <= 9000
        de.append(result.fun)
    ours = _median_cost(function, method, dim=dim, seeds=3)
    assert ours <= 10.0 * max(float(np.median(de)), 1e-12)


def _pyswarms_median(function: str, dim: int, seeds: int, shift: float) -> float:
    """pyswarms' GlobalBestPSO (NOTES 2 settings: w .7298, c1 = c2 = 1.49618), 60 particles x 150
    iterations = 9000 evaluations; it draws from numpy's global state, so each seed sets it."""
    import pyswarms

    f, bound = FUNCTIONS[function]
    costs = []
    for seed in range(seeds):
        np.random.seed(seed)  # noqa: NPY002 - pyswarms has no Generator argument
        swarm = pyswarms.single.GlobalBestPSO(
            n_particles=60, dimensions=dim, options={"c1": 1.49618, "c2": 1.49618, "w": 0.7298},
            bounds=(np.full(dim, -bound), np.full(dim, bound)))
        cost, _ = swarm.optimize(lambda x: f(x - shift), iters=150, verbose=False)
        assert len(swarm.cost_history) == 150
        costs.append(cost)
    return float(np.median(costs))


ORACLE_CASES = [(method, function, dim) for method in ("pso", "aco_pso", "aco")
                for function, dim in (("sphere", 10), ("rosenbrock", 10), ("rastrigin", 10), ("ackley", 10),
                                      ("rastrigin", 30), ("ackley", 30))
                if (method, function, dim) != ("aco_pso", "ackley", 10)]  # see the test after this one


@pytest.mark.parametrize(("method", "function", "dim"), ORACLE_CASES)
def test_beside_pyswarms_at_the_same_budget(method: str, function: str, dim: int) -> None:
    """The PSO oracle in the same run, same budget and seeds, optimum shifted off the box centre:
    ours no worse than 10x pyswarms' median. Our PSO is the same algorithm (constriction form), so
    it must also not be far better (more than 100x would mean leakage, not skill)."""
    shift = 0.17 * FUNCTIONS[function][1]
    theirs = _pyswarms_median(function, dim, seeds=3, shift=shift)
    ours = _median_cost(function, method, dim=dim, seeds=3, shift=shift)
    assert ours <= 10.0 * max(theirs, 1e-12)
    if method == "pso":
        assert ours >= theirs / 100.0


def test_hybrid_converges_early_on_ackley_d10_beside_pyswarms() -> None:
    """A measured weakness, kept visible: the hybrid as printed (elite of one at the start, eq 18,
    and refinement towards the best, eq 20) settles in one of Ackley's first local minima (1.155)
    on some seeds at D = 10 (2 of these 8), where pyswarms reaches ~3e-3 on every seed. Its
    good seeds are as good as pyswarms, and it never ends worse than those minima."""
    f, bound = FUNCTIONS["ackley"]
    shift = 0.17 * bound
    theirs = _pyswarms_median("ackley", 10, seeds=3, shift=shift)
    ours = [minimise(lambda x: f(x - shift), [[-bound, bound]] * 10, method="aco_pso", params=AcoPsoParams(),
                     iterations=150, rng=np.random.default_rng(s)).cost for s in range(8)]
    assert min(ours) <= 10.0 * theirs
    assert max(ours) < 1.7
    assert sum(c > 1.0 for c in ours) >= 2  # the weakness itself: a fix changes this and docs/RESULTS.md


def test_eq17_pheromone_gathers_on_each_solution_as_it_stays_among_the_best() -> None:
    """Eq 17, tau <- rho tau + dtau, on each archived solution: when no later candidate beats the
    first population, each keeps its rank and after k iterations holds w_r (1 - rho^k) / (1 - rho)
    (a geometric sum of its rank weight). It used to live on ranks, where the same sum for every
    rank made the ants' choice tau / sum(tau) independent of rho."""
    calls = {"n": 0}

    def first_population_best(x: np.ndarray) -> np.ndarray:
        calls["n"] += 1
        return np.sum(x**2, axis=1) if calls["n"] == 1 else np.full(x.shape[0], 1e9)

    params = AcoPsoParams(population=12, ants_start=2, ants_end=8, rho=0.7)
    k = 5
    result = minimise(first_population_best, [[-1.0, 1.0]] * 3, method="aco_pso", params=params,
                      iterations=k + 1, rng=np.random.default_rng(3))
    tau = result.state.arrays["pheromone"]
    expected = rank_weights(12, params.q) * (1.0 - params.rho**k) / (1.0 - params.rho)
    np.testing.assert_allclose(tau, expected, rtol=1e-12)


def test_the_evaporation_rate_changes_the_search() -> None:
    """Same seed, two evaporation rates: the ants draw different elite solutions, so the candidates
    evaluated and the best found differ (they were identical for every rho)."""
    seen: dict[float, list[np.ndarray]] = {}
    results = {}
    for rho in (0.1, 0.95):
        evaluated: list[np.ndarray] = []

        def recorded(x: np.ndarray, store: list[np.ndarray] = evaluated) -> np.ndarray:
            store.append(x.copy())
            return rastrigin(x)

        results[rho] = minimise(recorded, [[-5.12, 5.12]] * 6, method="aco_pso",
                                params=AcoPsoParams(population=24, ants_start=4, ants_end=20, rho=rho),
                                iterations=30, rng=np.random.default_rng(11))
        seen[rho] = evaluated
    np.testing.assert_array_equal(seen[0.1][0], seen[0.95][0])  # the same first population
    assert not np.array_equal(np.concatenate(seen[0.1]), np.concatenate(seen[0.95]))
    assert results[0.1].cost != results[0.95].cost


def test_eq_15_as_printed_constricts_the_velocity_and_cognitive_term_only() -> None:
    """The paper's eq 15: v' = 0.7 (v + k1 r1 (p - x)) + k2 r2 (g - x), k1 = k2 = 1, written out here
    with the same draws; the standard step is Clerc-Kennedy's
    chi (v + phi/2 r1 (p - x) + phi/2 r2 (g - x))."""
    from planner.optimise.pso import pso_velocity_step

    rng = np.random.default_rng(4)
    x, v, personal = rng.uniform(-1, 1, (3, 5, 4))
    best = rng.uniform(-1, 1, 4)
    lo, hi = -10.0 * np.ones(4), 10.0 * np.ones(4)  # wide: no clamp
    draws = np.random.default_rng(9)
    r1, r2 = draws.random(x.shape), draws.random(x.shape)
    x_paper, v_paper = pso_velocity_step(x, v, personal, best, lo, hi, PsoParams(constants="paper"),
                                         np.random.default_rng(9))
    expected = 0.7 * (v + r1 * (personal - x)) + r2 * (best[None, :] - x)
    np.testing.assert_allclose(v_paper, expected, rtol=1e-14)
    np.testing.assert_allclose(x_paper, x + expected, rtol=1e-14)
    _, v_standard = pso_velocity_step(x, v, personal, best, lo, hi, PsoParams(), np.random.default_rng(9))
    chi = constriction_factor(4.1)
    np.testing.assert_allclose(v_standard, chi * (v + 2.05 * r1 * (personal - x) + 2.05 * r2 * (best - x)),
                               rtol=1e-14)
    with pytest.raises(PlannerError, match="constants"):
        PsoParams(constants="textbook")
    with pytest.raises(PlannerError, match="constants"):
        AcoPsoParams(constants="textbook")

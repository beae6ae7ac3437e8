"""Optimise a mission's fuzzy rule base: every candidate of an iteration flown as one batch.

``rule_cost(scenario, encoding, seeds)`` is a vectorised cost ``(S, N) -> (S,)`` for
``planner.optimise.minimise``: candidate ``s`` decodes to a rule base and is flown on every seed in
``seeds`` (common random numbers), all ``S x len(seeds)`` episodes in one ``simulate`` call; its cost
is the mean ``planner.fitness.episode_fitness``, speed matched: each seed's asked speed is the
``carrot`` planner's mean ground speed on it (flown once, when the cost is made). Given several
scenarios (of one task kind), the cost is the mean over them of each one's cost relative to the
hand-written rules' there: one rule set trained for canals with and without obstacles, say.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.fitness import episode_fitness
from planner.fuzzy import FuzzyRules
from planner.optimise import OptimiseProgress, OptimiseResult, OptimiseState, minimise
from planner.rule_encoding import RuleEncoding
from planner.run_metrics import compute_batch_metrics
from planner.scenario import Scenario
from planner.simulator import SimWorkspace, simulate

__all__ = ["rule_cost", "optimise_rules", "optimiser_params", "training_seeds", "PLANNER_OF_METHOD"]

PLANNER_OF_METHOD = {"aco_pso": "aco_pso_fuzzy", "pso": "pso_fuzzy", "aco": "aco_pso_fuzzy"}


Cost = Callable[[NDArray[np.float64]], NDArray[np.float64]]


def rule_cost(scenarios: Scenario | Sequence[Scenario], encoding: RuleEncoding, seeds: Sequence[int],
              clearance_margin_m: float | None = None) -> Cost:
    """The vectorised fitness of rule vectors on one scenario, or, over several of one task kind
    (rules that must serve them all; each is flown as its own batch, on every seed), the mean of
    each mission's fitness relative to the hand-written rules' (``encoding.template``) on it, on the
    same seeds: 1 is as good as the hand-written rules everywhere. Missions differ in how hard they
    are; a plain mean lets the hardest one's larger errors decide the training. ``clearance_margin_m``
    adds ``planner.fitness``'s clearance term with that margin (None: the paper's fitness)."""
    group = [scenarios] if isinstance(scenarios, Scenario) else list(scenarios)
    if not group:
        raise PlannerError("rule optimisation needs at least one mission")
    if len({type(s.task) for s in group}) > 1:
        raise PlannerError("rules are optimised over missions of one task kind")
    costs = [_scenario_cost(s, encoding, seeds, clearance_margin_m) for s in group]
    if len(costs) == 1:
        return costs[0]
    hand_written = encoding.encode(encoding.template)[None, :]
    scales = [float(c(hand_written)[0]) for c in costs]
    for scenario, scale in zip(group, scales, strict=True):
        if not (np.isfinite(scale) and scale > 0.0):
            raise PlannerError(f"mission '{scenario.name}': the hand-written rules' fitness there is "
                               f"{scale}, which cannot scale the others'")

    def cost(population: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.mean([c(population) / scale for c, scale in zip(costs, scales, strict=True)], axis=0)

    return cost


def _scenario_cost(scenario: Scenario, encoding: RuleEncoding, seeds: Sequence[int],
                   clearance_margin_m: float | None) -> Cost:
    """``rule_cost`` of one scenario (flown with a fuzzy planner)."""
    if not seeds:
        raise PlannerError("rule optimisation needs at least one seed per candidate")
    fuzzy = scenario if scenario.planner.is_fuzzy else replace(
        scenario, planner=replace(scenario.planner, kind="fixed_fuzzy"))
    n_seeds = len(seeds)
    asked = _asked_speeds(fuzzy, seeds)
    workspace = SimWorkspace()  # every iteration flies the same batch shape: reuse its memory
    clearance = None if clearance_margin_m is None else (fuzzy.vehicle.safety_radius_m, clearance_margin_m)

    def cost(population: NDArray[np.float64]) -> NDArray[np.float64]:
        rules = encoding.decode_population(population)
        batch_rules = [r for r in rules for _ in range(n_seeds)]
        rngs = [np.random.default_rng(seed) for _ in rules for seed in seeds]
        result = simulate(fuzzy, rngs=rngs, rules=batch_rules, record_pings=False, workspace=workspace)
        cruise = fuzzy.vehicle.cruise_speed_mps
        batch = compute_batch_metrics(result, with_grid=False)
        scores = np.array([episode_fitness(fuzzy.task, m, cruise, asked[k % n_seeds], clearance=clearance)
                           for k, m in enumerate(batch)])
        return scores.reshape(len(rules), n_seeds).mean(axis=1)

    return cost


def _asked_speeds(scenario: Scenario, seeds: Sequence[int]) -> list[float | None]:
    """The speed the mission asks for on each seed: the ``carrot`` planner's mean ground speed there
    (the executive's command with no rule scaling it; ``planner.fitness``)."""
    carrot = replace(scenario, planner=replace(scenario.planner, kind="carrot"))
    result = simulate(carrot, rngs=[np.random.default_rng(seed) for seed in seeds], record_pings=False)
    return [m["mean_speed_mps"] for m in compute_batch_metrics(result, with_grid=False)]


def training_seeds(seed: int, episodes: int) -> list[int]:
    """The episode seeds every candidate of an optimisation with optimiser seed ``seed`` flies."""
    return [int(s) for s in np.random.default_rng(seed).integers(0, 2**32, size=episodes)]


def optimiser_params(method: str, population: int, evaporation: float | None = None,
                     pso_constants: str | None = None) -> object:
    """The optimiser parameters for ``population`` evaluations per iteration (ants rise 1/6 -> 5/6);
    ``evaporation``: ACO-PSO's eq 17 rho (default ``AcoPsoParams.rho``); ``pso_constants``: the
    particles' eq 15 constants, ``standard`` (default) or ``paper`` (as printed;
    ``planner.optimise.pso`` says why the default deviates)."""
    from planner.optimise import AcoParams, AcoPsoParams, PsoParams

    if evaporation is not None and method != "aco_pso":
        raise PlannerError("an evaporation rate (eq 17's rho) is ACO-PSO's alone")
    if pso_constants is not None and method == "aco":
        raise PlannerError("PSO constants are for methods with particles: pso, aco_pso")
    constants = pso_constants or "standard"
    if method == "aco_pso":
        rho = AcoPsoParams.rho if evaporation is None else evaporation
        return AcoPsoParams(population=population, ants_start=population // 6,
                            ants_end=(5 * population) // 6, rho=rho, constants=constants)
    if method == "pso":
        return PsoParams(population=population, constants=constants)
    if method == "aco":
        return AcoParams(archive_size=max(2, (5 * population) // 6), ants=population)
    raise PlannerError("method must be one of aco_pso, pso, aco")


def optimise_rules(scenario: Scenario | Sequence[Scenario], *, method: str = "aco_pso", population: int = 60,
                   iterations: int = 150, seeds: Sequence[int] = (0, 1), rng: np.random.Generator | None,
                   encoding: RuleEncoding | None = None,
                   callback: Callable[[OptimiseProgress], bool | None] | None = None,
                   state: OptimiseState | None = None,
                   trust: float | None = None,
                   evaporation: float | None = None,
                   pso_constants: str | None = None,
                   clearance_margin_m: float | None = None) -> tuple[FuzzyRules, OptimiseResult]:
    """Optimise the rule base of ``scenario`` (or of several: their mean fitness, ``rule_cost``);
    returns the best rules and the optimiser's result.

    ``state`` (from a result or a progress of an earlier call with the same arguments) resumes a
    stopped run exactly; ``rng`` may then be None. ``trust`` limits the search to a region around
    the hand-written rules (``RuleEncoding.bounds``); None searches the whole box. ``evaporation`` is
    ACO-PSO's pheromone persistence rho (eq 17); ``pso_constants`` the particles' eq 15 constants;
    ``clearance_margin_m`` the fitness's clearance term (``planner.fitness``; None: none).
    """
    encoding = encoding or RuleEncoding.default()
    params = optimiser_params(method, population, evaporation, pso_constants)
    # the hand-written rules seed the first population: the paper optimises its preliminary rules
    start = encoding.encode(encoding.template)[None, :]
    cost = rule_cost(scenario, encoding, seeds, clearance_margin_m)
    result = minimise(cost, encoding.bounds(trust), method=method,  # type: ignore[arg-type]
                      params=params, iterations=iterations, rng=rng, callback=callback, initial=start,
                      state=state)
    rules = encoding.decode(result.x, name=f"{method}-optimised")
    return rules, result

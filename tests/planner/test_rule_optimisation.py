"""Rule optimisation flies every candidate on the same seeds, as one batch."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planner.fitness import episode_fitness
from planner.rule_encoding import RuleEncoding
from planner.rule_optimisation import optimise_rules, rule_cost
from planner.run_metrics import compute_metrics
from planner.simulator import simulate
from tests.planner.canal_cases import canal_scenario


@pytest.fixture(scope="module")
def short_canal():
    scenario = canal_scenario(np.array([[0.0, 0.0], [200.0, 0.0]]), 20.0, "starboard")
    return replace(scenario, sim=replace(scenario.sim, max_time_s=60.0))


def test_cost_is_the_mean_fitness_over_common_seeds(short_canal) -> None:
    encoding = RuleEncoding.default()
    fixed = encoding.encode(encoding.template)
    other = encoding.bounds().mean(axis=1)
    costs = rule_cost(short_canal, encoding, seeds=(4, 5))(np.stack([fixed, other]))
    assert costs.shape == (2,)
    expected = []
    carrot = replace(short_canal, planner=replace(short_canal.planner, kind="carrot"))
    asked = {seed: compute_metrics(simulate(carrot, rngs=[np.random.default_rng(seed)]), 0)["mean_speed_mps"]
             for seed in (4, 5)}  # speed matched: the speed the mission asks for on each seed
    for vector in (fixed, other):
        scores = []
        for seed in (4, 5):
            result = simulate(short_canal, rngs=[np.random.default_rng(seed)],
                              rules=[encoding.decode(vector)])
            scores.append(episode_fitness(short_canal.task, compute_metrics(result, 0),
                                          short_canal.vehicle.cruise_speed_mps, asked[seed]))
        expected.append(np.mean(scores))
    np.testing.assert_allclose(costs, expected)


def test_the_clearance_margin_adds_its_term_to_each_episode(short_canal) -> None:
    """With a margin, each episode pays 10 per metre its hull came nearer than the safety radius plus
    the margin to a wall (the runs' own clearance, from the metrics); a margin it never comes near
    changes nothing."""
    encoding = RuleEncoding.default()
    fixed = encoding.encode(encoding.template)[None, :]
    plain = rule_cost(short_canal, encoding, seeds=(4, 5))(fixed)[0]
    shortfalls = []
    for seed in (4, 5):
        result = simulate(short_canal, rngs=[np.random.default_rng(seed)], rules=[encoding.template])
        clearance = compute_metrics(result, 0)["min_clearance_m"]
        shortfalls.append(short_canal.vehicle.safety_radius_m + 10.0 - clearance)
    assert min(shortfalls) > 0.0  # 10 m beyond the safety radius: nearer than that to the bank
    wide = rule_cost(short_canal, encoding, seeds=(4, 5), clearance_margin_m=10.0)(fixed)[0]
    assert wide - plain == pytest.approx(10.0 * np.mean(shortfalls))
    assert rule_cost(short_canal, encoding, seeds=(4, 5), clearance_margin_m=0.0)(fixed)[0] == plain


def test_optimise_rules_spends_the_budget_and_returns_its_best(short_canal) -> None:
    seen = []
    rules, result = optimise_rules(short_canal, method="pso", population=6, iterations=3, seeds=(0,),
                                   rng=np.random.default_rng(2),
                                   callback=lambda p: seen.append(p.evaluations))
    assert seen == [6, 12, 18] and result.evaluations == 18
    encoding = RuleEncoding.default()
    again = rule_cost(short_canal, encoding, seeds=(0,))(encoding.encode(rules)[None, :])[0]
    assert again == pytest.approx(result.cost)
    assert rules.name == "pso-optimised"


def test_cost_over_several_missions_is_the_mean_of_their_costs(short_canal) -> None:
    """One rule set trained for several missions scores the mean of their costs, each relative to the
    hand-written rules' cost on that mission (so those rules score exactly 1); a lone mission in a
    list scores as itself; missions of different task kinds are refused."""
    from planner.errors import PlannerError
    from tests.planner.target_cases import curving_track, target_scenario

    bent = canal_scenario(np.array([[0.0, 0.0], [100.0, 0.0], [160.0, 60.0]]), 24.0, "port")
    bent = replace(bent, sim=replace(bent.sim, max_time_s=60.0))
    encoding = RuleEncoding.default()
    box = encoding.bounds()
    population = np.stack([encoding.encode(encoding.template), box.mean(axis=1)])
    each = [rule_cost(s, encoding, seeds=(1, 2))(population) for s in (short_canal, bent)]
    assert not np.allclose(each[0], each[1])  # the two missions score differently
    both = rule_cost([short_canal, bent], encoding, seeds=(1, 2))(population)
    # row 0 of the population is the hand-written rules: each mission's scale is its own cost there
    np.testing.assert_array_equal(both, (each[0] / each[0][0] + each[1] / each[1][0]) / 2.0)
    assert both[0] == 1.0
    np.testing.assert_array_equal(rule_cost([bent], encoding, seeds=(1, 2))(population), each[1])
    times, positions = curving_track(1.0, 30.0, [(10.0, 2.0)])
    with pytest.raises(PlannerError, match="one task kind"):
        rule_cost([short_canal, target_scenario(times, positions)], encoding, seeds=(1,))

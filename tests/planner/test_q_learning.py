"""Fuzzy Q-learning: the update of eqs 22-25 by hand, and its effect and switch in the loop."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planner.q_learning import N_CANDIDATES, choose_candidates, q_state_size, td_update
from planner.scenario import QLearningParams
from planner.simulator import simulate
from tests.planner.canal_cases import canal_scenario, smooth_centre


def test_td_update_matches_eqs_22_to_25_by_hand() -> None:
    n_rules = 3
    qrow = np.zeros(q_state_size(n_rules))
    q = np.array([[0.5, 0.1, -0.2], [0.0, 0.3, 0.2], [-0.1, -0.4, 0.6]])
    qrow[: n_rules * N_CANDIDATES] = q.ravel()
    phi_t = np.array([0.2, 0.5, 0.3])
    choice = np.zeros(n_rules, dtype=np.int64)
    # no exploration: greedy choices are the row maxima
    choose_candidates(qrow, phi_t, 0.0, np.full(2 * n_rules, 0.9), choice)
    np.testing.assert_array_equal(choice, [0, 1, 2])
    q_t = 0.2 * 0.5 + 0.5 * 0.3 + 0.3 * 0.6  # eq 22
    phi_next = np.array([0.6, 0.1, 0.3])
    v_next = 0.6 * 0.5 + 0.1 * 0.3 + 0.3 * 0.6  # eq 24
    reward, gamma, step = -0.4, 0.9, 0.05
    delta = reward + gamma * v_next - q_t  # eq 23
    td_update(qrow, phi_next, reward, gamma, step)
    expected = q.copy()
    for i, j in enumerate(choice):
        expected[i, j] += step * delta * phi_t[i]  # eq 25
    np.testing.assert_allclose(qrow[: n_rules * N_CANDIDATES].reshape(n_rules, N_CANDIDATES), expected)


def test_exploration_picks_the_drawn_candidate() -> None:
    qrow = np.zeros(q_state_size(2))
    choice = np.zeros(2, dtype=np.int64)
    choose_candidates(qrow, np.array([0.5, 0.5]), 1.0, np.array([0.0, 0.0, 0.1, 0.99]), choice)
    np.testing.assert_array_equal(choice, [0, 2])


@pytest.fixture(scope="module")
def canal():
    scenario = canal_scenario(smooth_centre(300.0, [(100.0, 30.0, 80.0)]), 20.0, "starboard",
                              current_mps=(0.1, -0.1), gust_sigma_mps=0.05)
    return scenario


def test_learning_changes_q_and_is_deterministic(canal) -> None:
    learning = replace(canal, planner=replace(canal.planner, q_learning=QLearningParams(enabled=True)))
    first = simulate(learning, rngs=[np.random.default_rng(1)])
    second = simulate(learning, rngs=[np.random.default_rng(1)])
    np.testing.assert_array_equal(first.history, second.history)
    q = first.final_state["q_learning"][0, : 8 * N_CANDIDATES]
    assert np.count_nonzero(q) > 0
    off = simulate(canal, rngs=[np.random.default_rng(1)])
    assert np.count_nonzero(off.final_state["q_learning"]) == 0
    assert not np.array_equal(off.history, first.history)


def test_switched_off_it_leaves_the_random_streams_alone(canal) -> None:
    tuned_but_off = replace(canal, planner=replace(canal.planner,
                                                   q_learning=QLearningParams(enabled=False, epsilon=0.5)))
    np.testing.assert_array_equal(simulate(canal).history, simulate(tuned_but_off).history)

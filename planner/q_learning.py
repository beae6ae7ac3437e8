"""Fuzzy Q-learning online, on top of a rule base (paper eqs 21-25; Glorennec & Jouffe 1997).

Each rule ``i`` has ``J = 3`` candidate consequents, its own gains scaled by a row of
``CANDIDATE_SCALES`` (``[k_att, k_rep, speed_factor]`` factors: as written, bolder, more careful),
and a q-value per candidate. Every step, per rule, the candidate is chosen epsilon-greedily; the
action is the firing-weighted mix (eq 13) of the chosen consequents. With normalised firing
``phi`` (type-2 firing is already the mean of lower and upper normalised strengths, eq 22)::

    Q(t)   = sum_i phi_i(t) q[i, j_i]                  (eq 22)
    V(t+1) = sum_i phi_i(t+1) max_j q[i, j]            (eq 24)
    dQ     = r(t+1) + gamma V(t+1) - Q(t)              (eq 23)
    q[i, j_i] += learning_rate * alpha * dQ * phi_i(t) (eqs 21, 25)

Reward per step (higher is better): wall following ``-min(|d - d_ref| / d_ref, 2)``; target
following ``-min(|range - follow| / follow, 2)``; route tasks ``-min(|cross-track| / 10 m, 2)``;
each minus ``0.02 |yaw rate|`` in deg/s (the paper's joggle). The learner state per vehicle is a row
``(R J + 2 R + 2,)``: q-values, last choices, last firing, last Q and a has-last flag.
"""

from __future__ import annotations

import numpy as np

from planner.jit import jit

__all__ = ["CANDIDATE_SCALES", "N_CANDIDATES", "q_state_size", "choose_candidates", "td_update"]

CANDIDATE_SCALES = np.array([[1.0, 1.0, 1.0], [1.5, 0.67, 1.1], [0.67, 1.5, 0.85]])
N_CANDIDATES = CANDIDATE_SCALES.shape[0]


def q_state_size(n_rules: int) -> int:
    return n_rules * N_CANDIDATES + 2 * n_rules + 2


@jit
def td_update(qrow, firing, reward, gamma, step):
    """Eqs 22-25 for the transition that ends now (``firing`` is phi(t+1)); no-op on the first step."""
    n_rules = firing.shape[0]
    n_cand = N_CANDIDATES
    base_choice = n_rules * n_cand
    base_firing = base_choice + n_rules
    last_q = base_firing + n_rules
    if qrow[last_q + 1] < 0.5:
        return
    v_next = 0.0
    for i in range(n_rules):
        best = qrow[i * n_cand]
        for j in range(1, n_cand):
            best = max(best, qrow[i * n_cand + j])
        v_next += firing[i] * best
    delta = reward + gamma * v_next - qrow[last_q]
    for i in range(n_rules):
        j = int(qrow[base_choice + i])
        qrow[i * n_cand + j] += step * delta * qrow[base_firing + i]


@jit
def choose_candidates(qrow, firing, epsilon, uniforms, choice):
    """Epsilon-greedy candidate per rule into ``choice (R,)``; remembers phi, choices and Q(t).

    ``uniforms (2R,)`` in [0, 1): explore-or-not and which candidate, per rule.
    """
    n_rules = firing.shape[0]
    n_cand = N_CANDIDATES
    base_choice = n_rules * n_cand
    base_firing = base_choice + n_rules
    last_q = base_firing + n_rules
    q_now = 0.0
    for i in range(n_rules):
        if uniforms[i] < epsilon:
            j = min(int(uniforms[n_rules + i] * n_cand), n_cand - 1)
        else:
            j = 0
            for c in range(1, n_cand):
                if qrow[i * n_cand + c] > qrow[i * n_cand + j]:
                    j = c
        choice[i] = j
        qrow[base_choice + i] = j
        qrow[base_firing + i] = firing[i]
        q_now += firing[i] * qrow[i * n_cand + j]
    qrow[last_q] = q_now
    qrow[last_q + 1] = 1.0

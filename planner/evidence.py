"""Dempster-Shafer evidence on the frame {O, E} (paper eqs 1-4).

A cell's basic probability assignment is ``(m(O), m(E), m(Theta))`` with ``m(Theta) = 1 - m(O) -
m(E)`` (eq 3; ``m(empty set) = 0``); every cell starts vacuous, ``(0, 0, 1)`` (eq 4). Evidence is
fused with Dempster's rule (NOTES 1)::

    K    = m1(O) m2(E) + m1(E) m2(O)
    m(O) = (m1(O) m2(O) + m1(O) m2(T) + m1(T) m2(O)) / (1 - K)      (same for E)
    m(T) = m1(T) m2(T) / (1 - K)

with ``1 - K`` guarded by ``EPSILON``: total conflict (``K = 1``) leaves the cell vacuous.
Murphy's inverse sonar model (Introduction to AI Robotics, sec. 11.4) turns one return into
evidence for a cell at range ``r`` and ``alpha`` off the beam axis,
for a sonar of range ``R`` and half beam width ``beta``::

    region I  (|r - s| < tolerance): m(O) = ((R - r)/R + (beta - alpha)/beta) / 2 * Max_occ
    region II (r < s - tolerance):   m(E) = ((R - r)/R + (beta - alpha)/beta) / 2

Layers: belief ``Bel(O) = m(O)``, plausibility ``Pl(O) = 1 - m(E)``, pignistic ``BetP(O) = m(O) +
m(T)/2``, unknown ``m(T)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.jit import jit

__all__ = ["EPSILON", "combine", "combine_masses", "murphy_evidence", "murphy_masses",
           "evidence_layers"]

EPSILON = 1e-12


@jit
def combine(occ1, emp1, occ2, emp2):
    """Dempster's rule for two BPAs on {O, E}; returns ``(m(O), m(E), K)``."""
    unk1 = 1.0 - occ1 - emp1
    unk2 = 1.0 - occ2 - emp2
    conflict = occ1 * emp2 + emp1 * occ2
    norm = max(1.0 - conflict, EPSILON)
    occ = (occ1 * occ2 + occ1 * unk2 + unk1 * occ2) / norm
    emp = (emp1 * emp2 + emp1 * unk2 + unk1 * emp2) / norm
    return occ, emp, conflict


def combine_masses(m1: ArrayLike, m2: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Vectorised Dempster's rule.

    Args:
        m1, m2: ``(..., 3)`` masses ``[m(O), m(E), m(Theta)]``.
    Returns:
        fused masses ``(..., 3)`` and the conflict ``K (...)``.
    """
    a = np.asarray(m1, dtype=np.float64)
    b = np.asarray(m2, dtype=np.float64)
    conflict = a[..., 0] * b[..., 1] + a[..., 1] * b[..., 0]
    norm = np.maximum(1.0 - conflict, EPSILON)
    occ = (a[..., 0] * b[..., 0] + a[..., 0] * b[..., 2] + a[..., 2] * b[..., 0]) / norm
    emp = (a[..., 1] * b[..., 1] + a[..., 1] * b[..., 2] + a[..., 2] * b[..., 1]) / norm
    unk = np.clip(1.0 - occ - emp, 0.0, 1.0)  # = m1(T) m2(T) / (1 - K); vacuous at total conflict
    return np.stack([occ, emp, unk], axis=-1), conflict


@jit
def murphy_evidence(range_m, alpha_rad, sonar_range_m, half_beam_rad):
    """The shared weight ``((R - r)/R + (beta - alpha)/beta) / 2`` of Murphy's model, in [0, 1]."""
    r_part = (sonar_range_m - range_m) / sonar_range_m
    a_part = (half_beam_rad - abs(alpha_rad)) / half_beam_rad
    w = 0.5 * (min(max(r_part, 0.0), 1.0) + min(max(a_part, 0.0), 1.0))
    return w


def murphy_masses(range_m: ArrayLike, alpha_rad: ArrayLike, measured_m: float, sonar_range_m: float,
                  half_beam_rad: float, tolerance_m: float,
                  max_occupied: float = 0.98) -> NDArray[np.float64]:
    """Murphy's inverse model for cells at ``range_m (...)`` / ``alpha_rad (...)``.

    Returns masses ``(..., 3)``; cells beyond ``measured_m + tolerance_m`` get the vacuous BPA.
    """
    r = np.asarray(range_m, dtype=np.float64)
    a = np.abs(np.asarray(alpha_rad, dtype=np.float64))
    weight = 0.5 * (np.clip((sonar_range_m - r) / sonar_range_m, 0.0, 1.0)
                    + np.clip((half_beam_rad - a) / half_beam_rad, 0.0, 1.0))
    region_one = np.abs(r - measured_m) < tolerance_m
    region_two = r <= measured_m - tolerance_m
    occ = np.where(region_one, weight * max_occupied, 0.0)
    emp = np.where(region_two, weight, 0.0)
    return np.stack([occ, emp, 1.0 - occ - emp], axis=-1)


def evidence_layers(occupied: ArrayLike, empty: ArrayLike) -> dict[str, NDArray[np.float64]]:
    """Belief, plausibility, pignistic P(O) and unknown layers from ``m(O)``, ``m(E)`` (any shape)."""
    occ = np.asarray(occupied, dtype=np.float64)
    emp = np.asarray(empty, dtype=np.float64)
    unknown = np.clip(1.0 - occ - emp, 0.0, 1.0)
    return {"belief": occ, "plausibility": 1.0 - emp, "pignistic": occ + 0.5 * unknown,
            "unknown": unknown}

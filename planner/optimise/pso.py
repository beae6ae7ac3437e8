"""Constriction particle swarm (Clerc & Kennedy, IEEE TEC 2002; the paper's eqs 15-16).

``v <- chi (v + phi1 r1 (p - x) + phi2 r2 (g - x))``, ``x <- x + v`` with ``phi1 = phi2 = phi / 2``
and ``chi = 2 / |2 - phi - sqrt(phi^2 - 4 phi)|``. We use ``phi = 4.1`` (``chi = 0.7298``, the usual
choice; the paper's chi = 0.7 corresponds to phi ~ 4.128). Velocities are clamped to
``v_max_frac`` of the box width; positions leaving the box are put back on its face with the
velocity component zeroed.

``constants="paper"`` flies eq 15 as printed: ``v <- 0.7 (v + k1 r1 (p - x)) + k2 r2 (g - x)``, the
constriction on the velocity and the cognitive term only, with ``k1 = k2 = 1`` (the paper gives
``varsigma = 0.7`` and ``v_1^p = v_2^p = 1``, which we read as the two acceleration constants: eq 15
has no other). The standard swarm is the default, a deviation kept for a measured reason: on the
standard functions (``bench/optimisers.py``, docs/RESULTS.md section 6, 9000 evaluations) the
printed constants exploit more, closer on Sphere and Ackley at D = 10 but 8x (Sphere) and 5x
(Ackley) further at D = 30, and the rule vector has 78 dimensions. ``optimize --pso-constants
paper`` (job and experiment field ``pso_constants``) flies them as printed.

Arrays: positions and velocities ``(P, N)``, personal bests ``(P, N)`` with costs ``(P,)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError

__all__ = ["PsoParams", "constriction_factor", "pso_velocity_step", "PSO_CONSTANTS", "PAPER_CHI",
           "PAPER_ACCELERATIONS"]

PSO_CONSTANTS = ("standard", "paper")
PAPER_CHI = 0.7  # eq 15's varsigma
PAPER_ACCELERATIONS = (1.0, 1.0)  # eq 15's k1, k2 (the paper's "v_1^p = v_2^p = 1")


def constriction_factor(phi: float) -> float:
    """Clerc-Kennedy constriction ``chi(phi)``, defined for ``phi > 4``."""
    if not phi > 4.0:
        raise PlannerError("pso.phi must be > 4")
    return 2.0 / abs(2.0 - phi - math.sqrt(phi * phi - 4.0 * phi))


@dataclass(frozen=True)
class PsoParams:
    """Swarm size (``population`` evaluations per iteration) and the constriction settings."""

    population: int = 60
    phi: float = 4.1
    v_max_frac: float = 0.5
    constants: str = "standard"  # or "paper": eq 15 as printed (module docstring)

    def __post_init__(self) -> None:
        if self.population < 2:
            raise PlannerError("pso.population must be >= 2")
        if self.constants not in PSO_CONSTANTS:
            raise PlannerError(f"pso constants must be one of {', '.join(PSO_CONSTANTS)}")
        constriction_factor(self.phi)
        if not 0.0 < self.v_max_frac <= 1.0:
            raise PlannerError("pso.v_max_frac must be in (0, 1]")

    @property
    def chi(self) -> float:
        return constriction_factor(self.phi)


def pso_velocity_step(x: NDArray[np.float64], v: NDArray[np.float64], personal: NDArray[np.float64],
                      best: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64],
                      params: PsoParams | Any, rng: np.random.Generator) -> tuple[NDArray[np.float64],
                                                                           NDArray[np.float64]]:
    """One constriction update of positions ``x (P, N)`` and velocities ``v`` (eqs 15-16); ``params``
    a ``PsoParams`` or ``AcoPsoParams`` (``phi``, ``chi``, ``v_max_frac``, ``constants``)."""
    r1 = rng.random(x.shape)
    r2 = rng.random(x.shape)
    if params.constants == "paper":
        k1, k2 = PAPER_ACCELERATIONS
        v_new = PAPER_CHI * (v + k1 * r1 * (personal - x)) + k2 * r2 * (best[None, :] - x)
    else:
        half = 0.5 * params.phi
        v_new = params.chi * (v + half * r1 * (personal - x) + half * r2 * (best[None, :] - x))
    v_max = params.v_max_frac * (hi - lo)
    v_new = np.clip(v_new, -v_max, v_max)
    x_new = x + v_new
    outside = (x_new < lo) | (x_new > hi)
    x_new = np.clip(x_new, lo, hi)
    v_new = np.where(outside, 0.0, v_new)
    return x_new, v_new

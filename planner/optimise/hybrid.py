"""Adaptive ACO-PSO hybrid (the paper's eqs 14-20).

A population of ``K_N`` evaluations per iteration is split between particles and ants; the ant
count rises linearly from ``N_aN`` to ``K_end`` (eq 14)::

    K_Ic = int((K_end - N_aN) I_N / I_max) + N_aN        particles: K_N - K_Ic

Particles move by constriction PSO (eqs 15-16, ``planner.optimise.pso``); as ants take over, the
particles with the worst personal bests retire. Ants work on an archive of the best ``K_N``
solutions found by anyone, sorted best first, each solution carrying a pheromone level updated every
iteration as ``tau <- rho tau + dtau`` (eq 17) with ``dtau`` the Socha rank weight of its rank then;
a new solution starts with none, so one that stays among the best gathers more than a newcomer of the
same rank, the more so the higher ``rho`` (at ``rho = 0`` the choice is by rank alone). Each ant takes
a temporary solution from the ``L_Ic = int(K_Ic I_N / I_max)`` elite (eq 18; at least 1), drawn in
proportion to pheromone, samples around it with ``sigma_d = zeta sum_l |s~_d - s_ld| / (N - 1)``
(eq 19), and is refined towards the best solution, ``s <- s + psi3 (s_1 - s)`` with ``psi3 ~ U[0, refine]^N``
(eq 20; ``refine = 1`` as printed). The ants' finds guide the particles through the shared best.
"""

from __future__ import annotations

from dataclasses import dataclass

from planner.errors import PlannerError
from planner.optimise.pso import PSO_CONSTANTS, constriction_factor

__all__ = ["AcoPsoParams", "ant_count", "elite_count"]


@dataclass(frozen=True)
class AcoPsoParams:
    """``population`` = K_N; ants rise from ``ants_start`` (N_aN) to ``ants_end`` (K_end)."""

    population: int = 60
    ants_start: int = 10
    ants_end: int = 50
    phi: float = 4.1
    v_max_frac: float = 0.5
    rho: float = 0.9
    q: float = 0.1
    zeta: float = 0.85
    refine: float = 1.0
    constants: str = "standard"  # the particles' eq 15 constants (``planner.optimise.pso``)

    def __post_init__(self) -> None:
        if self.population < 4:
            raise PlannerError("aco_pso.population must be >= 4")
        if not 0 <= self.ants_start <= self.ants_end < self.population:
            raise PlannerError("aco_pso needs 0 <= ants_start <= ants_end < population (a particle stays)")
        if not 0.0 <= self.rho < 1.0 or not self.q > 0.0 or not self.zeta > 0.0:
            raise PlannerError("aco_pso.rho must be in [0, 1), q and zeta > 0")
        if not 0.0 <= self.refine <= 1.0:
            raise PlannerError("aco_pso.refine must be in [0, 1]")
        constriction_factor(self.phi)
        if self.constants not in PSO_CONSTANTS:
            raise PlannerError(f"aco_pso constants must be one of {', '.join(PSO_CONSTANTS)}")

    @property
    def chi(self) -> float:
        return constriction_factor(self.phi)


def ant_count(params: AcoPsoParams, iteration: int, iterations: int) -> int:
    """Eq 14: ants in ``iteration`` (0-based) of ``iterations``."""
    frac = iteration / max(iterations, 1)
    return int((params.ants_end - params.ants_start) * frac) + params.ants_start


def elite_count(ants: int, iteration: int, iterations: int, archive_size: int) -> int:
    """Eq 18: size of the elite the ants draw their temporary solutions from (at least 1)."""
    return min(max(int(ants * iteration / max(iterations, 1)), 1), archive_size)

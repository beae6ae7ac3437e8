"""Ant colony optimisation for continuous domains, ACO_R (Socha & Dorigo, EJOR 2008).

An archive of ``k`` solutions sorted best first; solution ``l`` (rank from 1) weighs
``w_l = exp(-(l-1)^2 / (2 q^2 k^2)) / (q k sqrt(2 pi))``. Each ant picks a guide ``l`` with
probability ``w_l / sum w`` and samples ``x_d = s_ld + sigma_ld N(0, 1)`` with
``sigma_ld = xi sum_e |s_ed - s_ld| / (k - 1)``; the ants join the archive and the best ``k``
stay. Two parameterisations (NOTES 1): Socha's (``q = 1e-4, xi = 0.85``, one guide per ant) and a
common open implementation's (``q = 0.5, xi = 1``, a guide per dimension): ``guide="per_ant"`` or
``"per_dimension"``. Samples leaving the box are clipped to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError

__all__ = ["AcoParams", "rank_weights", "sample_ants"]


@dataclass(frozen=True)
class AcoParams:
    """Archive size ``k``, ants per iteration, locality ``q``, spread ``xi``, guide choice."""

    archive_size: int = 50
    ants: int = 60
    q: float = 1e-4
    xi: float = 0.85
    guide: Literal["per_ant", "per_dimension"] = "per_ant"

    def __post_init__(self) -> None:
        if self.archive_size < 2 or self.ants < 1:
            raise PlannerError("aco.archive_size must be >= 2 and aco.ants >= 1")
        if not self.q > 0.0 or not self.xi > 0.0:
            raise PlannerError("aco.q and aco.xi must be > 0")
        if self.guide not in ("per_ant", "per_dimension"):
            raise PlannerError("aco.guide must be 'per_ant' or 'per_dimension'")

    @classmethod
    def open_implementation(cls) -> AcoParams:
        """The widely copied parameterisation: ``q = 0.5, xi = 1``, a guide per dimension."""
        return cls(q=0.5, xi=1.0, guide="per_dimension")


def rank_weights(k: int, q: float) -> NDArray[np.float64]:
    """Socha's rank weights ``(k,)`` for ranks 1..k."""
    ranks = np.arange(k, dtype=np.float64)
    return np.exp(-(ranks**2) / (2.0 * q * q * k * k)) / (q * k * math.sqrt(2.0 * math.pi))


def spread(archive: NDArray[np.float64], means: NDArray[np.float64], xi: float) -> NDArray[np.float64]:
    """``xi sum_e |s_e - mean| / (k - 1)`` per dimension for each mean ``(M, N)`` (eq 19's form)."""
    k = archive.shape[0]
    return xi * np.abs(archive[None, :, :] - means[:, None, :]).sum(axis=1) / (k - 1)


def sample_ants(archive: NDArray[np.float64], probabilities: NDArray[np.float64], n_ants: int, xi: float,
                per_dimension: bool, lo: NDArray[np.float64], hi: NDArray[np.float64],
                rng: np.random.Generator) -> NDArray[np.float64]:
    """New solutions ``(n_ants, N)`` from the sorted ``archive (k, N)``."""
    k, n = archive.shape
    if per_dimension:
        guides = rng.choice(k, size=(n_ants, n), p=probabilities)
        means = archive[guides, np.arange(n)[None, :]]
        sigma = xi * np.abs(archive[None, :, :] - means[:, None, :]).sum(axis=1) / (k - 1)
    else:
        guides = rng.choice(k, size=n_ants, p=probabilities)
        means = archive[guides]
        sigma = spread(archive, means, xi)
    return np.clip(means + sigma * rng.standard_normal((n_ants, n)), lo, hi)

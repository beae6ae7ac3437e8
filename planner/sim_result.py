"""What a closed-loop batch returns (``SimResult``) and what a caller watching it sees (``SimProgress``).

Columns of the history and the pings: ``planner.state``. Metrics of a result:
``planner.run_metrics.compute_metrics`` (which reads this module; this module reads no metrics).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.occupancy_grid import GridLayout
from planner.scenario import Scenario

__all__ = ["SimProgress", "SimResult"]


@dataclass(frozen=True)
class SimProgress:
    """What ``on_frame`` sees after each chunk: return False from the callback to stop the run."""

    step: int
    n_steps: int
    history: NDArray[np.float64]
    grid_occupied: NDArray[np.float64]
    grid_empty: NDArray[np.float64]
    done: NDArray[np.bool_]
    pings: NDArray[np.float64] | None = None
    """``(B, P, N_PING)`` ping rows recorded so far (``n_pings`` of them per vehicle; None unless
    the run records pings)"""
    n_pings: NDArray[np.int64] | None = None


@dataclass(frozen=True, eq=False)
class SimResult:
    """Outcome of a batch: ``history (B, T+1, N_HISTORY)`` valid up to ``n_rows[b]`` rows per vehicle;
    its metrics: ``planner.run_metrics.compute_metrics``."""

    scenario: Scenario
    history: NDArray[np.float64]
    n_rows: NDArray[np.int64]
    pings: list[NDArray[np.float64]] | None
    grid_layout: GridLayout
    grid_occupied: NDArray[np.float64]
    grid_empty: NDArray[np.float64]
    track_losses: NDArray[np.int64]
    reached_goal: NDArray[np.bool_]
    stopped: bool
    final_state: dict[str, NDArray[Any]]

    @property
    def batch_size(self) -> int:
        return int(self.history.shape[0])

    def trajectory(self, b: int = 0) -> NDArray[np.float64]:
        """History rows ``(n_rows[b], N_HISTORY)`` of vehicle ``b``."""
        return self.history[b, : self.n_rows[b]]

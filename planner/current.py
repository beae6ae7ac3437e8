"""Water current: one space-time field for every kind, plus a Gauss-Markov gust.

Every current kind of the mission (uniform, DVL-like time series, gridded, gridded over time) is the
same object here: a field sampled on a regular grid ``(T, N_north, N_east)`` of velocities towards
which the water flows, interpolated bilinearly in space (clamped at the edges) and linearly in time
(held before the first and after the last sample). A uniform current is a 1 x 1 grid at one time.

The gust is a first-order Gauss-Markov process per vehicle and per component, exact in discrete
time: ``g_k+1 = a g_k + sigma sqrt(1 - a^2) w_k``, ``a = exp(-dt / tau)``, ``w_k ~ N(0, 1)``; its
stationary standard deviation is ``sigma``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner import config_layout as L
from planner.errors import PlannerError
from planner.jit import jit, jit_phase
from planner.state import A_GUST_E, A_GUST_N

__all__ = ["GustParams", "CurrentField", "sample_current", "sample_current_batch", "gust_decay",
           "current_at_vehicle", "step_gust"]


@dataclass(frozen=True)
class GustParams:
    """Gauss-Markov gust: stationary std ``sigma_mps`` per component, correlation time."""

    sigma_mps: float = 0.0
    time_constant_s: float = 30.0

    def __post_init__(self) -> None:
        if self.sigma_mps < 0.0 or not self.time_constant_s > 0.0:
            raise PlannerError("gust needs sigma_mps >= 0 and time_constant_s > 0")


@dataclass(frozen=True, eq=False)
class CurrentField:
    """Current velocity field.

    Attributes:
        times_s: ``(T,)`` increasing sample times.
        origin_m: ``(2,)`` [north, east] of grid node (0, 0).
        cell_m: grid spacing (both axes).
        north_mps, east_mps: ``(T, N_north, N_east)`` velocity components (towards).
        gust: optional Gauss-Markov gust added per vehicle.
    """

    times_s: NDArray[np.float64]
    origin_m: NDArray[np.float64]
    cell_m: float
    north_mps: NDArray[np.float64]
    east_mps: NDArray[np.float64]
    gust: GustParams = field(default_factory=GustParams)

    def __post_init__(self) -> None:
        times = np.ascontiguousarray(self.times_s, dtype=np.float64)
        north = np.ascontiguousarray(self.north_mps, dtype=np.float64)
        east = np.ascontiguousarray(self.east_mps, dtype=np.float64)
        if north.ndim != 3 or north.shape != east.shape or north.shape[0] != times.shape[0]:
            raise PlannerError("current field arrays must be (T, N_north, N_east) with T times")
        if times.shape[0] > 1 and np.any(np.diff(times) <= 0.0):
            raise PlannerError("current times_s must be strictly increasing")
        if not self.cell_m > 0.0:
            raise PlannerError("current cell_m must be > 0")
        object.__setattr__(self, "times_s", times)
        object.__setattr__(self, "north_mps", north)
        object.__setattr__(self, "east_mps", east)
        object.__setattr__(self, "origin_m", np.ascontiguousarray(self.origin_m, dtype=np.float64))

    @classmethod
    def uniform(cls, velocity_mps: ArrayLike, gust: GustParams | None = None) -> CurrentField:
        v = np.asarray(velocity_mps, dtype=np.float64).reshape(2)
        return cls(np.zeros(1), np.zeros(2), 1.0, np.full((1, 1, 1), v[0]), np.full((1, 1, 1), v[1]),
                   gust or GustParams())

    @classmethod
    def time_series(cls, times_s: ArrayLike, velocities_mps: ArrayLike,
                    gust: GustParams | None = None) -> CurrentField:
        """A DVL-like log: ``times_s (T,)``, ``velocities_mps (T, 2)``."""
        v = np.asarray(velocities_mps, dtype=np.float64).reshape(-1, 2)
        return cls(np.asarray(times_s, dtype=np.float64), np.zeros(2), 1.0,
                   v[:, 0].reshape(-1, 1, 1), v[:, 1].reshape(-1, 1, 1), gust or GustParams())

    @classmethod
    def none(cls) -> CurrentField:
        return cls.uniform((0.0, 0.0))


@jit
def _axis_weight(coord, n):
    """Index and weight of linear interpolation on a clamped axis of n nodes."""
    if n == 1 or coord <= 0.0:
        return 0, 0.0
    if coord >= n - 1:
        return n - 2, 1.0
    i = int(math.floor(coord))
    return i, coord - i


@jit
def sample_current(times_s, origin_m, cell_m, north_mps, east_mps, t_s, north_m, east_m):
    """Current ``(north_mps, east_mps)`` at one point and time (see module docstring)."""
    n_t, n_n, n_e = north_mps.shape
    if n_t == 1 or t_s <= times_s[0]:
        k, wk = 0, 0.0
    elif t_s >= times_s[n_t - 1]:
        k, wk = n_t - 2, 1.0
    else:
        k = int(np.searchsorted(times_s, t_s, side="right")) - 1
        wk = (t_s - times_s[k]) / (times_s[k + 1] - times_s[k])
    i, wi = _axis_weight((north_m - origin_m[0]) / cell_m, n_n)
    j, wj = _axis_weight((east_m - origin_m[1]) / cell_m, n_e)
    out_n = 0.0
    out_e = 0.0
    for dk in range(2):
        ck = (1.0 - wk) if dk == 0 else wk
        if ck == 0.0:
            continue
        for di in range(2):
            ci = (1.0 - wi) if di == 0 else wi
            if ci == 0.0:
                continue
            for dj in range(2):
                cj = (1.0 - wj) if dj == 0 else wj
                if cj == 0.0:
                    continue
                c = ck * ci * cj
                out_n += c * north_mps[k + dk, i + di, j + dj]
                out_e += c * east_mps[k + dk, i + di, j + dj]
    return out_n, out_e


def sample_current_batch(current: CurrentField, t_s: float,
                         positions_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Current (without gust) at ``positions_m (B, 2)`` and time ``t_s``; returns ``(B, 2)``."""
    pos = np.asarray(positions_m, dtype=np.float64).reshape(-1, 2)
    out = np.empty_like(pos)
    for b in range(pos.shape[0]):
        out[b] = sample_current(current.times_s, current.origin_m, current.cell_m,
                                current.north_mps, current.east_mps, t_s, pos[b, 0], pos[b, 1])
    return out


def gust_decay(gust: GustParams, dt_s: float) -> tuple[float, float]:
    """Discrete Gauss-Markov coefficients ``(a, b)``: ``g_next = a g + b w``."""
    a = math.exp(-dt_s / gust.time_constant_s)
    return a, gust.sigma_mps * math.sqrt(max(0.0, 1.0 - a * a))


@jit_phase
def current_at_vehicle(current, loop, t_s, north_m, east_m):
    """The true current at the vehicle: the field (``CurrentArrays``) plus the gust in the loop state."""
    c_n, c_e = sample_current(current.times_s, current.origin_m, current.cell_m, current.north_mps,
                              current.east_mps, t_s, north_m, east_m)
    c_n += loop[A_GUST_N]
    c_e += loop[A_GUST_E]
    return c_n, c_e


@jit_phase
def step_gust(cfg, loop, draws, k_step):
    """Advance the gust one step (first-order Gauss-Markov, ``gust_decay``) by the step's draws."""
    loop[A_GUST_N] = cfg[L.C_GUST_A] * loop[A_GUST_N] + cfg[L.C_GUST_B] * draws.gust_noise[k_step, 0]
    loop[A_GUST_E] = cfg[L.C_GUST_A] * loop[A_GUST_E] + cfg[L.C_GUST_B] * draws.gust_noise[k_step, 1]

"""Current fields and the Gauss-Markov gust (planner.current) against hand-computed interpolation
and the AR(1) process's stationary statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.current import CurrentField, GustParams, gust_decay, sample_current, sample_current_batch
from planner.errors import PlannerError

FAST = settings(max_examples=200, deadline=None)

# a DVL-like log: (t, north, east)
LOG_TIMES = [0.0, 10.0, 30.0]
LOG_VELOCITIES = [(1.0, 0.0), (3.0, -2.0), (0.0, 4.0)]


def _at(current: CurrentField, t_s: float, north_m: float = 0.0, east_m: float = 0.0) -> tuple[float, float]:
    out = sample_current_batch(current, t_s, np.array([[north_m, east_m]]))
    return float(out[0, 0]), float(out[0, 1])


@pytest.mark.parametrize("t_s", [-100.0, 0.0, 17.0, 1e6])
@pytest.mark.parametrize("position", [(0.0, 0.0), (-300.0, 1e4), (55.5, -7.0)])
def test_uniform_current_everywhere_and_always(t_s: float, position: tuple[float, float]) -> None:
    current = CurrentField.uniform((0.4, -0.25))
    assert _at(current, t_s, *position) == pytest.approx((0.4, -0.25), abs=1e-15)


def test_none_is_still_water() -> None:
    assert _at(CurrentField.none(), 5.0, 3.0, 4.0) == (0.0, 0.0)


@pytest.mark.parametrize(
    ("t_s", "expected"),
    [
        (-5.0, (1.0, 0.0)),  # held before the first sample
        (0.0, (1.0, 0.0)),
        (2.5, (1.5, -0.5)),  # a quarter of the way to (3, -2)
        (5.0, (2.0, -1.0)),
        (10.0, (3.0, -2.0)),
        (20.0, (1.5, 1.0)),  # halfway between (3, -2) and (0, 4)
        (25.0, (0.75, 2.5)),
        (30.0, (0.0, 4.0)),
        (1000.0, (0.0, 4.0)),  # held after the last sample
    ],
)
def test_time_series_linear_in_time(t_s: float, expected: tuple[float, float]) -> None:
    current = CurrentField.time_series(LOG_TIMES, LOG_VELOCITIES)
    assert _at(current, t_s, 12.0, -40.0) == pytest.approx(expected, abs=1e-12)


def _field_value(t_s: float, north_m: float, east_m: float) -> tuple[float, float]:
    """A field linear in t, north and east separately (bilinear x linear interpolation is exact)."""
    return (0.2 + 0.01 * north_m - 0.02 * east_m + 1e-4 * north_m * east_m + 0.003 * t_s,
            -0.1 + 0.005 * north_m + 0.015 * east_m - 2e-4 * north_m * east_m - 0.001 * t_s)


ORIGIN = (100.0, -50.0)
CELL_M = 10.0
TIMES = np.array([0.0, 60.0, 200.0])
NODES_N = ORIGIN[0] + CELL_M * np.arange(5)  # 100 .. 140
NODES_E = ORIGIN[1] + CELL_M * np.arange(7)  # -50 .. 10


def _grid_field() -> CurrentField:
    t, n, e = np.meshgrid(TIMES, NODES_N, NODES_E, indexing="ij")
    north, east = _field_value(t, n, e)
    return CurrentField(TIMES, np.array(ORIGIN), CELL_M, north, east)


@FAST
@given(st.floats(0.0, 200.0), st.floats(100.0, 140.0), st.floats(-50.0, 10.0))
def test_grid_reproduces_a_bilinear_field_inside(t_s: float, north_m: float, east_m: float) -> None:
    current = _grid_field()
    assert _at(current, t_s, north_m, east_m) == pytest.approx(_field_value(t_s, north_m, east_m), abs=1e-12)


@FAST
@given(st.floats(-100.0, 400.0), st.floats(0.0, 300.0), st.floats(-200.0, 150.0))
def test_grid_clamps_outside(t_s: float, north_m: float, east_m: float) -> None:
    """Outside the grid the value of the nearest edge point; before/after the samples, the end sample."""
    current = _grid_field()
    clamped = _field_value(min(max(t_s, 0.0), 200.0), min(max(north_m, 100.0), 140.0),
                           min(max(east_m, -50.0), 10.0))
    assert _at(current, t_s, north_m, east_m) == pytest.approx(clamped, abs=1e-12)


def test_grid_value_at_a_node_and_a_hand_computed_midpoint() -> None:
    north = np.zeros((1, 2, 2))
    north[0] = [[0.0, 1.0], [2.0, 5.0]]  # nodes (i, j): (0,0)=0, (0,1)=1, (1,0)=2, (1,1)=5
    current = CurrentField(np.zeros(1), np.array([0.0, 0.0]), 4.0, north, -north)
    assert _at(current, 0.0, 4.0, 0.0) == pytest.approx((2.0, -2.0))
    # centre of the cell: mean of the four nodes = 2.0; a quarter across east on the north edge: 2 + 3/4
    assert _at(current, 0.0, 2.0, 2.0) == pytest.approx((2.0, -2.0))
    assert _at(current, 0.0, 4.0, 1.0) == pytest.approx((2.75, -2.75))


def test_batch_matches_scalar_sampler() -> None:
    current = _grid_field()
    rng = np.random.default_rng(3)
    points = rng.uniform([80.0, -70.0], [160.0, 30.0], size=(25, 2))
    batch = sample_current_batch(current, 75.0, points)
    assert batch.shape == (25, 2)
    for p, row in zip(points, batch, strict=True):
        scalar = sample_current(current.times_s, current.origin_m, current.cell_m, current.north_mps,
                                current.east_mps, 75.0, p[0], p[1])
        assert tuple(row) == pytest.approx(scalar, abs=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"times_s": np.zeros(2)}, "T times"),  # 2 times, 1 grid
        ({"north_mps": np.zeros((1, 2))}, r"\(T, N_north, N_east\)"),
        ({"east_mps": np.zeros((1, 2, 3))}, r"\(T, N_north, N_east\)"),
        ({"cell_m": 0.0}, "cell_m"),
        ({"cell_m": -1.0}, "cell_m"),
    ],
)
def test_current_field_validation(kwargs: dict[str, object], match: str) -> None:
    base: dict[str, object] = {"times_s": np.zeros(1), "origin_m": np.zeros(2), "cell_m": 1.0,
                               "north_mps": np.zeros((1, 2, 2)), "east_mps": np.zeros((1, 2, 2))}
    base.update(kwargs)
    with pytest.raises(PlannerError, match=match):
        CurrentField(**base)  # type: ignore[arg-type]


@pytest.mark.parametrize("times", [[0.0, 10.0, 10.0], [0.0, 20.0, 10.0]])
def test_time_series_times_must_increase(times: list[float]) -> None:
    with pytest.raises(PlannerError, match="strictly increasing"):
        CurrentField.time_series(times, LOG_VELOCITIES)


@pytest.mark.parametrize(("sigma", "tau"), [(-0.1, 30.0), (0.1, 0.0), (0.1, -5.0), (0.1, math.nan)])
def test_gust_validation(sigma: float, tau: float) -> None:
    with pytest.raises(PlannerError, match="gust"):
        GustParams(sigma_mps=sigma, time_constant_s=tau)


@pytest.mark.parametrize(("sigma", "tau", "dt"), [(0.2, 30.0, 0.1), (0.5, 5.0, 1.0), (0.0, 10.0, 1.0),
                                                  (1.0, 2.0, 50.0)])
def test_gust_decay_coefficients(sigma: float, tau: float, dt: float) -> None:
    a, b = gust_decay(GustParams(sigma, tau), dt)
    assert a == pytest.approx(math.exp(-dt / tau), rel=1e-15)
    assert b == pytest.approx(sigma * math.sqrt(1.0 - math.exp(-2.0 * dt / tau)), rel=1e-12, abs=1e-300)
    assert a**2 * sigma**2 + b**2 == pytest.approx(sigma**2, rel=1e-12, abs=1e-300)  # variance kept


def _simulate(a: float, b: float, g0: float, noise: np.ndarray) -> np.ndarray:
    out = np.empty(noise.shape[0] + 1)
    g = g0
    out[0] = g
    for k, w in enumerate(noise.tolist(), start=1):
        g = a * g + b * w
        out[k] = g
    return out


def test_gust_stationary_std_and_autocorrelation() -> None:
    """One long seeded run: std -> sigma (5 %), lag-k autocorrelation -> a^k within 4 Bartlett
    standard errors of AR(1), var(r_k) ~ [(1+a^2)(1-a^2k)/(1-a^2) - 2k a^2k] / N."""
    sigma, tau, dt, n = 0.3, 5.0, 1.0, 200_000
    a, b = gust_decay(GustParams(sigma, tau), dt)
    rng = np.random.default_rng(20240611)
    g = _simulate(a, b, sigma * rng.standard_normal(), rng.standard_normal(n))
    assert float(np.std(g)) == pytest.approx(sigma, rel=0.05)
    centred = g - g.mean()
    var = float(np.mean(centred**2))
    for k in (1, 2, 5, 10):
        r_k = float(np.mean(centred[:-k] * centred[k:])) / var
        se = math.sqrt(((1 + a * a) * (1 - a ** (2 * k)) / (1 - a * a) - 2 * k * a ** (2 * k)) / n)
        assert abs(r_k - a**k) < 4.0 * se, (k, r_k, a**k, se)


def test_gust_converges_to_sigma_from_rest() -> None:
    """Many seeded chains started at 0: after 20 correlation times the spread across chains is sigma
    (the discrete recursion is exact, so the variance is sigma^2 (1 - a^2n) at every step)."""
    sigma, tau, dt, chains = 0.5, 8.0, 2.0, 20_000
    a, b = gust_decay(GustParams(sigma, tau), dt)
    rng = np.random.default_rng(7)
    g = np.zeros(chains)
    for step in range(1, 81):
        g = a * g + b * rng.standard_normal(chains)
        if step == 2:
            expected = sigma * math.sqrt(1.0 - a ** (2 * step))
            assert float(np.std(g)) == pytest.approx(expected, rel=0.05)
    assert float(np.std(g)) == pytest.approx(sigma, rel=0.05)

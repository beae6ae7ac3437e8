"""Where on its beam an echo came from (``planner.echoes.echo_point``, ``planner.echo_bearing``).

A sonar reports the nearest echo over its beam. From a plane seen at an incidence ``theta`` larger
than the half beam ``beta`` that is the edge of the beam nearer the normal, at range
``d / cos(theta - beta)`` for a plane ``d`` away; put on the axis it lies
``d (1 - cos(theta) / cos(theta - beta))`` in front of the plane. With ``range_slope`` the echo is
put on the edge towards which the range fell from the ping before, which for a plane is that edge:
on the plane itself.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from planner import config_layout as L
from planner.echoes import echo_point, forget_echo
from planner.metrics import polyline_distance_series
from planner.scenario import Scenario
from planner.simulator import simulate
from planner.state import A_LAST_ECHO_T, H_E, H_N, H_T, N_LOOP
from tests.planner.canal_cases import canal_scenario

HALF_BEAM = math.radians(1.5)
STEP = math.radians(1.8)
PERIOD_S = 0.08
WALL_M = 4.0  # the plane east = WALL_M; the sensor at the origin, its normal towards it is +east


def _cfg(on: bool) -> np.ndarray:
    cfg = np.zeros(L.N_CONFIG)
    cfg[L.C_ECHO_BEARING] = 1.0 if on else 0.0
    cfg[L.C_HALF_BEAM] = HALF_BEAM
    cfg[L.C_HEAD_STEP] = STEP
    cfg[L.C_PING_PERIOD] = PERIOD_S
    cfg[L.C_RANGE_NOISE] = 0.1
    return cfg


def _nearest_echo_m(off_normal_rad: float) -> float:
    """The nearest echo of a beam whose axis lies ``off_normal_rad`` off the plane's normal."""
    return WALL_M / math.cos(max(abs(off_normal_rad) - HALF_BEAM, 0.0))


def _ping(cfg: np.ndarray, ax: np.ndarray, t_s: float, off_normal_rad: float) -> tuple[float, float]:
    axis = math.pi / 2.0 - off_normal_rad  # compass bearing: the normal points east (90 degrees)
    return echo_point(cfg, ax, t_s, 0.0, 0.0, math.cos(axis), math.sin(axis), _nearest_echo_m(off_normal_rad))


@pytest.mark.parametrize("incidence_deg", [40.0, 60.0, 75.0, 82.0])
@pytest.mark.parametrize("towards_normal", [True, False])
def test_an_oblique_echo_lands_on_the_plane_and_on_the_axis_in_front_of_it(incidence_deg: float,
                                                                           towards_normal: bool) -> None:
    theta = math.radians(incidence_deg)
    before = theta + STEP if towards_normal else theta - STEP  # the head steps towards the normal or away
    for on in (False, True):
        ax = np.zeros(N_LOOP)
        forget_echo(ax)
        cfg = _cfg(on)
        _ping(cfg, ax, 0.0, before)
        _, east_m = _ping(cfg, ax, PERIOD_S, theta)
        in_front_m = WALL_M * (1.0 - math.cos(theta) / math.cos(theta - HALF_BEAM))
        if on:
            assert east_m == pytest.approx(WALL_M, abs=1e-9)
        else:
            assert WALL_M - east_m == pytest.approx(in_front_m, rel=1e-9)
            assert in_front_m > 0.02


def test_near_the_normal_either_edge_is_as_near_the_plane_as_the_axis() -> None:
    cfg = _cfg(True)
    ax = np.zeros(N_LOOP)
    forget_echo(ax)
    _ping(cfg, ax, 0.0, math.radians(2.0))
    _, east_m = _ping(cfg, ax, PERIOD_S, math.radians(0.2))
    assert abs(east_m - WALL_M) < WALL_M * (1.0 - math.cos(2.0 * HALF_BEAM)) + 1e-12


def test_without_a_neighbouring_echo_before_it_an_echo_stays_on_the_axis() -> None:
    cfg = _cfg(True)
    theta = math.radians(70.0)
    axis_east = _nearest_echo_m(theta) * math.cos(theta)
    for before_s, before_rad in ((None, 0.0), (3.0 * PERIOD_S, theta + STEP), (PERIOD_S, theta + 4.0 * STEP)):
        ax = np.zeros(N_LOOP)
        forget_echo(ax)
        if before_s is not None:
            _ping(cfg, ax, 0.0, before_rad)
        _, east_m = _ping(cfg, ax, before_s if before_s is not None else 0.0, theta)
        assert east_m == pytest.approx(axis_east, rel=1e-12)
    assert ax[A_LAST_ECHO_T] == pytest.approx(PERIOD_S)  # remembered for the next ping


STRAIGHT = np.array([[0.0, 0.0], [400.0, 0.0]])
SEEDS = (0, 1, 2)


def _true_offsets_m(scenario: Scenario, bearing: str) -> tuple[float, float]:
    """Mean true wall distance less the standoff (settled: after 80 s, before the last 20 s), and
    the run's RMSE, over the seeds."""
    planner = dataclasses.replace(scenario.planner, echo_bearing=bearing)
    result = simulate(dataclasses.replace(scenario, planner=planner),
                      rngs=[np.random.default_rng(s) for s in SEEDS], record_pings=False)
    # the followed (starboard) bank
    wall = np.ascontiguousarray(scenario.world.wall_segments(scenario.task.wall_index))
    errors = []
    for b in range(len(SEEDS)):
        rows = result.trajectory(b)
        settled = (rows[:, H_T] > 80.0) & (rows[:, H_T] < rows[-1, H_T] - 20.0)
        distance = polyline_distance_series(np.ascontiguousarray(rows[settled, H_N]),
                                            np.ascontiguousarray(rows[settled, H_E]), wall)
        errors.append(distance - scenario.task.wall_distance_m)
    error = np.concatenate(errors)
    return float(np.mean(error)), float(np.sqrt(np.mean(error**2)))


@pytest.mark.parametrize("kind", ["fixed_fuzzy", "los"])
def test_on_a_straight_bank_the_vehicle_holds_the_true_standoff(kind: str) -> None:
    """On the axis the sensed wall lies in front of the bank, and the vehicle holds the sensed one
    at the standoff, 0.2-0.3 m too far from the bank; from the beam's edge it holds the bank's."""
    scenario = canal_scenario(STRAIGHT, 20.0, "starboard", kind=kind)
    axis_mean, axis_rmse = _true_offsets_m(scenario, "axis")
    edge_mean, edge_rmse = _true_offsets_m(scenario, "range_slope")
    assert axis_mean > 0.15
    assert abs(edge_mean) < 0.08
    assert edge_rmse < 0.8 * axis_rmse

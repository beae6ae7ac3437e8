"""The unlabelled echo model against the sonar equation, Rayleigh fading's moments and the geometry
of a surface bounce, and its false returns against their configured rates."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import stats

from planner import config_layout as L
from planner.echo_model import (
    ECHO_DRAWS,
    HIT_CLUTTER,
    HIT_MULTIPATH,
    HIT_NONE,
    HIT_TARGET,
    HIT_WALL,
    RAYLEIGH_MEAN_DB,
    RAYLEIGH_STD_DB,
    EchoParams,
    fading_db,
    mean_excess_db,
    strongest_echo,
    target_strength_from_echo,
)
from planner.errors import PlannerError
from planner.scenario import PlannerConfig, Route, Scenario, SimParams
from planner.simulator import simulate
from planner.sonar import SonarParams
from planner.state import P_FLAGS, P_INTENSITY, P_RANGE, PING_FALSE
from planner.tasks import WaypointsTask
from planner.vehicle import StartState
from planner.world import build_world


def _cfg(fom_db=110.0, absorb=0.2, clutter=0.0, clutter_db=3.0, multipath=0.0, loss_db=6.0, depth_m=5.0,
         range_m=60.0):
    cfg = np.zeros(L.N_CONFIG)
    cfg[L.C_SONAR_RANGE] = range_m
    cfg[L.C_ECHO_FOM] = fom_db
    cfg[L.C_ECHO_ABSORB] = absorb
    cfg[L.C_ECHO_TS_WALL] = -10.0
    cfg[L.C_ECHO_TS_OBSTACLE] = 0.0
    cfg[L.C_ECHO_TS_TARGET] = -15.0
    cfg[L.C_ECHO_CLUTTER] = clutter
    cfg[L.C_ECHO_CLUTTER_DB] = clutter_db
    cfg[L.C_ECHO_MULTIPATH] = multipath
    cfg[L.C_ECHO_MP_LOSS] = loss_db
    cfg[L.C_ECHO_DEPTH] = depth_m
    return cfg


def _echoes(cfg, best_m, kind, n, seed=0):
    draws = np.random.default_rng(seed).random((n, ECHO_DRAWS))
    return [strongest_echo(cfg, best_m, kind, draws[k]) for k in range(n)]


def test_fading_has_the_exponential_distributions_moments_in_db():
    # 10 log10(E), E ~ Exp(1): mean -10 gamma / ln 10 = -2.507 dB, std 10 pi / (sqrt(6) ln 10) = 5.570 dB
    u = (np.arange(400_000) + 0.5) / 400_000
    levels = np.array([fading_db(x) for x in u[::4]])
    assert RAYLEIGH_MEAN_DB == pytest.approx(-2.5068, abs=1e-4)
    assert RAYLEIGH_STD_DB == pytest.approx(5.5700, abs=1e-4)
    assert levels.mean() == pytest.approx(RAYLEIGH_MEAN_DB, abs=0.02)
    assert levels.std() == pytest.approx(RAYLEIGH_STD_DB, abs=0.02)


def test_mean_excess_is_the_sonar_equation():
    cfg = _cfg(fom_db=110.0, absorb=0.2)
    # FOM + TS - 2 (20 log10 R + alpha R), written out at 30 m for a target of -15 dB
    assert mean_excess_db(cfg, -15.0, 30.0) == pytest.approx(110.0 - 15.0 - 40.0 * math.log10(30.0) - 12.0)


@pytest.mark.parametrize("mean_db", [-3.0, 0.0, 3.0, 8.0])
def test_detection_probability_is_rayleighs(mean_db):
    """An echo of mean excess m dB is detected with probability exp(-10^(-m/10)) (Rayleigh fading)."""
    range_m = 30.0
    cfg = _cfg()
    cfg[L.C_ECHO_FOM] += mean_db - mean_excess_db(cfg, -15.0, range_m)  # the mean excess at 30 m: mean_db
    n = 20_000
    detected = sum(kind == HIT_TARGET for _, _, kind in _echoes(cfg, range_m, HIT_TARGET, n))
    p = math.exp(-(10.0 ** (-mean_db / 10.0)))
    assert abs(detected / n - p) < 4.0 * math.sqrt(p * (1.0 - p) / n)


def test_the_strength_read_off_the_echoes_is_the_targets_less_the_fadings_mean():
    cfg = _cfg()
    echoes = _echoes(cfg, 12.0, HIT_TARGET, 20_000)
    strengths = [target_strength_from_echo(cfg, excess, r) for r, excess, kind in echoes
                 if kind == HIT_TARGET]
    assert len(strengths) > 19_900  # 38 dB above threshold: all but a handful detected
    assert np.mean(strengths) == pytest.approx(-15.0 + RAYLEIGH_MEAN_DB, abs=0.15)


def test_multipath_ghost_lies_where_the_surface_bounce_puts_it():
    """A wall echo by the surface: half the direct path plus the path from the wall to the sensor's
    image above the surface (image method), written out here with vectors."""
    depth_m = 4.0
    cfg = _cfg(multipath=1.0, depth_m=depth_m)
    for range_m in (3.0, 10.0, 25.0):
        sensor = np.array([0.0, -depth_m])  # (horizontal, vertical), the surface at 0
        image = np.array([0.0, depth_m])
        wall = np.array([range_m, -depth_m])
        apparent = 0.5 * (np.linalg.norm(wall - sensor) + np.linalg.norm(wall - image))
        echoes = _echoes(cfg, range_m, HIT_WALL, 2000)
        ranges = {round(r, 9) for r, _, kind in echoes if kind == HIT_MULTIPATH}
        assert ranges == {round(float(apparent), 9)}


@pytest.mark.parametrize("range_m", [4.0, 10.0, 40.0])
def test_a_multipath_ghost_is_reported_when_it_is_the_stronger_echo(range_m):
    """With the bounce on every ping, the ghost (mean D dB below the direct echo) wins as often as
    the weaker in the mean of two Rayleigh-faded echoes does: ``P(E2 / E1 > 10^(D/10)) = 1 / (1 +
    10^(D/10))`` for independent ``E1, E2 ~ Exp(1)``."""
    cfg = _cfg(multipath=1.0, depth_m=5.0)
    ghost_m = 0.5 * (range_m + math.sqrt(range_m**2 + 100.0))
    d_db = 6.0 + 40.0 * math.log10(ghost_m / range_m) + 0.4 * (ghost_m - range_m)
    p = 1.0 / (1.0 + 10.0 ** (d_db / 10.0))
    n = 20_000
    kinds = [kind for _, _, kind in _echoes(cfg, range_m, HIT_WALL, n)]
    share = kinds.count(HIT_MULTIPATH) / n
    assert abs(share - p) < 4.0 * math.sqrt(p * (1.0 - p) / n) + 1e-4
    if range_m <= 10.0:  # 40 dB or more above threshold: every ping detects one of them
        assert kinds.count(HIT_WALL) + kinds.count(HIT_MULTIPATH) == n


def test_clutter_is_seen_where_nothing_is_and_loses_to_a_strong_echo():
    cfg = _cfg(clutter=0.2, clutter_db=3.0)
    n = 20_000
    open_water = _echoes(cfg, math.inf, HIT_NONE, n)
    p = 0.2 * math.exp(-(10.0 ** (-3.0 / 10.0)))  # occurs, and its fading leaves it above threshold
    seen = [r for r, _, kind in open_water if kind == HIT_CLUTTER]
    assert abs(len(seen) / n - p) < 4.0 * math.sqrt(p * (1.0 - p) / n)
    assert stats.kstest(np.array(seen) / 60.0, "uniform").pvalue > 1e-3
    near_target = [kind for _, _, kind in _echoes(cfg, 8.0, HIT_TARGET, 2000)]
    assert near_target.count(HIT_TARGET) == 2000  # 50 dB above threshold: clutter never wins


def test_echo_params_refuse_bad_values():
    with pytest.raises(PlannerError, match="model"):
        EchoParams(model="psychic")
    with pytest.raises(PlannerError, match="clutter_prob"):
        EchoParams(clutter_prob=1.0)


def test_the_kernels_pings_in_open_water_are_clutter_at_its_rate():
    """End to end: a vehicle crossing open water hears only clutter, at the configured rate, each
    ping flagged false and carrying its excess."""
    echo = EchoParams(model="unlabelled", clutter_prob=0.1, clutter_mean_db=6.0)
    sonar = SonarParams(range_m=40.0, dropout_prob=0.0, echo=echo)
    scenario = Scenario(world=build_world([]), route=Route(np.array([[200.0, 0.0]])), task=WaypointsTask(),
                        start=StartState((0.0, 0.0), 5.0, 0.0, 1.0), sonar=sonar,
                        planner=PlannerConfig(kind="los"), sim=SimParams(0.2, 60.0, 0))
    result = simulate(scenario, rngs=[np.random.default_rng(7)], record_pings=True)
    pings = result.pings[0]
    returned = np.isfinite(pings[:, P_RANGE])
    p = 0.1 * math.exp(-(10.0 ** (-6.0 / 10.0)))
    n = pings.shape[0]
    assert abs(returned.mean() - p) < 4.0 * math.sqrt(p * (1.0 - p) / n)
    flags = pings[returned, P_FLAGS].astype(np.int64)
    assert np.all(flags & int(PING_FALSE))
    assert np.all(pings[returned, P_INTENSITY] > 0.0)
    labelled_sonar = dataclasses.replace(sonar, echo=EchoParams(model="labelled"))
    labelled = dataclasses.replace(scenario, sonar=labelled_sonar)
    quiet = simulate(labelled, rngs=[np.random.default_rng(7)], record_pings=True).pings[0]
    assert not np.isfinite(quiet[:, P_RANGE]).any()  # the idealised sonar hears nothing there

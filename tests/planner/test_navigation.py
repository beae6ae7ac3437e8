"""Navigation: the dead-reckoned pose and the current estimate against their analytic behaviour.

- DVL noise alone: the position error is a random walk, E|e|^2 = 2 sigma_v^2 dt t (both axes).
- An AHRS bias alone: the vehicle steers its estimate along the route, so the truth turns away by
  the bias: the error after a straight run of length d is 2 d sin(b / 2).
- The current filter (first order, gain a = dt / tau) of white water-track noise sigma_w: steady-state
  error sigma_w sqrt(a / (2 - a)) per axis, no bias.
- Position fixes without noise put the estimate on the truth at every fix.
- Ideal navigation is the truth; a dead-reckoning run is the same alone and in a batch.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from missions import load_mission
from missions.compile import compile_mission
from planner.navigation import NavigationParams
from planner.run_metrics import compute_metrics
from planner.simulator import simulate
from planner.state import H_CUR_E, H_CUR_EST_E, H_CUR_EST_N, H_CUR_N, H_E, H_N, H_NAV_E, H_NAV_N, H_T

QUIET = dict(
    dvl_noise_mps=0.0,
    dvl_scale_sigma=0.0,
    dvl_dropout_prob=0.0,
    water_track_noise_mps=0.0,
    ahrs_noise_rad=0.0,
    ahrs_bias_sigma_rad=0.0,
)


def _open_water(max_time_s: float, current: Any = (0.0, 0.0), **navigation: Any) -> Any:
    """A straight 2 km leg north in open water (nothing for the sonar), flown for ``max_time_s``."""
    mission = load_mission(
        {
            "format": "auv-mission/1",
            "name": "open water",
            "start": {"position_m": [0, 0], "speed_mps": 1.5},
            "route": {"waypoints_m": [[2000, 0]]},
            "task": {"kind": "waypoints"},
            "planner": {"kind": "los"},
            "environment": {"current": {"kind": "uniform", "velocity_mps": list(current)}},
            "grid": {"cell_m": 5.0},
            "sim": {"dt_s": 0.2, "max_time_s": max_time_s},
        }
    )
    scenario = compile_mission(mission)
    return dataclasses.replace(scenario, navigation=NavigationParams(**{**QUIET, **navigation}))


def _histories(scenario: Any, n: int, first_seed: int = 0) -> np.ndarray:
    result = simulate(scenario, rngs=[np.random.default_rng(first_seed + k) for k in range(n)])
    assert (result.n_rows == result.n_rows[0]).all()
    return np.stack([result.trajectory(b) for b in range(n)])


def test_dvl_noise_drifts_as_a_random_walk() -> None:
    sigma_v, dt_s = 0.05, 0.2
    rows = _histories(_open_water(200.0, model="dead_reckoning", dvl_noise_mps=sigma_v), 240)
    error2 = (rows[:, :, H_NAV_N] - rows[:, :, H_N]) ** 2 + (rows[:, :, H_NAV_E] - rows[:, :, H_E]) ** 2
    for t_s in (50.0, 100.0, 200.0):
        k = int(round(t_s / dt_s))
        assert rows[0, k, H_T] == pytest.approx(t_s)
        expected = 2.0 * sigma_v**2 * dt_s * t_s
        # 240 draws of a chi-square with 2 degrees of freedom: the mean is within 20 % (3 sigma)
        assert error2[:, k].mean() == pytest.approx(expected, rel=0.2)


def test_a_heading_bias_turns_the_true_track_away() -> None:
    """Steering by a biased AHRS, the vehicle keeps its estimate on the route while the truth is the
    estimate turned by the episode's bias about the start: the same angle at every step, so the
    error grows as 2 d sin(b / 2) with the distance d run."""
    sigma_b = math.radians(2.0)
    rows = _histories(_open_water(300.0, model="dead_reckoning", ahrs_bias_sigma_rad=sigma_b), 1, 5)[0]
    late = rows[rows[:, H_T] >= 20.0]
    turned = np.arctan2(late[:, H_E], late[:, H_N]) - np.arctan2(late[:, H_NAV_E], late[:, H_NAV_N])
    bias = turned[-1]
    assert 0.05 * sigma_b < abs(bias) < 4.0 * sigma_b  # a draw of N(0, sigma_b)
    np.testing.assert_allclose(turned, bias, atol=1e-9)
    d = np.hypot(late[:, H_NAV_N], late[:, H_NAV_E])
    error = np.hypot(late[:, H_NAV_N] - late[:, H_N], late[:, H_NAV_E] - late[:, H_E])
    np.testing.assert_allclose(error, 2.0 * d * np.sin(abs(bias) / 2.0), rtol=1e-6)
    assert np.abs(late[:, H_NAV_E]).max() < 0.5  # the estimate keeps to the route, north


def test_the_current_filter_errs_as_its_analytic_steady_state() -> None:
    sigma_w, dt_s, tau_s = 0.05, 0.2, 10.0
    rows = _histories(
        _open_water(
            300.0,
            (0.3, -0.2),
            model="dead_reckoning",
            water_track_noise_mps=sigma_w,
            current_filter_tau_s=tau_s,
        ),
        60,
    )
    settled = rows[:, int(100.0 / dt_s) :]  # ten time constants in
    err_n = (settled[:, :, H_CUR_EST_N] - settled[:, :, H_CUR_N]).ravel()
    err_e = (settled[:, :, H_CUR_EST_E] - settled[:, :, H_CUR_E]).ravel()
    gain = dt_s / tau_s
    expected = sigma_w * math.sqrt(gain / (2.0 - gain))
    for err in (err_n, err_e):
        assert err.std() == pytest.approx(expected, rel=0.1)
        assert abs(err.mean()) < 0.2 * expected


def test_noise_free_fixes_put_the_estimate_on_the_truth() -> None:
    period_s = 10.0
    rows = _histories(
        _open_water(
            100.0, model="dead_reckoning", dvl_noise_mps=0.05, fix_period_s=period_s, fix_noise_m=0.0
        ),
        1,
    )[0]
    error = np.hypot(rows[:, H_NAV_N] - rows[:, H_N], rows[:, H_NAV_E] - rows[:, H_E])
    at_fixes = np.isclose(np.mod(rows[:, H_T] + 1e-9, period_s), 0.0, atol=1e-6) & (rows[:, H_T] > 0)
    assert at_fixes.sum() == 10
    assert np.all(error[at_fixes] == 0.0)
    assert error[~at_fixes].max() > 0.0


def test_ideal_navigation_is_the_truth() -> None:
    rows = _histories(_open_water(60.0, (0.2, 0.1), model="ideal"), 1)[0]
    assert np.array_equal(rows[:, H_NAV_N], rows[:, H_N]) and np.array_equal(rows[:, H_NAV_E], rows[:, H_E])
    assert np.array_equal(rows[1:, H_CUR_EST_N], rows[1:, H_CUR_N])
    result = simulate(_open_water(60.0, (0.2, 0.1), model="ideal"), rngs=[np.random.default_rng(0)])
    metrics = compute_metrics(result, 0)
    assert metrics["nav_error_max_m"] == 0.0 and metrics["current_error_rmse_mps"] == 0.0
    assert metrics["mean_speed_mps"] == pytest.approx(metrics["path_length_m"] / metrics["duration_s"])


def test_dead_reckoning_alone_equals_in_a_batch() -> None:
    scenario = _open_water(
        60.0, (0.2, 0.1), **{**dataclasses.asdict(NavigationParams()), "model": "dead_reckoning"}
    )
    alone = simulate(scenario, rngs=[np.random.default_rng(3)]).trajectory(0)
    batched = simulate(scenario, rngs=[np.random.default_rng(k) for k in range(4)]).trajectory(3)
    assert np.array_equal(alone, batched, equal_nan=True)
    assert np.abs(alone[:, H_NAV_N] - alone[:, H_N]).max() > 0.0


def test_a_wall_within_the_dvl_beams_reach_is_told_by_geometry():
    """The beams lean 30 degrees from the vertical: at 3 m altitude they meet the bottom
    3 tan 30 = 1.732 m out. A wall nearer than that stands in a beam's way, farther it does not."""
    from planner import config_layout as L
    from planner.geometry import build_segment_index
    from planner.navigation import dvl_near_wall
    from planner.state import Environment

    segments = np.array([[0.0, 0.0, 100.0, 0.0]])  # a wall along the north axis
    index = build_segment_index(segments, 60.0)
    env = Environment(segments, index.meta, index.starts, index.items, np.zeros((0, 5)), False, np.zeros(1),
                      np.zeros((1, 2)))
    params = NavigationParams(model="dead_reckoning", dvl_altitude_m=3.0)
    assert params.dvl_reach_m == pytest.approx(3.0 * math.tan(math.radians(30.0)))
    cfg = np.zeros(L.N_CONFIG)
    cfg[L.C_NAV_DVL_REACH] = params.dvl_reach_m
    for east_m, near in ((1.70, True), (-1.70, True), (1.76, False), (10.0, False)):
        assert dvl_near_wall(cfg, env, 50.0, east_m) is near, east_m
    cfg[L.C_NAV_DVL_REACH] = 0.0  # altitude 0: the beams meet the bottom under the vehicle
    assert not dvl_near_wall(cfg, env, 50.0, 0.5)


def _along_wall(east_m: float, **navigation: Any) -> Any:
    """``_open_water``'s leg with a wall ``east_m`` to starboard of it, the vehicle speeding up from
    0.3 m/s (a held DVL velocity then lags the truth)."""
    from planner.world import build_world

    scenario = _open_water(60.0, **navigation)
    wall = np.array([[-50.0, east_m], [2500.0, east_m]])
    start = dataclasses.replace(scenario.start, speed_mps=0.3)
    return dataclasses.replace(scenario, world=build_world([wall]), start=start)


def test_dvl_dropouts_come_near_walls_only():
    """All noise off but the near-wall dropouts (half the samples lost): beside a wall 1 m off the
    track the held velocities lag the accelerating vehicle and the estimate falls behind; 10 m off,
    beyond the beams' 1.7 m reach, nothing is lost and the estimate is the truth."""
    near = _histories(_along_wall(1.0, model="dead_reckoning", dvl_near_wall_dropout_prob=0.5), 4)
    far = _histories(_along_wall(10.0, model="dead_reckoning", dvl_near_wall_dropout_prob=0.5), 4)

    def error(h: np.ndarray) -> np.ndarray:
        return np.hypot(h[:, :, H_NAV_N] - h[:, :, H_N], h[:, :, H_NAV_E] - h[:, :, H_E]).max(axis=1)

    assert np.all(error(far) < 1e-9)
    assert np.all(error(near) > 0.05)


def test_a_route_ends_at_the_goal_not_at_the_edge_of_its_tolerance() -> None:
    """A 200 m leg north, goal tolerance 5 m. The vehicle stops once it believes itself within a
    fifth of the tolerance (``GOAL_ARRIVAL_SHARE``): with ideal navigation 1 m short, less one step.
    With a held AHRS bias b alone the truth is the belief turned by b about the start, so it truly
    ends ``sqrt((200 - 199 cos b)^2 + (199 sin b)^2)`` from the goal: 3.6 m at b = 1 deg, within
    the tolerance. (Stopping at the tolerance's edge, as the vehicle did, left the navigation no
    room: 6.0 m, a miss.)"""
    from planner.state import H_NAV_YAW, H_YAW
    from planner.task_progress import GOAL_ARRIVAL_SHARE

    def leg(**navigation: Any) -> Any:
        scenario = _open_water(300.0, **navigation)
        route = dataclasses.replace(scenario.route, waypoints_m=np.array([[200.0, 0.0]]),
                                    goal_tolerance_m=5.0)
        return dataclasses.replace(scenario, route=route)

    step_m = 1.5 * 0.2
    arrive_m = GOAL_ARRIVAL_SHARE * 5.0
    ideal = compute_metrics(simulate(leg(model="ideal"), rngs=[np.random.default_rng(0)]), 0)
    assert ideal["reached_goal"]
    assert arrive_m - step_m <= ideal["goal_miss_m"] <= arrive_m
    for seed in range(4):
        result = simulate(leg(model="dead_reckoning", ahrs_bias_sigma_rad=math.radians(1.0)),
                          rngs=[np.random.default_rng(seed)])
        rows = result.trajectory(0)
        bias_rad = float(np.median(np.angle(np.exp(1j * (rows[:, H_NAV_YAW] - rows[:, H_YAW])))))
        believed_m = 200.0 - arrive_m
        expected = math.hypot(200.0 - believed_m * math.cos(bias_rad), believed_m * math.sin(bias_rad))
        metrics = compute_metrics(result, 0)
        assert metrics["goal_miss_m"] == pytest.approx(expected, abs=step_m)
        assert metrics["reached_goal"] == (metrics["goal_miss_m"] <= 5.0)

"""3-DOF vehicle model (planner.vehicle) against the analytic solutions of its first-order lags."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.angles import wrap_pi
from planner.errors import PlannerError
from planner.vehicle import N_VEHICLE_STATE, VehicleParams, heading_gain_per_s, step_vehicle

FAST = settings(max_examples=200, deadline=None)
MAX_SPEED = 2.57
MAX_RATE = math.radians(8.0)
T_U = 4.0
T_R = 1.5


def _state(north: float = 0.0, east: float = 0.0, yaw: float = 0.0, speed: float = 0.0,
           rate: float = 0.0) -> np.ndarray:
    return np.array([north, east, yaw, speed, rate], dtype=np.float64)


def _step(state: np.ndarray, speed_cmd: float, yaw_cmd: float, current: tuple[float, float] = (0.0, 0.0),
          dt: float = 0.1, t_u: float = T_U, t_r: float = T_R, gain: float | None = None) -> None:
    step_vehicle(state, speed_cmd, yaw_cmd, current[0], current[1], MAX_SPEED, MAX_RATE, t_u, t_r,
                 heading_gain_per_s(t_r) if gain is None else gain, dt)


def test_state_width() -> None:
    assert N_VEHICLE_STATE == 5


@pytest.mark.parametrize(("u0", "u_cmd", "dt", "n"), [(0.0, 2.0, 0.1, 50), (2.5, 0.5, 0.25, 40),
                                                       (1.0, 1.0, 1.0, 10), (0.0, 1.5, 2.0, 7)])
def test_speed_first_order_response_is_exact(u0: float, u_cmd: float, dt: float, n: int) -> None:
    state = _state(yaw=0.3, speed=u0)
    for k in range(1, n + 1):
        _step(state, u_cmd, 0.3, dt=dt)
        assert state[3] == pytest.approx(u_cmd + (u0 - u_cmd) * math.exp(-k * dt / T_U), abs=1e-12)


@pytest.mark.parametrize(("speed_cmd", "limit"), [(10.0, MAX_SPEED), (-3.0, 0.0)])
def test_speed_command_clipped(speed_cmd: float, limit: float) -> None:
    state = _state(speed=1.0)
    for k in range(1, 201):
        _step(state, speed_cmd, 0.0, dt=0.5)
        assert 0.0 <= state[3] <= MAX_SPEED
        assert state[3] == pytest.approx(limit + (1.0 - limit) * math.exp(-k * 0.5 / T_U), abs=1e-12)
    assert state[3] == pytest.approx(limit, abs=1e-9)


@pytest.mark.parametrize("heading_error", [2.0, -2.0, 3.0, -3.1])
def test_yaw_rate_saturates_and_yaw_integrates_exactly(heading_error: float) -> None:
    """A large heading error saturates the rate command; then r(t) = r_max (1 - exp(-t/T_r)) and the
    yaw turned is its integral r_max (t - T_r (1 - exp(-t/T_r)))."""
    assert heading_gain_per_s(T_R) * abs(heading_error) > MAX_RATE
    sign = math.copysign(1.0, heading_error)
    state = _state(speed=1.0)
    turned = 0.0
    dt = 0.1
    for k in range(1, 101):
        before = state[2]
        _step(state, 1.0, wrap_pi(state[2] + heading_error), dt=dt)
        turned += wrap_pi(state[2] - before)
        t = k * dt
        assert abs(state[4]) <= MAX_RATE + 1e-15
        assert state[4] == pytest.approx(sign * MAX_RATE * (1.0 - math.exp(-t / T_R)), abs=1e-12)
        assert turned == pytest.approx(sign * MAX_RATE * (t - T_R * (1.0 - math.exp(-t / T_R))), abs=1e-9)
    assert abs(state[4]) == pytest.approx(MAX_RATE, rel=2e-3)  # 10 s = 6.7 T_r


def test_straight_line_with_current() -> None:
    """Zero heading error and no yaw rate: a straight line; ground velocity = u (cos, sin) + current.
    Positions use the midpoint speed of each step (trapezoid of the exact u(t))."""
    yaw, u0, u_cmd, current, dt, n = 0.7, 0.5, 2.0, (0.3, -0.2), 0.1, 200
    state = _state(north=10.0, east=-5.0, yaw=yaw, speed=u0)
    for _ in range(n):
        _step(state, u_cmd, yaw, current=current, dt=dt)
    speeds = u_cmd + (u0 - u_cmd) * np.exp(-np.arange(n + 1) * dt / T_U)
    water_distance = float(np.sum(0.5 * (speeds[1:] + speeds[:-1])) * dt)
    t = n * dt
    assert state[0] == pytest.approx(10.0 + water_distance * math.cos(yaw) + current[0] * t, abs=1e-9)
    assert state[1] == pytest.approx(-5.0 + water_distance * math.sin(yaw) + current[1] * t, abs=1e-9)
    assert state[2] == pytest.approx(yaw, abs=1e-12)
    # against the exact integral of u(t): the trapezoid error is at most t dt^2 max|u''| / 12
    exact = u_cmd * t + (u0 - u_cmd) * T_U * (1.0 - math.exp(-t / T_U))
    bound = t * dt**2 * abs(u0 - u_cmd) / T_U**2 / 12.0
    assert abs(water_distance - exact) <= bound
    assert water_distance != exact  # the bound is not vacuous


@FAST
@given(st.floats(-math.pi, math.pi), st.floats(0.0, 2.5), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0),
       st.floats(0.01, 2.0))
def test_one_step_ground_displacement(yaw: float, speed: float, c_n: float, c_e: float, dt: float) -> None:
    """At constant speed and heading one step moves u dt (cos yaw, sin yaw) + c dt exactly."""
    state = _state(north=1.0, east=2.0, yaw=yaw, speed=speed)
    _step(state, speed, yaw, current=(c_n, c_e), dt=dt)
    assert state[0] == pytest.approx(1.0 + (speed * math.cos(yaw) + c_n) * dt, abs=1e-9)
    assert state[1] == pytest.approx(2.0 + (speed * math.sin(yaw) + c_e) * dt, abs=1e-9)
    assert state[3] == pytest.approx(speed, abs=1e-12)
    assert -math.pi <= state[2] < math.pi


@pytest.mark.parametrize("t_r", [0.5, 1.5, 4.0])
def test_heading_gain_gives_damping_ratio_0_8(t_r: float) -> None:
    """Closed loop T psi'' + psi' + K psi = 0: zeta = 1 / (2 sqrt(K T)); K = 1/(4 zeta^2 T)."""
    gain = heading_gain_per_s(t_r)
    assert gain == pytest.approx(1.0 / (4.0 * 0.64 * t_r), rel=1e-12)
    poles = np.roots([t_r, 1.0, gain])
    zeta = -poles[0].real / abs(poles[0])
    assert zeta == pytest.approx(0.8, rel=1e-9)
    assert VehicleParams(yaw_time_constant_s=t_r).heading_gain_per_s == gain


def test_small_heading_step_overshoots_like_a_zeta_0_8_loop() -> None:
    """Unsaturated step response of the heading loop: overshoot exp(-pi zeta / sqrt(1 - zeta^2)) = 1.52 %."""
    step_rad, dt = 0.05, 0.005
    assert heading_gain_per_s(T_R) * step_rad < MAX_RATE
    state = _state(speed=1.0)
    peak = 0.0
    for _ in range(int(40.0 / dt)):
        _step(state, 1.0, step_rad, dt=dt)
        peak = max(peak, state[2])
    overshoot = peak / step_rad - 1.0
    assert overshoot == pytest.approx(math.exp(-math.pi * 0.8 / 0.6), abs=5e-4)
    assert state[2] == pytest.approx(step_rad, abs=1e-5)


def test_vehicle_params_defaults_valid() -> None:
    params = VehicleParams()
    assert params.cruise_speed_mps <= params.max_speed_mps


@pytest.mark.parametrize("field", ["length_m", "max_speed_mps", "max_yaw_rate_rad_s", "speed_time_constant_s",
                                   "yaw_time_constant_s", "safety_radius_m"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan])
def test_vehicle_params_positive_fields(field: str, value: float) -> None:
    with pytest.raises(PlannerError, match=f"vehicle.{field}"):
        VehicleParams(**{field: value})


@pytest.mark.parametrize("cruise", [0.0, -0.5, 3.0, math.nan])
def test_vehicle_params_cruise_speed(cruise: float) -> None:
    with pytest.raises(PlannerError, match="vehicle.cruise_speed_mps"):
        VehicleParams(cruise_speed_mps=cruise, max_speed_mps=2.57)

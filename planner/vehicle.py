"""3-DOF AUV model (north, east, yaw) with first-order surge and yaw-rate response.

State per vehicle (one row of a ``(B, 5)`` array): ``[north_m, east_m, yaw_rad, speed_mps,
yaw_rate_rad_s]``; ``speed_mps`` is surge through the water. Ground velocity is the water-relative
velocity plus the current at the vehicle (Fossen: ``nu = nu_r + nu_c``)::

    d north / dt = u cos(yaw) + c_north        d yaw / dt = r
    d east  / dt = u sin(yaw) + c_east
    d u / dt = (u_cmd - u) / T_u               d r / dt = (r_cmd - r) / T_r

``u`` is clipped to [0, max_speed], ``r_cmd`` to +/- max_yaw_rate. The first-order lags are
integrated exactly over a step (zero-order hold on the command), positions with the midpoint
heading. The heading autopilot is a P loop on the heading error whose gain makes the yaw loop
damped with ratio 0.8 for the given yaw time constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner import config_layout as L
from planner.angles import wrap_pi
from planner.errors import PlannerError
from planner.jit import jit, jit_phase
from planner.state import A_VG_E, A_VG_N, N_VEHICLE, V_E, V_N, V_RATE, V_SPEED, V_YAW

__all__ = ["VehicleParams", "StartState", "N_VEHICLE_STATE", "step_vehicle", "heading_gain_per_s",
           "move_vehicle", "course_over_ground"]

N_VEHICLE_STATE = N_VEHICLE  # north, east, yaw, speed, yaw rate (planner.state.V_*)
YAW_DAMPING_RATIO = 0.8


@dataclass(frozen=True)
class VehicleParams:
    """Vehicle limits and response; defaults are the paper's 5.5 m AUV (5 kn max)."""

    length_m: float = 5.5
    max_speed_mps: float = 2.57
    cruise_speed_mps: float = 1.5
    max_yaw_rate_rad_s: float = math.radians(8.0)
    speed_time_constant_s: float = 4.0
    yaw_time_constant_s: float = 1.5
    safety_radius_m: float = 1.5

    def __post_init__(self) -> None:
        for name in ("length_m", "max_speed_mps", "max_yaw_rate_rad_s", "speed_time_constant_s",
                     "yaw_time_constant_s", "safety_radius_m"):
            if not getattr(self, name) > 0.0:
                raise PlannerError(f"vehicle.{name} must be > 0, got {getattr(self, name)}")
        if not 0.0 < self.cruise_speed_mps <= self.max_speed_mps:
            raise PlannerError("vehicle.cruise_speed_mps must be in (0, max_speed_mps]")

    @property
    def heading_gain_per_s(self) -> float:
        return heading_gain_per_s(self.yaw_time_constant_s)


def heading_gain_per_s(yaw_time_constant_s: float) -> float:
    """P gain of the heading loop: r_cmd = K * heading error; zeta = 0.8 for the lag T_r."""
    return 1.0 / (4.0 * YAW_DAMPING_RATIO**2 * yaw_time_constant_s)


@dataclass(frozen=True)
class StartState:
    """Initial pose and speed (SI, radians)."""

    position_m: tuple[float, float] = (0.0, 0.0)
    depth_m: float = 5.0
    yaw_rad: float = 0.0
    speed_mps: float = 1.0


@jit
def step_vehicle(state, speed_cmd_mps, yaw_cmd_rad, current_north_mps, current_east_mps,
                 max_speed_mps, max_yaw_rate_rad_s, speed_time_constant_s, yaw_time_constant_s,
                 heading_gain, dt_s):
    """Advance one vehicle's state row ``(5,)`` (``planner.state.V_*``) in place by ``dt_s``
    seconds."""
    yaw_rate_cmd = heading_gain * wrap_pi(yaw_cmd_rad - state[V_YAW])
    if yaw_rate_cmd > max_yaw_rate_rad_s:
        yaw_rate_cmd = max_yaw_rate_rad_s
    elif yaw_rate_cmd < -max_yaw_rate_rad_s:
        yaw_rate_cmd = -max_yaw_rate_rad_s
    speed_cmd = min(max(speed_cmd_mps, 0.0), max_speed_mps)
    speed_old = state[V_SPEED]
    rate_old = state[V_RATE]
    a_u = 1.0 - math.exp(-dt_s / speed_time_constant_s)
    a_r = 1.0 - math.exp(-dt_s / yaw_time_constant_s)
    speed_new = speed_old + a_u * (speed_cmd - speed_old)
    rate_new = rate_old + a_r * (yaw_rate_cmd - rate_old)
    # exact integral of the first-order yaw rate over the step
    yaw_change = yaw_rate_cmd * dt_s - (yaw_rate_cmd - rate_old) * yaw_time_constant_s * a_r
    yaw_mid = state[V_YAW] + 0.5 * yaw_change
    speed_mid = 0.5 * (speed_old + speed_new)
    state[V_N] += (speed_mid * math.cos(yaw_mid) + current_north_mps) * dt_s
    state[V_E] += (speed_mid * math.sin(yaw_mid) + current_east_mps) * dt_s
    state[V_YAW] = wrap_pi(state[V_YAW] + yaw_change)
    state[V_SPEED] = speed_new
    state[V_RATE] = rate_new


@jit_phase
def move_vehicle(cfg, vs, prev, loop, speed_cmd_mps, heading_cmd_rad, current_north_mps, current_east_mps,
                 dt_s):
    """Move: the vehicle ``vs`` under its autopilot's commands through the true current over one
    step; keeps the state before in ``prev`` and the ground velocity over the step in ``loop``."""
    for q in range(vs.shape[0]):
        prev[q] = vs[q]
    step_vehicle(vs, speed_cmd_mps, heading_cmd_rad, current_north_mps, current_east_mps, cfg[L.C_MAX_SPEED],
                 cfg[L.C_MAX_YAW_RATE], cfg[L.C_SPEED_TAU], cfg[L.C_YAW_TAU], cfg[L.C_HEADING_GAIN], dt_s)
    loop[A_VG_N] = (vs[V_N] - prev[V_N]) / dt_s
    loop[A_VG_E] = (vs[V_E] - prev[V_E]) / dt_s


@jit
def course_over_ground(loop, vs):
    """Unit vector of the course made good over the last step, or of the heading below 0.2 m/s."""
    vg_n = loop[A_VG_N]
    vg_e = loop[A_VG_E]
    vg = math.hypot(vg_n, vg_e)
    if vg > 0.2:
        return vg_n / vg, vg_e / vg
    return math.cos(vs[V_YAW]), math.sin(vs[V_YAW])

"""What the vehicle knows of itself: dead-reckoned pose and a filtered current estimate.

A real AUV does not know its true pose or the true current. It integrates DVL bottom-track velocity
(measured in the body frame, with noise, a scale error and dropouts, during which the last velocity
is held) rotated by the AHRS heading (with noise and a per-episode bias); optional position fixes
(USBL-like: a period and a noise) reset the drift. It estimates the current as the difference of
bottom-track (over ground) and water-track (through the water) velocity, low-pass filtered with
time constant ``current_filter_tau_s`` (a gust is seen late and noisily). The planner, the grid
(pings registered with the estimated pose) and the tracker read only the estimate; the simulator
moves the truth and the metrics score the truth.

Per step, with measured heading ``psi_m = psi + b + sigma_psi z`` at mid-step and body velocity
``v_b = R(-psi) v_g`` over ground, the DVL reads ``(1 + s) v_b + sigma_v z``; the estimate moves by
``R(psi_m) v_dvl dt``. With ``s = b = 0`` and ``sigma_psi = 0`` the position error is a random walk,
``E |e|^2 = 2 sigma_v^2 dt t`` (both axes); the current estimate, a first-order filter
``c <- c + a (c_meas - c)`` with ``a = dt / tau`` of white measurement noise of standard deviation
``sigma_c`` per axis, errs in steady state by ``sigma_c sqrt(a / (2 - a))`` per axis. Until ``tau``
has passed, ``a = dt / t``: the estimate is the mean of the measurements so far, so it starts from
the first one rather than from still water (a cross current unknown for the first ``tau`` set the
vehicle onto a bank as it turned to follow it).

``model = "ideal"`` copies the truth into the estimate each step (the planner then flies exactly as
with perfect sensing, draws no extra random numbers, and earlier results reproduce bit for bit).

Row of the estimate (``planner.state.NV_*``): the estimated vehicle row (``V_*`` layout), the one
before the step, the current estimate, the AHRS bias and DVL scale error of the episode, the time
of the next fix, and the last DVL body velocity (held through dropouts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from planner import config_layout as L
from planner.angles import wrap_pi
from planner.errors import PlannerError
from planner.geometry import candidate_range, point_segment_distance
from planner.jit import jit, jit_phase
from planner.state import (
    A_VG_E,
    A_VG_N,
    NV_BIAS,
    NV_CUR_E,
    NV_CUR_N,
    NV_DVL_X,
    NV_DVL_Y,
    NV_NEXT_FIX,
    NV_PREV,
    NV_SCALE,
    V_E,
    V_N,
    V_RATE,
    V_SPEED,
    V_YAW,
)

__all__ = ["NavigationParams", "navigate", "NAV_IDEAL", "NAV_DEAD_RECKONING", "dvl_near_wall",
           "DVL_BEAM_ANGLE_RAD"]

NAV_IDEAL, NAV_DEAD_RECKONING = 0.0, 1.0
# a Janus DVL's four beams lean this far from the vertical (Teledyne RDI Pathfinder, Nortek DVL1000)
DVL_BEAM_ANGLE_RAD = math.radians(30.0)
# draws per step (``planner.state.NAV_DRAWS``): AHRS, DVL x, y, water track x, y, fix n, e, dropout
_Z_AHRS, _Z_DVL_X, _Z_DVL_Y, _Z_WT_X, _Z_WT_Y, _Z_FIX_N, _Z_FIX_E, _Z_DROPOUT = range(8)


@dataclass(frozen=True)
class NavigationParams:
    """The navigation sensors (SI: m/s, rad, s, m). ``fix_period_s = 0``: no position fixes. Dead
    reckoning by default; the values are ``missions.navigation``'s datasheet defaults."""

    model: Literal["ideal", "dead_reckoning"] = "dead_reckoning"
    dvl_noise_mps: float = 0.01
    dvl_scale_sigma: float = 0.002
    dvl_dropout_prob: float = 0.01
    dvl_altitude_m: float = 3.0
    dvl_near_wall_dropout_prob: float = 0.5
    water_track_noise_mps: float = 0.02
    ahrs_noise_rad: float = math.radians(0.05)
    ahrs_bias_sigma_rad: float = math.radians(0.5)
    fix_period_s: float = 0.0
    fix_noise_m: float = 2.0
    current_filter_tau_s: float = 20.0

    def __post_init__(self) -> None:
        if self.model not in ("ideal", "dead_reckoning"):
            raise PlannerError(f"navigation.model must be ideal or dead_reckoning, got {self.model!r}")
        for name in ("dvl_noise_mps", "dvl_scale_sigma", "water_track_noise_mps", "ahrs_noise_rad",
                     "ahrs_bias_sigma_rad", "fix_period_s", "fix_noise_m"):
            if not getattr(self, name) >= 0.0:
                raise PlannerError(f"navigation.{name} must be >= 0, got {getattr(self, name)}")
        if not 0.0 <= self.dvl_dropout_prob < 1.0 or not 0.0 <= self.dvl_near_wall_dropout_prob < 1.0:
            raise PlannerError("navigation.dvl_dropout_prob and dvl_near_wall_dropout_prob must be in [0, 1)")
        if self.dvl_altitude_m < 0.0:
            raise PlannerError("navigation.dvl_altitude_m must be >= 0")

    @property
    def dvl_reach_m(self) -> float:
        """How far from the vehicle, horizontally, its DVL's beams meet the bottom: ``altitude tan 30
        deg`` (a Janus array's beams lean 30 degrees from the vertical). A wall nearer than that stands
        in a beam's way."""
        return self.dvl_altitude_m * math.tan(DVL_BEAM_ANGLE_RAD)
        if not self.current_filter_tau_s > 0.0:
            raise PlannerError("navigation.current_filter_tau_s must be > 0")

    @property
    def dead_reckoning(self) -> bool:
        return self.model == "dead_reckoning"


@jit_phase
def _copy_truth(vs, prev, nav, c_n, c_e):
    """Ideal navigation: the estimate is the truth, the current estimate the true current."""
    for q in range(5):
        nav[NV_PREV + q] = prev[q]
        nav[q] = vs[q]
    nav[NV_CUR_N] = c_n
    nav[NV_CUR_E] = c_e


@jit_phase
def _dvl_body_velocity(cfg, vs, prev, nav, z, dt_s, near_wall):
    """The DVL's bottom-track velocity in the body frame over the step (held through a dropout, more
    likely ``near_wall``: ``dvl_near_wall``)."""
    yaw_mid = prev[V_YAW] + 0.5 * wrap_pi(vs[V_YAW] - prev[V_YAW])
    vg_n = (vs[V_N] - prev[V_N]) / dt_s
    vg_e = (vs[V_E] - prev[V_E]) / dt_s
    if z[_Z_DROPOUT] >= (cfg[L.C_NAV_DROPOUT_NEAR_Z] if near_wall else cfg[L.C_NAV_DROPOUT_Z]):
        scale = 1.0 + nav[NV_SCALE]
        body_x = math.cos(yaw_mid) * vg_n + math.sin(yaw_mid) * vg_e
        body_y = -math.sin(yaw_mid) * vg_n + math.cos(yaw_mid) * vg_e
        nav[NV_DVL_X] = scale * body_x + cfg[L.C_NAV_DVL] * z[_Z_DVL_X]
        nav[NV_DVL_Y] = scale * body_y + cfg[L.C_NAV_DVL] * z[_Z_DVL_Y]
    return yaw_mid


@jit_phase
def navigate(cfg, vs, prev, nav, loop, z, t_end_s, c_n, c_e, dt_s, near_wall):
    """Update the estimate ``nav`` after the vehicle moved from ``prev`` to ``vs`` through the true
    current ``(c_n, c_e)``; ``z`` are the step's ``NAV_DRAWS`` standard normal draws; ``near_wall``:
    a wall stands in a DVL beam's way (``dvl_near_wall``). Writes the
    estimated ground velocity into ``loop`` (the planner's course over ground)."""
    if cfg[L.C_NAV_MODEL] == NAV_IDEAL:
        _copy_truth(vs, prev, nav, c_n, c_e)
        return
    for q in range(5):
        nav[NV_PREV + q] = nav[q]
    yaw_mid = _dvl_body_velocity(cfg, vs, prev, nav, z, dt_s, near_wall)
    yaw_m = yaw_mid + nav[NV_BIAS] + cfg[L.C_NAV_AHRS] * z[_Z_AHRS]  # the AHRS at mid-step
    cos_m, sin_m = math.cos(yaw_m), math.sin(yaw_m)
    est_vg_n = cos_m * nav[NV_DVL_X] - sin_m * nav[NV_DVL_Y]
    est_vg_e = sin_m * nav[NV_DVL_X] + cos_m * nav[NV_DVL_Y]
    nav[V_N] += est_vg_n * dt_s
    nav[V_E] += est_vg_e * dt_s
    nav[V_YAW] = wrap_pi(vs[V_YAW] + nav[NV_BIAS] + cfg[L.C_NAV_AHRS] * z[_Z_AHRS])
    nav[V_SPEED] = vs[V_SPEED]
    nav[V_RATE] = vs[V_RATE]
    loop[A_VG_N] = est_vg_n
    loop[A_VG_E] = est_vg_e
    # the current: over ground minus through the water (the water track: surge along the bow)
    speed_mid = 0.5 * (prev[V_SPEED] + vs[V_SPEED])
    wt_x = speed_mid + cfg[L.C_NAV_WATER] * z[_Z_WT_X]
    wt_y = cfg[L.C_NAV_WATER] * z[_Z_WT_Y]
    meas_n = est_vg_n - (cos_m * wt_x - sin_m * wt_y)
    meas_e = est_vg_e - (sin_m * wt_x + cos_m * wt_y)
    # the mean of the measurements so far until the time constant has passed, then the first-order
    # filter: the estimate starts from the first measurement, not from still water
    gain = min(max(dt_s / cfg[L.C_NAV_CUR_TAU], dt_s / max(t_end_s, dt_s)), 1.0)
    nav[NV_CUR_N] += gain * (meas_n - nav[NV_CUR_N])
    nav[NV_CUR_E] += gain * (meas_e - nav[NV_CUR_E])
    if cfg[L.C_NAV_FIX_PERIOD] > 0.0 and t_end_s >= nav[NV_NEXT_FIX] - 1e-9:
        nav[V_N] = vs[V_N] + cfg[L.C_NAV_FIX_NOISE] * z[_Z_FIX_N]
        nav[V_E] = vs[V_E] + cfg[L.C_NAV_FIX_NOISE] * z[_Z_FIX_E]
        nav[NV_NEXT_FIX] += cfg[L.C_NAV_FIX_PERIOD]


@jit
def dvl_near_wall(cfg, env, north_m, east_m):
    """Whether a wall or a polygon's edge lies within the DVL's reach (``NavigationParams.dvl_reach_m``)
    of the vehicle at ``(north_m, east_m)``: a beam then strikes it instead of the bottom."""
    reach = cfg[L.C_NAV_DVL_REACH]
    if reach <= 0.0:
        return False
    segments = env.segments
    first, last, use_items = candidate_range(env.seg_meta, env.seg_starts, segments.shape[0], north_m, east_m)
    for q in range(first, last):
        s = env.seg_items[q] if use_items else q
        if point_segment_distance(north_m, east_m, segments[s, 0], segments[s, 1], segments[s, 2],
                                  segments[s, 3]) < reach:
            return True
    return False

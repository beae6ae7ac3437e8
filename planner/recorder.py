"""Record: one history row per step and one row per ping, columns as ``planner.state`` declares."""

from __future__ import annotations

import math

from planner import target_tracker as T
from planner.jit import jit, jit_phase
from planner.state import (
    A_N_PINGS,
    A_VG_E,
    A_VG_N,
    H_COURSE_CMD,
    H_CUR_E,
    H_CUR_EST_E,
    H_CUR_EST_N,
    H_CUR_N,
    H_E,
    H_HEADING_CMD,
    H_N,
    H_NAV_E,
    H_NAV_N,
    H_NAV_YAW,
    H_RATE,
    H_SPEED,
    H_SPEED_CMD,
    H_T,
    H_TGT_E,
    H_TGT_N,
    H_THETA_UR,
    H_TRACK,
    H_TRACK_SOURCE,
    H_VG_E,
    H_VG_N,
    H_WALL_MODE,
    H_WALL_SENSED,
    H_YAW,
    P_BEAM,
    P_E,
    P_FLAGS,
    P_INTENSITY,
    P_N,
    P_RANGE,
    P_T,
    P_YAW,
    V_E,
    V_N,
    V_RATE,
    V_SPEED,
    V_YAW,
)

__all__ = ["record_step", "record_ping"]


@jit_phase
def record_step(hist, row, t_s, vs, ax, trk, commands, wall_sensed_m, wall_mode, current_n, current_e,
                reference_radius_m):
    """Write history row ``row`` of one vehicle (``hist (T+1, N_HISTORY)``) at ``t_s``, after the
    step, from its vehicle state ``vs``, loop state ``ax`` and track ``trk``: ``commands`` is
    ``(course_cmd_rad, speed_cmd_mps, heading_cmd_rad)``."""
    hist[row, H_T] = t_s
    hist[row, H_N] = vs[V_N]
    hist[row, H_E] = vs[V_E]
    hist[row, H_YAW] = vs[V_YAW]
    hist[row, H_SPEED] = vs[V_SPEED]
    hist[row, H_RATE] = vs[V_RATE]
    hist[row, H_COURSE_CMD] = commands[0]
    hist[row, H_SPEED_CMD] = commands[1]
    hist[row, H_HEADING_CMD] = commands[2]
    hist[row, H_WALL_SENSED] = wall_sensed_m
    status = trk[T.T_STATUS]
    hist[row, H_TGT_N] = trk[T.T_N] if status != T.STATUS_NONE else math.nan
    hist[row, H_TGT_E] = trk[T.T_E] if status != T.STATUS_NONE else math.nan
    hist[row, H_THETA_UR] = T.uncertainty_rate(trk, reference_radius_m)
    hist[row, H_TRACK] = status
    hist[row, H_CUR_N] = current_n
    hist[row, H_CUR_E] = current_e
    hist[row, H_VG_N] = ax[A_VG_N]
    hist[row, H_VG_E] = ax[A_VG_E]
    hist[row, H_WALL_MODE] = wall_mode


@jit
def record_ping(pings, loop, t_s, s_n, s_e, s_yaw, head_rad, measured_m, flags, excess_db):
    """Append a ping row to ``pings (P, N_PING)`` (while there is room; ``loop[A_N_PINGS]`` counts)."""
    row = int(loop[A_N_PINGS])
    if row < pings.shape[0]:
        pings[row, P_T] = t_s
        pings[row, P_N] = s_n
        pings[row, P_E] = s_e
        pings[row, P_YAW] = s_yaw
        pings[row, P_BEAM] = head_rad
        pings[row, P_RANGE] = measured_m
        pings[row, P_FLAGS] = flags
        pings[row, P_INTENSITY] = excess_db
        loop[A_N_PINGS] += 1.0


@jit
def record_navigation(hist, row, nav, current_est_n, current_est_e, trk):
    """Write what the vehicle believed into history row ``row``: its position and heading (the
    navigation row ``nav``, ``planner.state.NV_*``) and the current it corrected for; and what its
    followed track truly followed (``trk``'s source, for the metrics)."""
    hist[row, H_NAV_N] = nav[V_N]
    hist[row, H_NAV_E] = nav[V_E]
    hist[row, H_NAV_YAW] = nav[V_YAW]
    hist[row, H_CUR_EST_N] = current_est_n
    hist[row, H_CUR_EST_E] = current_est_e
    hist[row, H_TRACK_SOURCE] = trk[T.T_SOURCE] if trk[T.T_STATUS] != T.STATUS_NONE else T.SOURCE_NONE

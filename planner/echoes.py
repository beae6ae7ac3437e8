"""Perceive from one echo: a contact for the target tracker, or an obstacle point the grid confirms.

An echo from the target (the simulator labels it; ``planner.sonar_returns``) comes from the near
side of a target of known radius: its centre, on the ping's axis, joins the burst of contacts of
the beam's pass over the target (eqs 7-8, ``planner.target_tracker``). Any other echo becomes an
obstacle point (``planner.perception.push_point``) once the grid believes its cell or a neighbour
occupied.
"""

from __future__ import annotations

from planner import config_layout as L
from planner import target_tracker as T
from planner.jit import jit_phase
from planner.occupancy_grid import occupied_near
from planner.perception import push_point

__all__ = ["perceive_echo"]


@jit_phase
def perceive_echo(cfg, veh, grid, grid_ok, t_s, s_n, s_e, axis_n, axis_e, measured_m, has_return, is_target):
    """Feed the echo of a ping at ``t_s`` from ``(s_n, s_e)`` along ``(axis_n, axis_e)`` at
    ``measured_m`` (``has_return``: any echo; ``is_target``: from the target) to the tracker
    ``veh.track`` or the point buffer ``veh.points`` (its slot marked in ``grid_ok``)."""
    trk = veh.track
    if not is_target and trk[T.T_BURST_K] > 0.0:
        # the beam has left the target (or something nearer hides it): the pass is one contact
        T.end_contact_burst(trk, t_s, cfg[L.C_TRK_R], cfg[L.C_TRK_Q], cfg[L.C_TRK_GATE])
    if not has_return:
        return
    if is_target:
        centre = measured_m + cfg[L.C_TARGET_RADIUS]
        T.add_contact(trk, t_s, s_n + centre * axis_n, s_e + centre * axis_e)
        if trk[T.T_BURST_K] * cfg[L.C_HEAD_STEP] >= T.BURST_MAX_SWEEP_RAD:
            T.end_contact_burst(trk, t_s, cfg[L.C_TRK_R], cfg[L.C_TRK_Q], cfg[L.C_TRK_GATE])
        return
    hit_n = s_n + measured_m * axis_n
    hit_e = s_e + measured_m * axis_e
    if occupied_near(grid.occupied, grid.empty, cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL], hit_n,
                     hit_e, cfg[L.C_OCC_BELIEF]):
        pm = veh.point_meta
        grid_ok[int(pm[0])] = True  # the slot push_point fills
        push_point(veh.points, pm, hit_n, hit_e, t_s)

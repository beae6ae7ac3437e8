"""Perceive from one echo: a contact for the target tracker, or an obstacle point the grid confirms.

An echo from the target (the simulator labels it; ``planner.sonar_returns``) comes from the near
side of a target of known radius: its centre, on the ping's axis, joins the burst of contacts of
the beam's pass over the target (eqs 7-8, ``planner.target_tracker``). Any other echo becomes an
obstacle point (``planner.perception.push_point``) once the grid believes its cell or a neighbour
occupied.

An unlabelled echo (``planner.echo_model``) has been classified (``planner.association``) before
its ping entered the grid: the followed track's contacts gather in its burst, candidates' in theirs
(and, like static echoes, become obstacle points once a second echo confirms them).
"""

from __future__ import annotations

from planner import association as A
from planner import config_layout as L
from planner import target_tracker as T
from planner.echo_model import target_strength_from_echo
from planner.jit import jit_phase
from planner.occupancy_grid import occupied_near
from planner.perception import push_point

__all__ = ["perceive_echo", "perceive_unlabelled", "push_confirmed_point"]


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
        trk[T.T_SOURCE] = T.SOURCE_TARGET  # labelled: the tracker only ever follows the target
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


@jit_phase
def perceive_unlabelled(cfg, veh, grid, grid_ok, t_s, ping_id, beam, measured_m, excess_db, has_return,
                        echo_class, from_target, confirmed):
    """Feed an unlabelled echo of class ``echo_class`` (``planner.association.ECHO_*``) of a ping
    ``ping_id`` at ``t_s`` along ``beam = (s_n, s_e, axis_n, axis_e)`` (from where the vehicle
    believes it is) at ``measured_m`` with ``excess_db`` to the bursts, the tracks and, if
    ``confirmed`` (``push_confirmed_point``), the point buffer; ``from_target``, the truth, rides
    along for the metrics only."""
    s_n, s_e, axis_n, axis_e = beam
    trk = veh.track
    followed = trk[T.FOLLOWED_BURST:T.FOLLOWED_BURST + T.N_BURST]
    candidates = trk[T.CANDIDATE_BURST:T.CANDIDATE_BURST + T.N_BURST]
    centre = measured_m + cfg[L.C_TARGET_RADIUS]
    c_n = s_n + centre * axis_n
    c_e = s_e + centre * axis_e
    if followed[A.B_K] > 0.0 and (echo_class != A.ECHO_FOLLOWED or not A.joins_burst(followed, c_n, c_e)):
        # the beam has left the target: the pass is one contact
        A.end_followed_burst(cfg, trk, grid, t_s, s_n, s_e)
    is_candidate = echo_class == A.ECHO_CANDIDATE or echo_class == A.ECHO_CANDIDATE_NEAR
    other = not is_candidate
    if candidates[A.B_K] > 0.0 and (other or not A.joins_burst(candidates, c_n, c_e)):
        A.end_candidate_burst(cfg, trk, grid, s_n, s_e)
    if not has_return:
        return
    strength = target_strength_from_echo(cfg, excess_db, measured_m)
    if echo_class == A.ECHO_FOLLOWED:
        A.add_to_burst(followed, t_s, c_n, c_e, strength, from_target, ping_id, measured_m)
        if followed[A.B_K] * cfg[L.C_HEAD_STEP] >= T.BURST_MAX_SWEEP_RAD:
            A.end_followed_burst(cfg, trk, grid, t_s, s_n, s_e)
        return
    if is_candidate:
        A.add_to_burst(candidates, t_s, c_n, c_e, strength, from_target, ping_id, measured_m)
        if candidates[A.B_K] * cfg[L.C_HEAD_STEP] >= T.BURST_MAX_SWEEP_RAD:
            A.end_candidate_burst(cfg, trk, grid, s_n, s_e)
    if confirmed:
        push_confirmed_point(veh, grid_ok, t_s, s_n + measured_m * axis_n, s_e + measured_m * axis_e)


@jit_phase
def push_confirmed_point(veh, grid_ok, t_s, hit_n, hit_e):
    """An unlabelled echo at ``(hit_n, hit_e)`` becomes an obstacle point only where the grid
    believed its cell or a neighbour occupied before it (the caller's test): a second echo from
    there. A wall is struck by a few pings a pass (the beam is wider than the head's step); a false
    echo lands where nothing echoed before, and is not taken for an obstacle."""
    pm = veh.point_meta
    grid_ok[int(pm[0])] = True  # the slot push_point fills
    push_point(veh.points, pm, hit_n, hit_e, t_s)

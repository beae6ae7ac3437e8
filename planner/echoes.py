"""Perceive from one echo: a contact for the target tracker, or an obstacle point the grid confirms.

An echo from the target (the simulator labels it; ``planner.sonar_returns``) comes from the near
side of a target of known radius: its centre, on the ping's axis, joins the burst of contacts of
the beam's pass over the target (eqs 7-8, ``planner.target_tracker``). Any other echo becomes an
obstacle point (``planner.perception.push_point``) once the grid believes its cell or a neighbour
occupied.

An unlabelled echo (``planner.echo_model``) has been classified (``planner.association``) before
its ping entered the grid: the followed track's contacts gather in its burst, candidates' in theirs
(and, like static echoes, become obstacle points once a second echo confirms them: the grid's
belief before the ping, or the echo of the ping before it nearby, ``confirm_echo``).
"""

from __future__ import annotations

import math

from planner import association as A
from planner import config_layout as L
from planner import target_tracker as T
from planner.echo_model import target_strength_from_echo
from planner.jit import jit, jit_phase
from planner.occupancy_grid import occupied_near
from planner.perception import push_point
from planner.state import (
    A_ECHO_E,
    A_ECHO_N,
    A_ECHO_PENDING,
    A_LAST_ECHO_E,
    A_LAST_ECHO_N,
    A_LAST_ECHO_T,
)

__all__ = [
    "perceive_echo", "perceive_unlabelled", "push_confirmed_point", "confirm_echo", "echo_point",
    "forget_echo", "CONFIRM_REACH_CELLS",
    "CONFIRM_GRAZING_RAD",
    "ECHO_NONE_LAST", "ECHO_WAITING", "ECHO_TAKEN",
]

# how far from the last ping's echo an echo confirms it: ``CONFIRM_REACH_CELLS`` cells, plus the
# range step of two pings on a wall seen at ``CONFIRM_GRAZING_RAD`` (the spacing of the pings along
# the beam's arc over the tangent of the grazing angle: 11 times it at 5 degrees; at 10 degrees the
# wall ahead of a slow full-circle sonar went unconfirmed and seemed to end)
CONFIRM_REACH_CELLS = 2.0
CONFIRM_GRAZING_RAD = math.radians(5.0)
# echo_point: the last echo counts if it is at most this many ping periods old, on a bearing at
# most this many head steps off; two ranges differ by at most the slope of a surface seen at 85
# degrees (r tan(85 deg) per radian of bearing) to be taken for one surface
LAST_ECHO_PINGS = 1.5
NEIGHBOUR_STEPS = 1.5
MAX_SLOPE = math.tan(math.radians(85.0))
# loop[A_ECHO_PENDING]: no echo on the last ping; its echo waits for confirmation; it was taken
ECHO_NONE_LAST, ECHO_WAITING, ECHO_TAKEN = 0.0, 1.0, 2.0


@jit
def echo_point(cfg, ax, t_s, s_n, s_e, axis_n, axis_e, range_m):
    """Where an echo ``range_m`` off along the axis ``(axis_n, axis_e)`` of a ping from ``(s_n, s_e)``
    at ``t_s`` came from: on the axis, or (``cfg[C_ECHO_BEARING]`` on) on the edge of the beam
    towards which the range falls; then remembers the echo in the loop state ``ax``
    (``A_LAST_ECHO_*``) for the next ping (``forget_echo`` for a ping without one).

    A sonar reports the nearest echo over its beam's width ``2 beta``. From a surface seen at an
    incidence ``theta > beta`` that is the edge of the beam nearer the surface's normal, where the
    range is shortest (a surface is tangent to the arc of its return: Leonard & Durrant-Whyte 1992,
    regions of constant depth); put on the axis, it lies ``r (cos(theta - beta) - cos(theta))``
    in front of the surface, 0.08-0.5 m for a wall 4 m off seen 40-80 degrees off its normal, so
    a wall line through such points runs in front of the wall and a vehicle holds off it by as
    much. Which edge: the one towards the last ping's echo if that lies nearer the sensor than this
    one (the head stepped towards the normal), else the other, when the last ping was the one
    before on a neighbouring bearing and the two ranges differ by more than the range noise and by
    no more than one surface at 85 degrees gives (else the echo stays on the axis). Near the normal
    the two edges lie as near the surface as the axis does."""
    hit_n = s_n + range_m * axis_n
    hit_e = s_e + range_m * axis_e
    last_n = ax[A_LAST_ECHO_N]
    last_e = ax[A_LAST_ECHO_E]
    last_t = ax[A_LAST_ECHO_T]
    ax[A_LAST_ECHO_N] = hit_n
    ax[A_LAST_ECHO_E] = hit_e
    ax[A_LAST_ECHO_T] = t_s
    if cfg[L.C_ECHO_BEARING] < 0.5 or not t_s - last_t <= LAST_ECHO_PINGS * cfg[L.C_PING_PERIOD]:
        return hit_n, hit_e
    # the last echo seen from here: its range, and its bearing off this axis (the turn from the
    # axis towards it, positive from north towards east)
    rel_n = last_n - s_n
    rel_e = last_e - s_e
    last_range = math.sqrt(rel_n * rel_n + rel_e * rel_e)
    along = rel_n * axis_n + rel_e * axis_e
    across = axis_n * rel_e - axis_e * rel_n
    bearing_off = math.atan2(across, along)  # rad
    step = cfg[L.C_HEAD_STEP]
    longer_m = range_m - last_range  # > 0: the range falls towards the last echo's side
    if (abs(bearing_off) > NEIGHBOUR_STEPS * step or abs(bearing_off) < 0.25 * step
            or abs(longer_m) <= cfg[L.C_RANGE_NOISE]
            or abs(longer_m) > min(range_m, last_range) * abs(bearing_off) * MAX_SLOPE):
        return hit_n, hit_e
    turn_rad = math.copysign(cfg[L.C_HALF_BEAM], bearing_off if longer_m > 0.0 else -bearing_off)
    cos_turn = math.cos(turn_rad)
    sin_turn = math.sin(turn_rad)
    return (s_n + range_m * (axis_n * cos_turn - axis_e * sin_turn),
            s_e + range_m * (axis_n * sin_turn + axis_e * cos_turn))


@jit
def forget_echo(ax):
    """A ping without an echo: the next one has none to compare with (``echo_point``)."""
    ax[A_LAST_ECHO_T] = -math.inf


@jit_phase
def perceive_echo(cfg, veh, grid, grid_ok, t_s, s_n, s_e, axis_n, axis_e, measured_m, has_return, is_target):
    """Feed the echo of a ping at ``t_s`` from ``(s_n, s_e)`` along ``(axis_n, axis_e)`` at
    ``measured_m`` (``has_return``: any echo; ``is_target``: from the target) to the tracker
    ``veh.track`` or the point buffer ``veh.points`` (its slot marked in ``grid_ok``)."""
    trk = veh.track
    if not is_target and trk[T.T_BURST_K] > 0.0:
        # the beam has left the target (or something nearer hides it): the pass is one contact
        T.end_contact_burst(trk, t_s, cfg[L.C_TRK_R], cfg[L.C_TRK_Q], cfg[L.C_TRK_GATE])
    if not has_return or is_target:
        forget_echo(veh.loop)  # nothing here to tell the side of the next echo's beam by
    if not has_return:
        return
    if is_target:
        trk[T.T_SOURCE] = T.SOURCE_TARGET  # labelled: the tracker only ever follows the target
        centre = measured_m + cfg[L.C_TARGET_RADIUS]
        T.add_contact(trk, t_s, s_n + centre * axis_n, s_e + centre * axis_e)
        if trk[T.T_BURST_K] * cfg[L.C_HEAD_STEP] >= T.BURST_MAX_SWEEP_RAD:
            T.end_contact_burst(trk, t_s, cfg[L.C_TRK_R], cfg[L.C_TRK_Q], cfg[L.C_TRK_GATE])
        return
    hit_n, hit_e = echo_point(cfg, veh.loop, t_s, s_n, s_e, axis_n, axis_e, measured_m)
    if occupied_near(grid.occupied, grid.empty, cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL], hit_n,
                     hit_e, cfg[L.C_OCC_BELIEF]):
        pm = veh.point_meta
        grid_ok[int(pm[0])] = True  # the slot push_point fills
        push_point(veh.points, pm, hit_n, hit_e, t_s)


@jit_phase
def perceive_unlabelled(cfg, veh, grid, t_s, ping_id, beam, measured_m, excess_db, has_return, echo_class,
                        from_target):
    """Feed an unlabelled echo of class ``echo_class`` (``planner.association.ECHO_*``) of a ping
    ``ping_id`` at ``t_s`` along ``beam = (s_n, s_e, axis_n, axis_e)`` (from where the vehicle
    believes it is) at ``measured_m`` with ``excess_db`` to the bursts and the tracks (an echo the
    caller confirmed goes to the point buffer: ``push_confirmed_point``); ``from_target``, the
    truth, rides along for the metrics only."""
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


@jit_phase
def push_confirmed_point(veh, grid_ok, t_s, hit_n, hit_e):
    """An unlabelled echo at ``(hit_n, hit_e)`` becomes an obstacle point only where the grid
    believed its cell or a neighbour occupied before it (the caller's test): a second echo from
    there. A wall is struck by a few pings a pass (the beam is wider than the head's step); a false
    echo lands where nothing echoed before, and is not taken for an obstacle."""
    pm = veh.point_meta
    grid_ok[int(pm[0])] = True  # the slot push_point fills
    push_point(veh.points, pm, hit_n, hit_e, t_s)


@jit_phase
def confirm_echo(cfg, veh, grid_ok, t_s, range_m, hit_n, hit_e, grid_says):
    """Whether an unlabelled echo at ``(hit_n, hit_e)``, ``range_m`` off, is a second echo from its
    place: the grid believed it occupied before the ping (``grid_says``), or the ping before this
    one echoed near it (``CONFIRM_REACH_CELLS``, ``CONFIRM_GRAZING_RAD``). The beam is wider than the
    head's step, so a wall or a hull echoes on consecutive pings, a false echo on one; and where a
    wall echoes a false echo is rarely the stronger, so it seldom meets an echo on the next ping.
    The echo confirmed, the one before it, if it waits, becomes an obstacle point too (``A_ECHO_*``:
    the last echo, and whether it waits or was taken). With a slow head the grid alone confirmed a
    wall only from the third ping of a pass, too late to round a bend (the 270-degree 80 m sonar on
    the S-bends: a contact on 2 of 3 seeds)."""
    ax = veh.loop
    arc_m = range_m * cfg[L.C_HEAD_STEP]  # two pings apart along the beam's arc
    reach_m = CONFIRM_REACH_CELLS * cfg[L.C_CELL] + arc_m / math.tan(CONFIRM_GRAZING_RAD)
    d2 = (hit_n - ax[A_ECHO_N]) ** 2 + (hit_e - ax[A_ECHO_E]) ** 2
    near_last = ax[A_ECHO_PENDING] != ECHO_NONE_LAST and d2 <= reach_m * reach_m
    if near_last and ax[A_ECHO_PENDING] == ECHO_WAITING:
        push_confirmed_point(veh, grid_ok, t_s, ax[A_ECHO_N], ax[A_ECHO_E])
    confirmed = grid_says or near_last
    ax[A_ECHO_N] = hit_n
    ax[A_ECHO_E] = hit_e
    ax[A_ECHO_PENDING] = ECHO_TAKEN if confirmed else ECHO_WAITING
    return confirmed

"""Perceive the followed wall each step, and what it asks of the speed (wall-following tasks).

``perceive_wall`` fits the wall from the usable points (``planner.perception.estimate_wall``),
keeps rounding an end when a wall far across the water would turn the vehicle back, turns the
reference towards the wall no faster than the vehicle can and only into water the grid has seen,
holds the vehicle out across a gap it could not leave before the next thing standing out of the
wall (boats moored close together), and remembers the last line (dead reckoning on it for a while)
when the sonar has lost it. The loop state keeps the last line (``A_WALL_*``).
"""

from __future__ import annotations

import math

from planner import config_layout as L
from planner.jit import jit, jit_phase
from planner.local_planner import CORNER_RADIUS_FACTOR, corner_speed
from planner.occupancy_grid import GridView
from planner.perception import (
    W_CORNER_E,
    W_CORNER_N,
    W_DIST,
    W_E,
    W_FOUND,
    W_N,
    W_NE,
    W_NEXT,
    W_NEXT_TE,
    W_NEXT_TN,
    W_NN,
    W_ROUNDING,
    W_TE,
    W_TN,
    PreviousLine,
    WallQuery,
    estimate_wall,
    hold_out_for_protrusion,
    hold_unseen_turn,
    keep_rounding,
    limit_wall_turn,
    remember_wall,
    take_next_line,
    wall_ends_within,
)
from planner.state import (
    A_CORNER,
    A_CORNER_E,
    A_CORNER_N,
    A_CORNER_NEXT_TE,
    A_CORNER_NEXT_TN,
    A_CORNER_TE,
    A_CORNER_TN,
    A_WALL_E,
    A_WALL_N,
    A_WALL_NE,
    A_WALL_NN,
    A_WALL_ROUNDING,
    A_WALL_T,
    V_E,
    V_N,
    V_SPEED,
    V_YAW,
    WALL_MODE_CORNER,
    WALL_MODE_LINE,
    WALL_MODE_NONE,
    WALL_MODE_ROUNDING,
    WALL_MODE_SLOWING,
)

__all__ = ["perceive_wall", "wall_end_ahead", "wall_speed_limit", "wall_mode", "wall_sensed_m",
           "WALL_TURN_RATE_FRACTION", "ROUNDING_HANDOVER_STANDOFFS"]

WALL_TURN_RATE_FRACTION = 1.0  # turn the wall reference no faster than the vehicle can (share of r_max)
# rounding an end, a new line leading back the way the vehicle came does not take over, nor one
# further off than this many standoffs that turns it away from the side it rounds to
ROUNDING_HANDOVER_STANDOFFS = 2.5
# nor one that turns the vehicle more than this away from the side it rounds to
ROUNDING_AWAY_RAD = math.radians(30.0)
# at a corner ahead, the wall after it is followed once the course is within this share of the turn
# from its direction (at half the turn, the carrot on the next offset line turned the vehicle less
# than the arc: with a 2.5 m standoff it overshot onto the bank, 7 of 8 seeds of
# test_a_corner_ahead_at_a_small_standoff_keeps_its_arc's canal)
CORNER_HANDOVER_SHARE = 0.25
# a corner ahead lost from one step to the next once the course has turned through all but this
# share of its turn hands over to the wall after it (turning on the arc the wall after the corner
# comes to lie beside, no longer ahead, and the wall before it, kept on the switch penalty's
# account, would be followed again: the carrot behind the beam)
CORNER_LOST_HANDOVER_SHARE = 0.5


@jit_phase
def _fit_wall(cfg, vs, ax, grid, pts, n_use, ws, t_s, course_n, course_e):
    """``estimate_wall`` from the step's usable points ``pts`` into ``ws.wall``; returns whether the
    wall memory still holds the last line."""
    # look for a corner ahead early enough to round it on its arc
    turn_radius = max(vs[V_SPEED], 0.5) / cfg[L.C_MAX_YAW_RATE]
    anticipation = cfg[L.C_LOOKAHEAD] + 2.0 * CORNER_RADIUS_FACTOR * turn_radius
    reach = cfg[L.C_WALL_DISTANCE] + anticipation + 2.0
    has_prev = t_s - ax[A_WALL_T] <= cfg[L.C_WALL_MEMORY]
    # no hysteresis while rounding an end point: a wall further on may take over
    penalty = 0.0 if ax[A_WALL_ROUNDING] > 0.5 else cfg[L.C_WALL_SWITCH_PENALTY]
    estimate_wall(pts, n_use, (vs[V_N], vs[V_E], vs[V_YAW]), course_n, course_e,
                  WallQuery(cfg[L.C_SIDE], cfg[L.C_WALL_DISTANCE], anticipation, reach, cfg[L.C_FIT_WINDOW],
                            penalty),
                  PreviousLine(has_prev, ax[A_WALL_N], ax[A_WALL_E], ax[A_WALL_NN], ax[A_WALL_NE]),
                  GridView(grid.occupied, grid.empty, cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL]), ws)
    return has_prev


@jit
def _prev_line_distance(ax, pos_n, pos_e):
    """How far the vehicle at ``(pos_n, pos_e)`` is from the last line kept in ``ax``."""
    return abs((pos_n - ax[A_WALL_N]) * ax[A_WALL_NN] + (pos_e - ax[A_WALL_E]) * ax[A_WALL_NE])


@jit
def _turns_back(wall, course_n, course_e):
    """Whether following ``wall`` would turn the vehicle on course ``(course_n, course_e)`` back the
    way it came (never for a vehicle without a course)."""
    if math.hypot(course_n, course_e) < 1e-9:
        return False
    return wall[W_TN] * course_n + wall[W_TE] * course_e < 0.0


@jit
def _turns_back_or_away(wall, side, course_n, course_e):
    """Whether following ``wall`` would turn the vehicle on course ``(course_n, course_e)`` back the
    way it came, or more than ``ROUNDING_AWAY_RAD`` away from the followed ``side`` (+1 starboard)."""
    norm = math.hypot(course_n, course_e)
    if norm < 1e-9:
        return False
    to_starboard = (course_n * wall[W_TE] - course_e * wall[W_TN]) / norm
    return _turns_back(wall, course_n, course_e) or side * to_starboard < -math.sin(ROUNDING_AWAY_RAD)


@jit
def _turned_through(before_tn, before_te, next_tn, next_te, course_n, course_e, share_left):
    """Whether the course over ground ``(course_n, course_e)`` has turned through all but
    ``share_left`` of the turn from the direction ``before_t*`` to ``next_t*`` (unit vectors)."""
    norm = math.hypot(course_n, course_e)
    if norm < 1e-9:
        return False
    turn = math.acos(min(max(before_tn * next_tn + before_te * next_te, -1.0), 1.0))
    along_next = (course_n * next_tn + course_e * next_te) / norm
    return along_next > math.cos(share_left * turn)


@jit
def _round_corner(wall, course_n, course_e):
    """Whether the course over ground ``(course_n, course_e)`` has turned through all but
    ``CORNER_HANDOVER_SHARE`` of the turn at the corner ahead of ``wall``."""
    return _turned_through(wall[W_TN], wall[W_TE], wall[W_NEXT_TN], wall[W_NEXT_TE], course_n, course_e,
                           CORNER_HANDOVER_SHARE)


@jit
def _recall_lost_corner(ax, pos_n, pos_e, side, wall_distance_m, course_n, course_e, wall):
    """Where ``wall``, a line with no corner ahead (or the end of one, rounded), follows a step
    whose wall had one (kept in ``ax``) and the course has turned through all but
    ``CORNER_LOST_HANDOVER_SHARE`` of that corner's turn: the reference is handed over to the wall
    after the corner."""
    if ax[A_CORNER] < 0.5 or not _turned_through(ax[A_CORNER_TN], ax[A_CORNER_TE], ax[A_CORNER_NEXT_TN],
                                                 ax[A_CORNER_NEXT_TE], course_n, course_e,
                                                 CORNER_LOST_HANDOVER_SHARE):
        return
    kept = (wall[W_CORNER_N], wall[W_CORNER_E], wall[W_NEXT_TN], wall[W_NEXT_TE])
    wall[W_NEXT] = 1.0
    wall[W_CORNER_N] = ax[A_CORNER_N]
    wall[W_CORNER_E] = ax[A_CORNER_E]
    wall[W_NEXT_TN] = ax[A_CORNER_NEXT_TN]
    wall[W_NEXT_TE] = ax[A_CORNER_NEXT_TE]
    take_next_line(pos_n, pos_e, side, wall_distance_m, wall)
    if wall[W_NEXT] > 0.5:  # not on the next line's water side: the line found stands
        wall[W_NEXT] = 0.0
        wall[W_CORNER_N], wall[W_CORNER_E], wall[W_NEXT_TN], wall[W_NEXT_TE] = kept


@jit
def _remember_corner(wall, ax):
    """Keep in ``ax`` the corner ahead of this step's ``wall``, if it has one."""
    has_corner = wall[W_FOUND] > 0.5 and wall[W_NEXT] > 0.5
    ax[A_CORNER] = 1.0 if has_corner else 0.0
    if has_corner:
        ax[A_CORNER_N] = wall[W_CORNER_N]
        ax[A_CORNER_E] = wall[W_CORNER_E]
        ax[A_CORNER_TN] = wall[W_TN]
        ax[A_CORNER_TE] = wall[W_TE]
        ax[A_CORNER_NEXT_TN] = wall[W_NEXT_TN]
        ax[A_CORNER_NEXT_TE] = wall[W_NEXT_TE]


@jit_phase
def perceive_wall(cfg, vs, ax, grid, pts, n_use, ws, t_s, dt_s, course_n, course_e):
    """The followed wall at ``t_s`` into ``ws.wall`` (``W_*``) from the usable points ``pts`` (the
    first ``n_use``), vehicle state ``vs``, course over ground ``(course_n, course_e)``; updates the
    last line kept in the loop state ``ax``."""
    wall = ws.wall
    pos_n = vs[V_N]
    pos_e = vs[V_E]
    side = cfg[L.C_SIDE]
    has_prev = _fit_wall(cfg, vs, ax, grid, pts, n_use, ws, t_s, course_n, course_e)
    far_m = ROUNDING_HANDOVER_STANDOFFS * cfg[L.C_WALL_DISTANCE]
    turns_away = (wall[W_FOUND] > 0.5 and has_prev and wall[W_DIST] > far_m
                  and _turns_back_or_away(wall, side, course_n, course_e))
    turns_back = wall[W_FOUND] > 0.5 and has_prev and _turns_back(wall, course_n, course_e)
    if (turns_away or turns_back) and ax[A_WALL_ROUNDING] > 0.5 and wall[W_ROUNDING] < 0.5:
        # rounding an end, a wall that would turn the vehicle back, however near, or one far across
        # the water that would turn it away from the side it rounds to, is not the followed one
        # going on (at an acute corner the inner bank beyond the end hides behind it, and the far
        # bank of the next reach is the nearest wall on the followed side; at a right angle the next
        # reach's far bank lies ahead, across the bow, nearer than 2.5 standoffs where the vehicle
        # swings wide; the bank behind a moored boat runs on the way the vehicle goes): round on
        keep_rounding(ax[A_WALL_N], ax[A_WALL_E], pos_n, pos_e, side, wall)
    elif turns_away and ax[A_WALL_ROUNDING] < 0.5 and _prev_line_distance(ax, pos_n, pos_e) < far_m:
        # following a line near by, the reference does not jump to such a wall either (just after a
        # rounding, the next reach's far bank ahead across the bow): the line near by goes on
        remember_wall(ax[A_WALL_N], ax[A_WALL_E], ax[A_WALL_NN], ax[A_WALL_NE], pos_n, pos_e, side, wall)
    if wall[W_FOUND] > 0.5 and wall[W_NEXT] < 0.5 and cfg[L.C_WALL_AHEAD_REPELS] < 0.5:
        # flying the arc (the wall ahead left to it), the corner is lost before the turn is done
        _recall_lost_corner(ax, pos_n, pos_e, side, cfg[L.C_WALL_DISTANCE], course_n, course_e, wall)
    elif wall[W_FOUND] > 0.5 and wall[W_NEXT] > 0.5 and _round_corner(wall, course_n, course_e):
        # nearly round a corner ahead, the wall after it is the one followed. Otherwise the wall
        # before it stays the nearest beside on the switch penalty's account while the vehicle draws
        # away from it: a vehicle that turned inside the arc lost the corner once the next wall no
        # longer lay ahead, and the carrot went back to the wall before it (course 170 deg). Not
        # sooner: the carrot on the next offset line turns the vehicle less than the arc does
        take_next_line(pos_n, pos_e, side, cfg[L.C_WALL_DISTANCE], wall)
    if wall[W_FOUND] > 0.5:
        if has_prev:
            # the reference turns towards the wall side no faster than the vehicle can, also when the
            # anchor jumps to another line (a line fitted through the aft arc of a boat moored along
            # the wall runs across the canal into the bank behind it)
            limit_wall_turn(wall, ax[A_WALL_NN], ax[A_WALL_NE], side,
                            WALL_TURN_RATE_FRACTION * cfg[L.C_MAX_YAW_RATE] * dt_s, pos_n, pos_e)
            # and, once the sonar has swept its sector twice, only into water it has seen; sooner too
            # when it rounds the end of the wall seen so far: a slow sonar (a full circle at 100 m
            # takes 27 s) has not looked ahead again since the start, and the wall there is unseen,
            # not ended
            if t_s >= cfg[L.C_WALL_SEARCH_S] or wall[W_ROUNDING] > 0.5:
                hold_unseen_turn(wall, ax[A_WALL_NN], ax[A_WALL_NE], side, pos_n, pos_e,
                                 cfg[L.C_WALL_DISTANCE], cfg[L.C_LOOKAHEAD], grid.occupied, grid.empty,
                                 cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL])
        ax[A_WALL_N] = wall[W_N]
        ax[A_WALL_E] = wall[W_E]
        ax[A_WALL_NN] = wall[W_NN]
        ax[A_WALL_NE] = wall[W_NE]
        ax[A_WALL_T] = t_s
        ax[A_WALL_ROUNDING] = wall[W_ROUNDING]
        if wall[W_NEXT] < 0.5 and wall[W_ROUNDING] < 0.5:
            # out from the wall, the vehicle is not led into a gap it cannot leave in time (between
            # boats moored along a bank); the line kept above is the wall's own
            turn_radius = max(vs[V_SPEED], 0.5) / cfg[L.C_MAX_YAW_RATE]
            hold_out_for_protrusion(wall, pts.north_m, pts.east_m, n_use, pos_n, pos_e,
                                    cfg[L.C_WALL_DISTANCE], turn_radius, cfg[L.C_LOOKAHEAD])
    elif has_prev:
        # dead reckoning on the last line for a while
        remember_wall(ax[A_WALL_N], ax[A_WALL_E], ax[A_WALL_NN], ax[A_WALL_NE], pos_n, pos_e, side, wall)
    _remember_corner(wall, ax)


@jit_phase
def wall_end_ahead(cfg, vs, grid, pts, n_use, wall, rounding_speed_mps):
    """Whether the vehicle slows to round an end of the ``wall``: rounding one now, or one ahead within
    the distance the speed lag needs to come down to the rounding speed (about two time constants)."""
    if wall[W_FOUND] < 0.5:
        return False
    if wall[W_ROUNDING] > 0.5:
        return True
    if wall[W_NEXT] < 0.5 and vs[V_SPEED] > rounding_speed_mps:
        brake_m = cfg[L.C_SPEED_TAU] * (vs[V_SPEED] + rounding_speed_mps)
        return wall_ends_within(pts.north_m, pts.east_m, n_use, wall, vs[V_N], vs[V_E], brake_m,
                                grid.occupied, grid.empty, cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL],
                                cfg[L.C_OCC_BELIEF])
    return False


@jit
def wall_speed_limit(cfg, is_wall_task, wall, slow_for_end, rounding_speed_mps, speed_cmd_mps):
    """The speed command under the wall's limits: round the end of a wall at the standoff no faster
    than the vehicle can turn on that arc; at a corner ahead whose arc the room inside it tightens,
    no faster than flies that arc."""
    if slow_for_end:
        return min(speed_cmd_mps, rounding_speed_mps)
    if is_wall_task and wall[W_FOUND] > 0.5 and wall[W_NEXT] > 0.5:
        return min(speed_cmd_mps, corner_speed(cfg, wall))
    return speed_cmd_mps


@jit
def wall_mode(wall, slow_for_end):
    """The history's ``wall_mode`` of a step (``planner.state.WALL_MODE_*``)."""
    if wall[W_FOUND] > 0.5:
        if wall[W_NEXT] > 0.5:
            return WALL_MODE_CORNER
        if wall[W_ROUNDING] > 0.5:
            return WALL_MODE_ROUNDING
        return WALL_MODE_SLOWING if slow_for_end else WALL_MODE_LINE
    return WALL_MODE_NONE


@jit
def wall_sensed_m(wall):
    """The sensed distance to the followed wall (nan when none)."""
    return wall[W_DIST] if wall[W_FOUND] > 0.5 else math.nan

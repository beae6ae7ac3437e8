"""The local planner: from perception to a desired course and speed (paper Figure 2, SPEC 4.4-4.9).

Three deciders share one perception (obstacle points confirmed by the grid, the wall model, the
target track) and one goal geometry, so a comparison measures the decision layer alone:

- ``fuzzy`` (``fixed_fuzzy`` / ``pso_fuzzy`` / ``aco_pso_fuzzy``): Takagi-Sugeno rules whose
  consequents are APF gain sets (eqs 11-13, ``planner.fuzzy``);
- ``apf``: one gain set, eqs 5, 9, 10;
- ``los``: integral line-of-sight guidance on the offset line of the sensed wall or on the route
  leg; pure pursuit of the target's estimate. No obstacle avoidance: the honest baseline.

Goal geometry: for wall following the carrot is ``lookahead`` ahead on the line ``wall_distance``
off the fitted wall (this is where LOS points too); for waypoints the carrot on the current leg;
for a target the carrot is where the station point, ``follow_distance`` behind the target's
estimate (along its estimated velocity), will be ``TARGET_LEAD_YAW_TAUS`` yaw time constants later
(lead pursuit: aiming at the station point itself is singular once the vehicle keeps station), the
target itself weighted by ``Theta_Ur``; nearer than ``follow_distance`` to a still target (whose
station point lies behind the vehicle), and while the track is lost, the carrot is the target's
estimate, so that the sonar's sector stays on it. The executive turns the desired
course into a heading with the DVL-measured current (crab angle), and the target speed law is
``v = |v_target| + k (range - follow)`` over ground, turned into a speed through the water with the
DVL current (none where ``v`` is 0: the vehicle cannot back off, so it stops and drifts; at least
half the cruise speed while the track is lost), and the course is bent where the heading it needs
would leave the target's estimate, as it will lie once the bow has come round (``bearing_ahead``),
further off the bow than ``TARGET_SECTOR_SHARE`` of a sector sonar's half sector
(``keep_in_sector``); route and wall tasks fly at cruise speed through
the water, times the fuzzy rules' speed factor; rounding the end of a wall, no faster than the
vehicle can turn on the standoff's arc, ``ROUNDING_MIN_SPEED_FRACTION``; at a corner ahead, no
faster than flies its arc, ``corner_speed``).
"""

from __future__ import annotations

import math

import numpy as np

from planner import config_layout as L
from planner import target_tracker as T
from planner.angles import wrap_pi
from planner.association import candidate, nearest_open_candidate
from planner.fuzzy import fire_rules
from planner.jit import jit
from planner.perception import (
    N_SECTORS,
    SECTOR_WIDTH_RAD,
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
    W_ROOM,
    W_TE,
    W_TN,
)
from planner.potential_field import attraction_magnitude, repulsion_magnitude, repulsion_magnitude_as_printed

__all__ = ["sector_obstacles", "goal_geometry", "corner_carrot", "fire", "decide", "step_reward",
           "heading_for_course", "field_geometry", "gain_force", "FIELD_ROWS",
           "FUZZY_SECTORS", "CORNER_RADIUS_FACTOR", "ROUNDING_MIN_SPEED_FRACTION", "corner_radius",
           "corner_speed", "corner_arc", "corner_path_offset", "arc_path_clear", "ARC_CLEAR_AFTER_M",
           "TARGET_LEAD_YAW_TAUS", "water_speed_for_ground_speed", "search_heading",
           "SEARCH_SWING_RAD", "SEARCH_TURN_RATE_FRACTION", "leg_start", "keep_in_sector",
           "TARGET_SECTOR_SHARE", "bearing_ahead"]

# the seven sectors of Figure 3 (l, sfl, fl, f, fr, sfr, r) among the 12 sectors around the bow
FUZZY_SECTORS = (9, 10, 11, 0, 1, 2, 3)
# corners are rounded on an arc this many turning radii wide (at cruise speed, full yaw rate)
CORNER_RADIUS_FACTOR = 2.0
# rounding the end of a wall (and from the braking distance before it), the speed is capped at
# r_max x standoff (the arc's speed), but not below this share of the cruise speed (docs/RESULTS.md
# section 3: a lower floor rounds corners tighter still, but the tuned rules gain less from it than
# the hand-written ones); the arc round a corner ahead is never sized for less than this share either
ROUNDING_MIN_SPEED_FRACTION = 0.5
# target following aims where the station point will be this many yaw time constants later (at
# the target's estimated speed): about the time the heading loop takes to settle
TARGET_LEAD_YAW_TAUS = 2.0
# a search for a target not yet seen swings the heading this far either side of the start heading
# before turning round, at this share of the maximum yaw rate
SEARCH_SWING_RAD = math.radians(60.0)
SEARCH_TURN_RATE_FRACTION = 0.8
# a sector sonar looks within its half sector of the bow: following a target, the heading keeps the
# target's estimate, where it will be when the bow has followed the heading (``bearing_ahead``),
# within this share of it (the estimate's error takes the rest; docs/RESULTS.md section 3, slow
# targets in a cross current)
TARGET_SECTOR_SHARE = 0.75
# the crab angle is worked out for at least this water speed (the cross current over the water speed
# grows without bound as the vehicle stops)
MIN_CRAB_SPEED_MPS = 0.5


# a wall ahead at a corner is the next wall to follow only if the points on its line run this far
# along it without a gap of more than SPAN_GAP_M: a canal's bank does; the face of a boat moored on
# the followed line (2-5 m), with a point of the far bank on the same line, does not
WALL_AHEAD_MIN_SPAN_M = 10.0
SPAN_GAP_M = 3
SPAN_BINS = 60  # 1 m bins along the next wall's line, from SPAN_BACK_M behind the corner
SPAN_BACK_M = 10.0


@jit
def next_wall_span(pts_n, pts_e, count, wall, side_n, side_e, explained_m, standoff_m):
    """How far (m) the points ``pts_* (count,)`` within ``explained_m`` of the next wall's line (the
    wall ahead at a corner: ``standoff_m`` to the followed side ``side_*`` of the corner's offset
    leg) run along it, from the first of them on the followed side, without a gap longer than
    ``SPAN_GAP_M``; 0 if none. Counted in 1 m bins from ``SPAN_BACK_M`` behind the corner."""
    seen = np.zeros(SPAN_BINS, dtype=np.bool_)
    for k in range(count):
        r_n = pts_n[k] - wall[W_CORNER_N]
        r_e = pts_e[k] - wall[W_CORNER_E]
        if abs(standoff_m - (r_n * side_n + r_e * side_e)) < explained_m:
            along = r_n * wall[W_NEXT_TN] + r_e * wall[W_NEXT_TE] + SPAN_BACK_M
            if 0.0 <= along < SPAN_BINS:
                seen[int(along)] = True
    first = -1
    last = -1
    for b in range(SPAN_BINS):
        if seen[b]:
            if first < 0:
                first = b
            elif b - last > SPAN_GAP_M:
                break
            last = b
    return float(last - first) if first >= 0 else 0.0


# the wall ahead is left to the arc only if the offset path round the corner is clear for this far
# past the corner (arc_path_clear): a boat moored on the next leg there, flown on the arc, has the
# vehicle come out of the turn heading for it; with the wall ahead repelling it turns early, inside
# the corner, which is the side to pass the boat on
ARC_CLEAR_AFTER_M = 30.0
# and only while the vehicle heads along that path within this angle: back from rounding a boat
# moored just before a corner, heading for the wall ahead 100 deg off the arc, it was left to the
# carrot, and the vehicle, speeding up, turned too slowly and met the bank
COS_ARC_HEADING_MAX = math.cos(math.radians(45.0))


@jit
def arc_path_clear(pts_n, pts_e, count, pos_n, pos_e, wall, side_n, side_e, band_m):
    """True unless one of the points ``pts_* (count,)`` lies within ``band_m`` of the offset path
    round a corner ahead (wall row with ``W_NEXT``): the followed offset line through the corner
    (``W_CORNER_*``, tangent ``W_T*``) from abeam of the vehicle to the corner, or the next one
    (tangent ``W_NEXT_T*``, ``side_*`` its normal towards the wall) for ``ARC_CLEAR_AFTER_M``
    past it. A wall followed at the standoff lies that far off its line, so ``band_m`` below the
    standoff leaves the banks out."""
    vehicle_along = (pos_n - wall[W_CORNER_N]) * wall[W_TN] + (pos_e - wall[W_CORNER_E]) * wall[W_TE]
    for k in range(count):
        r_n = pts_n[k] - wall[W_CORNER_N]
        r_e = pts_e[k] - wall[W_CORNER_E]
        along = r_n * wall[W_TN] + r_e * wall[W_TE]
        if vehicle_along <= along <= 0.0 and abs(r_n * wall[W_NN] + r_e * wall[W_NE]) < band_m:
            return False
        along_next = r_n * wall[W_NEXT_TN] + r_e * wall[W_NEXT_TE]
        if 0.0 <= along_next <= ARC_CLEAR_AFTER_M and abs(r_n * side_n + r_e * side_e) < band_m:
            return False
    return True


@jit
def sector_obstacles(pts_n, pts_e, pts_d, count, pos_n, pos_e, yaw, wall, cfg, arc_radius_m, sect_dist,
                     sect_n, sect_e):
    """Nearest repulsive point per 30 deg sector around the bow (``sect_* (12,)``; inf if none) among
    the usable points ``pts_n, pts_e (count,)``, ``pts_d`` their distances from the vehicle; ``cfg``
    gives the followed side, ``explained_m`` (``C_EXPLAINED``) and the standoff ``standoff_m``.

    With a wall model, points of the followed wall (not protruding more than ``explained_m`` towards
    the vehicle) are left out: the carrot handles them; so are points on the other side further than
    ``standoff_m`` (the far bank of a narrow canal must not push the vehicle onto the followed one).
    Given the radius of the arc round a corner ahead (``arc_radius_m``, ``corner_radius``; 0: the wall
    ahead repels, ``PlannerConfig.wall_ahead_repels``), so are the points of the wall ahead at a corner
    (``W_NEXT``: the next wall to follow, ``standoff_m`` to the followed side of the corner's offset
    leg) that stand out of it by no more than ``explained_m``: the corner carrot's arc turns for that
    wall, and its repulsion would turn the vehicle off the wall it follows before the corner
    (docs/experiments.md). Only while the arc is the path to fly: the wall ahead is a long one
    (``next_wall_span``), nothing else lies on the offset path round the corner (``arc_path_clear``),
    and the vehicle is on that path (``corner_path_offset``), each within the standoff less
    ``explained_m``, heading within 45 deg of it (``COS_ARC_HEADING_MAX``); on that arc the other
    side's points repel only within that band. Unless ``C_ASTERN_REPELS``, what lies abaft the beam
    further off than the standoff is left out too, with a wall model: the vehicle is leaving it
    behind, and the corner where a bank turns away, once passed, stands out of the line fitted to
    the bank's next leg while that line turns (``planner.perception.limit_wall_turn``) and would
    push the vehicle off it.
    """
    side_sign = cfg[L.C_SIDE]
    explained_m = cfg[L.C_EXPLAINED]
    standoff_m = cfg[L.C_WALL_DISTANCE]
    astern_repels = cfg[L.C_ASTERN_REPELS] > 0.5
    for s in range(N_SECTORS):
        sect_dist[s] = math.inf
    has_wall = wall[W_FOUND] > 0.5
    c_yaw = math.cos(yaw)
    s_yaw = math.sin(yaw)
    next_wall = arc_radius_m > 0.0 and has_wall and wall[W_NEXT] > 0.5
    # the followed side of the next wall's offset leg: its tangent turned a right angle to that side
    side_n = -side_sign * wall[W_NEXT_TE]
    side_e = side_sign * wall[W_NEXT_TN]
    band_m = standoff_m - explained_m
    if next_wall:
        off_m, path_n, path_e = corner_path_offset(wall, pos_n, pos_e, arc_radius_m)
        next_wall = (off_m < band_m and c_yaw * path_n + s_yaw * path_e > COS_ARC_HEADING_MAX
                     and next_wall_span(pts_n, pts_e, count, wall, side_n, side_e, explained_m, standoff_m)
                     > WALL_AHEAD_MIN_SPAN_M
                     and arc_path_clear(pts_n, pts_e, count, pos_n, pos_e, wall, side_n, side_e, band_m))
    # on that arc, sized to the room inside the corner (its middle a standoff from the inner bank's
    # corner), the inner bank repels only once nearer than the band the path was found clear by:
    # from a standoff off, the inner corner alone pushed the vehicle out of the turn, onto the wall
    # after it, where the wall ahead's push had balanced it
    far_m = band_m if next_wall else standoff_m
    for k in range(count):
        rel_n = pts_n[k] - pos_n
        rel_e = pts_e[k] - pos_e
        d = pts_d[k]
        lateral = side_sign * (-s_yaw * rel_n + c_yaw * rel_e)
        if has_wall:
            protrusion = (pts_n[k] - wall[W_N]) * wall[W_NN] + (pts_e[k] - wall[W_E]) * wall[W_NE]
            if lateral > -1.0 and protrusion < explained_m:
                continue
            if next_wall:
                beyond = (pts_n[k] - wall[W_CORNER_N]) * side_n + (pts_e[k] - wall[W_CORNER_E]) * side_e
                if standoff_m - beyond < explained_m:
                    continue
        if not astern_repels and has_wall and d > standoff_m and c_yaw * rel_n + s_yaw * rel_e < 0.0:
            continue
        if lateral < -1.0 and d > far_m:
            # the far bank repels only once nearer than the followed wall should be, also while the
            # followed wall is still being sought (a narrow canal's far bank would push the vehicle
            # onto the followed one before the sonar has swept it)
            continue
        bearing = math.atan2(rel_e, rel_n) - yaw
        sector = int(math.floor((bearing + 0.5 * SECTOR_WIDTH_RAD) / SECTOR_WIDTH_RAD)) % N_SECTORS
        if d < sect_dist[sector]:
            sect_dist[sector] = d
            sect_n[sector] = pts_n[k]
            sect_e[sector] = pts_e[k]


@jit
def corner_radius(cfg, wall):
    """Radius of the arc round a corner ahead (wall row with W_NEXT): ``CORNER_RADIUS_FACTOR`` times
    the turning radius at cruise speed, but no more than keeps the arc's middle ``wall_distance``
    clear of the nearest obstacle inside the corner (``W_ROOM``, from the offset path's corner: the
    inner bank of a narrow canal), and no less than the same factor times the turning radius at
    ``ROUNDING_MIN_SPEED_FRACTION`` of the cruise speed. The middle of an arc of radius ``r``
    tangent to both offset lines lies ``r (1 / cos(turn / 2) - 1)`` inside their corner."""
    factor_m = CORNER_RADIUS_FACTOR * cfg[L.C_CRUISE] / cfg[L.C_MAX_YAW_RATE]  # per unit of speed share
    cos_turn = min(max(wall[W_TN] * wall[W_NEXT_TN] + wall[W_TE] * wall[W_NEXT_TE], -1.0), 1.0)
    inset = 1.0 / max(math.cos(0.5 * math.acos(cos_turn)), 1e-6) - 1.0
    room_m = wall[W_ROOM] - cfg[L.C_WALL_DISTANCE]
    if inset <= 0.0 or room_m >= factor_m * inset:
        return factor_m
    return max(room_m / inset, ROUNDING_MIN_SPEED_FRACTION * factor_m)


@jit
def corner_speed(cfg, wall):
    """The speed cap at a corner ahead (wall row with W_NEXT): the speed whose turning radius times
    ``CORNER_RADIUS_FACTOR`` is ``corner_radius`` where the room inside the corner tightens the arc;
    ``inf`` where it does not (the rules' own speed stands)."""
    radius = corner_radius(cfg, wall)
    if radius >= CORNER_RADIUS_FACTOR * cfg[L.C_CRUISE] / cfg[L.C_MAX_YAW_RATE]:
        return math.inf
    return cfg[L.C_MAX_YAW_RATE] * radius / CORNER_RADIUS_FACTOR


@jit
def corner_arc(wall, radius_m):
    """The arc of the offset path round a corner ahead (wall row with W_NEXT), tangent to both offset
    lines: ``(turn (rad), m_n, m_e, radius (m), arc_in (m))``, ``m`` the unit normal of the first line
    towards the arc's centre, ``arc_in`` the distance from the arc's ends to the corner. A hairpin's
    arc is tightened from ``radius_m`` so that it still starts within 3 radii of the corner."""
    t1_n = wall[W_TN]
    t1_e = wall[W_TE]
    t2_n = wall[W_NEXT_TN]
    t2_e = wall[W_NEXT_TE]
    cos_turn = min(max(t1_n * t2_n + t1_e * t2_e, -1.0), 1.0)
    turn = math.acos(cos_turn)
    cross = t1_n * t2_e - t1_e * t2_n  # > 0: the path turns to starboard
    if cross >= 0.0:
        m_n = -t1_e
        m_e = t1_n
    else:
        m_n = t1_e
        m_e = -t1_n
    half = math.tan(0.5 * turn)
    if half > 3.0:
        radius_m = 3.0 * radius_m / half
    return turn, m_n, m_e, radius_m, radius_m * half


@jit
def corner_path_offset(wall, pos_n, pos_e, radius_m):
    """How far (m) the vehicle at ``pos_*`` is off the offset path round a corner ahead (wall row
    with W_NEXT), and the path's unit direction there: ``(off_m, dir_n, dir_e)``. The path is the
    first offset line up to the arc's start, the arc of ``corner_arc``, the next offset line from
    the arc's end."""
    _, m_n, m_e, radius_m, arc_in = corner_arc(wall, radius_m)
    r_n = pos_n - wall[W_CORNER_N]
    r_e = pos_e - wall[W_CORNER_E]
    along = r_n * wall[W_TN] + r_e * wall[W_TE]
    if along <= -arc_in:
        return abs(r_n * m_n + r_e * m_e), wall[W_TN], wall[W_TE]
    along_next = r_n * wall[W_NEXT_TN] + r_e * wall[W_NEXT_TE]
    if along_next >= arc_in:
        return abs(r_n * wall[W_NEXT_TE] - r_e * wall[W_NEXT_TN]), wall[W_NEXT_TN], wall[W_NEXT_TE]
    centre_n = wall[W_CORNER_N] - arc_in * wall[W_TN] + radius_m * m_n
    centre_e = wall[W_CORNER_E] - arc_in * wall[W_TE] + radius_m * m_e
    from_centre_m = math.hypot(pos_n - centre_n, pos_e - centre_e)
    if from_centre_m < 1e-9:
        return radius_m, wall[W_TN], wall[W_TE]
    u_n = (pos_n - centre_n) / from_centre_m
    u_e = (pos_e - centre_e) / from_centre_m
    # the radius turned a right angle the way the path turns (+1: m is the first line's starboard
    # normal, the path turns to starboard)
    turn_sign = 1.0 if m_e * wall[W_TN] - m_n * wall[W_TE] > 0.0 else -1.0
    return abs(from_centre_m - radius_m), -turn_sign * u_e, turn_sign * u_n


@jit
def corner_carrot(wall, foot_n, foot_e, lookahead_m, radius_m):
    """Carrot ``lookahead_m`` ahead along the offset path round a corner (wall row with W_NEXT).

    The path is the offset line, a tangent arc of ``radius_m`` and the next offset line; ``foot``
    is the vehicle's projection on the first line. Past the arc's start the progress along the arc
    is taken as the distance travelled past it (good while the vehicle tracks the arc).
    """
    t1_n = wall[W_TN]
    t1_e = wall[W_TE]
    t2_n = wall[W_NEXT_TN]
    t2_e = wall[W_NEXT_TE]
    turn, m_n, m_e, radius_m, arc_in = corner_arc(wall, radius_m)
    to_corner = (wall[W_CORNER_N] - foot_n) * t1_n + (wall[W_CORNER_E] - foot_e) * t1_e
    straight = to_corner - arc_in  # distance from the foot to the arc's start
    arc_len = radius_m * turn
    start_n = wall[W_CORNER_N] - arc_in * t1_n
    start_e = wall[W_CORNER_E] - arc_in * t1_e
    if straight >= lookahead_m:
        return foot_n + lookahead_m * t1_n, foot_e + lookahead_m * t1_e
    travelled = lookahead_m - straight  # along the path from the arc's start to the carrot
    if travelled <= arc_len:
        phi = travelled / radius_m
        return (start_n + radius_m * (m_n * (1.0 - math.cos(phi)) + t1_n * math.sin(phi)),
                start_e + radius_m * (m_e * (1.0 - math.cos(phi)) + t1_e * math.sin(phi)))
    rest = travelled - arc_len
    end_n = wall[W_CORNER_N] + arc_in * t2_n
    end_e = wall[W_CORNER_E] + arc_in * t2_e
    return end_n + rest * t2_n, end_e + rest * t2_e


@jit
def search_heading(start_yaw_rad, search_s, rate_rad_s):
    """The heading ``search_s`` into a search for a target the sector has not seen: 60 degrees to
    starboard of the start heading, back to 60 degrees to port (both beams are in the sector by
    then), then round to port for good (astern), turning at ``rate_rad_s``."""
    swing = SEARCH_SWING_RAD / rate_rad_s
    turned = rate_rad_s * search_s
    if search_s <= swing:
        return start_yaw_rad + turned
    if search_s <= 3.0 * swing:
        return start_yaw_rad + 2.0 * SEARCH_SWING_RAD - turned
    return start_yaw_rad - SEARCH_SWING_RAD - (turned - 3.0 * SEARCH_SWING_RAD)


@jit
def leg_start(waypoints, idx, start_n, start_e):
    """Where the route's leg to waypoint ``idx`` of ``waypoints (W, 2)`` starts: the previous
    waypoint, or the start for the first."""
    if idx == 0:
        return start_n, start_e
    return waypoints[idx - 1, 0], waypoints[idx - 1, 1]


@jit
def goal_geometry(cfg, t_s, pos_n, pos_e, wall, waypoints, aux_wp, start_n, start_e, track, sigma_int,
                  integral):
    """Goal point, target point and weight, and the ILOS cross-track error.

    Returns ``(goal_n, goal_e, target_n, target_e, target_weight, cross_track_m, has_path)``:
    ``has_path`` is True when a path (wall offset line or route leg) defines the carrot, in which
    case ``cross_track_m`` is the signed error the integral acts on.
    """
    task = int(cfg[L.C_TASK])
    lookahead = cfg[L.C_LOOKAHEAD]
    target_n = 0.0
    target_e = 0.0
    target_weight = 0.0
    n_wp = waypoints.shape[0]
    goal_n = waypoints[n_wp - 1, 0]
    goal_e = waypoints[n_wp - 1, 1]
    if task == L.TASK_WALL:
        to_goal = math.hypot(goal_n - pos_n, goal_e - pos_e)
        # the wall, sensed where the vehicle is, leads it to the goal: the goal itself, where the
        # vehicle believes it to be, only sets where the run ends (planner.task_progress)
        if wall[W_FOUND] > 0.5:
            error = wall[W_DIST] - cfg[L.C_WALL_DISTANCE]  # > 0: too far from the wall
            shift = error + sigma_int * integral
            foot_n = pos_n - shift * wall[W_NN]
            foot_e = pos_e - shift * wall[W_NE]
            if wall[W_NEXT] > 0.5:
                radius = corner_radius(cfg, wall)
                carrot_n, carrot_e = corner_carrot(wall, foot_n, foot_e, lookahead, radius)
                return carrot_n, carrot_e, 0.0, 0.0, 0.0, error, True
            return (foot_n + lookahead * wall[W_TN], foot_e + lookahead * wall[W_TE],
                    0.0, 0.0, 0.0, error, True)
        if t_s < cfg[L.C_WALL_SEARCH_S] and to_goal > cfg[L.C_GOAL_CAPTURE]:
            # no wall sensed yet: hold the start heading as the course over ground until the sonar
            # has swept the sector twice (not the heading of the moment: the autopilot's crab angle
            # into a cross current would turn that, step after step, into a turn across the canal)
            start_yaw = cfg[L.C_START_YAW]
            return (pos_n + lookahead * math.cos(start_yaw), pos_e + lookahead * math.sin(start_yaw),
                    0.0, 0.0, 0.0, 0.0, False)
        return goal_n, goal_e, 0.0, 0.0, 0.0, 0.0, False
    if task == L.TASK_TARGET:
        status = track[T.T_STATUS]
        if status == T.STATUS_NONE:
            # not acquired yet: hold the start heading slowly (the sonar looks ahead) until the
            # beam has passed every bearing of its sector and found nothing; then look round
            look = cfg[L.C_START_YAW]
            if t_s >= cfg[L.C_TARGET_SEARCH_S] and cfg[L.C_FULL_CIRCLE] < 0.5:
                look = search_heading(cfg[L.C_START_YAW], t_s - cfg[L.C_TARGET_SEARCH_S],
                                      SEARCH_TURN_RATE_FRACTION * cfg[L.C_MAX_YAW_RATE])
                open_c = nearest_open_candidate(track, pos_n, pos_e)
                if open_c >= 0:
                    # searching, something seen that the next passes must confirm or drop
                    # (unlabelled echoes): the swing turns no further than keeps it within
                    # TARGET_SECTOR_SHARE of the half sector off the bow (it took a target starting
                    # abeam out of the sector on 2 of 3 dead-reckoned runs). Not towards it: in a
                    # canal most candidates are banks seen anew, and facing them led into a bank
                    seen = candidate(track, open_c)
                    bearing = math.atan2(seen[T.T_E] - pos_e, seen[T.T_N] - pos_n)
                    limit = TARGET_SECTOR_SHARE * cfg[L.C_HALF_SECTOR]
                    off = wrap_pi(look - bearing)
                    look = bearing + min(max(off, -limit), limit)
            return (pos_n + 20.0 * math.cos(look), pos_e + 20.0 * math.sin(look), 0.0, 0.0, 0.0, 0.0,
                    False)
        target_n = track[T.T_N]
        target_e = track[T.T_E]
        target_weight = T.uncertainty_rate(track, cfg[L.C_TRK_REF_RADIUS])
        if status == T.STATUS_LOST:
            # the contact is lost: look where the estimate says the target is (the sonar sweeps
            # the sector ahead), not at a station point that may lie behind the vehicle
            return target_n, target_e, target_n, target_e, target_weight, 0.0, False
        v_n = track[T.T_VN]
        v_e = track[T.T_VE]
        speed = math.hypot(v_n, v_e)
        if speed > 0.2:
            u_n = v_n / speed
            u_e = v_e / speed
        else:
            d = math.hypot(target_n - pos_n, target_e - pos_e)
            if d < 1e-6:
                return pos_n, pos_e, target_n, target_e, target_weight, 0.0, False
            if d < cfg[L.C_FOLLOW_DISTANCE]:
                # closer than the follow distance to a (nearly) still target: keep facing it, so
                # that it stays in the sonar's sector; the station point lies behind the vehicle
                return target_n, target_e, target_n, target_e, target_weight, 0.0, False
            u_n = (target_n - pos_n) / d
            u_e = (target_e - pos_e) / d
        follow = cfg[L.C_FOLLOW_DISTANCE]
        # aim where the station point will be a lead time later (never past the target): the
        # station point itself lies under the vehicle once it keeps station, where its bearing
        # swings with every wobble of the velocity estimate (tuned rules weaved about it after a
        # sharp turn, and lost the track)
        lead = min(TARGET_LEAD_YAW_TAUS * cfg[L.C_YAW_TAU] * speed, follow)
        behind = follow - lead
        return (target_n - behind * u_n, target_e - behind * u_e, target_n, target_e, target_weight,
                0.0, False)
    # waypoints: carrot on the current leg
    idx = int(aux_wp)
    b_n = waypoints[idx, 0]
    b_e = waypoints[idx, 1]
    a_n, a_e = leg_start(waypoints, idx, start_n, start_e)
    leg = math.hypot(b_n - a_n, b_e - a_e)
    to_b = math.hypot(b_n - pos_n, b_e - pos_e)
    if leg < 1e-6 or to_b < lookahead:
        return b_n, b_e, 0.0, 0.0, 0.0, 0.0, False
    t_n = (b_n - a_n) / leg
    t_e = (b_e - a_e) / leg
    right_n = -t_e
    right_e = t_n
    error = (pos_n - a_n) * right_n + (pos_e - a_e) * right_e
    along = (pos_n - a_n) * t_n + (pos_e - a_e) * t_e
    shift = error + sigma_int * integral
    foot_n = pos_n - shift * right_n
    foot_e = pos_e - shift * right_e
    ahead = min(lookahead, max(leg - along, 0.0))
    return foot_n + ahead * t_n, foot_e + ahead * t_e, 0.0, 0.0, 0.0, error, True


# ``field_geometry``'s table ``(FIELD_ROWS, N_SECTORS)``: per sector the unit vector away from its
# nearest point (n, e), the speed of approach, the tangential direction (n, e); then one row of the
# attraction layers: distance, magnitude at unit gain and offset (n, e) of the goal, then the target's
F_AWAY_N, F_AWAY_E, F_APPROACH, F_SIDE_N, F_SIDE_E, F_ATTRACTION = range(6)
FIELD_ROWS = 6


@jit
def field_geometry(aims, pos_n, pos_e, sectors, gamma_goal, gamma_target, form, rel_speed, heading_n,
                   heading_e, d_limit):
    """The parts of the APF force (eq 10) that no gain changes, into ``sectors.field (FIELD_ROWS,
    N_SECTORS)``: ``gain_force`` then costs a few products per gain set (the fuzzy decider weighs
    one per rule). ``aims`` is ``(goal_n, goal_e, target_n, target_e, target_weight)``, ``sectors``
    the nearest obstacle per sector (``planner.state.SectorScratch``). Sectors are filled where
    nearer than ``d_limit`` (the largest ``d_max`` to come).

    Each repulsion also gets a tangential part (``gain_force``'s ``k_tangent``), turned towards the
    goal's side of the obstacle (a rotational field, Masoud 2007): without it an obstacle dead
    ahead of the goal only cancels the attraction (the classic APF local minimum).
    """
    goal_n, goal_e, target_n, target_e, target_weight = aims
    sect_dist, sect_n, sect_e, field = sectors
    att = field[F_ATTRACTION]
    att[0] = math.hypot(goal_n - pos_n, goal_e - pos_e)
    att[1] = attraction_magnitude(1.0, att[0], gamma_goal, form) if att[0] > 1e-9 else 0.0
    att[2] = goal_n - pos_n
    att[3] = goal_e - pos_e
    if target_weight > 0.0:
        att[4] = math.hypot(target_n - pos_n, target_e - pos_e)
        att[5] = attraction_magnitude(1.0, att[4], gamma_target, form) if att[4] > 1e-9 else 0.0
        att[6] = target_n - pos_n
        att[7] = target_e - pos_e
    for s in range(N_SECTORS):
        d = sect_dist[s]
        if d < d_limit:
            dd = max(d, 1e-6)
            away_n = (pos_n - sect_n[s]) / dd
            away_e = (pos_e - sect_e[s]) / dd
            # velocity-relative (Ge & Cui 2002): only the speed of approach scales the repulsion
            field[F_APPROACH, s] = max(-(heading_n * away_n + heading_e * away_e), 0.0) * rel_speed
            # tangential part: slide round the obstacle on the goal's side
            side_n = -away_e
            side_e = away_n
            if side_n * (goal_n - pos_n) + side_e * (goal_e - pos_e) < 0.0:
                side_n = -side_n
                side_e = -side_e
            field[F_AWAY_N, s] = away_n
            field[F_AWAY_E, s] = away_e
            field[F_SIDE_N, s] = side_n
            field[F_SIDE_E, s] = side_e


@jit
def gain_force(k_att, k_rep, d_max, xi, lam, k_tangent, target_weight, sect_dist, field, printed_speed):
    """Total APF force (eq 10) for one gain set, given ``field_geometry`` (filled for this
    ``d_max`` or a larger one): attraction eq 9, repulsion eq 5 / eq 12. ``printed_speed >= 0``:
    eq 12 as printed at that ``|v_a - v_c|`` (attraction times it, ``repulsion_magnitude_as_printed``);
    negative: our reading (``planner.potential_field``)."""
    f_n = 0.0
    f_e = 0.0
    att = field[F_ATTRACTION]
    w_goal = lam if target_weight > 0.0 else 1.0
    if printed_speed >= 0.0:
        k_att = k_att * printed_speed
    if att[0] > 1e-9:
        mag = k_att * w_goal * att[1]
        f_n += mag * att[2] / att[0]
        f_e += mag * att[3] / att[0]
    if target_weight > 0.0 and att[4] > 1e-9:
        mag = k_att * (1.0 - lam) * target_weight * att[5]
        f_n += mag * att[6] / att[4]
        f_e += mag * att[7] / att[4]
    for s in range(N_SECTORS):
        d = sect_dist[s]
        if d < d_max:
            if printed_speed >= 0.0:
                mag = repulsion_magnitude_as_printed(k_rep, d, d_max, xi, printed_speed)
            else:
                mag = repulsion_magnitude(k_rep, d, d_max, xi, field[F_APPROACH, s])
            f_n += mag * (field[F_AWAY_N, s] + k_tangent * field[F_SIDE_N, s])
            f_e += mag * (field[F_AWAY_E, s] + k_tangent * field[F_SIDE_E, s])
    return f_n, f_e


@jit
def fire(cfg, speed_mps, task_distance_m, sect_dist, fuzzy_x, firing, centres, widths):
    """Fuzzy inputs ``fuzzy_x (9,)`` and normalised firing ``firing (R,)`` of the rule base.

    ``task_distance_m`` feeds the ``goal`` input: the distance to the route's end (wall and route
    tasks) or the range error to the target (target tasks), not to the carrot; ``speed_mps`` the
    speed input (eq 11: the speed through the water, or the current's, ``planner.fuzzy.SPEED_INPUTS``).
    """
    sense = cfg[L.C_SENSE_RANGE]
    for i in range(7):
        fuzzy_x[i] = min(sect_dist[FUZZY_SECTORS[i]] / sense, 1.0)
    fuzzy_x[7] = min(task_distance_m / cfg[L.C_GOAL_SCALE], 1.0)
    fuzzy_x[8] = min(speed_mps / cfg[L.C_MAX_SPEED], 1.0)
    fire_rules(fuzzy_x, centres, widths, int(cfg[L.C_FIRING]), cfg[L.C_TYPE2_SPREAD], firing)


@jit
def decide(cfg, pose, water_speed, aims, sectors, firing, consequents, choice, scales, v_ref):
    """Desired course (rad) and speed (m/s) of the APF or fuzzy decider at ``pose = (north, east,
    yaw)``, toward ``aims = (goal_n, goal_e, target_n, target_e, target_weight)``, given the nearest
    obstacle per sector (``planner.state.SectorScratch``, whose ``field`` is scratch space).

    Fuzzy: ``firing`` from :func:`fire`; rule ``p`` flies its consequent with ``k_att``, ``k_rep``
    and ``speed_factor`` scaled by row ``choice[p]`` of ``scales`` (row 0 is all ones: the rule as
    written; fuzzy Q-learning picks other rows). ``sectors.field (FIELD_ROWS, N_SECTORS)``: scratch
    space (``field_geometry``, shared by the rules).
    """
    pos_n, pos_e, yaw = pose
    target_weight = aims[4]
    sect_dist, field = sectors.distance_m, sectors.field
    kind = int(cfg[L.C_KIND])
    gamma_goal = cfg[L.C_GAMMA_GOAL]
    gamma_target = cfg[L.C_GAMMA_TARGET]
    form = int(cfg[L.C_ATT_FORM])
    k_tangent = cfg[L.C_K_TANGENT]
    heading_n = math.cos(yaw)
    heading_e = math.sin(yaw)
    if kind == L.KIND_APF:
        field_geometry(aims, pos_n, pos_e, sectors, gamma_goal, gamma_target, form, water_speed, heading_n,
                       heading_e, cfg[L.C_D_MAX])
        f_n, f_e = gain_force(cfg[L.C_K_ATT], cfg[L.C_K_REP], cfg[L.C_D_MAX], cfg[L.C_XI], cfg[L.C_LAMBDA],
                              k_tangent, target_weight, sect_dist, field, -1.0)
        speed = v_ref
    else:
        # eq 12 as printed scales by |v_a - v_c|, the speed through the water
        printed_speed = water_speed if cfg[L.C_CONSEQUENT_FORM] > 0.5 else -1.0
        d_limit = 0.0
        for p in range(firing.shape[0]):
            if firing[p] >= 1e-9:
                d_limit = max(d_limit, consequents[p, 2])
        field_geometry(aims, pos_n, pos_e, sectors, gamma_goal, gamma_target, form, water_speed, heading_n,
                       heading_e, d_limit)
        f_n = 0.0
        f_e = 0.0
        speed_factor = 0.0
        for p in range(firing.shape[0]):
            w = firing[p]
            if w < 1e-9:
                continue
            c = choice[p]
            k_att = consequents[p, 0] * scales[c, 0]
            k_rep = consequents[p, 1] * scales[c, 1]
            r_n, r_e = gain_force(k_att, k_rep, consequents[p, 2], consequents[p, 3], consequents[p, 4],
                                  k_tangent, target_weight, sect_dist, field, printed_speed)
            f_n += w * r_n
            f_e += w * r_e
            speed_factor += w * consequents[p, 5] * scales[c, 2]
        speed = v_ref * speed_factor
    if f_n * f_n + f_e * f_e < 1e-18:
        return yaw, speed
    return math.atan2(f_e, f_n), speed


@jit
def heading_for_course(course_rad, speed_mps, current_n, current_e):
    """Heading that makes good ``course_rad`` through the current (crab angle from the DVL)."""
    u = max(speed_mps, MIN_CRAB_SPEED_MPS)
    cross = -current_n * math.sin(course_rad) + current_e * math.cos(course_rad)
    ratio = min(max(cross / u, -0.8), 0.8)
    return course_rad - math.asin(ratio)


@jit
def bearing_ahead(rel_n, rel_e, rel_vn, rel_ve, lead_s):
    """Bearing (rad) of a point at ``rel`` from the vehicle, moving at ``rel_v`` relative to it over
    ground, ``lead_s`` later: where a target will lie when the bow, which follows a heading command
    about ``1 / heading_gain`` later, has come round to it."""
    return math.atan2(rel_e + lead_s * rel_ve, rel_n + lead_s * rel_vn)


@jit
def keep_in_sector(course_rad, speed_mps, current_n, current_e, bearing_rad, limit_rad):
    """The course nearest ``course_rad`` whose heading (``heading_for_course`` at the water speed
    ``speed_mps``) has the bearing ``bearing_rad`` (from the vehicle) within ``limit_rad`` of the
    bow: ``course_rad`` itself where it does, else the course made good through the current with
    the bow ``limit_rad`` off that bearing, on the side the heading lay.

    Crabbing into a cross current turns the bow away from the course; a slow target (little water
    speed, a large crab angle) that turns towards the side the bow points away from leaves a sector
    sonar's view, and the track is lost."""
    heading = heading_for_course(course_rad, speed_mps, current_n, current_e)
    off = wrap_pi(bearing_rad - heading)
    if abs(off) <= limit_rad:
        return course_rad
    bow = bearing_rad - (limit_rad if off > 0.0 else -limit_rad)
    u = max(speed_mps, MIN_CRAB_SPEED_MPS)  # the water speed heading_for_course works with
    return math.atan2(u * math.sin(bow) + current_e, u * math.cos(bow) + current_n)


@jit
def water_speed_for_ground_speed(course_rad, ground_speed_mps, current_n, current_e, max_speed_mps):
    """Speed through the water that makes ``ground_speed_mps`` along ``course_rad`` in the current.

    Solves ``|g u_c - c| = u`` for the water-relative velocity ``g u_c - c`` (``u_c`` the course unit).
    """
    u_n = math.cos(course_rad)
    u_e = math.sin(course_rad)
    w_n = ground_speed_mps * u_n - current_n
    w_e = ground_speed_mps * u_e - current_e
    return min(math.sqrt(w_n * w_n + w_e * w_e), max_speed_mps)


@jit
def step_reward(cfg, task, wall, cross_track_m, to_target_n, to_target_e, target_weight, yaw_rate_rad_s):
    """The fuzzy Q-learning reward of the state reached (``planner.q_learning``)."""
    joggle = 0.02 * abs(math.degrees(yaw_rate_rad_s))
    if task == L.TASK_WALL:
        if wall[W_FOUND] < 0.5:
            return -2.0 - joggle
        ref = cfg[L.C_WALL_DISTANCE]
        return -min(abs(wall[W_DIST] - ref) / ref, 2.0) - joggle
    if task == L.TASK_TARGET:
        if target_weight <= 0.0:
            return -2.0 - joggle
        follow = cfg[L.C_FOLLOW_DISTANCE]
        return -min(abs(math.hypot(to_target_n, to_target_e) - follow) / follow, 2.0) - joggle
    return -min(abs(cross_track_m) / 10.0, 2.0) - joggle

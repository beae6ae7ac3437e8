"""What the planner knows: obstacle points confirmed by the evidential grid, the followed wall.

Sonar returns that the grid believes occupied go into a ring buffer per vehicle ``(K, 3)`` of
``[north_m, east_m, t_s]``. A buffered point counts as an obstacle while it is younger than
``max_age_s`` and its cell (or a neighbour: ``occupied_near``) is still believed occupied: evidence
of emptiness from later pings (a moved obstacle) retires it. This gives the APF its obstacle set in
O(K), not O(map).

Wall model (wall following): the followed-side point nearest the vehicle, or the wall ahead at a
corner turning towards the followed side (see ``estimate_wall``), anchors a local least-squares
line through the points within ``fit_window_m`` of it. The line's normal points to the vehicle; the
travel direction follows from the side (wall on the right for starboard). Points not protruding
more than ``explained_m`` from that line towards the vehicle are the followed wall itself: they set
the carrot, not the repulsion. Everything else repels.

From one step to the next the reference turns towards the followed side no faster than the vehicle
can turn (``limit_wall_turn``), and only into water the grid has seen (``hold_unseen_turn``): the
sonar sweeps the sector ahead, so the bank behind a boat moored along the wall may be unseen when
the line through the boat's aft arc swings the reference across the canal towards it.
"""

from __future__ import annotations

import math
from collections import namedtuple

from planner import config_layout as L
from planner.jit import jit
from planner.occupancy_grid import cell_of, occupied_near, seen_empty

__all__ = ["WallQuery", "PreviousLine", "FitLimit", "push_point", "point_is_valid", "recheck_points",
           "usable_points", "estimate_wall", "remember_wall",
           "wall_ends_within", "limit_wall_turn", "hold_unseen_turn", "hold_out_for_protrusion",
           "s_turn_length_m", "N_SECTORS", "SECTOR_WIDTH_RAD",
           "W_FOUND", "W_N", "W_E", "W_NN", "W_NE", "W_TN", "W_TE", "W_DIST", "W_NEXT", "W_CORNER_N",
           "W_CORNER_E", "W_NEXT_TN", "W_NEXT_TE", "W_ROUNDING", "W_ROOM", "N_WALL", "keep_rounding",
           "take_next_line"]

# what estimate_wall is asked: the followed side (+1 starboard, -1 port), the standoff, how far
# ahead a corner is looked for, the reach of the anchor search, the fit window, and the penalty per
# metre from the previous line that keeps the wall being followed
WallQuery = namedtuple("WallQuery", ["side_sign", "wall_distance_m", "anticipation_m", "reach_m",
                                     "fit_window_m", "switch_penalty"])
# the line followed before: whether there is one, its point (north, east) and normal
PreviousLine = namedtuple("PreviousLine", ["has_prev", "north_m", "east_m", "normal_n", "normal_e"])
# a fit limited, for a wall ahead, to no further than ``lateral_max_m`` to the followed side of the
# direction ``(dir_n, dir_e)``
FitLimit = namedtuple("FitLimit", ["dir_n", "dir_e", "lateral_max_m"])
NO_FIT_LIMIT = FitLimit(0.0, 0.0, math.inf)

N_SECTORS = 12
SECTOR_WIDTH_RAD = 2.0 * math.pi / N_SECTORS
# wall estimate row: found, line point (n, e), normal (n, e), tangent (n, e), distance of vehicle;
# then, at a corner turning towards the wall side: flag, the corner of the offset path (n, e) and the
# tangent of the wall after it (n, e)
W_FOUND, W_N, W_E, W_NN, W_NE, W_TN, W_TE, W_DIST = 0, 1, 2, 3, 4, 5, 6, 7
W_NEXT, W_CORNER_N, W_CORNER_E, W_NEXT_TN, W_NEXT_TE = 8, 9, 10, 11, 12
ROUNDING_MAX_RAD = math.radians(60.0)
SIDE_MIN_TAN = math.tan(math.radians(20.0))
# a wall ahead is looked for within this far either side of the course (or half the standoff)
FRONT_MIN_HALF_WIDTH_M = 2.0
W_ROUNDING = 13  # 1 while rounding the end of the wall seen so far (a corner turning away)
# at a corner ahead: the distance from the offset path's corner to the nearest obstacle point inside
# the corner (inf if none; ``local_planner.corner_radius`` sizes the arc by it)
W_ROOM = 14
N_WALL = 15
# hold_unseen_turn: the water checked ends this far short of the wall (its face's cells hold the
# return's evidence), and a run of unseen cells no longer than this is tolerated (noise, a sample
# on a cell edge)
SEEN_MARGIN_M = 1.0
SEEN_GAP_M = 1.0
# wall_ends_within: open water along the wall line for longer than this is an end of the wall; a
# point this close to the line lies on it; the stretch where the wall must show to go on
OPENING_GAP_M = 2.0
ON_LINE_M = 1.5
END_SEEN_BEFORE_M = 1.0
END_SEEN_AFTER_M = 5.0
# hold_out_for_protrusion: how far beyond its horizon a wall standing out further is a bend
BUMP_MARGIN_M = 10.0


@jit
def push_point(points, meta, north_m, east_m, t_s):
    """Append to the ring buffer ``points (K, 3)``; ``meta = [next slot, count]``."""
    k = points.shape[0]
    slot = meta[0]
    points[slot, 0] = north_m
    points[slot, 1] = east_m
    points[slot, 2] = t_s
    meta[0] = (slot + 1) % k
    if meta[1] < k:
        meta[1] += 1


@jit
def point_is_valid(points, k, t_s, max_age_s, grid_occ, grid_emp, origin_n, origin_e, cell_m,
                   threshold):
    """True while buffered point ``k`` is recent and the grid still believes its cell or a
    neighbour occupied."""
    if t_s - points[k, 2] > max_age_s:
        return False
    return occupied_near(grid_occ, grid_emp, origin_n, origin_e, cell_m, points[k, 0], points[k, 1],
                         threshold)


@jit
def recheck_points(pts, count, t_s, cfg, grid_occ, grid_emp, grid_ok):
    """``grid_ok (K,)``: 1 for each of the ``count`` buffered points ``pts`` the grid ``grid_occ,
    grid_emp`` still confirms at ``t_s`` (``point_is_valid``), 0 for the rest and for expired ones.
    A function of its own, not inlined into the step: the loops over the point buffer run faster so
    (docs/RESULTS.md section 7)."""
    for q in range(count):
        # an expired point is refused without a look at the grid (until its slot is refilled)
        grid_ok[q] = point_is_valid(pts, q, t_s, cfg[L.C_MAX_AGE], grid_occ, grid_emp, cfg[L.C_GRID_N0],
                                    cfg[L.C_GRID_E0], cfg[L.C_CELL], cfg[L.C_OCC_BELIEF] * 0.75)


@jit
def usable_points(pts, count, t_s, max_age_s, grid_ok, pos_n, pos_e, use_n, use_e, use_d):
    """The usable points of the step (confirmed by the grid, younger than ``max_age_s``) into
    ``use_n, use_e``, in buffer order, with their distances from ``(pos_n, pos_e)`` in ``use_d``
    (which the wall fit and the planner's sectors share); returns how many. The distances in this
    loop rather than a pass of their own over the copy: 0.963-0.976 of the batch's time."""
    n_use = 0
    for q in range(count):
        if grid_ok[q] and t_s - pts[q, 2] <= max_age_s:
            use_n[n_use] = pts[q, 0]
            use_e[n_use] = pts[q, 1]
            rel_n = pts[q, 0] - pos_n
            rel_e = pts[q, 1] - pos_e
            use_d[n_use] = math.sqrt(rel_n * rel_n + rel_e * rel_e)
            n_use += 1
    return n_use


@jit
def _fit_line(pts_n, pts_e, count, anchor, pos_n, pos_e, yaw, side_sign, fit_window_m, grid, out, member,
              prior_nn=0.0, prior_ne=0.0):
    return _fit_line_within(pts_n, pts_e, count, anchor, pos_n, pos_e, yaw, side_sign, fit_window_m,
                            NO_FIT_LIMIT, grid, out, member, prior_nn, prior_ne)


@jit
def _fit_members(pts_n, pts_e, count, anchor, pos_n, pos_e, side_sign, fit_window_m, limit, member):
    """The points of the fit (within ``fit_window_m`` of point ``anchor`` and inside ``limit``) into
    ``member``, ascending; returns their count, mean (north, east) and scatter ``(s_nn, s_ne, s_ee)``."""
    dir_n, dir_e, lateral_max_m = limit
    anchor_n = pts_n[anchor]
    anchor_e = pts_e[anchor]
    w2 = fit_window_m * fit_window_m
    sum_n = 0.0
    sum_e = 0.0
    count_fit = 0
    for k in range(count):
        d_n = pts_n[k] - anchor_n
        d_e = pts_e[k] - anchor_e
        lateral = side_sign * (-dir_e * (pts_n[k] - pos_n) + dir_n * (pts_e[k] - pos_e))
        if d_n * d_n + d_e * d_e <= w2 and lateral <= lateral_max_m:
            member[count_fit] = k
            count_fit += 1
            sum_n += pts_n[k]
            sum_e += pts_e[k]
    if count_fit == 0:
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0
    mean_n = sum_n / count_fit
    mean_e = sum_e / count_fit
    s_nn = 0.0
    s_ne = 0.0
    s_ee = 0.0
    for m in range(count_fit):
        k = member[m]
        a = pts_n[k] - mean_n
        b = pts_e[k] - mean_e
        s_nn += a * a
        s_ne += a * b
        s_ee += b * b
    return count_fit, mean_n, mean_e, s_nn, s_ne, s_ee


@jit
def _end_of_wall(pts_n, pts_e, count, member, count_fit, pos_n, pos_e, side_sign, fit_window_m, grid, line):
    """Past the end of the wall seen so far (a corner turning away): the end point is the wall.
    ``line`` is the fitted line ``(mean_n, mean_e, normal_n, normal_e, tangent_n, tangent_e)``;
    returns it, and the vehicle's offset from it, for the end point where the vehicle has passed it
    (with 1.0 as last value: rounding), else as given (0.0)."""
    mean_n, mean_e, normal_n, normal_e, tangent_n, tangent_e = line
    to_n = pos_n - mean_n
    to_e = pos_e - mean_e
    rounding = 0.0
    # past the end of the wall seen so far (a corner turning away): the end point is the wall
    end = -1
    end_along = -math.inf
    for m in range(count_fit):
        k = member[m]
        along = (pts_n[k] - mean_n) * tangent_n + (pts_e[k] - mean_e) * tangent_e
        if along > end_along:
            end_along = along
            end = k
    vehicle_along = to_n * tangent_n + to_e * tangent_e
    if end >= 0 and vehicle_along > end_along + 0.5:
        # an end only if no wall point continues the line beyond it (points just outside the fit
        # window, seen at grazing incidence, say the wall goes on), unless the grid has seen open
        # water between the end and the nearest such point: then that point lies on a wall across
        # the line's way (the far bank of a narrow canal at a corner turning away)
        m = 0
        next_along = math.inf
        for k in range(count):
            if m < count_fit and member[m] == k:
                m += 1  # a point of the fit
            else:
                rel_n = pts_n[k] - mean_n
                rel_e = pts_e[k] - mean_e
                along = rel_n * tangent_n + rel_e * tangent_e
                if end_along < along <= end_along + 2.0 * fit_window_m and \
                        abs(rel_n * normal_n + rel_e * normal_e) < 1.5:
                    next_along = min(next_along, along)
        if next_along < math.inf and not _open_water_along(
                grid.occupied, grid.empty, grid.origin_n, grid.origin_e, grid.cell_m, mean_n, mean_e,
                tangent_n, tangent_e, normal_n, normal_e, end_along,
                int((next_along - end_along) / grid.cell_m), OPENING_GAP_M):
            end = -1
    if end >= 0 and vehicle_along > end_along + 0.5:
        rel_n = pos_n - pts_n[end]
        rel_e = pos_e - pts_e[end]
        norm = math.sqrt(rel_n * rel_n + rel_e * rel_e)
        if norm > 1e-6:
            fit_tn = tangent_n
            fit_te = tangent_e
            mean_n = pts_n[end]
            mean_e = pts_e[end]
            normal_n = rel_n / norm
            normal_e = rel_e / norm
            tangent_n = -normal_e * side_sign
            tangent_e = normal_n * side_sign
            # the wall beyond the end is unseen (a forward sonar does not look back round it): turn
            # at most ROUNDING_MAX_RAD off the wall seen so far until more of it shows up
            turn = math.atan2(fit_tn * tangent_e - fit_te * tangent_n,
                              fit_tn * tangent_n + fit_te * tangent_e)
            if abs(turn) > ROUNDING_MAX_RAD:
                limit = ROUNDING_MAX_RAD if turn > 0.0 else -ROUNDING_MAX_RAD
                tangent_n = fit_tn * math.cos(limit) - fit_te * math.sin(limit)
                tangent_e = fit_tn * math.sin(limit) + fit_te * math.cos(limit)
                normal_n = tangent_e * side_sign
                normal_e = -tangent_n * side_sign
            to_n = rel_n
            to_e = rel_e
            rounding = 1.0
    return mean_n, mean_e, normal_n, normal_e, tangent_n, tangent_e, to_n, to_e, rounding


@jit
def _fit_line_within(pts_n, pts_e, count, anchor, pos_n, pos_e, yaw, side_sign, fit_window_m, limit, grid,
                     out, member, prior_nn=0.0, prior_ne=0.0):
    """Least-squares line through the points ``pts_n, pts_e (count,)`` within ``fit_window_m`` of
    point ``anchor``
    (and, for a wall ahead, no further than ``limit.lateral_max_m`` to the followed side of the
    direction ``limit.dir_*`` (``FitLimit``), so the followed wall's own points do not skew it);
    ``grid`` the ``GridView`` the end of the line is checked on.

    When the vehicle has passed the last of those points along the travel direction, the wall seen
    so far ends there (a corner turning away): the end point becomes the wall, with the normal
    pointing from it to the vehicle, so the vehicle rounds the corner at the standoff; by at most
    ``ROUNDING_MAX_RAD`` off the wall seen so far, since what lies beyond the end is unseen.
    ``member (K,)`` int scratch space: the indices of the points the fit uses, ascending (the later
    passes visit only those, usually a small part of the buffer, in its order: the sums are unchanged).
    Through fewer than three points the line runs along ``prior_nn, prior_ne``, the normal of the
    line followed before (a unit vector; zero: none, and the normal points at the vehicle).
    """
    count_fit, mean_n, mean_e, s_nn, s_ne, s_ee = _fit_members(pts_n, pts_e, count, anchor, pos_n, pos_e,
                                                                side_sign, fit_window_m, limit, member)
    if count_fit == 0:
        return 0
    to_n = pos_n - mean_n
    to_e = pos_e - mean_e
    if count_fit >= 3 and s_nn + s_ee > 1e-6:
        # principal axis of the 2x2 scatter matrix
        theta = 0.5 * math.atan2(2.0 * s_ne, s_nn - s_ee)
        normal_n = -math.sin(theta)
        normal_e = math.cos(theta)
    elif prior_nn * prior_nn + prior_ne * prior_ne > 0.5:
        # too few points to say which way the line runs: as the line followed before
        normal_n = prior_nn
        normal_e = prior_ne
    else:
        norm = math.sqrt(to_n * to_n + to_e * to_e)
        if norm < 1e-9:
            return 0
        normal_n = to_n / norm
        normal_e = to_e / norm
    dist = to_n * normal_n + to_e * normal_e
    if abs(dist) < 0.5:
        # on the line: the wall is on the followed side of the heading
        left_n = math.sin(yaw) * side_sign
        left_e = -math.cos(yaw) * side_sign
        if normal_n * left_n + normal_e * left_e < 0.0:
            normal_n = -normal_n
            normal_e = -normal_e
    elif dist < 0.0:
        normal_n = -normal_n
        normal_e = -normal_e
    tangent_n = -normal_e * side_sign  # starboard: travel with the wall on the right
    tangent_e = normal_n * side_sign
    mean_n, mean_e, normal_n, normal_e, tangent_n, tangent_e, to_n, to_e, rounding = _end_of_wall(
        pts_n, pts_e, count, member, count_fit, pos_n, pos_e, side_sign, fit_window_m, grid,
        (mean_n, mean_e, normal_n, normal_e, tangent_n, tangent_e))
    if rounding > 0.5:
        out[W_ROUNDING] = 1.0
    out[W_FOUND] = 1.0
    out[W_N] = mean_n
    out[W_E] = mean_e
    out[W_NN] = normal_n
    out[W_NE] = normal_e
    out[W_TN] = tangent_n
    out[W_TE] = tangent_e
    out[W_DIST] = abs(to_n * normal_n + to_e * normal_e)
    return count_fit


@jit
def _wall_continues(grid_occ, grid_emp, origin_n, origin_e, cell_m, line, pos_n, pos_e, until_m,
                    max_gap_m):
    """True unless the grid shows open water for more than ``max_gap_m`` along ``line`` (a wall
    row), between abeam of the vehicle and ``until_m`` ahead: the opening at a corner turning away
    has been seen empty, while a wall running on into a corner is occupied or unseen behind its
    face (``_open_water_along``)."""
    base = (pos_n - line[W_N]) * line[W_TN] + (pos_e - line[W_E]) * line[W_TE]
    return not _open_water_along(grid_occ, grid_emp, origin_n, origin_e, cell_m, line[W_N], line[W_E],
                                 line[W_TN], line[W_TE], line[W_NN], line[W_NE], base, int(until_m / cell_m),
                                 max_gap_m)


@jit
def _open_water_along(grid_occ, grid_emp, origin_n, origin_e, cell_m, p_n, p_e, t_n, t_e, nn, ne, from_m,
                      steps, max_gap_m):
    """True if the grid shows a run of open water the sonar has seen longer than ``max_gap_m`` along
    the wall line through ``p`` with tangent ``t`` and normal ``nn, ne`` (towards the vehicle), in
    ``steps`` samples a cell apart from ``from_m`` along it. Samples half a metre behind the fitted
    face, three cells across: all three seen empty (``seen_empty``) is open water."""
    n_i, n_j = grid_occ.shape
    empty_run = 0.0
    for k in range(steps):
        along = from_m + k * cell_m
        c_n = p_n + along * t_n - 0.5 * nn
        c_e = p_e + along * t_e - 0.5 * ne
        empty = True
        for w in range(-1, 2):
            i, j = cell_of(origin_n, origin_e, cell_m, n_i, n_j, c_n - w * cell_m * nn, c_e - w * cell_m * ne)
            if i < 0:
                continue
            if not seen_empty(grid_occ[i, j], grid_emp[i, j]):
                empty = False
                break
        if empty:
            empty_run += cell_m
            if empty_run > max_gap_m:
                return True
        else:
            empty_run = 0.0
    return False


@jit
def _opening_ahead(grid_occ, grid_emp, origin_n, origin_e, cell_m, line, pos_n, pos_e, within_m):
    """True if the grid shows open water the sonar has seen for more than ``OPENING_GAP_M`` along
    the followed wall ``line`` (a wall row), just behind its face (``_wall_continues``), within
    ``within_m`` ahead of abeam of the vehicle. The end itself hides the water beyond it: seen from
    the vehicle, ``D`` off the line, the cells ``h`` behind the face show only from ``h x / D`` past
    the end of a wall ``x`` ahead, so the line is searched that much further (``h`` the deepest of
    its samples, 1.5 cells)."""
    shadow_m = 1.5 * cell_m * within_m / max(line[W_DIST], cell_m)
    return not _wall_continues(grid_occ, grid_emp, origin_n, origin_e, cell_m, line, pos_n, pos_e,
                               within_m + shadow_m + OPENING_GAP_M, OPENING_GAP_M)


@jit
def _points_on_line(pts_n, pts_e, count, line, pos_n, pos_e, from_m, to_m):
    """True if one of the usable obstacle points ``pts_n, pts_e (count,)`` lies on ``line`` (a wall
    row; within ``ON_LINE_M`` of it) between ``from_m`` and ``to_m`` ahead of abeam of the vehicle
    along the line (branch-free: it vectorises)."""
    base = (pos_n - line[W_N]) * line[W_TN] + (pos_e - line[W_E]) * line[W_TE]
    lo = base + from_m
    hi = base + to_m
    found = False
    for k in range(count):
        rel_n = pts_n[k] - line[W_N]
        rel_e = pts_e[k] - line[W_E]
        along = rel_n * line[W_TN] + rel_e * line[W_TE]
        off = rel_n * line[W_NN] + rel_e * line[W_NE]
        found |= (lo <= along) & (along <= hi) & (abs(off) < ON_LINE_M)
    return found


@jit
def _occupied_on_line(grid_occ, grid_emp, origin_n, origin_e, cell_m, line, pos_n, pos_e, from_m, to_m,
                      threshold):
    """True if the grid believes ``line`` (a wall row) occupied (``occupied_near``, sampled every
    cell) somewhere between ``from_m`` and ``to_m`` ahead of abeam of the vehicle."""
    base = (pos_n - line[W_N]) * line[W_TN] + (pos_e - line[W_E]) * line[W_TE]
    steps = int((to_m - from_m) / cell_m) + 1
    for k in range(steps + 1):
        along = base + from_m + k * (to_m - from_m) / steps
        if occupied_near(grid_occ, grid_emp, origin_n, origin_e, cell_m, line[W_N] + along * line[W_TN],
                         line[W_E] + along * line[W_TE], threshold):
            return True
    return False


@jit
def wall_ends_within(pts_n, pts_e, count, line, pos_n, pos_e, within_m, grid_occ, grid_emp, origin_n,
                     origin_e, cell_m, threshold):
    """True if the followed wall ``line`` (a wall row) ends within ``within_m`` ahead of abeam of the
    vehicle, so the vehicle must slow down now to round the end at the standoff: nothing shows the
    wall going on from ``within_m - END_SEEN_BEFORE_M`` to ``within_m + END_SEEN_AFTER_M`` (no
    usable point ``pts_n, pts_e (count,)`` on the line there and no cell of it believed occupied
    with ``threshold``), or the grid shows open water along it sooner (``_opening_ahead``).

    Either sign alone would be late or wrong: the water just past a corner turning away lies in
    the shadow of the corner until the vehicle is nearly there, and at grazing incidence a few
    metres of a wall that goes on may have no usable return, or no occupied cell (evidence of
    emptiness from the next ping along the wall). Together they fire on the shipped canal only at
    its sharper bends (docs/RESULTS.md section 3).
    """
    from_m = within_m - END_SEEN_BEFORE_M
    to_m = within_m + END_SEEN_AFTER_M
    # the grid first: its first sample usually answers, the points take a pass over the buffer
    goes_on = (_occupied_on_line(grid_occ, grid_emp, origin_n, origin_e, cell_m, line, pos_n, pos_e,
                                 from_m, to_m, threshold)
               or _points_on_line(pts_n, pts_e, count, line, pos_n, pos_e, from_m, to_m))
    return not goes_on or _opening_ahead(grid_occ, grid_emp, origin_n, origin_e, cell_m, line, pos_n,
                                         pos_e, within_m)


@jit
def estimate_wall(pts, count, pose, course_n, course_e, query, prev, grid, ws):
    """Fit the followed wall to the usable obstacle points ``pts`` (``planner.state.UsablePoints``,
    the first ``count``, in buffer order, with their distances from the vehicle at ``pose = (north,
    east, yaw)``) as ``query`` asks (``WallQuery``), beside the line followed before (``prev``,
    ``PreviousLine``) and the grid (``GridView``); fills ``ws.wall (N_WALL,)``; the rest of ``ws``
    (``planner.state.WallScratch``: ``fit_member (K,)`` int, ``ahead_line (N_WALL,)``,
    ``front_dist, score (K,)``) is scratch space.

    ``course_*`` is the unit direction of travel over ground (ahead and abeam are measured on it:
    the heading differs by the crab angle). ``side_sign`` +1 starboard, -1 port. The anchor is the
    followed-side point nearest the vehicle
    (plus ``switch_penalty`` times its distance to the previous line, ``has_prev``: point
    ``prev_n, prev_e``, normal ``prev_nn, prev_ne``, so the wall being followed is kept; with a
    previous line, only points that lie towards it from the vehicle count as beside). A wall
    ahead closer than ``wall_distance + anticipation`` that the followed wall runs on into without a
    gap is a corner turning towards the wall side: its line is fitted too and the corner of the
    offset path (both lines shifted by the standoff) is reported, so the carrot can round it in time,
    with the room inside the corner (``W_ROOM``) that sizes the arc.
    At a corner turning away the wall ahead is the opposite bank and is left alone.
    """
    pts_n, pts_e, pts_d = pts
    pos_n, pos_e, yaw = pose
    side_sign, wall_distance_m, anticipation_m, reach_m, fit_window_m, switch_penalty = query
    has_prev, prev_n, prev_e, prev_nn, prev_ne = prev
    grid_occ, grid_emp, origin_n, origin_e, cell_m = grid
    out, member, ahead_line, front_dist, score = ws
    out[:] = 0.0
    c_yaw = course_n
    s_yaw = course_e
    best = -1
    best_score = math.inf
    front = -1
    # a wall ahead no nearer than this is left alone (below): the nearest point ahead is sought
    # only among nearer ones, which finds the same point whenever it matters
    front_d = wall_distance_m + anticipation_m
    front_half_width = max(FRONT_MIN_HALF_WIDTH_M, 0.5 * wall_distance_m)
    # a corner turning away stays the anchor while the vehicle swings round it
    behind_m = wall_distance_m + 0.5 * (anticipation_m - wall_distance_m)
    # two passes: every point's candidacy as the wall ahead and as the anchor, branch-free (so it
    # vectorises), then the first nearest of each, in buffer order
    penalty = switch_penalty if has_prev else 0.0
    for k in range(count):
        dist = pts_d[k]
        near = dist <= reach_m
        rel_n = pts_n[k] - pos_n
        rel_e = pts_e[k] - pos_e
        ahead = c_yaw * rel_n + s_yaw * rel_e
        lateral = side_sign * (-s_yaw * rel_n + c_yaw * rel_e)  # > 0: on the followed side
        in_front = near and ahead > 0.0 and abs(lateral) <= front_half_width
        front_dist[k] = dist if in_front else math.inf
        # a side point lies at least 20 deg off the course: far ahead, the side of a point is
        # a matter of a degree or two of crab angle (the bank ahead is the corner logic's)
        beside = near and lateral > max(0.5, SIDE_MIN_TAN * ahead) and ahead > -behind_m
        # and, with a wall followed, towards it from the vehicle (against its normal): heading
        # across the canal, points of the far bank behind the vehicle lie on the followed side of
        # the course
        beside = beside and (not has_prev or rel_n * prev_nn + rel_e * prev_ne < 0.0)
        offset = penalty * abs((pts_n[k] - prev_n) * prev_nn + (pts_e[k] - prev_e) * prev_ne)
        score[k] = (dist + offset if has_prev else dist) if beside else math.inf
    for k in range(count):
        if front_dist[k] < front_d:
            front_d = front_dist[k]
            front = k
        if score[k] < best_score:
            best_score = score[k]
            best = k
    if best >= 0:
        n_fit = _fit_line(pts_n, pts_e, count, best, pos_n, pos_e, yaw, side_sign, fit_window_m, grid, out,
                          member, prev_nn if has_prev else 0.0, prev_ne if has_prev else 0.0)
        if not has_prev and n_fit < 3:
            out[:] = 0.0  # no wall: nothing of the sparse fit (its line, a rounding flag) is left behind
            return
    if front < 0 or front == best:
        return
    if out[W_ROUNDING] > 0.5:
        return
    if best < 0:
        # no followed wall yet: a wall ahead is taken only when near (far ahead it may well be
        # the opposite bank, which the course points at while crabbing across a current)
        # nor when it lies further to the other side of the course than the narrowest wall ahead
        # looked for: with a large standoff the opposite bank, which a crabbed course converges
        # on, comes within the half width, and followed from the wrong side it reads as an end
        lateral = side_sign * (-s_yaw * (pts_n[front] - pos_n) + c_yaw * (pts_e[front] - pos_e))
        if front_d < wall_distance_m + 0.25 * anticipation_m and lateral >= -FRONT_MIN_HALF_WIDTH_M:
            _fit_line(pts_n, pts_e, count, front, pos_n, pos_e, yaw, side_sign, fit_window_m, grid, out,
                      member)
        return
    ahead_line[:] = 0.0
    _fit_line_within(pts_n, pts_e, count, front, pos_n, pos_e, yaw, side_sign, fit_window_m,
                     FitLimit(course_n, course_e, front_half_width), grid, ahead_line, member)
    t1_n = out[W_TN]
    t1_e = out[W_TE]
    t2_n = ahead_line[W_TN]
    t2_e = ahead_line[W_TE]
    denom = t1_n * t2_e - t1_e * t2_n
    if abs(denom) < 0.2:  # nearly parallel: no corner to round
        return
    # where the two wall faces meet, along the followed line from abeam of the vehicle
    u_faces = ((ahead_line[W_N] - out[W_N]) * t2_e - (ahead_line[W_E] - out[W_E]) * t2_n) / denom
    base = (pos_n - out[W_N]) * t1_n + (pos_e - out[W_E]) * t1_e
    if u_faces - base < 0.0:
        return
    if not _wall_continues(grid_occ, grid_emp, origin_n, origin_e, cell_m, out, pos_n, pos_e,
                           u_faces - base - 1.0, 4.0):
        return
    # corner of the offset path: intersection of the two lines shifted by the standoff
    p1_n = out[W_N] + wall_distance_m * out[W_NN]
    p1_e = out[W_E] + wall_distance_m * out[W_NE]
    p2_n = ahead_line[W_N] + wall_distance_m * ahead_line[W_NN]
    p2_e = ahead_line[W_E] + wall_distance_m * ahead_line[W_NE]
    u = ((p2_n - p1_n) * t2_e - (p2_e - p1_e) * t2_n) / denom
    corner_n = p1_n + u * t1_n
    corner_e = p1_e + u * t1_e
    out[W_NEXT] = 1.0
    out[W_CORNER_N] = corner_n
    out[W_CORNER_E] = corner_e
    out[W_NEXT_TN] = t2_n
    out[W_NEXT_TE] = t2_e
    # the room inside the corner, which sizes the arc round it
    out[W_ROOM] = _room_inside_corner(pts_n, pts_e, count, (pos_n, pos_e, c_yaw, s_yaw), side_sign, out,
                                      ahead_line, (p1_n, p1_e, p2_n, p2_e, corner_n, corner_e))


@jit
def _room_inside_corner(pts_n, pts_e, count, pose, side_sign, wall, ahead_line, offsets):
    """The room inside a corner ahead: the distance from the offset path's corner to the nearest
    point on the vehicle's side of both offset lines and on the other side of its course than the
    followed wall (the inner bank of a narrow canal at its corner; a followed wall that bends
    smoothly bulges inside the offset lines too, on the followed side), which the arc round the
    corner must keep clear of. ``pose`` is ``(north, east, course unit north, east)``, ``offsets``
    a point of each offset line and their corner ``(p1_n, p1_e, p2_n, p2_e, corner_n, corner_e)``."""
    pos_n, pos_e, c_yaw, s_yaw = pose
    p1_n, p1_e, p2_n, p2_e, corner_n, corner_e = offsets
    room2 = math.inf
    for k in range(count):
        inside_1 = (pts_n[k] - p1_n) * wall[W_NN] + (pts_e[k] - p1_e) * wall[W_NE] > 0.0
        inside_2 = (pts_n[k] - p2_n) * ahead_line[W_NN] + (pts_e[k] - p2_e) * ahead_line[W_NE] > 0.0
        far_side = side_sign * (-s_yaw * (pts_n[k] - pos_n) + c_yaw * (pts_e[k] - pos_e)) < 0.0
        d_n = pts_n[k] - corner_n
        d_e = pts_e[k] - corner_e
        d2 = d_n * d_n + d_e * d_e
        room2 = min(room2, d2 if inside_1 and inside_2 and far_side else math.inf)
    return math.sqrt(room2)


@jit
def remember_wall(line_n, line_e, normal_n, normal_e, pos_n, pos_e, side_sign, out):
    """Fill ``out`` from a remembered wall line (dead reckoning while the sonar has lost it)."""
    dist = (pos_n - line_n) * normal_n + (pos_e - line_e) * normal_e
    if dist < 0.0:
        return
    out[W_FOUND] = 1.0
    out[W_N] = line_n
    out[W_E] = line_e
    out[W_NN] = normal_n
    out[W_NE] = normal_e
    out[W_TN] = -normal_e * side_sign
    out[W_TE] = normal_n * side_sign
    out[W_DIST] = dist


@jit
def take_next_line(pos_n, pos_e, side_sign, wall_distance_m, out):
    """Hand the reference in ``out (N_WALL,)``, a wall with a corner ahead (``W_NEXT``), over to the
    wall after the corner: the line ``wall_distance_m`` beyond the offset path's corner along
    ``W_NEXT_T*``, with the normal the followed side gives it. Nothing changes where the vehicle
    is not on its water side."""
    t_n = out[W_NEXT_TN]
    t_e = out[W_NEXT_TE]
    normal_n = side_sign * t_e
    normal_e = -side_sign * t_n
    line_n = out[W_CORNER_N] - wall_distance_m * normal_n
    line_e = out[W_CORNER_E] - wall_distance_m * normal_e
    if (pos_n - line_n) * normal_n + (pos_e - line_e) * normal_e <= 0.0:
        return
    out[:] = 0.0
    remember_wall(line_n, line_e, normal_n, normal_e, pos_n, pos_e, side_sign, out)


@jit
def keep_rounding(end_n, end_e, pos_n, pos_e, side_sign, out):
    """Fill ``out (N_WALL,)`` with the rounding of the end point ``end_n, end_e`` of the wall
    followed so far: the wall through it square to the line from it to the vehicle, flagged
    ``W_ROUNDING``, the form ``_fit_line_within`` gives an end being rounded (without its cap on the
    turn from the wall seen so far: the caller's ``limit_wall_turn`` limits the turn from the last
    reference). The other fields are cleared."""
    d_n = pos_n - end_n
    d_e = pos_e - end_e
    dist = math.hypot(d_n, d_e)
    if dist < 1e-9:
        return
    out[:] = 0.0
    remember_wall(end_n, end_e, d_n / dist, d_e / dist, pos_n, pos_e, side_sign, out)
    out[W_ROUNDING] = 1.0


@jit
def limit_wall_turn(wall, prev_nn, prev_ne, side_sign, max_turn_rad, pos_n, pos_e):
    """Turn the wall's normal towards the followed side by at most ``max_turn_rad`` from the last
    one, in place: the reference the vehicle follows may bend round a corner turning away, or jump
    to another line, no faster than the vehicle can turn, so it swings wide enough for the sonar to
    see what lies beyond (a bank hidden behind a moored boat). Turns away from the wall side
    (corners ahead) are not limited."""
    tn_prev = -prev_ne * side_sign
    te_prev = prev_nn * side_sign
    turn = math.atan2(tn_prev * wall[W_TE] - te_prev * wall[W_TN],
                      tn_prev * wall[W_TN] + te_prev * wall[W_TE])
    # for starboard (+1) a turn towards the wall is clockwise (turn > 0)
    if side_sign * turn <= max_turn_rad:
        return
    limit = max_turn_rad * side_sign
    t_n = tn_prev * math.cos(limit) - te_prev * math.sin(limit)
    t_e = tn_prev * math.sin(limit) + te_prev * math.cos(limit)
    wall[W_TN] = t_n
    wall[W_TE] = t_e
    wall[W_NN] = t_e * side_sign
    wall[W_NE] = -t_n * side_sign
    wall[W_DIST] = abs((pos_n - wall[W_N]) * wall[W_NN] + (pos_e - wall[W_E]) * wall[W_NE])


@jit
def _seen_water(grid_occ, grid_emp, origin_n, origin_e, cell_m, a_n, a_e, b_n, b_e, max_gap_m):
    """True unless more than ``max_gap_m`` in a row of the segment from ``a`` to ``b`` (sampled
    every cell) lies in cells the grid has not seen empty (``seen_empty``; off the grid counts as
    not seen)."""
    n_i, n_j = grid_occ.shape
    length = math.hypot(b_n - a_n, b_e - a_e)
    steps = int(length / cell_m) + 1
    gap = 0.0
    for k in range(steps + 1):
        f = k / steps
        i, j = cell_of(origin_n, origin_e, cell_m, n_i, n_j, a_n + f * (b_n - a_n), a_e + f * (b_e - a_e))
        if i >= 0 and seen_empty(grid_occ[i, j], grid_emp[i, j]):
            gap = 0.0
            continue
        gap += length / steps
        if gap > max_gap_m:
            return False
    return True


@jit
def _reference_seen(grid_occ, grid_emp, origin_n, origin_e, cell_m, pos_n, pos_e, dist_m, nn, ne, tn, te,
                    wall_distance_m, lookahead_m):
    """True if the grid has seen the water a wall reference (normal ``nn, ne``, tangent ``tn, te``,
    the vehicle ``dist_m`` from the wall) leads into: the way from the vehicle to its carrot
    (``lookahead_m`` along the offset line, as ``local_planner.goal_geometry`` puts it) and, from the
    carrot, the water the reference claims lies between it and the wall (``wall_distance_m`` less
    ``SEEN_MARGIN_M``, where the wall's own cells are)."""
    shift = dist_m - wall_distance_m
    carrot_n = pos_n - shift * nn + lookahead_m * tn
    carrot_e = pos_e - shift * ne + lookahead_m * te
    inner = max(wall_distance_m - SEEN_MARGIN_M, 0.0)
    return (_seen_water(grid_occ, grid_emp, origin_n, origin_e, cell_m, pos_n, pos_e, carrot_n, carrot_e,
                        SEEN_GAP_M)
            and _seen_water(grid_occ, grid_emp, origin_n, origin_e, cell_m, carrot_n, carrot_e,
                            carrot_n - inner * nn, carrot_e - inner * ne, SEEN_GAP_M))


@jit
def hold_unseen_turn(wall, prev_nn, prev_ne, side_sign, pos_n, pos_e, wall_distance_m, lookahead_m,
                     grid_occ, grid_emp, origin_n, origin_e, cell_m):
    """Undo, in place, a turn of the wall's normal towards the followed side (from the last normal
    ``prev_nn, prev_ne``) unless the grid has seen the water the turned reference leads into
    (``_reference_seen``). A line fitted through the aft arc of a boat moored along the wall runs
    across the canal into the bank behind it, and the sonar, which sweeps only the sector ahead, may
    not have looked there yet. Held, the reference runs on parallel to the last one, through the new
    line's point, until the sonar has seen the water or the wall itself. Returns True if held."""
    tn_prev = -prev_ne * side_sign
    te_prev = prev_nn * side_sign
    if side_sign * (tn_prev * wall[W_TE] - te_prev * wall[W_TN]) <= 0.0:
        return False  # a turn away from the wall side (or none): nothing to confirm
    if _reference_seen(grid_occ, grid_emp, origin_n, origin_e, cell_m, pos_n, pos_e, wall[W_DIST],
                       wall[W_NN], wall[W_NE], wall[W_TN], wall[W_TE], wall_distance_m, lookahead_m):
        return False
    wall[W_NN] = prev_nn
    wall[W_NE] = prev_ne
    wall[W_TN] = tn_prev
    wall[W_TE] = te_prev
    wall[W_DIST] = abs((pos_n - wall[W_N]) * prev_nn + (pos_e - wall[W_E]) * prev_ne)
    return True


@jit
def s_turn_length_m(shift_m, turn_radius_m):
    """How far along its course a vehicle moves while it shifts sideways by ``shift_m`` on two arcs
    of radius ``turn_radius_m`` (one each way); shifts beyond two radii add a straight run at 90 deg."""
    if shift_m <= 0.0:
        return 0.0
    if shift_m >= 2.0 * turn_radius_m:
        return 2.0 * turn_radius_m
    cos_turn = 1.0 - shift_m / (2.0 * turn_radius_m)
    return 2.0 * turn_radius_m * math.sqrt(1.0 - cos_turn * cos_turn)


@jit
def hold_out_for_protrusion(wall, pts_n, pts_e, count, pos_n, pos_e, wall_distance_m, turn_radius_m,
                            lookahead_m):
    """Keep the vehicle out from the wall, in place, while something stands out of the wall close
    ahead: returns the shift applied (m).

    A vehicle further from the wall (``wall``, ``W_*``) than the standoff by ``excess`` is led back
    in by the reference (past a boat moored along a bank, the bank behind it). If an obstacle point
    stands out of the wall line towards the vehicle's track (more than ``ON_LINE_M`` from the line,
    and not past the track by more) within the distance the vehicle needs to turn in and out again
    (two S-turns of ``excess`` on ``turn_radius_m`` arcs, plus the ``lookahead_m``), the way in
    leads into a gap it cannot leave in time (the next boat). The wall line is moved out towards the
    vehicle, parallel, by as much as the point stands out but no more than ``excess``: the vehicle
    holds its offset, bridges the gap, and follows the next boat as the wall once it is beside.

    Nothing is held where the wall itself bends towards the track (it stands out further still
    beyond that distance, within ``BUMP_MARGIN_M``: a bend, not something in front of the wall),
    nor where a point lies past the track by more than ``ON_LINE_M`` but less than a standoff (a
    wall across the track, a corner ahead, is the corner logic's; something in the way, the
    planner's)."""
    excess = wall[W_DIST] - wall_distance_m
    if excess <= ON_LINE_M:
        return 0.0
    horizon = lookahead_m + 2.0 * s_turn_length_m(excess, turn_radius_m)
    line_n = wall[W_N]
    line_e = wall[W_E]
    nn = wall[W_NN]
    ne = wall[W_NE]
    tn = wall[W_TN]
    te = wall[W_TE]
    stand_out = 0.0
    beyond = 0.0
    for k in range(count):
        along = (pts_n[k] - pos_n) * tn + (pts_e[k] - pos_e) * te
        out_of_line = (pts_n[k] - line_n) * nn + (pts_e[k] - line_e) * ne
        if along <= 0.0 or along > horizon + BUMP_MARGIN_M or out_of_line <= ON_LINE_M:
            continue
        if out_of_line >= wall[W_DIST] + ON_LINE_M:
            if out_of_line < wall[W_DIST] + wall_distance_m:
                return 0.0  # a wall across the track (a corner ahead) or something in the way
            continue  # the far bank
        if along <= horizon:
            stand_out = max(stand_out, out_of_line)
        else:
            beyond = max(beyond, out_of_line)
    if beyond > stand_out:
        return 0.0  # the wall bends towards the track
    shift = min(stand_out, excess)
    if shift <= 0.0:
        return 0.0
    wall[W_N] = line_n + shift * nn
    wall[W_E] = line_e + shift * ne
    wall[W_DIST] -= shift
    return shift

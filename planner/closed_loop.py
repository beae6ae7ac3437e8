"""The compiled closed loop: sonar -> grid -> perception/tracker -> planner -> vehicle, per step.

``advance`` runs ``n_steps`` steps for every vehicle of a batch (an outer ``prange`` over vehicles:
they are independent, so the result does not depend on threads or batch size). All state lives in
the arrays passed in; random numbers are drawn beforehand by each vehicle's Generator, so the
kernel itself is deterministic. Array layouts are documented in ``planner.simulator``.
"""

from __future__ import annotations

import inspect
import math

import numba
import numpy as np

from planner import config_layout as L
from planner import target_tracker as T
from planner.angles import wrap_pi
from planner.collision_guard import MAX_SAMPLES as GUARD_SAMPLES
from planner.collision_guard import guard_course
from planner.current import sample_current
from planner.detour import (
    DETOUR_CLEAR,
    DETOUR_FOUND,
    HEAP_PER_CELL,
    REACH_LOOKAHEADS,
    plan_cell_m,
    plan_detour,
    run_is_clear,
)
from planner.detour import MAX_SIDE as DETOUR_SIDE
from planner.geometry import candidate_range, ray_circle, ray_segment_hit
from planner.jit import borrowed, claim_next, jit, jit_parallel, prange
from planner.local_planner import (
    CORNER_RADIUS_FACTOR,
    FIELD_ROWS,
    ROUNDING_MIN_SPEED_FRACTION,
    TARGET_SECTOR_SHARE,
    bearing_ahead,
    corner_speed,
    decide,
    fire,
    goal_geometry,
    heading_for_course,
    keep_in_sector,
    leg_start,
    sector_obstacles,
    step_reward,
    water_speed_for_ground_speed,
)
from planner.occupancy_grid import (
    MAX_RAYS_PER_PING,
    PING_BLOCK_CELLS,
    PING_MASS_ROWS,
    fuse_ping,
    occupied_near,
    ray_starts,
)
from planner.perception import (
    N_SECTORS,
    N_WALL,
    W_DIST,
    W_E,
    W_FOUND,
    W_N,
    W_NE,
    W_NEXT,
    W_NN,
    W_ROUNDING,
    W_TE,
    W_TN,
    estimate_wall,
    hold_unseen_turn,
    keep_rounding,
    limit_wall_turn,
    point_is_valid,
    push_point,
    remember_wall,
    wall_ends_within,
)
from planner.q_learning import choose_candidates, td_update
from planner.sonar import SCAN_MARGIN_M, advance_head, advance_head_within, target_scan_window
from planner.vehicle import step_vehicle

__all__ = ["advance", "advance_serial", "advance_parallel", "target_position", "H_T", "N_HISTORY", "N_AUX",
           "N_PING"]

# history columns
H_T, H_N, H_E, H_YAW, H_SPEED, H_RATE, H_COURSE_CMD, H_SPEED_CMD, H_HEADING_CMD = range(9)
H_WALL_SENSED, H_TGT_N, H_TGT_E, H_THETA_UR, H_TRACK, H_CUR_N, H_CUR_E, H_VG_N, H_VG_E = range(9, 18)
# 0 no wall, 1 following a line, 2 rounding an end, 3 a corner ahead, 4 the end of the wall ahead
# while the vehicle is faster than the rounding speed (it slows to round it)
H_WALL_MODE = 18
N_HISTORY = 19
# aux columns
A_GUST_N, A_GUST_E, A_HEAD, A_HEAD_DIR, A_NEXT_PING, A_INTEGRAL, A_WAYPOINT, A_DONE, A_DONE_STEP = range(9)
A_PING_ID, A_VG_N, A_VG_E, A_N_PINGS = range(9, 13)
# the last wall line found: point (n, e), normal (n, e), time
A_WALL_N, A_WALL_E, A_WALL_NN, A_WALL_NE, A_WALL_T, A_WALL_ROUNDING = range(13, 19)
# a detour's carrot round obstacles across a route's leg (planner.detour): north, east, 1 if in use,
# and the side of the leg's line it keeps to (+1 right, -1 left, 0 none)
A_DETOUR_N, A_DETOUR_E, A_DETOUR_ON, A_DETOUR_SIDE = range(19, 23)
N_AUX = 23
WALL_TURN_RATE_FRACTION = 1.0  # turn the wall reference no faster than the vehicle can (share of r_max)
# rounding an end, a new line further off than this many standoffs, and leading back the way the
# vehicle came, does not take over
ROUNDING_HANDOVER_STANDOFFS = 2.5
# looking for a target not yet acquired, or lost: at least this share of the cruise speed
SEARCH_SPEED_FRACTION = 0.5
# recorded ping columns: t, sensor n, e, yaw, beam angle rel. bow, range (nan: none), flags
N_PING = 7
VALIDITY_EVERY_STEPS = 5
DETOUR_EVERY_S = 2.0  # a detour is re-planned this often
PING_TARGET, PING_DROPOUT, PING_NO_RETURN = 1.0, 2.0, 4.0


@jit
def target_position(times, positions, t_s):
    """Target position at ``t_s`` (linear between samples, held at the ends)."""
    n = times.shape[0]
    if n == 1 or t_s <= times[0]:
        return positions[0, 0], positions[0, 1]
    if t_s >= times[n - 1]:
        return positions[n - 1, 0], positions[n - 1, 1]
    k = int(np.searchsorted(times, t_s, side="right")) - 1
    w = (t_s - times[k]) / (times[k + 1] - times[k])
    return (positions[k, 0] + w * (positions[k + 1, 0] - positions[k, 0]),
            positions[k, 1] + w * (positions[k + 1, 1] - positions[k, 1]))


@jit
def waypoint_reached(waypoints, idx, start_n, start_e, pos_n, pos_e, accept_m):
    """True once the vehicle at ``(pos_n, pos_e)`` is within ``accept_m`` of waypoint ``idx`` of
    ``waypoints (W, 2)``, or has passed it: crossed the line through it square to the leg that ends
    there (from the previous waypoint, or the start for the first), as ArduPilot's waypoint
    navigation also counts it. A vehicle that cannot turn inside the acceptance circle (a
    lawnmower's lanes closer than its turning diameter) would otherwise circle the waypoint."""
    b_n = waypoints[idx, 0]
    b_e = waypoints[idx, 1]
    if math.hypot(b_n - pos_n, b_e - pos_e) < accept_m:
        return True
    a_n, a_e = leg_start(waypoints, idx, start_n, start_e)
    leg_n = b_n - a_n
    leg_e = b_e - a_e
    if leg_n * leg_n + leg_e * leg_e < 1e-12:
        return False
    return (pos_n - b_n) * leg_n + (pos_e - b_e) * leg_e >= 0.0


@jit
def _cast_beam(o_n, o_e, dirs, n_rays, t_s, max_range, segments, seg_meta, seg_starts, seg_items, circles,
               has_target, tgt_n, tgt_e, tgt_radius, hits):
    """First hit of the beam's rays ``dirs (R, 2)`` (unit north, east; ``n_rays`` of them), the
    nearest over the rays (the first ray of equal ones): ``(range, is_target)``; range ``inf`` if
    nothing within reach. ``hits (R,)`` scratch. A ray's hit is ``ray_segment``'s, with the terms
    that do not depend on the ray (the segment relative to the sensor) computed once per segment."""
    for k in range(n_rays):
        hits[k] = math.inf
    first, last, use_items = candidate_range(seg_meta, seg_starts, segments.shape[0], o_n, o_e)
    for q in range(first, last):
        s = np.uint64(seg_items[q] if use_items else q)  # unsigned: no negative-index fix-up per read
        n0 = segments[s, 0]
        e0 = segments[s, 1]
        seg_n = segments[s, 2] - n0
        seg_e = segments[s, 3] - e0
        rel_n = n0 - o_n
        rel_e = e0 - o_e
        num_t = rel_n * seg_e - rel_e * seg_n
        for k in range(n_rays):
            t = ray_segment_hit(dirs[k, 0], dirs[k, 1], seg_n, seg_e, rel_n, rel_e, num_t)
            if t < hits[k]:
                hits[k] = t
    best = math.inf
    best_target = False
    for k in range(n_rays):
        d_n = dirs[k, 0]
        d_e = dirs[k, 1]
        ray_best = hits[k]
        for c in range(circles.shape[0]):
            c_n = circles[c, 0] + circles[c, 3] * t_s
            c_e = circles[c, 1] + circles[c, 4] * t_s
            t = ray_circle(o_n, o_e, d_n, d_e, c_n, c_e, circles[c, 2])
            if t < ray_best:
                ray_best = t
        is_target = False
        if has_target:
            t = ray_circle(o_n, o_e, d_n, d_e, tgt_n, tgt_e, tgt_radius)
            if t < ray_best:
                ray_best = t
                is_target = True
        if ray_best > max_range:
            ray_best = math.inf
            is_target = False
        if ray_best < best:
            best = ray_best
            best_target = is_target
    return best, best_target


@jit
def _pings(b, t, dt, k_step, cfg, prev, vs, ax, trk, occ, emp, stmp, dty, pts, pm,
           segments, seg_meta, seg_starts, seg_items, circles, has_target, tgt_times, tgt_pos,
           ray_offsets, noise, uniform, pings, record_pings, grid_ok, starts, cells, masses, ray_dirs,
           ray_hits):
    """The sonar pings during step ``k_step`` of the call (from ``t`` to ``t + dt``) of vehicle
    ``b``, each with its own pose: ping slot ``slot`` at ``tp`` is a fraction ``frac`` through the
    step. ``vs, ax, trk, occ, emp, stmp, dty, pts, pm`` are that vehicle's rows of the batch
    arrays, ``noise, uniform`` its ``(n_steps, slots)`` draws, all borrowed (``_advance_vehicle``:
    an owned array costs reference counting on every call). ``starts, cells,
    masses``: ``fuse_ping``'s table and scratch space; ``ray_dirs (R, 2)``, ``ray_hits (R,)``:
    ``_cast_beam``'s. The loop over the pings runs here rather than in the step loop's body, where
    it took longer: 0.92 of the batch's time (docs/RESULTS.md section 7; likewise the loops over
    the point buffer, ``_recheck_points`` and ``_usable_points``)."""
    slot = 0
    t_end = t + dt
    while ax[A_NEXT_PING] < t_end - 1e-12 and slot < noise.shape[1]:
        tp = ax[A_NEXT_PING]
        frac = (tp - t) / dt
        s_n = prev[0] + frac * (vs[0] - prev[0])
        s_e = prev[1] + frac * (vs[1] - prev[1])
        s_yaw = wrap_pi(prev[2] + frac * wrap_pi(vs[2] - prev[2]))
        head = ax[A_HEAD]
        axis = s_yaw + head
        axis_n = math.cos(axis)
        axis_e = math.sin(axis)
        sonar_range = cfg[L.C_SONAR_RANGE]
        tgt_n = 0.0
        tgt_e = 0.0
        if has_target:
            tgt_n, tgt_e = target_position(tgt_times, tgt_pos, tp)
        n_rays = ray_offsets.shape[0]
        for k in range(n_rays):
            if ray_offsets[k] == 0.0:
                ray_dirs[k, 0] = axis_n
                ray_dirs[k, 1] = axis_e
            else:
                ang = axis + ray_offsets[k]
                ray_dirs[k, 0] = math.cos(ang)
                ray_dirs[k, 1] = math.sin(ang)
        best, best_target = _cast_beam(s_n, s_e, ray_dirs, n_rays, tp, sonar_range, segments, seg_meta,
                                       seg_starts, seg_items, circles, has_target, tgt_n, tgt_e,
                                       cfg[L.C_TARGET_RADIUS], ray_hits)
        dropout = uniform[k_step, slot] < cfg[L.C_DROPOUT]
        measured = math.nan
        flags = 0.0
        ax[A_PING_ID] += 1.0
        ping_id = int(ax[A_PING_ID])  # from 1: a stamp of 0 means no ping yet
        if dropout:
            flags = PING_DROPOUT
        else:
            has_return = best < math.inf
            if has_return:
                measured = min(max(best + cfg[L.C_RANGE_NOISE] * noise[k_step, slot], 0.0), sonar_range)
                if best_target:
                    flags = PING_TARGET
            else:
                flags = PING_NO_RETURN
            if not best_target and trk[T.T_BURST_K] > 0.0:
                # the beam has left the target (or something nearer hides it): the pass is one contact
                T.end_contact_burst(trk, tp, cfg[L.C_TRK_R], cfg[L.C_TRK_Q], cfg[L.C_TRK_GATE])
            fuse_ping(occ, emp, stmp, ping_id, cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL], s_n, s_e,
                      axis, axis_n, axis_e, measured if has_return else sonar_range, has_return,
                      not best_target, sonar_range, cfg[L.C_HALF_BEAM], cfg[L.C_TOLERANCE], cfg[L.C_MAX_OCC],
                      cfg[L.C_DISCOUNT], dty, starts, cells, masses)
            if has_return:
                hit_n = s_n + measured * axis_n
                hit_e = s_e + measured * axis_e
                if best_target:
                    # the echo comes from the near side of a target of known radius: its centre, on this
                    # ping's axis, joins the burst of the beam's pass over the target
                    centre = measured + cfg[L.C_TARGET_RADIUS]
                    T.add_contact(trk, tp, s_n + centre * axis_n, s_e + centre * axis_e)
                    if trk[T.T_BURST_K] * cfg[L.C_HEAD_STEP] >= T.BURST_MAX_SWEEP_RAD:
                        T.end_contact_burst(trk, tp, cfg[L.C_TRK_R], cfg[L.C_TRK_Q], cfg[L.C_TRK_GATE])
                else:
                    if occupied_near(occ, emp, cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL],
                                     hit_n, hit_e, cfg[L.C_OCC_BELIEF]):
                        grid_ok[int(pm[0])] = True  # the slot push_point fills
                        push_point(pts, pm, hit_n, hit_e, tp)
        if record_pings:
            row = int(ax[A_N_PINGS])
            if row < pings.shape[1]:
                pings[b, row, 0] = tp
                pings[b, row, 1] = s_n
                pings[b, row, 2] = s_e
                pings[b, row, 3] = s_yaw
                pings[b, row, 4] = head
                pings[b, row, 5] = measured
                pings[b, row, 6] = flags
                ax[A_N_PINGS] += 1.0
        focus = False
        centre = 0.0
        half = 0.0
        if cfg[L.C_SCAN_TARGET] > 0.5 and trk[T.T_STATUS] == T.STATUS_TRACKING:
            # a target tracked: sweep only the water between the bow and it (planner.sonar), unless that
            # lies outside a sector sonar's sector
            rel_n = trk[T.T_N] - s_n
            rel_e = trk[T.T_E] - s_e
            extent = cfg[L.C_TARGET_RADIUS] + T.uncertainty_radius(trk) + SCAN_MARGIN_M
            bearing = wrap_pi(math.atan2(rel_e, rel_n) - s_yaw)
            centre, half = target_scan_window(bearing, math.hypot(rel_n, rel_e), extent)
            focus = cfg[L.C_FULL_CIRCLE] > 0.5 or abs(centre) - half < cfg[L.C_HALF_SECTOR]
        if focus:
            ax[A_HEAD], ax[A_HEAD_DIR] = advance_head_within(head, ax[A_HEAD_DIR], cfg[L.C_HEAD_STEP],
                                                             cfg[L.C_HALF_SECTOR], cfg[L.C_FULL_CIRCLE] > 0.5,
                                                             centre, half)
        else:
            ax[A_HEAD], ax[A_HEAD_DIR] = advance_head(head, ax[A_HEAD_DIR], cfg[L.C_HEAD_STEP],
                                                      cfg[L.C_HALF_SECTOR], cfg[L.C_FULL_CIRCLE] > 0.5)
        ax[A_NEXT_PING] = tp + cfg[L.C_PING_PERIOD]
        slot += 1


@jit
def _recheck_points(pts, count, t, cfg, occ, emp, grid_ok):
    """``grid_ok (K,)``: 1 for each of the ``count`` buffered points ``pts`` the grid ``occ, emp``
    still confirms at time ``t`` (``point_is_valid``), 0 for the rest and for expired ones."""
    for q in range(count):
        # an expired point is refused without a look at the grid (until its slot is refilled)
        grid_ok[q] = point_is_valid(pts, q, t, cfg[L.C_MAX_AGE], occ, emp, cfg[L.C_GRID_N0],
                                    cfg[L.C_GRID_E0], cfg[L.C_CELL], cfg[L.C_OCC_BELIEF] * 0.75)


@jit
def _usable_points(pts, count, t, max_age_s, grid_ok, pos_n, pos_e, use_n, use_e, use_d):
    """The usable points of the step (confirmed by the grid, younger than ``max_age_s``) into
    ``use_n, use_e``, in buffer order, with their distances from ``(pos_n, pos_e)`` in ``use_d``
    (which the wall fit and the planner's sectors share); returns how many. The distances in this
    loop rather than a pass of their own over the copy: 0.963-0.976 of the batch's time."""
    n_use = 0
    for q in range(count):
        if grid_ok[q] and t - pts[q, 2] <= max_age_s:
            use_n[n_use] = pts[q, 0]
            use_e[n_use] = pts[q, 1]
            rel_n = pts[q, 0] - pos_n
            rel_e = pts[q, 1] - pos_e
            use_d[n_use] = math.sqrt(rel_n * rel_n + rel_e * rel_e)
            n_use += 1
    return n_use


@jit
def _record(hist, row, t_s, vs, ax, course, speed_cmd, heading_cmd, wall_sensed, trk, cur_n, cur_e,
            ref_radius):
    """Write history row ``row`` of one vehicle (``hist (T+1, N_HISTORY)``)."""
    hist[row, H_T] = t_s
    hist[row, H_N] = vs[0]
    hist[row, H_E] = vs[1]
    hist[row, H_YAW] = vs[2]
    hist[row, H_SPEED] = vs[3]
    hist[row, H_RATE] = vs[4]
    hist[row, H_COURSE_CMD] = course
    hist[row, H_SPEED_CMD] = speed_cmd
    hist[row, H_HEADING_CMD] = heading_cmd
    hist[row, H_WALL_SENSED] = wall_sensed
    status = trk[T.T_STATUS]
    hist[row, H_TGT_N] = trk[T.T_N] if status != T.STATUS_NONE else math.nan
    hist[row, H_TGT_E] = trk[T.T_E] if status != T.STATUS_NONE else math.nan
    hist[row, H_THETA_UR] = T.uncertainty_rate(trk, ref_radius)
    hist[row, H_TRACK] = status
    hist[row, H_CUR_N] = cur_n
    hist[row, H_CUR_E] = cur_e
    hist[row, H_VG_N] = ax[A_VG_N]
    hist[row, H_VG_E] = ax[A_VG_E]


@jit
def _carve(buffer, offset, n):
    """The next ``n`` elements of a 1-D ``buffer`` from ``offset``, and the offset after them."""
    return buffer[offset:offset + n], offset + n


@jit
def _hold(*owned):
    """Nothing: called last, it keeps the buffers it is given (and so their borrowed views) alive
    until then."""
    return len(owned)


@jit
def _advance_vehicle(b, step0, n_steps, cfg, vstate, aux, track, grid_occ, grid_emp, stamp, dirty, points,
                     pmeta, waypoints, start_pos, segments, seg_meta, seg_starts, seg_items, circles,
                     has_target, tgt_times, tgt_pos, cur_times, cur_origin, cur_cell, cur_north, cur_east,
                     centres, widths, consequents, streams, noise, uniform, gust_noise, history, pings,
                     record_pings, qstate, explore, scales):
    """Advance vehicle ``b`` by ``n_steps`` steps from global step ``step0`` (see ``advance``)."""
    dt = cfg[L.C_DT]
    task = int(cfg[L.C_TASK])
    kind = int(cfg[L.C_KIND])
    side = cfg[L.C_SIDE]
    n_rays = int(cfg[L.C_RAYS])
    n_points = points.shape[1]
    n_rules = centres.shape[1]
    # Every array the step loop hands to a call is borrowed (``planner.jit.borrowed``): an owned one
    # costs an atomic add and subtract on its allocation's reference count per call (4.5 % of the
    # loop's time, a tenth with the grid update's scratch), and the batch arrays' counts are shared
    # by both threads. The loop's own arrays
    # are views into buffers owned here until the end of the call (``_hold``).
    float_own = np.zeros(5 + 5 * n_points + 2 * N_WALL + (3 + FIELD_ROWS) * N_SECTORS + 9 + n_rules
                         + 4 * n_rays + MAX_RAYS_PER_PING * MAX_RAYS_PER_PING + 5 + N_AUX + T.N_TRACK
                         + 5 + 2 * GUARD_SAMPLES)
    int_own = np.zeros(2 * n_points + n_rules + 2, dtype=np.int64)
    # the detour search's scratch, only where detours are planned
    detour_cells = DETOUR_SIDE * DETOUR_SIDE if cfg[L.C_DETOUR_HALF] > 0.0 else 1
    blocked_own = np.empty(detour_cells, dtype=np.uint8)
    dcost_own = np.empty(detour_cells)
    dparent_own = np.empty(detour_cells, dtype=np.int64)
    heap_key_own = np.empty(HEAP_PER_CELL * detour_cells)
    heap_item_own = np.empty(HEAP_PER_CELL * detour_cells, dtype=np.int64)
    d_blocked, d_cost, d_parent = borrowed(blocked_own), borrowed(dcost_own), borrowed(dparent_own)
    d_heap_key, d_heap_item = borrowed(heap_key_own), borrowed(heap_item_own)
    detour_every = max(int(round(DETOUR_EVERY_S / dt)), 1)
    detour_reach_m = REACH_LOOKAHEADS * cfg[L.C_LOOKAHEAD]
    # a search only where the points the grid confirms come near the straight run: within the
    # clearance and two search cells (the search's blocked cells reach half a cell beyond it)
    detour_near_m = cfg[L.C_GUARD_CLEARANCE] + 2.0 * plan_cell_m(cfg[L.C_DETOUR_HALF], cfg[L.C_CELL])
    # fuse_ping's scratch is written before it is read: not zeroed (it is most of the memory)
    block_own = np.empty(PING_MASS_ROWS * PING_BLOCK_CELLS)
    cells_own = np.empty(2 * PING_BLOCK_CELLS, dtype=np.int64)
    fs = borrowed(float_own)
    ints = borrowed(int_own)
    prev, o = _carve(fs, 0, 5)
    # the usable points of the step, in buffer order, north and east apart: the per-step loops of
    # perception and the planner read them contiguously, without a validity test per point
    use_n, o = _carve(fs, o, n_points)
    use_e, o = _carve(fs, o, n_points)
    use_d, o = _carve(fs, o, n_points)
    front_dist, o = _carve(fs, o, n_points)
    score, o = _carve(fs, o, n_points)
    wall, o = _carve(fs, o, N_WALL)
    ahead_line, o = _carve(fs, o, N_WALL)
    sect_dist, o = _carve(fs, o, N_SECTORS)
    sect_n, o = _carve(fs, o, N_SECTORS)
    sect_e, o = _carve(fs, o, N_SECTORS)
    field_flat, o = _carve(fs, o, FIELD_ROWS * N_SECTORS)
    field = field_flat.reshape((FIELD_ROWS, N_SECTORS))
    fuzzy_x, o = _carve(fs, o, 9)
    firing, o = _carve(fs, o, n_rules)
    ray_offsets, o = _carve(fs, o, n_rays)
    ray_hits, o = _carve(fs, o, n_rays)
    ray_dirs_flat, o = _carve(fs, o, 2 * n_rays)
    ray_dirs = ray_dirs_flat.reshape((n_rays, 2))
    starts_flat, o = _carve(fs, o, MAX_RAYS_PER_PING * MAX_RAYS_PER_PING)
    starts = starts_flat.reshape((MAX_RAYS_PER_PING, MAX_RAYS_PER_PING))
    ray_starts(cfg[L.C_HALF_BEAM], cfg[L.C_CELL], starts)
    masses = borrowed(block_own).reshape((PING_MASS_ROWS, PING_BLOCK_CELLS))
    cells = borrowed(cells_own).reshape((2, PING_BLOCK_CELLS))
    # the small per-vehicle state, copied in and out: rows of neighbouring vehicles share cache lines,
    # and the two threads fly neighbouring vehicles at the same time
    vs, o = _carve(fs, o, 5)
    ax, o = _carve(fs, o, N_AUX)
    trk, o = _carve(fs, o, T.N_TRACK)
    guard_state, o = _carve(fs, o, 5)
    guard_flat, o_float = _carve(fs, o, 2 * GUARD_SAMPLES)
    guard_samples = guard_flat.reshape((2, GUARD_SAMPLES))
    vs[:] = vstate[b]
    ax[:] = aux[b]
    trk[:] = track[b]
    fit_member, o = _carve(ints, 0, n_points)
    grid_ok, o = _carve(ints, o, n_points)  # 1: the grid still confirms the point
    grid_ok[:] = 1
    choice, o = _carve(ints, o, n_rules)
    pm, o = _carve(ints, o, 2)
    pm[:] = pmeta[b]
    if o_float != float_own.shape[0] or o != int_own.shape[0]:  # no bounds checks in compiled code
        raise ValueError("_advance_vehicle: scratch buffers of the wrong size")
    # this vehicle's rows and the shared inputs: the caller holds them for the whole call
    pts = borrowed(points[b])
    hist = borrowed(history[b])
    occ, emp, stmp, dty = borrowed(grid_occ[b]), borrowed(grid_emp[b]), borrowed(stamp[b]), borrowed(dirty[b])
    cen, wid, con = borrowed(centres[b]), borrowed(widths[b]), borrowed(consequents[b])
    # the random draws: vehicles whose Generators were in one state share one stream's rows
    src = streams[b]  # checked by ``advance``: compiled code checks no index
    qs, ex = borrowed(qstate[b]), borrowed(explore[src])
    nz, un, gn = borrowed(noise[src]), borrowed(uniform[src]), borrowed(gust_noise[src])
    cfg, waypoints, start_pos = borrowed(cfg), borrowed(waypoints), borrowed(start_pos)
    segments, seg_meta, seg_starts = borrowed(segments), borrowed(seg_meta), borrowed(seg_starts)
    seg_items, circles, tgt_times, tgt_pos = borrowed(seg_items), borrowed(circles), borrowed(tgt_times), \
        borrowed(tgt_pos)
    cur_times, cur_origin = borrowed(cur_times), borrowed(cur_origin)
    cur_north, cur_east, scales = borrowed(cur_north), borrowed(cur_east), borrowed(scales)
    pings = borrowed(pings)
    for k in range(n_rays):
        ray_offsets[k] = 0.0 if n_rays == 1 else cfg[L.C_BEAM_WIDTH] * (k / (n_rays - 1) - 0.5)
    # the speed at which the end of a wall can be rounded: the standoff's arc at the full yaw rate,
    # but not so slow that a current sets the vehicle off its course
    rounding_speed = max(cfg[L.C_MAX_YAW_RATE] * cfg[L.C_WALL_DISTANCE],
                         ROUNDING_MIN_SPEED_FRACTION * cfg[L.C_CRUISE])
    for k in range(n_steps):
        if ax[A_DONE] > 0.5:
            break
        step = step0 + k
        t = step * dt
        pos_n = vs[0]
        pos_e = vs[1]
        yaw = vs[2]
        # --- environment at the vehicle (the DVL measures it) ---
        c_n, c_e = sample_current(cur_times, cur_origin, cur_cell, cur_north, cur_east, t, pos_n, pos_e)
        c_n += ax[A_GUST_N]
        c_e += ax[A_GUST_E]
        # --- perception ---
        count = int(pm[1])
        if step % VALIDITY_EVERY_STEPS == 0:
            # the grid's verdict on old points changes slowly: re-check it once a second
            _recheck_points(pts, count, t, cfg, occ, emp, grid_ok)
        n_use = _usable_points(pts, count, t, cfg[L.C_MAX_AGE], grid_ok, pos_n, pos_e, use_n, use_e, use_d)
        vg_n = ax[A_VG_N]
        vg_e = ax[A_VG_E]
        vg = math.hypot(vg_n, vg_e)
        if vg > 0.2:
            course_n = vg_n / vg
            course_e = vg_e / vg
        else:
            course_n = math.cos(yaw)
            course_e = math.sin(yaw)
        wall[W_FOUND] = 0.0
        if task == L.TASK_WALL:
            # look for a corner ahead early enough to round it on its arc
            turn_radius = max(vs[3], 0.5) / cfg[L.C_MAX_YAW_RATE]
            anticipation = cfg[L.C_LOOKAHEAD] + 2.0 * CORNER_RADIUS_FACTOR * turn_radius
            reach = cfg[L.C_WALL_DISTANCE] + anticipation + 2.0
            has_prev = t - ax[A_WALL_T] <= cfg[L.C_WALL_MEMORY]
            # no hysteresis while rounding an end point: a wall further on may take over
            penalty = 0.0 if ax[A_WALL_ROUNDING] > 0.5 else cfg[L.C_WALL_SWITCH_PENALTY]
            estimate_wall(use_n, use_e, use_d, n_use, pos_n, pos_e, yaw, course_n, course_e, side,
                          cfg[L.C_WALL_DISTANCE], anticipation, reach, cfg[L.C_FIT_WINDOW], has_prev,
                          ax[A_WALL_N], ax[A_WALL_E], ax[A_WALL_NN], ax[A_WALL_NE],
                          penalty, occ, emp, cfg[L.C_GRID_N0],
                          cfg[L.C_GRID_E0], cfg[L.C_CELL], wall, fit_member, ahead_line, front_dist, score)
            if (wall[W_FOUND] > 0.5 and has_prev and ax[A_WALL_ROUNDING] > 0.5 and wall[W_ROUNDING] < 0.5
                    and wall[W_DIST] > ROUNDING_HANDOVER_STANDOFFS * cfg[L.C_WALL_DISTANCE]
                    and wall[W_TN] * course_n + wall[W_TE] * course_e < 0.0):
                # rounding an end, a wall far across the water that would turn the vehicle back is
                # not the followed one going on (at an acute corner the inner bank beyond the end
                # hides behind it, and the far bank of the next reach is the nearest wall on the
                # followed side; the bank behind a moored boat runs on the way the vehicle goes):
                # round the end on
                keep_rounding(ax[A_WALL_N], ax[A_WALL_E], pos_n, pos_e, side, wall)
            if wall[W_FOUND] > 0.5:
                if has_prev:
                    # the reference turns towards the wall side no faster than the vehicle can, also
                    # when the anchor jumps to another line (a line fitted through the aft arc of a
                    # boat moored along the wall runs across the canal into the bank behind it)
                    limit_wall_turn(wall, ax[A_WALL_NN], ax[A_WALL_NE], side,
                                    WALL_TURN_RATE_FRACTION * cfg[L.C_MAX_YAW_RATE] * dt, pos_n, pos_e)
                    # and, once the sonar has swept its sector twice, only into water it has seen;
                    # sooner too when it rounds the end of the wall seen so far: a slow sonar (a
                    # full circle at 100 m takes 27 s) has not looked ahead again since the start,
                    # and the wall there is unseen, not ended
                    if t >= cfg[L.C_WALL_SEARCH_S] or wall[W_ROUNDING] > 0.5:
                        hold_unseen_turn(wall, ax[A_WALL_NN], ax[A_WALL_NE], side, pos_n, pos_e,
                                         cfg[L.C_WALL_DISTANCE], cfg[L.C_LOOKAHEAD], occ, emp,
                                         cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL])
                ax[A_WALL_N] = wall[W_N]
                ax[A_WALL_E] = wall[W_E]
                ax[A_WALL_NN] = wall[W_NN]
                ax[A_WALL_NE] = wall[W_NE]
                ax[A_WALL_T] = t
                ax[A_WALL_ROUNDING] = wall[W_ROUNDING]
            elif has_prev:
                # dead reckoning on the last line for a while
                remember_wall(ax[A_WALL_N], ax[A_WALL_E], ax[A_WALL_NN], ax[A_WALL_NE],
                              pos_n, pos_e, side, wall)
        slow_for_end = False
        if task == L.TASK_WALL and wall[W_FOUND] > 0.5:
            if wall[W_ROUNDING] > 0.5:
                slow_for_end = True
            elif wall[W_NEXT] < 0.5 and vs[3] > rounding_speed:
                # an end of the wall ahead within the distance the speed lag needs to come down to
                # the rounding speed (about two time constants)
                brake_m = cfg[L.C_SPEED_TAU] * (vs[3] + rounding_speed)
                slow_for_end = wall_ends_within(use_n, use_e, n_use, wall, pos_n, pos_e, brake_m, occ, emp,
                                                cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL],
                                                cfg[L.C_OCC_BELIEF])
        sector_obstacles(use_n, use_e, use_d, n_use, pos_n, pos_e, yaw, wall, side, cfg[L.C_EXPLAINED],
                         cfg[L.C_WALL_DISTANCE], sect_dist, sect_n, sect_e)
        # --- goal geometry and decision ---
        sigma = cfg[L.C_LOS_SIGMA] if kind == L.KIND_LOS else 0.0
        goal_n, goal_e, tgt_n, tgt_e, tgt_w, cross, has_path = goal_geometry(
            cfg, t, pos_n, pos_e, wall, waypoints, ax[A_WAYPOINT], start_pos[0], start_pos[1],
            trk, sigma, ax[A_INTEGRAL])
        if cfg[L.C_DETOUR_HALF] > 0.0:
            if step % detour_every == 0:
                wp = int(ax[A_WAYPOINT])
                status, d_n, d_e, d_side = DETOUR_CLEAR, 0.0, 0.0, 0.0
                if not run_is_clear(use_n, use_e, n_use, pos_n, pos_e, waypoints[wp, 0], waypoints[wp, 1],
                                    cfg[L.C_DETOUR_HALF], detour_near_m):
                    status, d_n, d_e, d_side = plan_detour(
                        occ, emp, cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL], cfg[L.C_OCC_BELIEF],
                        pos_n, pos_e, waypoints[wp, 0], waypoints[wp, 1], cfg[L.C_GUARD_CLEARANCE],
                        cfg[L.C_DETOUR_HALF], detour_reach_m, ax[A_DETOUR_SIDE], d_blocked, d_cost, d_parent,
                        d_heap_key, d_heap_item)
                ax[A_DETOUR_ON] = 1.0 if status == DETOUR_FOUND else 0.0
                if status == DETOUR_FOUND:
                    ax[A_DETOUR_SIDE] = d_side
                elif status == DETOUR_CLEAR:
                    ax[A_DETOUR_SIDE] = 0.0
                ax[A_DETOUR_N] = d_n
                ax[A_DETOUR_E] = d_e
            if ax[A_DETOUR_ON] > 0.5:
                goal_n = ax[A_DETOUR_N]
                goal_e = ax[A_DETOUR_E]
        v_ref = cfg[L.C_CRUISE]
        if task == L.TASK_TARGET:
            if trk[T.T_STATUS] == T.STATUS_NONE:
                v_ref = SEARCH_SPEED_FRACTION * cfg[L.C_CRUISE]
            else:
                rng_t = math.hypot(trk[T.T_N] - pos_n, trk[T.T_E] - pos_e)
                v_t = math.hypot(trk[T.T_VN], trk[T.T_VE])
                v_ref = v_t + cfg[L.C_RANGE_GAIN] * (rng_t - cfg[L.C_FOLLOW_DISTANCE])
                if trk[T.T_STATUS] == T.STATUS_LOST:
                    # search: never park beside an estimate where nothing is seen
                    v_ref = max(v_ref, SEARCH_SPEED_FRACTION * cfg[L.C_CRUISE])
                elif not T.velocity_known(trk):
                    # a new track's velocity is the prior's 0 until the beam's next pass, and its
                    # estimate stands still meanwhile: close in as if the target kept the vehicle's
                    # own speed (no range rate), not as if it were still (stopping short of an
                    # estimate the vehicle is drawing level with)
                    v_ref = vs[3] + cfg[L.C_RANGE_GAIN] * (rng_t - cfg[L.C_FOLLOW_DISTANCE])
                v_ref = min(max(v_ref, 0.0), cfg[L.C_MAX_SPEED])
        if kind == L.KIND_LOS:
            aim_n = tgt_n if task == L.TASK_TARGET and tgt_w > 0.0 else goal_n
            aim_e = tgt_e if task == L.TASK_TARGET and tgt_w > 0.0 else goal_e
            course = math.atan2(aim_e - pos_e, aim_n - pos_n)
            speed_cmd = v_ref
            if has_path and sigma > 0.0:
                look = cfg[L.C_LOOKAHEAD]
                shifted = cross + sigma * ax[A_INTEGRAL]
                ax[A_INTEGRAL] += dt * look * cross / (shifted * shifted + look * look)
                lim = cfg[L.C_LOS_LIMIT]
                ax[A_INTEGRAL] = min(max(ax[A_INTEGRAL], -lim), lim)
        else:
            if task == L.TASK_TARGET:
                task_distance = abs(math.hypot(tgt_n - pos_n, tgt_e - pos_e) - cfg[L.C_FOLLOW_DISTANCE])
            else:
                task_distance = math.hypot(waypoints[-1, 0] - pos_n, waypoints[-1, 1] - pos_e)
            if kind == L.KIND_FUZZY:
                fire(cfg, vs[3], task_distance, sect_dist, fuzzy_x, firing, cen, wid)
                if cfg[L.C_QL_ENABLED] > 0.5:
                    # fuzzy Q-learning (eqs 21-25): learn from the step just flown, then choose
                    reward = step_reward(cfg, task, wall, cross, tgt_n - pos_n, tgt_e - pos_e, tgt_w,
                                         vs[4])
                    td_update(qs, firing, reward, cfg[L.C_QL_GAMMA], cfg[L.C_QL_STEP])
                    choose_candidates(qs, firing, cfg[L.C_QL_EPSILON], ex[k], choice)
            course, speed_cmd = decide(cfg, pos_n, pos_e, yaw, vs[3], goal_n, goal_e, tgt_n,
                                       tgt_e, tgt_w, sect_dist, sect_n, sect_e, firing, con,
                                       choice, scales, v_ref, field)
        if task == L.TASK_TARGET and trk[T.T_STATUS] != T.STATUS_NONE:
            if v_ref > 0.0:
                speed_cmd = water_speed_for_ground_speed(course, speed_cmd, c_n, c_e, cfg[L.C_MAX_SPEED])
            else:
                # too close to a target that is not drawing away: stop and drift (the vehicle cannot
                # back off; stemming the current along a course at the target would close in on it)
                speed_cmd = 0.0
            if cfg[L.C_FULL_CIRCLE] < 0.5:
                # a sector sonar sees the target only so far off the bow: crabbing into a cross
                # current, or turning after a target that turns, must not take the bow away from it
                # (by the time the bow has followed the heading: the heading loop's time constant)
                bearing = bearing_ahead(trk[T.T_N] - pos_n, trk[T.T_E] - pos_e, trk[T.T_VN] - ax[A_VG_N],
                                        trk[T.T_VE] - ax[A_VG_E], 1.0 / cfg[L.C_HEADING_GAIN])
                course = keep_in_sector(course, speed_cmd, c_n, c_e, bearing,
                                        TARGET_SECTOR_SHARE * cfg[L.C_HALF_SECTOR])
        if cfg[L.C_GUARD_CLEARANCE] > 0.0:
            # no turn onto a course that sweeps the bow through an obstacle seen (planner.collision_guard)
            course, speed_cmd = guard_course(vs, course, speed_cmd, c_n, c_e, cfg, use_n, use_e, use_d, n_use,
                                             cfg[L.C_GUARD_CLEARANCE], guard_state, guard_samples)
        if slow_for_end:
            # round the end of a wall at the standoff: no faster than the vehicle can turn on that arc
            speed_cmd = min(speed_cmd, rounding_speed)
        elif task == L.TASK_WALL and wall[W_FOUND] > 0.5 and wall[W_NEXT] > 0.5:
            # a corner ahead whose arc the room inside it tightens: no faster than flies that arc
            speed_cmd = min(speed_cmd, corner_speed(cfg, wall))
        heading_cmd = heading_for_course(course, speed_cmd, c_n, c_e)
        # --- vehicle ---
        for q in range(5):
            prev[q] = vs[q]
        step_vehicle(vs, speed_cmd, heading_cmd, c_n, c_e, cfg[L.C_MAX_SPEED],
                     cfg[L.C_MAX_YAW_RATE], cfg[L.C_SPEED_TAU], cfg[L.C_YAW_TAU],
                     cfg[L.C_HEADING_GAIN], dt)
        ax[A_VG_N] = (vs[0] - prev[0]) / dt
        ax[A_VG_E] = (vs[1] - prev[1]) / dt
        # --- sonar pings during the step, each with its own pose ---
        t_end = t + dt
        _pings(b, t, dt, k, cfg, prev, vs, ax, trk, occ, emp, stmp, dty, pts, pm, segments, seg_meta,
               seg_starts, seg_items, circles, has_target, tgt_times, tgt_pos, ray_offsets, nz, un, pings,
               record_pings, grid_ok, starts, cells, masses, ray_dirs, ray_hits)
        if task == L.TASK_TARGET:
            T.predict_track(trk, t_end, cfg[L.C_TRK_Q])
            T.check_timeout(trk, t_end, cfg[L.C_TRK_TIMEOUT])
        # --- gust (Gauss-Markov) ---
        ax[A_GUST_N] = cfg[L.C_GUST_A] * ax[A_GUST_N] + cfg[L.C_GUST_B] * gn[k, 0]
        ax[A_GUST_E] = cfg[L.C_GUST_A] * ax[A_GUST_E] + cfg[L.C_GUST_B] * gn[k, 1]
        wall_sensed = wall[W_DIST] if wall[W_FOUND] > 0.5 else math.nan
        _record(hist, step + 1, t_end, vs, ax, course, speed_cmd, heading_cmd, wall_sensed, trk, c_n, c_e,
                cfg[L.C_TRK_REF_RADIUS])
        if wall[W_FOUND] > 0.5:
            if wall[W_NEXT] > 0.5:
                mode = 3.0
            elif wall[W_ROUNDING] > 0.5:
                mode = 2.0
            else:
                mode = 4.0 if slow_for_end else 1.0
        else:
            mode = 0.0
        hist[step + 1, H_WALL_MODE] = mode
        # --- route progress and end conditions ---
        new_n = vs[0]
        new_e = vs[1]
        n_wp = waypoints.shape[0]
        goal_n = waypoints[n_wp - 1, 0]
        goal_e = waypoints[n_wp - 1, 1]
        if task == L.TASK_TARGET:
            if t_end >= cfg[L.C_TARGET_END]:
                ax[A_DONE] = 1.0
        else:
            idx = int(ax[A_WAYPOINT])
            if task == L.TASK_WAYPOINTS and idx < n_wp - 1:
                if waypoint_reached(waypoints, idx, start_pos[0], start_pos[1], new_n, new_e,
                                    cfg[L.C_WAYPOINT_ACCEPT]):
                    ax[A_WAYPOINT] = idx + 1.0
                    ax[A_INTEGRAL] = 0.0
            elif math.hypot(goal_n - new_n, goal_e - new_e) <= cfg[L.C_GOAL_TOL]:
                ax[A_DONE] = 1.0
        if ax[A_DONE] > 0.5:
            ax[A_DONE_STEP] = step + 1.0
    vstate[b, :] = vs
    aux[b, :] = ax
    track[b, :] = trk
    pmeta[b, :] = pm
    _hold(float_own, int_own, block_own, cells_own, blocked_own, dcost_own, dparent_own, heap_key_own,
          heap_item_own)


@jit
def advance_serial(step0, n_steps, cfg, vstate, aux, track, grid_occ, grid_emp, stamp, dirty, points, pmeta,
                   waypoints, start_pos, segments, seg_meta, seg_starts, seg_items, circles, has_target,
                   tgt_times, tgt_pos, cur_times, cur_origin, cur_cell, cur_north, cur_east, centres, widths,
                   consequents, streams, noise, uniform, gust_noise, history, pings, record_pings,
                   qstate, explore, scales):
    """``advance`` one vehicle after the other (no thread pool: compiles faster for a single run)."""
    for b in range(vstate.shape[0]):
        _advance_vehicle(b, step0, n_steps, cfg, vstate, aux, track, grid_occ, grid_emp, stamp, dirty, points,
                         pmeta, waypoints, start_pos, segments, seg_meta, seg_starts, seg_items, circles,
                         has_target, tgt_times, tgt_pos, cur_times, cur_origin, cur_cell, cur_north,
                         cur_east, centres, widths, consequents, streams, noise, uniform, gust_noise, history,
                         pings, record_pings, qstate, explore, scales)


@jit_parallel
def advance_parallel(n_workers, step0, n_steps, cfg, vstate, aux, track, grid_occ, grid_emp, stamp, dirty,
                     points, pmeta, waypoints, start_pos, segments, seg_meta, seg_starts, seg_items, circles,
                     has_target, tgt_times, tgt_pos, cur_times, cur_origin, cur_cell, cur_north, cur_east,
                     centres, widths, consequents, streams, noise, uniform, gust_noise, history, pings,
                     record_pings, qstate, explore, scales):
    """``advance`` with the vehicles spread over ``n_workers`` threads (at most one per vehicle):
    one loop iteration per thread, each taking the next vehicle nobody has taken until none is left
    (``claim_next``), so a thread whose vehicles were quick (finished, flew fewer steps) or whose
    core was slower flies more or fewer of them. Vehicles are independent: a result does not
    depend on the thread that flew it."""
    n_vehicles = vstate.shape[0]
    next_vehicle = np.empty(1, dtype=np.int64)
    next_vehicle[0] = 0
    for _ in prange(n_workers):
        b = claim_next(next_vehicle)
        while b < n_vehicles:
            _advance_vehicle(b, step0, n_steps, cfg, vstate, aux, track, grid_occ, grid_emp, stamp, dirty,
                             points, pmeta, waypoints, start_pos, segments, seg_meta, seg_starts, seg_items,
                             circles, has_target, tgt_times, tgt_pos, cur_times, cur_origin, cur_cell,
                             cur_north, cur_east, centres, widths, consequents, streams, noise, uniform,
                             gust_noise, history, pings, record_pings, qstate, explore, scales)
            b = claim_next(next_vehicle)


_ARG_INDEX = {name: k for k, name in enumerate(inspect.signature(advance_serial).parameters)}


def advance(*args) -> None:
    """Advance every vehicle ``n_steps`` steps from global step ``step0``.

    Arguments as ``advance_serial``. ``noise``/``uniform`` are ``(S, n_steps, P)`` per ping slot,
    ``gust_noise`` ``(S, n_steps, 2)`` and ``explore`` ``(S, n_steps or 1, E)``, one row per random
    stream; ``streams (B,)`` int gives each vehicle's row (vehicles whose Generators were in one
    state share one: ``planner.simulator``); ``history`` rows ``step0 + 1 ... step0 + n_steps`` are
    written (row 0 is the initial state); ``dirty (B, TI, TJ)`` marks the grid tiles written
    (``planner.occupancy_grid.update_ping``). A batch of one runs serially, larger ones in parallel;
    the results are the same (vehicles are independent).
    """
    vstate = args[3]
    streams = args[_ARG_INDEX["streams"]]
    rows = min(args[_ARG_INDEX[name]].shape[0] for name in ("noise", "uniform", "gust_noise", "explore"))
    if streams.shape != vstate.shape[:1] or not 0 <= streams.min() <= streams.max() < rows:
        raise ValueError("advance: streams must give each vehicle a row of the drawn blocks")
    if vstate.shape[0] == 1:
        advance_serial(*args)
    else:
        advance_parallel(min(numba.get_num_threads(), vstate.shape[0]), *args)

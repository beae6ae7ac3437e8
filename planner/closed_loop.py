"""The compiled closed loop: each step a short sequence of phases, each in the module that owns it.

One step of one vehicle (``_fly_steps``), in the order of the paper's Figure 2:

1. the true current at the vehicle (``planner.current``), which the DVL measures;
2. perceive: the obstacle points the grid still confirms (``planner.perception``), the followed
   wall (``planner.wall_following``), the nearest obstacle per sector (``planner.local_planner``);
3. decide: goal geometry, the detour round obstacles across a route's leg (``planner.detour``),
   the reference speed and the course of the LOS, APF or fuzzy planner (``planner.guidance``);
4. guard: keep a followed target in view, refuse courses through obstacles seen
   (``planner.collision_guard``), the wall's speed limits;
5. autopilot: the heading that makes good the course through the current;
6. move: the vehicle through the true current (``planner.vehicle``); navigate: the vehicle's
   estimate of its pose and of the current from its DVL and AHRS (``planner.navigation``);
7. sense, map, perceive per ping during the step (``_sonar_pings``): the echo
   (``planner.sonar_returns``), the grid update (``planner.occupancy_grid.fuse_ping``), the
   contact or obstacle point (``planner.echoes``), the head's next angle (``planner.sonar``);
   then the tracker's prediction and the gust;
8. record (``planner.recorder``) and the task's progress (``planner.task_progress``).

The planner's phases (2-5, the registration of the pings, the progress) see the vehicle through
its navigation estimate (``pveh``: the estimated rows in place of the true ones) and the current
estimate; the move, the ray cast and the records use the truth. With ideal navigation the
estimate is a copy of the truth.

``advance`` runs ``n_steps`` steps for every vehicle of a batch (vehicles are independent, so the
result does not depend on threads or batch size). All state lives in the arrays passed in, laid out
as ``planner.state`` declares; random numbers are drawn beforehand by each vehicle's Generator, so
the kernel itself is deterministic.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from planner import config_layout as L
from planner import target_tracker as T
from planner.angles import wrap_pi
from planner.association import (
    ECHO_CANDIDATE,
    ECHO_FOLLOWED,
    ECHO_NONE,
    ECHO_STATIC,
    behind_static,
    classify_echo,
    drop_silent_candidates,
    may_be_target,
)
from planner.collision_guard import MAX_SAMPLES as GUARD_SAMPLES
from planner.collision_guard import guard_course
from planner.current import current_at_vehicle, step_gust
from planner.detour import HEAP_PER_CELL, REACH_LOOKAHEADS, plan_cell_m, update_detour
from planner.detour import MAX_SIDE as DETOUR_SIDE
from planner.echo_model import ECHO_UNLABELLED, HIT_TARGET
from planner.echoes import (
    ECHO_NONE_LAST,
    confirm_echo,
    echo_point,
    forget_echo,
    perceive_echo,
    perceive_unlabelled,
    push_confirmed_point,
)
from planner.guidance import choose_course, keep_target_in_view, reference_speed
from planner.jit import borrowed, claim_next, jit, jit_parallel, jit_phase, prange
from planner.local_planner import (
    FIELD_ROWS,
    ROUNDING_MIN_SPEED_FRACTION,
    corner_radius,
    goal_geometry,
    heading_for_course,
    sector_obstacles,
)
from planner.navigation import NAV_IDEAL, dvl_near_wall, navigate
from planner.occupancy_grid import (
    MAX_RAYS_PER_PING,
    PING_BLOCK_CELLS,
    PING_MASS_ROWS,
    BeamModel,
    fuse_ping,
    occupied_near,
    ray_starts,
)
from planner.perception import N_SECTORS, N_WALL, W_FOUND, W_NEXT, recheck_points, usable_points
from planner.recorder import record_navigation, record_ping, record_step
from planner.sonar import steer_head
from planner.sonar_returns import cast_ping, ping_echo, ping_pose, unlabelled_echo
from planner.state import (
    A_DETOUR_E,
    A_DETOUR_N,
    A_DETOUR_ON,
    A_DONE,
    A_ECHO_PENDING,
    A_HEAD,
    A_INTEGRAL,
    A_NEXT_PING,
    A_PING_ID,
    A_WAYPOINT,
    N_LOOP,
    N_NAV,
    N_VEHICLE,
    NV_CUR_E,
    NV_CUR_N,
    NV_PREV,
    PING_BEHIND,
    PING_TRACKED,
    V_E,
    V_N,
    V_YAW,
    CurrentArrays,
    DetourScratch,
    Environment,
    GridRows,
    GuardScratch,
    PingScratch,
    RouteArrays,
    RuleArrays,
    RuleScratch,
    Scratch,
    SectorScratch,
    StepConstants,
    UsablePoints,
    VehicleDraws,
    VehicleRecords,
    VehicleRows,
    WallScratch,
)
from planner.task_progress import update_progress
from planner.vehicle import course_over_ground, move_vehicle
from planner.wall_following import perceive_wall, wall_end_ahead, wall_mode, wall_sensed_m, wall_speed_limit

__all__ = ["advance", "advance_serial", "advance_parallel", "VALIDITY_EVERY_STEPS", "DETOUR_EVERY_S"]

VALIDITY_EVERY_STEPS = 5
DETOUR_EVERY_S = 2.0  # a detour is re-planned this often


@jit
def _labelled_ping(cfg, veh, grid, grid_ok, ping, model, tp, s_n, s_e, axis, best, best_kind, noise_value,
                   uniform_value):
    """Map and perceive a labelled echo (the simulator says whether it is the target's):
    ``(measured range, flags)``."""
    is_target = best_kind == HIT_TARGET
    measured, flags, dropout = ping_echo(cfg, best, is_target, noise_value, uniform_value)
    if not dropout:
        axis_n = math.cos(axis)
        axis_e = math.sin(axis)
        has_return = best < math.inf
        fuse_ping(grid, model, int(veh.loop[A_PING_ID]), s_n, s_e, axis, axis_n, axis_e,
                  measured if has_return else cfg[L.C_SONAR_RANGE], has_return, not is_target,
                  ping.ray_starts, ping.cells, ping.masses)
        perceive_echo(cfg, veh, grid, grid_ok, tp, s_n, s_e, axis_n, axis_e, measured, has_return, is_target)
    return measured, flags, math.nan


@jit
def _unlabelled_ping(cfg, veh, grid, grid_ok, ping, models, tp, s_n, s_e, axis, best, best_kind, noise_value,
                     uniform_value, echo_draws):
    """Map and perceive an unlabelled echo (range and intensity only, ``planner.echo_model``):
    classified against the grid as it was before the ping (``planner.association``), then fused;
    one from behind a wall the grid has mapped, or along it (``association.behind_static``), is no
    candidate for the target. ``models``: the ``BeamModel`` of a ping with an echo, and of one
    without (free water only as far as a wall would have been seen): ``(measured range, flags,
    excess dB)``."""
    measured, excess, flags, dropout, kind = unlabelled_echo(cfg, best, best_kind, noise_value, uniform_value,
                                                             echo_draws)
    if dropout:
        return measured, flags, excess
    ping_id = veh.loop[A_PING_ID]
    axis_n = math.cos(axis)
    axis_e = math.sin(axis)
    has_return = measured == measured
    echo_class = ECHO_STATIC
    tracking = int(cfg[L.C_TASK]) == L.TASK_TARGET
    hit_n = s_n + measured * axis_n
    hit_e = s_e + measured * axis_e
    centre = measured + cfg[L.C_TARGET_RADIUS]  # the contact's centre, a target radius beyond the echo
    centre_n = s_n + centre * axis_n
    centre_e = s_e + centre * axis_e
    if has_return and tracking:
        echo_class = classify_echo(cfg, veh.track, grid, tp, ping_id, centre_n, centre_e, hit_n, hit_e)
    if echo_class == ECHO_CANDIDATE and behind_static(grid, cfg, s_n, s_e, axis_n, axis_e, measured):
        echo_class = ECHO_STATIC  # behind a mapped wall or along it: mapped as any echo, tracked not
        flags += PING_BEHIND
    # an obstacle point needs a second echo from its cell or a neighbour (echoes.push_confirmed_point);
    # none from what may be the target (a candidate, or an echo near one): its trail is no obstacle
    confirmed = False
    target_like = (has_return and tracking
                   and may_be_target(cfg, veh.track, tp, echo_class, centre_n, centre_e, measured))
    point_n = hit_n
    point_e = hit_e
    if has_return and echo_class != ECHO_FOLLOWED and not target_like:
        # where on the beam an obstacle's echo came from (on the axis, or at an edge: echo_point)
        point_n, point_e = echo_point(cfg, veh.loop, tp, s_n, s_e, axis_n, axis_e, measured)
        grid_says = occupied_near(grid.occupied, grid.empty, cfg[L.C_GRID_N0], cfg[L.C_GRID_E0],
                                  cfg[L.C_CELL], point_n, point_e, cfg[L.C_OCC_BELIEF])
        confirmed = confirm_echo(cfg, veh, grid_ok, tp, measured, point_n, point_e, grid_says)
    else:
        veh.loop[A_ECHO_PENDING] = ECHO_NONE_LAST  # no echo of this ping waits for the next
        forget_echo(veh.loop)
    model, free_model = models  # with an echo; without one (free only as far as a wall is seen)
    fuse_ping(grid, model if has_return else free_model, int(ping_id), s_n, s_e, axis, axis_n, axis_e,
              measured if has_return else cfg[L.C_ECHO_FREE_REACH], has_return, echo_class != ECHO_FOLLOWED,
              ping.ray_starts, ping.cells, ping.masses)
    if tracking:
        beam = (s_n, s_e, axis_n, axis_e)
        perceive_unlabelled(cfg, veh, grid, tp, ping_id, beam, measured, excess, has_return,
                            echo_class if has_return else ECHO_NONE, kind == HIT_TARGET)
    if confirmed:  # an obstacle's or a wall's echo, or a false one, from where one echoed before
        push_confirmed_point(veh, grid_ok, tp, point_n, point_e)
    if echo_class == ECHO_FOLLOWED:
        flags += PING_TRACKED
    return measured, flags, excess


@jit
def _sonar_pings(k_step, t_s, dt_s, cfg, veh, pveh, grid, env, ping, grid_ok, draws, records):
    """Sense, map and perceive: the sonar pings during step ``k_step`` of the call (from ``t_s`` to
    ``t_s + dt_s``), each with its own pose, a fraction through the step: the true one (``veh``)
    for the ray cast, the estimated one (``pveh``) to register the echo; ``ping`` is the
    ``PingScratch``, ``grid_ok`` the point buffer's marks. The loop over the pings runs here, a
    function of its own, rather than in the step's body, where it took longer: 0.92 of the batch's
    time (docs/RESULTS.md section 7)."""
    ax = veh.loop
    noise, uniform = draws.noise, draws.uniform
    model = BeamModel(cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL], cfg[L.C_SONAR_RANGE],
                      cfg[L.C_HALF_BEAM], cfg[L.C_TOLERANCE], cfg[L.C_MAX_OCC], cfg[L.C_DISCOUNT])
    unlabelled = cfg[L.C_ECHO_MODEL] == ECHO_UNLABELLED
    # unlabelled: a ping without an echo reads the water as free only so far (echo_model.free_reach_m)
    free_model = BeamModel(cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL], cfg[L.C_ECHO_FREE_REACH],
                           cfg[L.C_HALF_BEAM], cfg[L.C_TOLERANCE], cfg[L.C_MAX_OCC], cfg[L.C_DISCOUNT])
    slot = 0
    t_end = t_s + dt_s
    while ax[A_NEXT_PING] < t_end - 1e-12 and slot < noise.shape[1]:
        tp = ax[A_NEXT_PING]
        s_n, s_e, s_yaw = ping_pose(veh.prev, veh.vs, (tp - t_s) / dt_s)
        head = ax[A_HEAD]
        axis = s_yaw + head
        best, best_kind = cast_ping(cfg, env, s_n, s_e, axis, math.cos(axis), math.sin(axis), tp, ping)
        s_n, s_e, s_yaw = ping_pose(pveh.prev, pveh.vs, (tp - t_s) / dt_s)  # registered where it believes
        axis = s_yaw + head
        ax[A_PING_ID] += 1.0  # from 1: a stamp of 0 means no ping yet
        if unlabelled:
            measured, flags, excess = _unlabelled_ping(cfg, veh, grid, grid_ok, ping, (model, free_model), tp,
                                                       s_n, s_e, axis, best, best_kind, noise[k_step, slot],
                                                       uniform[k_step, slot], draws.echo[k_step, slot])
        else:
            measured, flags, excess = _labelled_ping(cfg, veh, grid, grid_ok, ping, model, tp, s_n, s_e,
                                                     axis, best, best_kind, noise[k_step, slot],
                                                     uniform[k_step, slot])
        if records.record_pings:
            record_ping(records.pings, ax, tp, s_n, s_e, s_yaw, head, measured, flags, excess)
        steer_head(cfg, ax, veh.track, s_n, s_e, s_yaw, head)
        ax[A_NEXT_PING] = tp + cfg[L.C_PING_PERIOD]
        slot += 1


@jit_phase
def _decide(k_step, step, cfg, consts, veh, grid, route, rules, draws, pts, n_use, wall, sectors, fuzzy,
            detour):
    """Goal geometry, the detour's carrot where one is planned, the reference speed, and the
    planner's course and speed: ``(course, speed, reference speed)``. The scratch comes as the
    bundles each phase uses (a bundle handed on costs a reference count per array)."""
    task = int(cfg[L.C_TASK])
    kind = int(cfg[L.C_KIND])
    vs, ax = veh.vs, veh.loop
    # the ILOS integral: LOS's own; on a wall, every planner's where the mission asks (the default)
    integral = kind == L.KIND_LOS or (task == L.TASK_WALL and cfg[L.C_WALL_INTEGRAL] > 0.5)
    sigma = cfg[L.C_LOS_SIGMA] if integral else 0.0
    goal = goal_geometry(cfg, step * cfg[L.C_DT], vs[V_N], vs[V_E], wall, route.waypoints, ax[A_WAYPOINT],
                         route.start[0], route.start[1], veh.track, sigma, ax[A_INTEGRAL])
    if cfg[L.C_DETOUR_HALF] > 0.0:
        update_detour(cfg, consts, vs, ax, grid, pts, n_use, detour, route.waypoints, step)
        if ax[A_DETOUR_ON] > 0.5:
            goal = (ax[A_DETOUR_N], ax[A_DETOUR_E], goal[2], goal[3], goal[4], goal[5], goal[6])
    v_ref = reference_speed(cfg, task, veh.track, vs)
    course, speed_cmd = choose_course(cfg, task, kind, veh, sectors, fuzzy, wall, rules, draws, k_step,
                                      goal, route.waypoints, v_ref, sigma, cfg[L.C_DT])
    return course, speed_cmd, v_ref


@jit_phase
def _perceive(step, t_s, cfg, consts, vs, ax, points, count, grid, grid_ok, pts, ws, sectors):
    """The obstacle points the grid still confirms (of the ``count`` buffered ``points``, marks in
    ``grid_ok``) into ``pts``, the followed wall (wall tasks) into ``ws`` and the nearest obstacle per
    sector into ``sectors``: ``(number of usable points, slow for the end of the wall)``."""
    if step % VALIDITY_EVERY_STEPS == 0:
        # the grid's verdict on old points changes slowly: re-check it once a second
        recheck_points(points, count, t_s, cfg, grid.occupied, grid.empty, grid_ok)
    n_use = usable_points(points, count, t_s, cfg[L.C_MAX_AGE], grid_ok, vs[V_N], vs[V_E], pts.north_m,
                          pts.east_m, pts.distance_m)
    ws.wall[W_FOUND] = 0.0
    slow_for_end = False
    if int(cfg[L.C_TASK]) == L.TASK_WALL:
        course_n, course_e = course_over_ground(ax, vs)
        perceive_wall(cfg, vs, ax, grid, pts, n_use, ws, t_s, cfg[L.C_DT], course_n, course_e)
        slow_for_end = wall_end_ahead(cfg, vs, grid, pts, n_use, ws.wall, consts.rounding_speed_mps)
    # the arc round a corner ahead, for which the wall ahead may be left out of the repulsion
    arc_radius_m = 0.0
    if cfg[L.C_WALL_AHEAD_REPELS] < 0.5 and ws.wall[W_FOUND] > 0.5 and ws.wall[W_NEXT] > 0.5:
        arc_radius_m = corner_radius(cfg, ws.wall)
    sector_obstacles(pts.north_m, pts.east_m, pts.distance_m, n_use, vs[V_N], vs[V_E], vs[V_YAW], ws.wall,
                     cfg, arc_radius_m, sectors.distance_m, sectors.north_m, sectors.east_m)
    return n_use, slow_for_end


@jit_phase
def _fly_steps(step0, n_steps, cfg, consts, veh, grid, route, env, current, rules, draws, records, sc):
    """Up to ``n_steps`` steps of one vehicle from global step ``step0``: each the phases in order
    (module docstring). The scratch is taken apart into its bundles once, outside the loop: a named
    tuple handed to a phase is copied whole, and the whole scratch is a few hundred words."""
    dt = cfg[L.C_DT]
    task = int(cfg[L.C_TASK])
    vs, ax, trk, nav = veh.vs, veh.loop, veh.track, veh.nav
    # the planner's view of the vehicle: its navigation estimate in place of the truth
    est = nav[:N_VEHICLE]
    pveh = VehicleRows(est, nav[NV_PREV:NV_PREV + N_VEHICLE], ax, trk, veh.points, veh.point_meta,
                       veh.q_learning, nav)
    ideal = cfg[L.C_NAV_MODEL] == NAV_IDEAL
    pts, grid_ok, ws, sectors, fuzzy, ping, guard, detour = sc
    wall = ws.wall
    for k_step in range(n_steps):
        if ax[A_DONE] > 0.5:
            break
        step = step0 + k_step
        t = step * dt
        c_n, c_e = current_at_vehicle(current, ax, t, vs[V_N], vs[V_E])  # the truth, which moves it
        est_c_n, est_c_e = (c_n, c_e) if ideal else (nav[NV_CUR_N], nav[NV_CUR_E])  # what it corrects for
        n_use, slow_for_end = _perceive(step, t, cfg, consts, est, ax, veh.points, int(veh.point_meta[1]),
                                        grid, grid_ok, pts, ws, sectors)
        course, speed_cmd, v_ref = _decide(k_step, step, cfg, consts, pveh, grid, route, rules, draws, pts,
                                           n_use, wall, sectors, fuzzy, detour)
        # --- guard ---
        if task == L.TASK_TARGET:
            course, speed_cmd = keep_target_in_view(cfg, trk, ax, est, course, speed_cmd, v_ref, est_c_n,
                                                    est_c_e)
        if cfg[L.C_GUARD_CLEARANCE] > 0.0:
            # no turn onto a course that sweeps the bow through an obstacle seen (planner.collision_guard)
            course, speed_cmd = guard_course(est, course, speed_cmd, est_c_n, est_c_e, cfg, pts.north_m,
                                             pts.east_m, pts.distance_m, n_use, cfg[L.C_GUARD_CLEARANCE],
                                             guard.state, guard.samples)
        speed_cmd = wall_speed_limit(cfg, task == L.TASK_WALL, wall, slow_for_end, consts.rounding_speed_mps,
                                     speed_cmd)
        # --- autopilot (it steers by the AHRS: an error of the estimated heading is the vehicle's), move ---
        heading_cmd = heading_for_course(course, speed_cmd, est_c_n, est_c_e)
        heading_error = 0.0 if ideal else wrap_pi(est[V_YAW] - vs[V_YAW])
        move_vehicle(cfg, vs, veh.prev, ax, speed_cmd, heading_cmd - heading_error, c_n, c_e, dt)
        t_end = t + dt
        near_wall = not ideal and dvl_near_wall(cfg, env, vs[V_N], vs[V_E])  # the truth: it is physics
        navigate(cfg, vs, veh.prev, nav, ax, draws.nav_noise[0 if ideal else k_step], t_end, c_n, c_e, dt,
                 near_wall)
        # --- sense, map, perceive: the pings during the step ---
        _sonar_pings(k_step, t, dt, cfg, veh, pveh, grid, env, ping, grid_ok, draws, records)
        if task == L.TASK_TARGET:
            T.predict_track(trk, t_end, cfg[L.C_TRK_Q])
            if cfg[L.C_UNCERTAINTY_FORM] > 0.5:  # eqs 7-8 as printed give Theta_Ur
                T.step_printed_uncertainty(trk, draws.uncertainty[k_step, 0], cfg[L.C_UNCERTAINTY_SIGMA],
                                           cfg[L.C_TRK_REF_RADIUS])
            T.check_timeout(trk, t_end, cfg[L.C_TRK_TIMEOUT])
            if cfg[L.C_ECHO_MODEL] == ECHO_UNLABELLED:
                drop_silent_candidates(trk, t_end, cfg[L.C_TRK_TIMEOUT])
        step_gust(cfg, ax, draws, k_step)
        # --- record, progress ---
        record_step(records.history, step + 1, t_end, vs, ax, trk, (course, speed_cmd, heading_cmd),
                    wall_sensed_m(wall), wall_mode(wall, slow_for_end), c_n, c_e, cfg[L.C_TRK_REF_RADIUS])
        record_navigation(records.history, step + 1, nav, est_c_n, est_c_e, trk)
        update_progress(cfg, task, ax, est, route, t_end, step)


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
def _float_scratch_size(n_points, n_rules, n_rays):
    """Length of the float buffer ``_carve_scratch`` cuts the step's scratch and the vehicle's rows from."""
    return (5 * n_points + 2 * N_WALL + (3 + FIELD_ROWS) * N_SECTORS + 9 + n_rules + 4 * n_rays
            + MAX_RAYS_PER_PING * MAX_RAYS_PER_PING + 5 + 2 * GUARD_SAMPLES + 2 * N_VEHICLE + N_LOOP
            + T.N_TRACK + N_NAV)


@jit
def _carve_scratch(cfg, fs, ints, masses, cells, detour, n_points, n_rules):
    """The step's ``Scratch``, the vehicle's small rows ``(vs, prev, loop, track, nav)`` and
    ``point_meta``, all views of the borrowed buffers ``fs`` (float, ``_float_scratch_size`` long) and
    ``ints`` (int64, ``2 n_points + n_rules + 2``), the grid update's ``masses, cells`` and the detour
    search's ``detour`` buffers."""
    n_rays = int(cfg[L.C_RAYS])
    # the usable points of the step, in buffer order, north and east apart: the per-step loops of
    # perception and the planner read them contiguously, without a validity test per point
    use_n, o = _carve(fs, 0, n_points)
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
    fuzzy_x, o = _carve(fs, o, 9)
    firing, o = _carve(fs, o, n_rules)
    ray_offsets, o = _carve(fs, o, n_rays)
    ray_hits, o = _carve(fs, o, n_rays)
    ray_dirs_flat, o = _carve(fs, o, 2 * n_rays)
    starts_flat, o = _carve(fs, o, MAX_RAYS_PER_PING * MAX_RAYS_PER_PING)
    guard_state, o = _carve(fs, o, 5)
    guard_flat, o = _carve(fs, o, 2 * GUARD_SAMPLES)
    vs, o = _carve(fs, o, N_VEHICLE)
    prev, o = _carve(fs, o, N_VEHICLE)
    loop, o = _carve(fs, o, N_LOOP)
    trk, o = _carve(fs, o, T.N_TRACK)
    nav, o_float = _carve(fs, o, N_NAV)
    fit_member, o = _carve(ints, 0, n_points)
    grid_ok, o = _carve(ints, o, n_points)  # 1: the grid still confirms the point
    choice, o = _carve(ints, o, n_rules)
    point_meta, o = _carve(ints, o, 2)
    if o_float != fs.shape[0] or o != ints.shape[0]:  # no bounds checks in compiled code
        raise ValueError("_carve_scratch: scratch buffers of the wrong size")
    starts = starts_flat.reshape((MAX_RAYS_PER_PING, MAX_RAYS_PER_PING))
    ray_starts(cfg[L.C_HALF_BEAM], cfg[L.C_CELL], starts)
    for k in range(n_rays):
        ray_offsets[k] = 0.0 if n_rays == 1 else cfg[L.C_BEAM_WIDTH] * (k / (n_rays - 1) - 0.5)
    sc = Scratch(UsablePoints(use_n, use_e, use_d), grid_ok,
                 WallScratch(wall, fit_member, ahead_line, front_dist, score),
                 SectorScratch(sect_dist, sect_n, sect_e, field_flat.reshape((FIELD_ROWS, N_SECTORS))),
                 RuleScratch(fuzzy_x, firing, choice),
                 PingScratch(ray_offsets, ray_hits, ray_dirs_flat.reshape((n_rays, 2)), starts,
                             masses.reshape((PING_MASS_ROWS, PING_BLOCK_CELLS)),
                             cells.reshape((2, PING_BLOCK_CELLS))),
                 GuardScratch(guard_state, guard_flat.reshape((2, GUARD_SAMPLES))),
                 DetourScratch(detour[0], detour[1], detour[2], detour[3], detour[4]))
    return sc, (vs, prev, loop, trk, nav), point_meta


@jit
def _step_constants(cfg):
    """``StepConstants`` of the mission: the speed at which the end of a wall can be rounded (the
    standoff's arc at the full yaw rate, but not so slow that a current sets the vehicle off its
    course), and the detour's schedule, reach, and how near a point must come to the straight run
    (within the clearance and two search cells: the search's blocked cells reach half a cell beyond)."""
    rounding_speed = max(cfg[L.C_MAX_YAW_RATE] * cfg[L.C_WALL_DISTANCE],
                         ROUNDING_MIN_SPEED_FRACTION * cfg[L.C_CRUISE])
    return StepConstants(rounding_speed, max(int(round(DETOUR_EVERY_S / cfg[L.C_DT])), 1),
                         REACH_LOOKAHEADS * cfg[L.C_LOOKAHEAD],
                         cfg[L.C_GUARD_CLEARANCE] + 2.0 * plan_cell_m(cfg[L.C_DETOUR_HALF], cfg[L.C_CELL]))


@jit
def _shared_inputs(cfg, route, env, current, scales):
    """The inputs every vehicle reads, borrowed (the caller holds them for the whole call)."""
    return (borrowed(cfg), RouteArrays(borrowed(route.waypoints), borrowed(route.start)),
            Environment(borrowed(env.segments), borrowed(env.seg_meta), borrowed(env.seg_starts),
                        borrowed(env.seg_items), borrowed(env.circles), env.has_target,
                        borrowed(env.target_times_s), borrowed(env.target_positions_m)),
            CurrentArrays(borrowed(current.times_s), borrowed(current.origin_m), current.cell_m,
                          borrowed(current.north_mps), borrowed(current.east_mps)),
            borrowed(scales))


@jit
def _advance_vehicle(b, step0, n_steps, cfg, batch, grid, route, env, current, rules, draws, records):
    """Advance vehicle ``b`` by ``n_steps`` steps from global step ``step0`` (see ``advance``).

    Every array the step hands to a call is borrowed (``planner.jit.borrowed``): an owned one costs
    an atomic add and subtract on its allocation's reference count per call (4.5 % of the loop's
    time, a tenth with the grid update's scratch), and the batch arrays' counts are shared by both
    threads. The step's own arrays are views into buffers owned here until the end (``_hold``); the
    small per-vehicle rows are copied in and out (rows of neighbouring vehicles share cache lines,
    and the two threads fly neighbouring vehicles at the same time).
    """
    n_points = batch.points.shape[1]
    n_rules = rules.centres.shape[1]
    float_own = np.zeros(_float_scratch_size(n_points, n_rules, int(cfg[L.C_RAYS])))
    int_own = np.zeros(2 * n_points + n_rules + 2, dtype=np.int64)
    # the detour search's scratch, only where detours are planned
    detour_cells = DETOUR_SIDE * DETOUR_SIDE if cfg[L.C_DETOUR_HALF] > 0.0 else 1
    blocked_own = np.empty(detour_cells, dtype=np.uint8)
    dcost_own = np.empty(detour_cells)
    dparent_own = np.empty(detour_cells, dtype=np.int64)
    heap_key_own = np.empty(HEAP_PER_CELL * detour_cells)
    heap_item_own = np.empty(HEAP_PER_CELL * detour_cells, dtype=np.int64)
    # fuse_ping's scratch is written before it is read: not zeroed (it is most of the memory)
    block_own = np.empty(PING_MASS_ROWS * PING_BLOCK_CELLS)
    cells_own = np.empty(2 * PING_BLOCK_CELLS, dtype=np.int64)
    detour = (borrowed(blocked_own), borrowed(dcost_own), borrowed(dparent_own), borrowed(heap_key_own),
              borrowed(heap_item_own))
    sc, small, pm = _carve_scratch(cfg, borrowed(float_own), borrowed(int_own), borrowed(block_own),
                                   borrowed(cells_own), detour, n_points, n_rules)
    vs, prev, loop, trk, nav = small
    vs[:] = batch.vehicle[b]
    loop[:] = batch.loop[b]
    trk[:] = batch.track[b]
    nav[:] = batch.nav[b]
    pm[:] = batch.point_meta[b]
    sc.grid_ok[:] = 1
    veh = VehicleRows(vs, prev, loop, trk, borrowed(batch.points[b]), pm, borrowed(batch.q_learning[b]), nav)
    rows = GridRows(borrowed(grid.occupied[b]), borrowed(grid.empty[b]), borrowed(grid.stamp[b]),
                    borrowed(grid.dirty[b]))
    # the random draws: vehicles whose Generators were in one state share one stream's rows
    src = draws.streams[b]  # checked by ``advance``: compiled code checks no index
    own_draws = VehicleDraws(borrowed(draws.noise[src]), borrowed(draws.uniform[src]),
                             borrowed(draws.gust_noise[src]), borrowed(draws.explore[src]),
                             borrowed(draws.nav_noise[src]), borrowed(draws.echo[src]),
                             borrowed(draws.uncertainty[src]))
    cfg, route, env, current, scales = _shared_inputs(cfg, route, env, current, rules.scales)
    own_rules = RuleArrays(borrowed(rules.centres[b]), borrowed(rules.widths[b]),
                           borrowed(rules.consequents[b]), scales)
    own_records = VehicleRecords(borrowed(records.history[b]), borrowed(records.pings[b]),
                                 records.record_pings)
    consts = _step_constants(cfg)
    _fly_steps(step0, n_steps, cfg, consts, veh, rows, route, env, current, own_rules, own_draws, own_records,
               sc)
    batch.vehicle[b, :] = vs
    batch.loop[b, :] = loop
    batch.track[b, :] = trk
    batch.nav[b, :] = nav
    batch.point_meta[b, :] = pm
    _hold(float_own, int_own, block_own, cells_own, blocked_own, dcost_own, dparent_own, heap_key_own,
          heap_item_own)


@jit
def advance_serial(step0, n_steps, cfg, batch, grid, route, env, current, rules, draws, records):
    """``advance`` one vehicle after the other (no thread pool: compiles faster for a single run)."""
    for b in range(batch.vehicle.shape[0]):
        _advance_vehicle(b, step0, n_steps, cfg, batch, grid, route, env, current, rules, draws, records)


@jit_parallel
def advance_parallel(n_workers, step0, n_steps, cfg, batch, grid, route, env, current, rules, draws, records):
    """``advance`` with the vehicles spread over ``n_workers`` threads (at most one per vehicle):
    one loop iteration per thread, each taking the next vehicle nobody has taken until none is left
    (``claim_next``), so a thread whose vehicles were quick (finished, flew fewer steps) or whose
    core was slower flies more or fewer of them. Vehicles are independent: a result does not
    depend on the thread that flew it."""
    n_vehicles = batch.vehicle.shape[0]
    next_vehicle = np.empty(1, dtype=np.int64)
    next_vehicle[0] = 0
    for _ in prange(n_workers):
        b = claim_next(next_vehicle)
        while b < n_vehicles:
            _advance_vehicle(b, step0, n_steps, cfg, batch, grid, route, env, current, rules, draws, records)
            b = claim_next(next_vehicle)


def advance(step0, n_steps, cfg, batch, grid, route, env, current, rules, draws, records) -> None:
    """Advance every vehicle ``n_steps`` steps from global step ``step0``.

    ``batch`` (``BatchState``), ``grid`` (``BatchGrid``), ``records`` (``Records``) are written;
    ``route``, ``env``, ``current``, ``rules``, ``draws`` (``planner.state``'s bundles) are read.
    ``draws.noise``/``uniform`` are ``(S, n_steps, P)`` per ping slot, ``gust_noise`` ``(S, n_steps, 2)``
    and ``explore`` ``(S, n_steps or 1, E)``, one row per random stream; ``draws.streams (B,)`` int
    gives each vehicle's row (vehicles whose Generators were in one state share one:
    ``planner.simulator``); history rows ``step0 + 1 ... step0 + n_steps`` are written (row 0 is the
    initial state); ``grid.dirty (B, TI, TJ)`` marks the grid tiles written
    (``planner.occupancy_grid.update_ping``). A batch of one runs serially, larger ones in parallel;
    the results are the same (vehicles are independent).
    """
    streams = draws.streams
    rows = min(a.shape[0] for a in (draws.noise, draws.uniform, draws.gust_noise, draws.explore,
                                    draws.nav_noise, draws.echo, draws.uncertainty))
    n_vehicles = batch.vehicle.shape[0]
    if streams.shape != (n_vehicles,) or not 0 <= streams.min() <= streams.max() < rows:
        raise ValueError("advance: streams must give each vehicle a row of the drawn blocks")
    args = (step0, n_steps, cfg, batch, grid, route, env, current, rules, draws, records)
    if n_vehicles == 1:
        advance_serial(*args)
    else:
        advance_parallel(min(numba.get_num_threads(), n_vehicles), *args)

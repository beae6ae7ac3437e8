"""Decide: the course and speed commanded each step, by the mission's planner kind.

``reference_speed`` is the speed the task asks for (cruise; behind a tracked target, the range
controller's). ``choose_course`` then steers by line-of-sight (ILOS on route legs), straight at the
goal geometry's carrot (``carrot``: the baseline that shows what the rules add, see
``carrot_course``) or by the local planner's APF/fuzzy decision (eqs 5-13,
``planner.local_planner.decide``), learning on the way with
fuzzy Q-learning where the mission asks (eqs 21-25). ``keep_target_in_view`` turns the command into a
water speed through the current and keeps a target inside a sector sonar's view.
"""

from __future__ import annotations

import math

from planner import config_layout as L
from planner import target_tracker as T
from planner.jit import jit, jit_phase
from planner.local_planner import (
    TARGET_SECTOR_SHARE,
    bearing_ahead,
    decide,
    fire,
    keep_in_sector,
    step_reward,
    water_speed_for_ground_speed,
)
from planner.perception import W_NEXT
from planner.q_learning import choose_candidates, td_update
from planner.state import A_INTEGRAL, A_VG_E, A_VG_N, NV_CUR_E, NV_CUR_N, V_E, V_N, V_RATE, V_SPEED, V_YAW

__all__ = ["reference_speed", "choose_course", "los_course", "carrot_course", "keep_target_in_view",
           "SEARCH_SPEED_FRACTION"]

# looking for a target not yet acquired, or lost: at least this share of the cruise speed
SEARCH_SPEED_FRACTION = 0.5
# the field planners' and the carrot's ILOS integral on a wall shifts the reference line by at most
# this share of the room between the standoff and the safety radius (0.375 m at the canal example's
# 4 m and 1.5 m; LOS's own bound, planner.los, still applies). At a quarter, a seed of the 2.5 m
# standoff's corner in tests/planner/test_generality.py touched the bank after it; at this share 1
# of 16 seeds there touches, as many as without the integral
WALL_INTEGRAL_SHARE = 0.15


@jit
def reference_speed(cfg, task, trk, vs):
    """The speed the task asks for: cruise, or, following a target, the range controller's."""
    v_ref = cfg[L.C_CRUISE]
    if task != L.TASK_TARGET:
        return v_ref
    if trk[T.T_STATUS] == T.STATUS_NONE:
        return SEARCH_SPEED_FRACTION * cfg[L.C_CRUISE]
    rng_t = math.hypot(trk[T.T_N] - vs[V_N], trk[T.T_E] - vs[V_E])
    v_t = math.hypot(trk[T.T_VN], trk[T.T_VE])
    v_ref = v_t + cfg[L.C_RANGE_GAIN] * (rng_t - cfg[L.C_FOLLOW_DISTANCE])
    if trk[T.T_STATUS] == T.STATUS_LOST:
        # search: never park beside an estimate where nothing is seen
        v_ref = max(v_ref, SEARCH_SPEED_FRACTION * cfg[L.C_CRUISE])
    elif not T.velocity_known(trk):
        # a new track's velocity is the prior's 0 until the beam's next pass, and its estimate
        # stands still meanwhile: close in as if the target kept the vehicle's own speed (no range
        # rate), not as if it were still (stopping short of an estimate the vehicle is drawing
        # level with)
        v_ref = vs[V_SPEED] + cfg[L.C_RANGE_GAIN] * (rng_t - cfg[L.C_FOLLOW_DISTANCE])
    return min(max(v_ref, 0.0), cfg[L.C_MAX_SPEED])


@jit_phase
def los_course(cfg, task, vs, loop, goal, v_ref, sigma, dt_s):
    """Line-of-sight guidance: the course at the aim point, the integral of ILOS updated on a route
    leg (``loop[A_INTEGRAL]``)."""
    goal_n, goal_e, tgt_n, tgt_e, tgt_w, cross, has_path = goal
    aim_n = tgt_n if task == L.TASK_TARGET and tgt_w > 0.0 else goal_n
    aim_e = tgt_e if task == L.TASK_TARGET and tgt_w > 0.0 else goal_e
    course = math.atan2(aim_e - vs[V_E], aim_n - vs[V_N])
    integrate_cross_track(cfg, loop, cross, has_path, sigma, dt_s)
    return course, v_ref


@jit
def integrate_cross_track(cfg, loop, cross_m, has_path, sigma, dt_s):
    """ILOS's integral of the cross-track error (``LosParams``; Borhaug, Pavlov & Pettersen 2008):
    ``d y_int / dt = Delta y_e / ((y_e + sigma y_int)^2 + Delta^2)``, bounded, in ``loop[A_INTEGRAL]``;
    only on a path (a wall's offset line, a route leg) and with ``sigma > 0``."""
    if has_path and sigma > 0.0:
        look = cfg[L.C_LOOKAHEAD]
        shifted = cross_m + sigma * loop[A_INTEGRAL]
        loop[A_INTEGRAL] += dt_s * look * cross_m / (shifted * shifted + look * look)
        lim = cfg[L.C_LOS_LIMIT]
        loop[A_INTEGRAL] = min(max(loop[A_INTEGRAL], -lim), lim)


@jit
def carrot_course(pos_n, pos_e, yaw_rad, goal, v_ref):
    """The ``carrot`` baseline: course straight at the goal geometry's carrot (the point on the
    wall's offset line ``lookahead`` ahead, the leg's carrot, the target's lead station point), at
    the reference speed: what the fuzzy planner's rules start from, without them and without the
    potential field (on a wall, shifted by the same ILOS integral as theirs,
    ``LosParams.every_planner_on_wall``). Where the carrot is the vehicle itself (on a still
    target), at the target's estimate; where that is too, the heading held."""
    goal_n, goal_e, tgt_n, tgt_e, tgt_w, _cross, _has_path = goal
    if math.hypot(goal_n - pos_n, goal_e - pos_e) > 1e-6:
        return math.atan2(goal_e - pos_e, goal_n - pos_n), v_ref
    if tgt_w > 0.0 and math.hypot(tgt_n - pos_n, tgt_e - pos_e) > 1e-6:
        return math.atan2(tgt_e - pos_e, tgt_n - pos_n), v_ref
    return yaw_rad, v_ref


@jit_phase
def choose_course(cfg, task, kind, veh, sectors, fuzzy, wall, rules, draws, k_step, goal, waypoints, v_ref,
                  sigma, dt_s):
    """Course (rad) and speed (m/s) commanded by the planner ``kind`` toward ``goal`` (the tuple of
    ``planner.local_planner.goal_geometry``) given the obstacles per sector (``SectorScratch``) and
    the ``wall`` estimate; ``rules`` this vehicle's rule base (``RuleArrays``), ``fuzzy`` the
    decider's scratch (``RuleScratch``), ``draws.explore[k_step]`` the step's exploration draws."""
    vs = veh.vs
    if kind == L.KIND_LOS:
        return los_course(cfg, task, vs, veh.loop, goal, v_ref, sigma, dt_s)
    goal_n, goal_e, tgt_n, tgt_e, tgt_w, cross, has_path = goal
    # the integral (sigma 0: not integrated for this planner) shifted the carrot; held while a
    # corner is rounded, where the error is the arc's, not a steady offset (anti-windup)
    integrate_cross_track(cfg, veh.loop, cross, has_path and wall[W_NEXT] < 0.5, sigma, dt_s)
    if sigma > 0.0:
        # nor may it move the wall's reference line into the safety margin: its shift at most
        # WALL_INTEGRAL_SHARE of the room between the standoff and the safety radius
        lim = WALL_INTEGRAL_SHARE * max(cfg[L.C_WALL_DISTANCE] - cfg[L.C_SAFETY], 0.0) / sigma
        veh.loop[A_INTEGRAL] = min(max(veh.loop[A_INTEGRAL], -lim), lim)
    if kind == L.KIND_CARROT:
        return carrot_course(vs[V_N], vs[V_E], vs[V_YAW], goal, v_ref)
    pos_n = vs[V_N]
    pos_e = vs[V_E]
    if task == L.TASK_TARGET:
        task_distance = abs(math.hypot(tgt_n - pos_n, tgt_e - pos_e) - cfg[L.C_FOLLOW_DISTANCE])
    else:
        task_distance = math.hypot(waypoints[-1, 0] - pos_n, waypoints[-1, 1] - pos_e)
    if kind == L.KIND_FUZZY:
        # the ninth input: the speed through the water, or the current's speed the vehicle estimates
        speed_input = vs[V_SPEED] if cfg[L.C_SPEED_INPUT] < 0.5 else math.hypot(veh.nav[NV_CUR_N],
                                                                                  veh.nav[NV_CUR_E])
        fire(cfg, speed_input, task_distance, sectors.distance_m, fuzzy.inputs, fuzzy.firing, rules.centres,
             rules.widths)
        if cfg[L.C_QL_ENABLED] > 0.5:
            # fuzzy Q-learning (eqs 21-25): learn from the step just flown, then choose
            reward = step_reward(cfg, task, wall, cross, tgt_n - pos_n, tgt_e - pos_e, tgt_w, vs[V_RATE])
            td_update(veh.q_learning, fuzzy.firing, reward, cfg[L.C_QL_GAMMA], cfg[L.C_QL_STEP])
            choose_candidates(veh.q_learning, fuzzy.firing, cfg[L.C_QL_EPSILON], draws.explore[k_step],
                              fuzzy.choice)
    return decide(cfg, (pos_n, pos_e, vs[V_YAW]), vs[V_SPEED], (goal_n, goal_e, tgt_n, tgt_e, tgt_w), sectors,
                  fuzzy.firing, rules.consequents, fuzzy.choice, rules.scales, v_ref)


@jit
def keep_target_in_view(cfg, trk, loop, vs, course_rad, speed_cmd_mps, v_ref, current_n, current_e):
    """Following a tracked target: the water speed that makes the commanded ground speed through the
    current (or stop and drift when too close), and a course that keeps the target inside a sector
    sonar's view. Returns ``(course, speed)``."""
    if trk[T.T_STATUS] == T.STATUS_NONE:
        return course_rad, speed_cmd_mps
    if v_ref > 0.0:
        speed_cmd_mps = water_speed_for_ground_speed(course_rad, speed_cmd_mps, current_n, current_e,
                                                     cfg[L.C_MAX_SPEED])
    else:
        # too close to a target that is not drawing away: stop and drift (the vehicle cannot back
        # off; stemming the current along a course at the target would close in on it)
        speed_cmd_mps = 0.0
    if cfg[L.C_FULL_CIRCLE] < 0.5:
        # a sector sonar sees the target only so far off the bow: crabbing into a cross current, or
        # turning after a target that turns, must not take the bow away from it (by the time the bow
        # has followed the heading: the heading loop's time constant)
        bearing = bearing_ahead(trk[T.T_N] - vs[V_N], trk[T.T_E] - vs[V_E], trk[T.T_VN] - loop[A_VG_N],
                                trk[T.T_VE] - loop[A_VG_E], 1.0 / cfg[L.C_HEADING_GAIN])
        course_rad = keep_in_sector(course_rad, speed_cmd_mps, current_n, current_e, bearing,
                                    TARGET_SECTOR_SHARE * cfg[L.C_HALF_SECTOR])
    return course_rad, speed_cmd_mps

"""The task's progress after each step: waypoints reached, and the end of the episode."""

from __future__ import annotations

import math

from planner import config_layout as L
from planner.jit import jit, jit_phase
from planner.local_planner import leg_start
from planner.state import A_DONE, A_DONE_STEP, A_INTEGRAL, A_WAYPOINT, V_E, V_N

__all__ = ["waypoint_reached", "update_progress", "GOAL_ARRIVAL_SHARE"]

# a route ends within this share of the goal's tolerance (or past the goal, square to the last leg):
# at the goal, leaving the rest of the tolerance to the navigation's error
GOAL_ARRIVAL_SHARE = 0.2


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


@jit_phase
def update_progress(cfg, task, loop, vs, route, t_end_s, step):
    """After step ``step`` (ending at ``t_end_s``): the next waypoint of a route once this one is
    reached; the episode over at the goal (route and wall tasks) or the end of the target's track."""
    if task == L.TASK_TARGET:
        if t_end_s >= cfg[L.C_TARGET_END]:
            loop[A_DONE] = 1.0
    else:
        waypoints = route.waypoints
        n_wp = waypoints.shape[0]
        idx = int(loop[A_WAYPOINT])
        if task == L.TASK_WAYPOINTS and idx < n_wp - 1:
            if waypoint_reached(waypoints, idx, route.start[0], route.start[1], vs[V_N], vs[V_E],
                                cfg[L.C_WAYPOINT_ACCEPT]):
                loop[A_WAYPOINT] = idx + 1.0
                loop[A_INTEGRAL] = 0.0
        else:
            to_goal = math.hypot(waypoints[n_wp - 1, 0] - vs[V_N], waypoints[n_wp - 1, 1] - vs[V_E])
            # the vehicle heads for the goal itself, not the edge of its tolerance circle, so that the
            # navigation's error has the rest of the tolerance to spend: it stops within
            # GOAL_ARRIVAL_SHARE of the tolerance (a fifth), or once past the line through the goal
            # square to the last leg (it cannot always turn inside). Following a wall it passes beside
            # the goal rather than through it (the goal lies where it believes, the wall where it
            # senses), so the line counts farther out, within the capture radius
            reach_m = cfg[L.C_GOAL_CAPTURE] if task == L.TASK_WALL else cfg[L.C_GOAL_TOL]
            arrive_m = GOAL_ARRIVAL_SHARE * cfg[L.C_GOAL_TOL]
            if to_goal <= reach_m and waypoint_reached(waypoints, n_wp - 1, route.start[0], route.start[1],
                                                       vs[V_N], vs[V_E], arrive_m):
                loop[A_DONE] = 1.0
    if loop[A_DONE] > 0.5:
        loop[A_DONE_STEP] = step + 1.0

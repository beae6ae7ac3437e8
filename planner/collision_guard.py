"""The collision guard: a commanded course is flown only if the turn onto it, and a run beyond,
keep clear of the obstacles the sonar has seen (the executive of SPEC 4, between decider and autopilot).

The fuzzy and APF deciders see obstacles through the nearest point per 30-degree sector, and their
course can swing across the bow from one step to the next: the field's tangential part turns to the
goal's side of the nearest point, and that side flips as the vehicle passes the goal's line. The
autopilot then turns the short way onto the new course, also when that turn sweeps the bow
through the obstacle it was avoiding (the shipped cluttered transit drove into its reef that way).

The guard rolls the vehicle model out (``planner.vehicle.step_vehicle`` under the executive's crab
angle, the DVL current held) onto the commanded course, through the turn and one turning diameter
beyond it. If the path comes within ``clearance_m`` of a usable obstacle point (or, already nearer
than that, any nearer than the vehicle is now), the guard tries courses ever further from the
command, ``CANDIDATE_STEP_RAD`` apart, the side nearer the bow first (a course more than half a turn
round is reached by turning the other way), and flies the first that keeps clear. If none does, it
flies the one that keeps the most clearance, at ``CRAWL_SPEED_FRACTION`` of the cruise speed
(slower turns tighter). Wall following does without it: its reference is the standoff from the
wall itself. LOS does without it: the baseline without obstacle avoidance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner import config_layout as L
from planner.angles import wrap_pi
from planner.errors import PlannerError
from planner.jit import jit
from planner.local_planner import heading_for_course
from planner.vehicle import step_vehicle

__all__ = ["GuardParams", "rollout_horizon_s", "rollout_clearance", "guard_course", "CANDIDATE_STEP_RAD",
           "CRAWL_SPEED_FRACTION", "MAX_SAMPLES", "CLEARANCE_SAFETY_RADII"]

# candidate courses either side of the command, this far apart (the last one is half a turn round)
CANDIDATE_STEP_RAD = math.radians(10.0)
# no safe course: the one with the most clearance, at this share of the cruise speed
CRAWL_SPEED_FRACTION = 0.3
# the rollout: steps of about this long (1.5 m at the cruise speed: a point 3 m off the path midway
# between two samples is judged 3.09 m off), at most this many, over at most this long
ROLLOUT_STEP_S = 1.0
MAX_SAMPLES = 96
MAX_HORIZON_S = 48.0
# already nearer than the clearance: a course may bring the vehicle no nearer than this less than now
NEARER_SLACK_M = 0.2
# the default clearance, in safety radii
CLEARANCE_SAFETY_RADII = 2.0


@dataclass(frozen=True)
class GuardParams:
    """Switch and clearance of the collision guard; ``clearance_m`` None: twice the vehicle's
    safety radius. ``detour``: on route tasks, also re-plan the carrot round obstacles seen across
    the leg (``planner.detour``, at the same clearance)."""

    enabled: bool = True
    clearance_m: float | None = None
    detour: bool = True  # with the guard, on route tasks: detours round what is seen (planner.detour)

    def __post_init__(self) -> None:
        if self.clearance_m is not None and not self.clearance_m > 0.0:
            raise PlannerError("planner.guard.clearance_m must be > 0")

    def clearance_for(self, safety_radius_m: float) -> float:
        """The clearance the guard keeps for a vehicle of ``safety_radius_m``."""
        if self.clearance_m is not None:
            return self.clearance_m
        return CLEARANCE_SAFETY_RADII * safety_radius_m


@jit
def rollout_horizon_s(cfg, yaw_rad, course_rad):
    """How long the rollout onto ``course_rad`` from ``yaw_rad`` runs: the turn at the maximum yaw
    rate plus two yaw time constants, then one turning diameter (``2 / r_max`` at any speed)."""
    r_max = cfg[L.C_MAX_YAW_RATE]
    turn_s = abs(wrap_pi(course_rad - yaw_rad)) / r_max + 2.0 * cfg[L.C_YAW_TAU]
    return min(turn_s + 2.0 / r_max, MAX_HORIZON_S)


@jit
def rollout_clearance(vs, course_rad, speed_cmd_mps, current_n, current_e, cfg, pts_n, pts_e, n_pts,
                      stop_below_m, state, samples):
    """Smallest distance (m) from the path the vehicle ``vs (5,)`` flies onto ``course_rad`` (the
    turn, then one turning diameter at its speed) to the points ``pts_n, pts_e (n_pts,)``, if
    below ``stop_below_m`` (the search stops at the first such distance); otherwise some distance
    no smaller than ``stop_below_m`` (the exact one where that is 0). ``state (5,)``, ``samples (2,
    MAX_SAMPLES)``: scratch. ``inf`` without points."""
    r_max = cfg[L.C_MAX_YAW_RATE]
    horizon_s = rollout_horizon_s(cfg, vs[2], course_rad)
    n_samples = min(int(math.ceil(horizon_s / ROLLOUT_STEP_S)), MAX_SAMPLES)
    dt_s = horizon_s / n_samples
    heading = heading_for_course(course_rad, speed_cmd_mps, current_n, current_e)
    for q in range(5):
        state[q] = vs[q]
    lo_n = hi_n = vs[0]
    lo_e = hi_e = vs[1]
    for k in range(n_samples):
        step_vehicle(state, speed_cmd_mps, heading, current_n, current_e, cfg[L.C_MAX_SPEED], r_max,
                     cfg[L.C_SPEED_TAU], cfg[L.C_YAW_TAU], cfg[L.C_HEADING_GAIN], dt_s)
        samples[0, k] = state[0]
        samples[1, k] = state[1]
        lo_n = min(lo_n, state[0])
        hi_n = max(hi_n, state[0])
        lo_e = min(lo_e, state[1])
        hi_e = max(hi_e, state[1])
    best2 = math.inf
    stop2 = stop_below_m * stop_below_m
    for p in range(n_pts):
        pn = pts_n[p]
        pe = pts_e[p]
        # a point further than that from the path's bounding box is no nearer than it to the path
        reach = stop_below_m if stop_below_m > 0.0 else min(math.sqrt(best2), 1e6)
        if pn < lo_n - reach or pn > hi_n + reach or pe < lo_e - reach or pe > hi_e + reach:
            continue
        for k in range(n_samples):
            dn = samples[0, k] - pn
            de = samples[1, k] - pe
            d2 = dn * dn + de * de
            if d2 < best2:
                best2 = d2
        if best2 < stop2:
            break
    return math.sqrt(best2)


@jit
def guard_course(vs, course_rad, speed_cmd_mps, current_n, current_e, cfg, pts_n, pts_e, pts_d, n_pts,
                 clearance_m, state, samples):
    """The course and speed the guard lets the vehicle ``vs (5,)`` fly for the decider's command
    (see the module docstring); the points ``pts_n, pts_e (n_pts,)``, ``pts_d`` their distances from
    the vehicle. Returns ``(course_rad, speed_mps)``; the command itself where it keeps clear."""
    if n_pts == 0:
        return course_rad, speed_cmd_mps
    d_now = math.inf
    for p in range(n_pts):
        d_now = min(d_now, pts_d[p])
    floor_m = max(min(clearance_m, d_now - NEARER_SLACK_M), 0.0)
    # nothing within the rollout's reach (its fastest ground speed for its time): the command stands
    fastest = max(vs[3], min(speed_cmd_mps, cfg[L.C_MAX_SPEED])) + math.hypot(current_n, current_e)
    if d_now > fastest * rollout_horizon_s(cfg, vs[2], course_rad) + floor_m:
        return course_rad, speed_cmd_mps
    if rollout_clearance(vs, course_rad, speed_cmd_mps, current_n, current_e, cfg, pts_n, pts_e, n_pts,
                         floor_m, state, samples) >= floor_m:
        return course_rad, speed_cmd_mps
    n_side = int(round(math.pi / CANDIDATE_STEP_RAD))
    for k in range(1, n_side + 1):
        first = course_rad + k * CANDIDATE_STEP_RAD
        second = course_rad - k * CANDIDATE_STEP_RAD
        # the side nearer the bow first: the shorter turn
        if abs(wrap_pi(second - vs[2])) < abs(wrap_pi(first - vs[2])):
            first, second = second, first
        if rollout_clearance(vs, first, speed_cmd_mps, current_n, current_e, cfg, pts_n, pts_e, n_pts,
                             floor_m, state, samples) >= floor_m:
            return wrap_pi(first), speed_cmd_mps
        # half a turn round is one course, not two
        if k < n_side and rollout_clearance(vs, second, speed_cmd_mps, current_n, current_e, cfg, pts_n,
                                            pts_e, n_pts, floor_m, state, samples) >= floor_m:
            return wrap_pi(second), speed_cmd_mps
    # nothing keeps clear: the most clearance, slowly
    crawl = min(speed_cmd_mps, CRAWL_SPEED_FRACTION * cfg[L.C_CRUISE])
    best = course_rad
    best_m = -1.0
    for k in range(2 * n_side):
        cand = course_rad + k * CANDIDATE_STEP_RAD
        d = rollout_clearance(vs, cand, crawl, current_n, current_e, cfg, pts_n, pts_e, n_pts, 0.0, state,
                              samples)
        if d > best_m:
            best_m = d
            best = cand
    return wrap_pi(best), crawl

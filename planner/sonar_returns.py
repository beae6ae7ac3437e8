"""Sense: what one ping of the simulated sonar returns from the world (SPEC 4.1).

The ping is registered with the pose at its own time (between the poses before and after the step);
its beam is sampled by rays (``Scratch.ray_offsets`` across the beam width), each cast against the
wall segments, the circle obstacles where they are at that time and the target; the nearest hit
within range is the echo, with Gaussian range noise, unless the ping drops out. With labelled echoes
the planner is told whether the echo came from the target; unlabelled ones
(``planner.echo_model``) carry range and intensity only, and may be false.
"""

from __future__ import annotations

import math

import numpy as np

from planner import config_layout as L
from planner.angles import wrap_pi
from planner.echo_model import HIT_CLUTTER, HIT_NONE, HIT_OBSTACLE, HIT_TARGET, HIT_WALL, strongest_echo
from planner.geometry import candidate_range, ray_circle, ray_segment_hit
from planner.jit import jit, jit_phase
from planner.state import PING_DROPOUT, PING_FALSE, PING_NO_RETURN, PING_TARGET, V_E, V_N, V_YAW

__all__ = ["target_position", "cast_beam", "ping_pose", "cast_ping", "ping_echo", "unlabelled_echo"]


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


@jit_phase
def _nearest_segment_hits(o_n, o_e, dirs, n_rays, env, hits):
    """``hits (R,)``: each ray's first hit on the wall segments (inf: none). A ray's hit is
    ``ray_segment``'s, with the terms that do not depend on the ray (the segment relative to the
    sensor) computed once per segment."""
    for k in range(n_rays):
        hits[k] = math.inf
    segments = env.segments
    first, last, use_items = candidate_range(env.seg_meta, env.seg_starts, segments.shape[0], o_n, o_e)
    for q in range(first, last):
        s = np.uint64(env.seg_items[q] if use_items else q)  # unsigned: no negative-index fix-up per read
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


@jit
def cast_beam(o_n, o_e, dirs, n_rays, t_s, max_range_m, env, tgt_n, tgt_e, tgt_radius_m, hits):
    """First hit of the beam's rays ``dirs (R, 2)`` (unit north, east; ``n_rays`` of them), the
    nearest over the rays (the first ray of equal ones): ``(range, what it hit)`` (``HIT_*`` of
    ``planner.echo_model``); range ``inf`` (``HIT_NONE``) if nothing within reach. ``hits (R,)``
    scratch."""
    _nearest_segment_hits(o_n, o_e, dirs, n_rays, env, hits)
    circles = env.circles
    best = math.inf
    best_kind = HIT_NONE
    for k in range(n_rays):
        d_n = dirs[k, 0]
        d_e = dirs[k, 1]
        ray_best = hits[k]
        kind = HIT_WALL
        for c in range(circles.shape[0]):
            if t_s < circles[c, 5] or t_s >= circles[c, 6]:
                continue  # not there yet, or moved away (a mission's timed changes)
            c_n = circles[c, 0] + circles[c, 3] * t_s
            c_e = circles[c, 1] + circles[c, 4] * t_s
            t = ray_circle(o_n, o_e, d_n, d_e, c_n, c_e, circles[c, 2])
            if t < ray_best:
                ray_best = t
                kind = HIT_OBSTACLE
        if env.has_target:
            t = ray_circle(o_n, o_e, d_n, d_e, tgt_n, tgt_e, tgt_radius_m)
            if t < ray_best:
                ray_best = t
                kind = HIT_TARGET
        if ray_best > max_range_m:
            ray_best = math.inf
            kind = HIT_NONE
        if ray_best < best:
            best = ray_best
            best_kind = kind
    return best, best_kind


@jit
def ping_pose(prev, vs, frac):
    """The sensor's pose a fraction ``frac`` through the step from vehicle state ``prev`` to ``vs``."""
    s_n = prev[V_N] + frac * (vs[V_N] - prev[V_N])
    s_e = prev[V_E] + frac * (vs[V_E] - prev[V_E])
    s_yaw = wrap_pi(prev[V_YAW] + frac * wrap_pi(vs[V_YAW] - prev[V_YAW]))
    return s_n, s_e, s_yaw


@jit_phase
def cast_ping(cfg, env, s_n, s_e, axis_rad, axis_n, axis_e, t_s, ping):
    """The noiseless echo of a ping along ``axis_rad`` (unit ``axis_n, axis_e``) from ``(s_n, s_e)``
    at ``t_s``: ``(range, what it hit)`` as ``cast_beam``; ``ping.ray_dirs``, ``ping.ray_hits`` scratch
    (``PingScratch``)."""
    tgt_n = 0.0
    tgt_e = 0.0
    if env.has_target:
        tgt_n, tgt_e = target_position(env.target_times_s, env.target_positions_m, t_s)
    ray_offsets = ping.ray_offsets
    ray_dirs = ping.ray_dirs
    n_rays = ray_offsets.shape[0]
    for k in range(n_rays):
        if ray_offsets[k] == 0.0:
            ray_dirs[k, 0] = axis_n
            ray_dirs[k, 1] = axis_e
        else:
            ang = axis_rad + ray_offsets[k]
            ray_dirs[k, 0] = math.cos(ang)
            ray_dirs[k, 1] = math.sin(ang)
    return cast_beam(s_n, s_e, ray_dirs, n_rays, t_s, cfg[L.C_SONAR_RANGE], env, tgt_n, tgt_e,
                     cfg[L.C_TARGET_RADIUS], ping.ray_hits)


@jit
def ping_echo(cfg, best_m, is_target, noise_value, uniform_value):
    """What the sonar reports of a nearest hit ``best_m`` (inf: none; ``is_target``: on the target):
    ``(measured range (nan: none), flags, dropped out)``, with Gaussian range noise ``noise_value``
    (a standard normal draw) and a dropout when ``uniform_value`` (uniform in [0, 1)) falls below
    the dropout probability."""
    if uniform_value < cfg[L.C_DROPOUT]:
        return math.nan, PING_DROPOUT, True
    if best_m < math.inf:
        measured = min(max(best_m + cfg[L.C_RANGE_NOISE] * noise_value, 0.0), cfg[L.C_SONAR_RANGE])
        return measured, PING_TARGET if is_target else 0.0, False
    return math.nan, PING_NO_RETURN, False


@jit
def unlabelled_echo(cfg, best_m, hit_kind, noise_value, uniform_value, echo_draws):
    """What a sonar without labels reports of a nearest hit ``best_m`` on ``hit_kind``: the
    strongest detected echo (``planner.echo_model.strongest_echo``, ``echo_draws`` its uniform
    draws) with range noise and dropouts as ``ping_echo``: ``(measured range (nan: none), excess dB,
    flags, dropped out, what it came from)``. The flags are the truth, for the records and the
    viewer: the planner reads the range and the excess only."""
    if uniform_value < cfg[L.C_DROPOUT]:
        return math.nan, math.nan, PING_DROPOUT, True, HIT_NONE
    range_m, excess, kind = strongest_echo(cfg, best_m, hit_kind, echo_draws)
    if range_m < math.inf:
        measured = min(max(range_m + cfg[L.C_RANGE_NOISE] * noise_value, 0.0), cfg[L.C_SONAR_RANGE])
        flags = PING_TARGET if kind == HIT_TARGET else (PING_FALSE if kind >= HIT_CLUTTER else 0.0)
        return measured, excess, flags, False, kind
    return math.nan, math.nan, PING_NO_RETURN, False, HIT_NONE

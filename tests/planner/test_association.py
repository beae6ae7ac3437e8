"""Finding the target among unlabelled echoes (``planner.association``), scored against the
simulator's truth: which object each echo came from."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from planner import association as A
from planner import config_layout as L
from planner import target_tracker as T
from planner.echo_model import EchoParams
from planner.echoes import confirm_echo
from planner.run_metrics import compute_metrics
from planner.simulator import simulate
from planner.state import (
    H_E,
    H_N,
    H_NAV_E,
    H_NAV_N,
    H_T,
    H_TGT_E,
    H_TGT_N,
    H_TRACK,
    H_TRACK_SOURCE,
    N_LOOP,
    GridRows,
    VehicleRows,
)
from planner.world import TargetTrack, build_world
from tests.planner.target_cases import crossing_scenario, curving_track, target_scenario

SEEDS = range(6)


def _unlabelled(scenario, **echo):
    echo_params = EchoParams(model="unlabelled", **echo)
    return dataclasses.replace(scenario, sonar=dataclasses.replace(scenario.sonar, echo=echo_params))


def _crossing(miss_m, **echo):
    """The scripted crossing (see the first test), without the collision guard: the guard takes a
    boat's trail of echoes for still obstacles and swerves along it (docs/RESULTS.md, "Obstacles";
    bench/crossing_traffic.py), which labelled echoes suffer alike; here only the association is
    under test."""
    times, positions = curving_track(1.0, 160.0, [])
    crossing = crossing_scenario(times, positions, meet_s=80.0, miss_m=miss_m, boat_speed_mps=1.0)
    scenario = _unlabelled(crossing, **echo)
    guard = dataclasses.replace(scenario.planner.guard, enabled=False)
    return dataclasses.replace(scenario, planner=dataclasses.replace(scenario.planner, guard=guard))


def _fly(scenario):
    result = simulate(scenario, rngs=[np.random.default_rng(100 + s) for s in SEEDS], record_pings=False)
    return result, [compute_metrics(result, b) for b in range(len(SEEDS))]


def test_a_boat_crossing_just_ahead_of_the_target_does_not_take_the_track():
    """Scripted crossing: the target runs north at 1 m/s; at 80 s a boat (radius 2 m, 0 dB against
    the target's -15 dB) crosses its track at right angles 3.5 m ahead of it, their echoes a metre
    or two apart. The followed track stays on the target through it (by the simulator's truth) on
    all but at most one of 24 seeds, and where it strays to the boat it comes back to the target
    within 10 s, its band above 0.875 (20 s of the 160 away or closing back in), every other seed's
    above 0.9. (One of 24 strays, dead-reckoned as with ideal navigation, seed 101, 109 or 113 as
    the planner changes: the boat's near side, 2.7 m ahead of the prediction, falls within the
    followed track's widened gate; left open, docs/sonar_returns.md.)"""
    scenario = _crossing(3.5)
    result = simulate(scenario, rngs=[np.random.default_rng(100 + s) for s in range(24)], record_pings=False)
    strayed = 0
    for b in range(24):
        m = compute_metrics(result, b)
        rows = result.trajectory(b)
        if m["target_track_switches"]:
            strayed += 1
            # up to 10 s after the boat and as long again to close back in: at most 20 s of 160
            assert m["target_band_frac"] > 0.875, (b, m)
            away = rows[:, H_TRACK_SOURCE] == T.SOURCE_OTHER
            assert away.sum() * scenario.sim.dt_s <= 10.0, (b, m)
            assert rows[-1, H_TRACK_SOURCE] == T.SOURCE_TARGET, b
            continue
        assert m["target_band_frac"] > 0.9, (b, m)
        # the estimate lies in the dead-reckoned frame: compare where it puts the target from the
        # vehicle with where the target truly is from the vehicle
        w = (rows[:, H_T] >= 70.0) & (rows[:, H_T] <= 100.0)
        truth = scenario.task.target.position_at(rows[w, H_T])
        error = np.hypot(rows[w, H_TGT_N] - rows[w, H_NAV_N] - (truth[:, 0] - rows[w, H_N]),
                         rows[w, H_TGT_E] - rows[w, H_NAV_E] - (truth[:, 1] - rows[w, H_E]))
        assert error.max() < 2.0, (b, error.max())
    assert strayed <= 1


def test_a_boat_alike_the_target_in_strength_is_told_apart_only_by_motion_and_we_say_so():
    """The same crossing with the boat as strong as the target: strength no longer tells them apart.
    The switches are counted by the truth; here we only check the metric sees what happened (the
    track's source at the end matches which object the estimate sits on)."""
    scenario = _crossing(3.5, obstacle_strength_db=-15.0)
    result, metrics = _fly(scenario)
    boat = scenario.world.circles[0]
    for b, m in enumerate(metrics):
        rows = result.trajectory(b)
        end = rows[-1]
        truth = scenario.task.target.position_at(end[H_T])
        boat_at = boat[:2] + boat[3:5] * end[H_T]
        on_target = math.hypot(end[H_TGT_N] - truth[0], end[H_TGT_E] - truth[1])
        on_boat = math.hypot(end[H_TGT_N] - boat_at[0], end[H_TGT_E] - boat_at[1])
        if on_boat < 3.0 and on_target > 6.0:
            assert m["target_track_switches"] >= 1, (b, m)
        if m["target_track_switches"] == 0:
            assert on_target < 3.0, (b, on_target)


def _no_target_canal(**echo):
    """A canal 30 m wide, heading north, the target behind the start and never in view."""
    times = np.array([0.0, 200.0])
    track = TargetTrack(times, np.array([[-300.0, 0.0], [-300.0, 0.0]]), 1.0)  # behind, never in view
    base = target_scenario(times, track.positions_m)
    walls = [np.array([[-50.0, -15.0], [600.0, -15.0]]), np.array([[-50.0, 15.0], [600.0, 15.0]])]
    scenario = dataclasses.replace(base, world=build_world(walls, target=track),
                                   task=dataclasses.replace(base.task, target=track),
                                   start=dataclasses.replace(base.start, yaw_rad=0.0))
    return _unlabelled(scenario, **echo)


def test_no_target_in_range_means_no_track_on_walls_clutter_or_ghosts():
    """A canal 30 m wide, multipath and clutter above their defaults, and the target out of range
    (behind the start): the vehicle holds its course, then turns to search, sweeping both banks;
    nothing the sonar hears may become the followed track. (At five times the default multipath,
    bench/sonar_returns.py measures the rate at which a bank seen anew is still taken.)"""
    scenario = _no_target_canal(clutter_prob=0.05, multipath_prob=0.1)
    result, _ = _fly(scenario)
    for b in range(len(SEEDS)):
        rows = result.trajectory(b)
        mapped = (result.grid_occupied[b] >= 0.4) & (result.grid_occupied[b] > result.grid_empty[b])
        assert mapped.sum() > 40  # the banks were seen
        assert np.all(rows[:, H_TRACK] == T.STATUS_NONE), b


def test_the_shipped_target_is_found_and_held_without_labels():
    """Open water, the paper's S-curve: found from its echoes within seconds and held in the band."""
    from missions import load_mission
    from missions.compile import compile_mission
    from tests.planner.golden_histories import EXAMPLES_DIR

    scenario = _unlabelled(compile_mission(load_mission(EXAMPLES_DIR / "target_following.json")))
    result, metrics = _fly(scenario)
    for b, m in enumerate(metrics):
        rows = result.trajectory(b)
        found_s = rows[np.argmax(rows[:, H_TRACK] != T.STATUS_NONE), H_T]
        assert found_s < 15.0, (b, found_s)
        assert m["target_track_switches"] == 0 and m["target_band_frac"] > 0.9, (b, m)


def _row():
    return np.zeros(T.N_TRACK)


def _grid(empty_mass):
    """A 200 x 200 grid of 1 m cells from (-50, -50), every cell with ``empty_mass`` of m(E)."""
    shape = (200, 200)
    return GridRows(np.zeros(shape), np.full(shape, empty_mass), np.zeros(shape), np.zeros((4, 4), np.uint8))


def _cfg():
    cfg = np.zeros(L.N_CONFIG)
    cfg[L.C_GRID_N0] = cfg[L.C_GRID_E0] = -50.0
    cfg[L.C_CELL] = 1.0
    cfg[L.C_TRK_R] = 0.5
    cfg[L.C_TRK_Q] = 0.15
    cfg[L.C_TRK_MAX_EXTENT] = 6.0
    cfg[L.C_TARGET_RADIUS] = 1.0
    cfg[L.C_TOLERANCE] = 0.75
    cfg[L.C_SONAR_RANGE] = 60.0
    return cfg


def _burst(trk, points, t_s=1.0, strength_db=-15.0, grid=None):
    acc = trk[T.CANDIDATE_BURST:T.CANDIDATE_BURST + T.N_BURST]
    for k, (n, e) in enumerate(points):
        A.add_to_burst(acc, t_s + 0.04 * k, n, e, strength_db, True, 1.0 + k, math.hypot(n, e) - 1.0)
    A.end_candidate_burst(_cfg(), trk, _grid(0.9) if grid is None else grid, 0.0, 0.0)


def _candidates(trk):
    return [A.candidate(trk, c) for c in range(T.N_CANDIDATES)
            if A.candidate(trk, c)[T.T_STATUS] == T.STATUS_TRACKING]


def test_a_single_echo_or_a_wide_run_of_echoes_starts_no_track():
    trk = _row()
    _burst(trk, [(10.0, 0.0)])  # one contact: clutter
    _burst(trk, [(10.0, 0.5 * k) for k in range(20)])  # 9.5 m wide: a wall's run
    assert _candidates(trk) == []
    _burst(trk, [(10.0, 0.0), (10.1, 0.4), (10.0, 0.8)])
    assert len(_candidates(trk)) == 1


def test_a_moving_candidate_is_confirmed_and_promoted_a_still_one_dropped():
    moving, still = _row(), _row()
    for k in range(6):
        t_s = 2.0 * k
        _burst(moving, [(10.0 + 1.0 * t_s, 0.0), (10.0 + 1.0 * t_s, 0.5)], t_s=t_s)
        _burst(still, [(10.0, 0.0), (10.0, 0.5)], t_s=t_s)
    assert moving[T.T_STATUS] == T.STATUS_TRACKING  # promoted: the followed track
    assert math.hypot(moving[T.T_VN], moving[T.T_VE]) > 0.5
    assert still[T.T_STATUS] == T.STATUS_NONE and _candidates(still) == []


def test_a_moving_candidate_that_never_leaves_water_behind_it_is_not_confirmed():
    """Bursts marching along as a wall seen anew at the edge of the range would: where the last one
    was, the grid reads no water (here: nothing seen), so nothing is confirmed or followed."""
    ghost = _row()
    unseen = _grid(0.0)
    for k in range(12):
        t_s = 2.0 * k
        _burst(ghost, [(10.0 + 1.0 * t_s, 0.0), (10.0 + 1.0 * t_s, 0.5)], t_s=t_s, grid=unseen)
    assert ghost[T.T_STATUS] == T.STATUS_NONE
    assert not any(A._moving(track)[0] for track in _candidates(ghost))


def _echo_vehicle(capacity=16):
    """A vehicle's rows as ``planner.echoes`` reads them: its loop state and its point buffer."""
    loop = np.zeros(N_LOOP)
    points = np.zeros((capacity, 3))
    meta = np.zeros(2, dtype=np.int64)
    empty = np.zeros(0)
    rows = VehicleRows(empty, empty, loop, empty, points, meta, empty, empty)
    return rows, np.zeros(capacity, dtype=np.bool_)


def _confirm(veh, grid_ok, t_s, range_m, bearing_rad, grid_says=False):
    cfg = np.zeros(L.N_CONFIG)
    cfg[L.C_CELL] = 1.0
    cfg[L.C_HEAD_STEP] = math.radians(1.8)
    hit_n, hit_e = range_m * math.cos(bearing_rad), range_m * math.sin(bearing_rad)
    return confirm_echo(cfg, veh, grid_ok, t_s, range_m, hit_n, hit_e, grid_says)


def test_a_wall_on_consecutive_pings_becomes_points_and_a_lone_echo_does_not():
    """A wall 20 m off seen square on, two pings 1.8 degrees apart (0.63 m): the second confirms the
    first, and both become points (the first here, the second by the caller). A false echo 30 m
    further out on the next ping is beyond the reach (2 cells + 1.57 m / tan 5 deg = 20 m at 50 m)
    and waits; the next echo, 40 m nearer, is one the grid already believes in: a point (its
    caller pushes it), the false one never."""
    veh, grid_ok = _echo_vehicle()
    step = math.radians(1.8)
    assert not _confirm(veh, grid_ok, 0.0, 20.0, 0.0)  # the first echo of a pass waits
    assert veh.point_meta[1] == 0
    assert _confirm(veh, grid_ok, 0.1, 20.0, step)  # the next ping's confirms it: it is a point,
    assert veh.point_meta[1] == 1  # and so is the confirming one (its caller pushes it)
    assert np.allclose(veh.points[0, :2], (20.0, 0.0)) and grid_ok[0]
    assert not _confirm(veh, grid_ok, 0.2, 50.0, 2.0 * step)  # 30 m beyond: a false echo waits
    assert _confirm(veh, grid_ok, 0.3, 10.0, 3.0 * step, grid_says=True)  # the grid confirms this one
    assert veh.point_meta[1] == 1  # the lone echo stays out


def test_the_confirming_reach_takes_a_wall_seen_obliquely():
    """Two pings 1.8 degrees apart on a straight wall seen at a grazing angle g step ``R dtheta / tan
    g`` in range. 40 m off, a wall at 10 degrees (7.1 m a ping) confirms itself and one at 2 degrees
    (36 m: the reach is 2 cells and 5 degrees' worth at the farther echo, 29 m) does not; 4 m off,
    the 2-cell floor takes a wall at 10 degrees (0.71 m)."""
    step = math.radians(1.8)
    for range_m, grazing_deg, confirms in ((40.0, 10.0, True), (40.0, 2.0, False), (4.0, 10.0, True)):
        veh, grid_ok = _echo_vehicle()
        jump_m = range_m * step / math.tan(math.radians(grazing_deg))
        assert not _confirm(veh, grid_ok, 0.0, range_m, 0.0)
        assert _confirm(veh, grid_ok, 0.1, range_m + jump_m, step) == confirms, (range_m, grazing_deg)


def _open_water_weave(kind, duration_s=150.0):
    """A target weaving in open water (1.1 m/s, 4 deg/s either way, 25 s a turn), 10 m ahead at the
    start, under the default sensing (dead reckoning, unlabelled echoes)."""
    times, positions = curving_track(1.1, duration_s, [(0.0, 4.0), (25.0, -4.0), (50.0, 4.0), (75.0, -4.0),
                                                       (100.0, 4.0), (125.0, -4.0)])
    return target_scenario(times, positions, kind=kind)


def test_the_targets_own_echoes_are_no_obstacle_points():
    """In open water every echo that becomes an obstacle point is the target's or false. Its echoes
    before a track takes them (a candidate's, or classed static in its own trail, which they marked
    occupied) were points once, 20-23 a run (258 in all) within 3 m of where the target had been in the first
    20 s (the search and the acquisition), and the collision guard and the field turned the vehicle
    away from the target it was to close on (with the guard, the fuzzy planner's search course lay
    20-30 deg off the target 10 m ahead). Now at most one such point in 12 runs (a false echo in
    the trail's cells, which its echoes marked occupied before a track took them)."""
    scenario = _open_water_weave("fixed_fuzzy", duration_s=20.0)
    seeds = range(12)
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in seeds], record_pings=False)
    trail = scenario.task.target.position_at(np.arange(0.0, 20.0, 0.2))
    points, meta = result.final_state["points"], result.final_state["point_meta"]
    in_trail = 0
    for b in range(len(seeds)):
        held = points[b, : int(meta[b, 1])]
        in_trail += sum(np.hypot(*(trail - p[:2]).T).min() < 3.0 for p in held)
    assert in_trail <= 1, in_trail


def test_with_the_guard_and_the_field_the_fuzzy_planner_closes_on_a_target_as_fast_as_los():
    """LOS flies at the target with neither the collision guard nor a repulsive field, so nothing
    it sees can hold it off: how well a planner can follow the target once the sonar finds it.
    The hand-written fuzzy rules, guard and field on, keep the target in the band as much (within
    0.01 of LOS's mean over 6 seeds; before the target's echoes stopped being obstacle points,
    0.929 against LOS's 0.963 here)."""
    bands = {}
    for kind in ("fixed_fuzzy", "los"):
        result = simulate(_open_water_weave(kind), rngs=[np.random.default_rng(s) for s in SEEDS],
                          record_pings=False)
        bands[kind] = np.mean([compute_metrics(result, b)["target_band_frac"] for b in range(len(SEEDS))])
    assert bands["los"] > 0.9, bands
    assert bands["fixed_fuzzy"] >= bands["los"] - 0.01, bands


def test_what_may_be_the_target_is_an_obstacle_when_nearer_than_the_target_may_come():
    """The same canal with no target in range, at five times the default multipath: ghosts start
    candidate tracks beside the banks, and an echo within a candidate's gate may be the target's,
    so it becomes no obstacle point. Nearer than the near side of a target at the inner edge of
    the band round the follow distance, whatever echoes is an obstacle: without that, the vehicle,
    searching, drove into a bank whose echoes it took for the target's on 2 of 20 runs (seeds 1002
    and 1007 of bench/sonar_returns.py). One run still does (1002: a ghost by the bank is followed
    as the target, and lost 4 s before the bank; before the target's echoes stopped being points,
    none of 20); no other touches a bank or follows a false track. (At a range a target at the
    band's edge may echo from, 1.0 m more, that run kept clear, but a target starting on the
    quarter astern was lost on 2 of 6 runs, its echoes become points as it passed the vehicle.)"""
    scenario = _no_target_canal(multipath_prob=0.25)
    seeds = range(1000, 1020)
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in seeds], record_pings=False)
    touched = [seeds[b] for b in range(len(seeds)) if compute_metrics(result, b)["collisions"]]
    tracked = [seeds[b] for b in range(len(seeds))
               if np.any(result.trajectory(b)[:, H_TRACK] != T.STATUS_NONE)]
    assert len(touched) <= 1 and set(tracked) <= set(touched), (touched, tracked)

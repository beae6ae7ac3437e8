"""Local planner geometry (planner.local_planner): the corner carrot on the line-arc-line path,
the crab angle against a cross current, the water speed for a requested ground speed, and the
target-following carrot that leads the station point."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planner import config_layout as L
from planner import target_tracker as T
from planner.local_planner import (
    ARC_CLEAR_AFTER_M,
    CORNER_RADIUS_FACTOR,
    ROUNDING_MIN_SPEED_FRACTION,
    SEARCH_SWING_RAD,
    TARGET_LEAD_YAW_TAUS,
    arc_path_clear,
    bearing_ahead,
    corner_carrot,
    corner_path_offset,
    corner_radius,
    corner_speed,
    goal_geometry,
    heading_for_course,
    keep_in_sector,
    search_heading,
    sector_obstacles,
    water_speed_for_ground_speed,
)
from planner.perception import (
    N_WALL,
    W_CORNER_E,
    W_CORNER_N,
    W_E,
    W_FOUND,
    W_NE,
    W_NEXT,
    W_NEXT_TE,
    W_NEXT_TN,
    W_ROOM,
    W_TE,
    W_TN,
)

FAST = settings(max_examples=200, deadline=None)


def _wall(heading_rad: float, turn_rad: float, corner: tuple[float, float]) -> np.ndarray:
    """Wall row: first line along ``heading``, then turned by ``turn`` (+ = to starboard) at ``corner``."""
    wall = np.zeros(N_WALL)
    wall[W_TN], wall[W_TE] = math.cos(heading_rad), math.sin(heading_rad)
    wall[W_NEXT] = 1.0
    wall[W_NEXT_TN], wall[W_NEXT_TE] = math.cos(heading_rad + turn_rad), math.sin(heading_rad + turn_rad)
    wall[W_CORNER_N], wall[W_CORNER_E] = corner
    return wall


def _rotate(vector: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rotate [north, east] by ``angle`` towards starboard (clockwise seen from above)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1]])


def _path_point(heading: float, turn: float, corner: np.ndarray, radius: float, s: float) -> np.ndarray:
    """Point at arc length ``s`` from the arc's start on the tangent line-arc-line path round a corner."""
    t1 = np.array([math.cos(heading), math.sin(heading)])
    t2 = np.array([math.cos(heading + turn), math.sin(heading + turn)])
    side = math.copysign(1.0, turn)
    arc_in = radius * math.tan(0.5 * abs(turn))  # tangent length of the fillet
    start = corner - arc_in * t1
    centre = start + radius * _rotate(t1, side * 0.5 * math.pi)
    arc_len = radius * abs(turn)
    if s <= 0.0:
        return start + s * t1
    if s <= arc_len:
        return centre + _rotate(start - centre, side * s / radius)
    return corner + arc_in * t2 + (s - arc_len) * t2


# ---- the 90 degree corner by hand: first line north along east = 0, corner at (100, 0), turn to east --

RIGHT_ANGLE = _wall(0.0, 0.5 * math.pi, (100.0, 0.0))
RADIUS = 10.0  # arc from (90, 0) to (100, 10) round the centre (90, 10)
CENTRE = np.array([90.0, 10.0])


@pytest.mark.parametrize(("foot_n", "lookahead", "expected"),
                         [(0.0, 20.0, (20.0, 0.0)), (50.0, 40.0, (90.0, 0.0)), (-30.0, 5.0, (-25.0, 0.0))])
def test_far_before_the_corner_carrot_is_straight_ahead(foot_n: float, lookahead: float,
                                                        expected: tuple[float, float]) -> None:
    assert corner_carrot(RIGHT_ANGLE, foot_n, 0.0, lookahead, RADIUS) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("travelled", [0.5, 5.0, 7.853981633974483, 12.0, 15.7])
def test_carrot_on_the_arc_of_a_right_angle(travelled: float) -> None:
    """``travelled`` past the arc's start (90, 0): angle phi = travelled / R round (90, 10)."""
    foot_n = 90.0 - 20.0 + travelled
    carrot = np.array(corner_carrot(RIGHT_ANGLE, foot_n, 0.0, 20.0, RADIUS))
    assert float(np.hypot(*(carrot - CENTRE))) == pytest.approx(RADIUS, abs=1e-9)
    phi = travelled / RADIUS
    np.testing.assert_allclose(carrot, [90.0 + RADIUS * math.sin(phi), 10.0 - RADIUS * math.cos(phi)],
                               atol=1e-9)


@pytest.mark.parametrize("beyond", [0.01, 3.0, 25.0])
def test_carrot_beyond_the_arc_is_on_the_second_line(beyond: float) -> None:
    arc_len = RADIUS * 0.5 * math.pi
    foot_n = 90.0 - 20.0 + arc_len + beyond
    carrot = corner_carrot(RIGHT_ANGLE, foot_n, 0.0, 20.0, RADIUS)
    assert carrot == pytest.approx((100.0, 10.0 + beyond), abs=1e-9)


def test_port_turn_mirrors_the_starboard_turn() -> None:
    port = _wall(0.0, -0.5 * math.pi, (100.0, 0.0))
    for foot_n in (0.0, 75.0, 85.0, 95.0):
        n_s, e_s = corner_carrot(RIGHT_ANGLE, foot_n, 0.0, 20.0, RADIUS)
        n_p, e_p = corner_carrot(port, foot_n, 0.0, 20.0, RADIUS)
        assert (n_p, e_p) == pytest.approx((n_s, -e_s), abs=1e-9)


@FAST
@given(st.floats(-math.pi, math.pi), st.floats(math.radians(5.0), math.radians(140.0)), st.booleans(),
       st.floats(-100.0, 100.0), st.floats(-100.0, 100.0), st.floats(1.0, 30.0), st.floats(-50.0, 150.0),
       st.floats(0.5, 60.0))
def test_carrot_is_lookahead_along_the_path(heading: float, turn_mag: float, starboard: bool,
                                            c_n: float, c_e: float, radius: float, before_m: float,
                                            lookahead: float) -> None:
    """For any corner (rotated, either side, 5-140 deg), a foot ``before_m`` ahead of the corner on the
    first line gives the path point ``lookahead`` further along line, fillet arc and next line."""
    turn = turn_mag if starboard else -turn_mag
    corner = np.array([c_n, c_e])
    t1 = np.array([math.cos(heading), math.sin(heading)])
    foot = corner - before_m * t1
    carrot = corner_carrot(_wall(heading, turn, (c_n, c_e)), foot[0], foot[1], lookahead, radius)
    arc_in = radius * math.tan(0.5 * turn_mag)
    expected = _path_point(heading, turn, corner, radius, lookahead - (before_m - arc_in))
    np.testing.assert_allclose(carrot, expected, atol=1e-7)


@pytest.mark.parametrize("turn_deg", [30.0, 90.0, -90.0, 140.0])
def test_carrot_moves_continuously_with_progress(turn_deg: float) -> None:
    """Along the path the carrot moves no faster than the foot: |dc| <= |d foot| (arc length)."""
    wall = _wall(0.3, math.radians(turn_deg), (40.0, 10.0))
    t1 = np.array([math.cos(0.3), math.sin(0.3)])
    befores = np.linspace(80.0, -60.0, 7001)
    carrots = np.array([corner_carrot(wall, *(np.array([40.0, 10.0]) - b * t1), 25.0, 8.0) for b in befores])
    steps = np.hypot(*np.diff(carrots, axis=0).T)
    assert np.all(steps <= abs(befores[1] - befores[0]) + 1e-9)
    assert np.all(steps >= 0.99 * abs(befores[1] - befores[0]))


def test_carrot_continuous_round_a_hairpin() -> None:
    wall = _wall(0.0, math.radians(160.0), (100.0, 0.0))
    lookaheads = np.linspace(0.0, 200.0, 20001)
    carrots = np.array([corner_carrot(wall, 0.0, 0.0, lookahead, 10.0) for lookahead in lookaheads])
    steps = np.hypot(*np.diff(carrots, axis=0).T)
    assert float(steps.max()) <= (lookaheads[1] - lookaheads[0]) + 1e-9


# ---- crab angle and speed through the water ---------------------------------------------------------

@FAST
@given(st.floats(-math.pi, math.pi), st.floats(0.5, 3.0), st.floats(-0.799, 0.799), st.floats(-1.0, 1.0))
def test_crab_angle_cancels_the_cross_current(course: float, speed: float, cross_frac: float,
                                              along: float) -> None:
    """Cross current c (to starboard of the course) and any along-course part: u sin(course - heading) = c,
    so the ground track has no cross-course velocity."""
    cross = cross_frac * speed
    u_c = np.array([math.cos(course), math.sin(course)])
    starboard = np.array([-math.sin(course), math.cos(course)])
    current = along * u_c + cross * starboard
    heading = heading_for_course(course, speed, current[0], current[1])
    assert speed * math.sin(course - heading) == pytest.approx(cross, abs=1e-12)
    assert math.cos(course - heading) > 0.0  # pointing ahead, into the current
    ground = speed * np.array([math.cos(heading), math.sin(heading)]) + current
    assert float(ground @ starboard) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(("course_deg", "current", "expected_deg"),
                         [(0.0, (0.0, 0.0), 0.0), (0.0, (0.0, 0.5), -30.0), (90.0, (-0.5, 0.0), 60.0),
                          (0.0, (0.7, 0.0), 0.0), (45.0, (0.0, 0.0), 45.0)])
def test_crab_angle_worked_examples(course_deg: float, current: tuple[float, float],
                                    expected_deg: float) -> None:
    """Speed 1 m/s, cross current 0.5 m/s: crab 30 deg into it (sin 30 = 0.5)."""
    heading = heading_for_course(math.radians(course_deg), 1.0, *current)
    assert math.degrees(heading) == pytest.approx(expected_deg, abs=1e-9)


def test_crab_angle_limited_when_the_current_is_too_strong() -> None:
    heading = heading_for_course(0.0, 1.0, 0.0, 2.0)  # cross current twice the speed
    assert heading == pytest.approx(-math.asin(0.8), abs=1e-12)


@FAST
@given(st.floats(-math.pi, math.pi), st.floats(0.6, 3.0), st.floats(-1.0, 1.0), st.floats(-1.5, 1.5))
def test_water_speed_gives_the_ground_speed_along_the_course(course: float, ground_speed: float,
                                                             along: float, cross: float) -> None:
    """Fly heading_for_course at water_speed_for_ground_speed: water velocity + current = g u_course."""
    assume(along < ground_speed - 0.05)  # the vehicle needs to head forward
    assume(abs(cross) <= 0.8 * math.hypot(ground_speed - along, cross) - 1e-6)  # crab limit
    u_c = np.array([math.cos(course), math.sin(course)])
    starboard = np.array([-math.sin(course), math.cos(course)])
    current = along * u_c + cross * starboard
    water_speed = water_speed_for_ground_speed(course, ground_speed, current[0], current[1], 100.0)
    assume(water_speed >= 0.5)  # heading_for_course floors the speed at 0.5 m/s
    assert water_speed == pytest.approx(math.hypot(ground_speed - along, cross), rel=1e-12)
    heading = heading_for_course(course, water_speed, current[0], current[1])
    ground = water_speed * np.array([math.cos(heading), math.sin(heading)]) + current
    np.testing.assert_allclose(ground, ground_speed * u_c, atol=1e-9)


@pytest.mark.parametrize(("course_deg", "ground", "current", "max_speed", "expected"),
                         [(0.0, 1.5, (0.5, 0.0), 3.0, 1.0),  # following current
                          (0.0, 1.5, (-0.5, 0.0), 3.0, 2.0),  # head current
                          (90.0, 1.2, (0.0, 0.0), 3.0, 1.2),
                          (0.0, 2.0, (0.0, 1.5), 3.0, 2.5),  # 3-4-5 with the cross current
                          (0.0, 2.0, (-1.0, 0.0), 2.57, 2.57)])  # clipped to max speed
def test_water_speed_worked_examples(course_deg: float, ground: float, current: tuple[float, float],
                                     max_speed: float, expected: float) -> None:
    speed = water_speed_for_ground_speed(math.radians(course_deg), ground, *current, max_speed)
    assert speed == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(("rel", "rel_v", "lead_s", "expected_deg"),
                         [((10.0, 0.0), (0.0, 1.0), 10.0, 45.0), ((10.0, 0.0), (0.0, 1.0), 0.0, 0.0),
                          ((0.0, -5.0), (0.0, 0.0), 4.0, -90.0),
                          ((-3.0, 4.0), (1.0, -1.0), 2.0, 116.56505117707799)])
def test_bearing_ahead_is_the_bearing_of_the_point_lead_seconds_on(rel: tuple[float, float],
                                                                    rel_v: tuple[float, float], lead_s: float,
                                                                    expected_deg: float) -> None:
    """10 m ahead, drawing right at 1 m/s: 10 s later 10 m right as well, 45 deg; a point still
    relative to the vehicle keeps its bearing; (-3, 4) + 2 s x (1, -1) = (-1, 2): 180 deg less
    atan(2) = 63.43 deg."""
    assert math.degrees(bearing_ahead(*rel, *rel_v, lead_s)) == pytest.approx(expected_deg, abs=1e-12)


@pytest.mark.parametrize(("course_deg", "bearing_deg", "expected_deg"),
                         [(0.0, 30.0, 0.0), (0.0, 80.0, 41.0), (0.0, -80.0, -41.0), (170.0, -100.0, -139.0),
                          (10.0, 49.0, 10.0)])
def test_keep_in_sector_without_current_turns_the_course_to_the_limit(course_deg: float, bearing_deg: float,
                                                                      expected_deg: float) -> None:
    """Still water: heading = course, so a target 80 deg off the course with a 39-deg limit bends
    the course to 41 deg (the bow 39 deg short of the target), on the side the target lies; across
    +-180 deg too (course 170, target at -100: 90 deg to starboard, bow at -139)."""
    course = keep_in_sector(math.radians(course_deg), 1.0, 0.0, 0.0, math.radians(bearing_deg),
                            math.radians(39.0))
    assert math.degrees(course) == pytest.approx(expected_deg, abs=1e-9)


@FAST
@given(st.floats(-math.pi, math.pi), st.floats(0.5, 2.0), st.floats(0.0, 0.39), st.floats(-math.pi, math.pi),
       st.floats(-math.pi, math.pi), st.floats(0.2, 1.5))
def test_keep_in_sector_puts_the_bow_at_the_limit_through_the_current(course: float, speed: float,
                                                                      current: float, set_rad: float,
                                                                      bearing: float, limit: float) -> None:
    """With any current the autopilot's heading for the returned course (``heading_for_course``)
    has the target within the limit of the bow: unchanged where it was, else exactly at the limit
    (currents below the crab angle's limit, 0.8 of the 0.5 m/s floor)."""
    c_n, c_e = current * math.cos(set_rad), current * math.sin(set_rad)
    new_course = keep_in_sector(course, speed, c_n, c_e, bearing, limit)
    before = heading_for_course(course, speed, c_n, c_e)
    after = heading_for_course(new_course, speed, c_n, c_e)
    off_before = math.remainder(bearing - before, 2.0 * math.pi)
    off_after = math.remainder(bearing - after, 2.0 * math.pi)
    assume(abs(abs(off_before) - limit) > 1e-9)  # on the limit itself, rounding decides
    assume(abs(abs(off_before) - math.pi) > 1e-9)  # dead astern, either side is the nearer one
    if abs(off_before) <= limit:
        assert new_course == course
    else:
        assert abs(off_after) == pytest.approx(limit, abs=1e-9)
        assert math.copysign(1.0, off_after) == math.copysign(1.0, off_before)


def _example_config(name: str) -> np.ndarray:
    from missions import load_mission
    from missions.compile import compile_mission
    from planner.simulator import grid_layout_for, pack_config

    examples = Path(__file__).resolve().parents[2] / "missions" / "examples"
    scenario = compile_mission(load_mission(examples / name), planner_kind="fixed_fuzzy")
    return pack_config(scenario, grid_layout_for(scenario))


def _target_config() -> np.ndarray:
    return _example_config("target_following.json")


@pytest.mark.parametrize(("speed_mps", "expected_behind_m"), [
    (1.2, 8.5 - TARGET_LEAD_YAW_TAUS * 1.5 * 1.2),  # the station point 2 x 1.5 s x 1.2 m/s on
    (4.0, 0.0),  # a lead past the target is cut at the target
])
def test_target_carrot_leads_the_station_point(speed_mps: float, expected_behind_m: float) -> None:
    """Target at (100, 50) m heading north-east; the carrot lies on the target's estimated track,
    ``follow - lead`` behind it, whatever the vehicle's own position."""
    cfg = _target_config()
    assert cfg[L.C_FOLLOW_DISTANCE] == 8.5 and cfg[L.C_YAW_TAU] == 1.5  # the example's vehicle and task
    track = np.zeros(T.N_TRACK)
    track[T.T_STATUS] = T.STATUS_TRACKING
    track[T.T_N], track[T.T_E] = 100.0, 50.0
    u = np.array([1.0, 1.0]) / math.sqrt(2.0)
    track[T.T_VN], track[T.T_VE] = speed_mps * u
    waypoints = np.array([[200.0, 50.0]])
    for pos in ((90.0, 45.0), (104.0, 58.0)):
        goal_n, goal_e, target_n, target_e, _, _, has_path = goal_geometry(
            cfg, 10.0, pos[0], pos[1], np.zeros(N_WALL), waypoints, 0.0, 0.0, 0.0, track, 0.0, 0.0)
        assert (target_n, target_e) == (100.0, 50.0) and not has_path
        np.testing.assert_allclose([goal_n, goal_e], np.array([100.0, 50.0]) - expected_behind_m * u,
                                   atol=1e-12)


def test_the_carrot_faces_a_still_target_from_inside_the_follow_distance_and_a_lost_one() -> None:
    """A target estimated still (0.1 m/s, under the 0.2 m/s below which its heading means nothing)
    at (100, 50) m: from 20 m away the carrot is the station point on the line of sight, 8.5 m short
    of the target less the lead; from 5 m away that point lies behind the vehicle, so the carrot is the target
    itself (the vehicle keeps facing it, and so keeps it in the sonar's sector). A lost track's
    carrot is its estimate, from anywhere: the vehicle looks for the target where it was."""
    cfg = _target_config()
    track = np.zeros(T.N_TRACK)
    track[T.T_STATUS] = T.STATUS_TRACKING
    track[T.T_N], track[T.T_E] = 100.0, 50.0
    track[T.T_VN] = 0.1
    waypoints = np.array([[200.0, 50.0]])

    def carrot(pos: tuple[float, float]) -> tuple[float, float]:
        goal_n, goal_e, target_n, target_e, _, _, has_path = goal_geometry(
            cfg, 10.0, pos[0], pos[1], np.zeros(N_WALL), waypoints, 0.0, 0.0, 0.0, track, 0.0, 0.0)
        assert (target_n, target_e) == (100.0, 50.0) and not has_path
        return goal_n, goal_e

    lead_m = TARGET_LEAD_YAW_TAUS * 1.5 * 0.1  # the lead at the estimated speed, as when it moves
    np.testing.assert_allclose(carrot((80.0, 50.0)), (100.0 - (8.5 - lead_m), 50.0), atol=1e-12)
    assert carrot((100.0, 45.0)) == (100.0, 50.0)
    track[T.T_STATUS] = T.STATUS_LOST
    track[T.T_VN] = 1.5  # a lost track's velocity is not followed either
    for pos in ((80.0, 50.0), (100.0, 45.0), (130.0, 90.0)):
        assert carrot(pos) == (100.0, 50.0)


def test_the_arc_round_a_corner_ahead_fits_the_room_inside_it() -> None:
    """A 90-degree corner of a canal ``w`` wide followed at the standoff ``s`` = 4 m: the inner
    bank's corner lies (w - s) sqrt(2) from the offset path's corner, and the middle of an arc of
    radius r tangent to both offset lines r (sqrt(2) - 1) inside it. At cruise (1.5 m/s, 8 deg/s)
    the arc is twice the turning radius, 21.5 m, which a 20 m canal has room for with s to spare and
    a 12 m canal does not: there the arc keeps s from the inner corner, r = ((w - s) sqrt(2) - s) /
    (sqrt(2) - 1) = 17.65 m, flown at the speed whose turning radius is half that (1.23 m/s). With
    less room still, never tighter than the arc at half the cruise speed."""
    cfg = _example_config("canal_wall_following.json")
    assert (cfg[L.C_CRUISE], cfg[L.C_WALL_DISTANCE]) == (1.5, 4.0)
    turning_m = cfg[L.C_CRUISE] / cfg[L.C_MAX_YAW_RATE]
    assert math.isclose(turning_m, 1.5 / math.radians(8.0))
    wall = _wall(0.0, math.radians(-90.0), (100.0, 0.0))
    for width_m in (20.0, 40.0):
        wall[W_ROOM] = (width_m - 4.0) * math.sqrt(2.0)
        assert corner_radius(cfg, wall) == CORNER_RADIUS_FACTOR * turning_m
        assert corner_speed(cfg, wall) == math.inf  # the rules' own speed stands
    wall[W_ROOM] = math.inf  # nothing inside the corner
    assert corner_speed(cfg, wall) == math.inf
    wall[W_ROOM] = (12.0 - 4.0) * math.sqrt(2.0)
    expected_m = (8.0 * math.sqrt(2.0) - 4.0) / (math.sqrt(2.0) - 1.0)
    assert math.isclose(expected_m, 17.65, abs_tol=0.01)
    assert math.isclose(corner_radius(cfg, wall), expected_m)
    assert math.isclose(corner_speed(cfg, wall), cfg[L.C_MAX_YAW_RATE] * expected_m / CORNER_RADIUS_FACTOR)
    assert math.isclose(corner_speed(cfg, wall), 1.23, abs_tol=0.01)
    wall[W_ROOM] = 5.0
    floor_m = CORNER_RADIUS_FACTOR * ROUNDING_MIN_SPEED_FRACTION * turning_m
    assert math.isclose(corner_radius(cfg, wall), floor_m)
    assert math.isclose(corner_speed(cfg, wall), ROUNDING_MIN_SPEED_FRACTION * cfg[L.C_CRUISE])
    # a gentler corner has its arc's middle nearer the offset corner (0.082 r inside it at 45
    # degrees): the same room leaves the full arc
    gentle = _wall(0.0, math.radians(-45.0), (100.0, 0.0))
    gentle[W_ROOM] = (12.0 - 4.0) * math.sqrt(2.0)
    inset = 1.0 / math.cos(math.radians(22.5)) - 1.0
    assert (gentle[W_ROOM] - 4.0) / inset > CORNER_RADIUS_FACTOR * turning_m
    assert corner_radius(cfg, gentle) == CORNER_RADIUS_FACTOR * turning_m


def _sector_cfg(side_sign: float, astern_repels: bool = True) -> np.ndarray:
    """The configuration ``sector_obstacles`` reads: the followed side, ``explained_m`` 1.5 m, a 4 m
    standoff, and whether what lies astern beyond it repels."""
    cfg = np.zeros(L.N_CONFIG)
    cfg[L.C_SIDE], cfg[L.C_EXPLAINED], cfg[L.C_WALL_DISTANCE] = side_sign, 1.5, 4.0
    cfg[L.C_WALL_AHEAD_REPELS] = 1.0
    cfg[L.C_ASTERN_REPELS] = 1.0 if astern_repels else 0.0
    return cfg


@pytest.mark.parametrize(("point", "beyond_standoff_astern"), [
    ((-6.0, 2.0), True),  # abaft the starboard beam, 6.3 m off
    ((-5.0, -1.0), True),  # astern, 5.1 m off
    ((-2.0, 1.0), False),  # abaft the beam, but within the standoff
    ((6.0, 2.0), False),  # forward of the beam
])
def test_what_lies_astern_beyond_the_standoff_is_left_out_only_when_asked(
        point: tuple[float, float], beyond_standoff_astern: bool) -> None:
    """Following the starboard bank (east 4) heading north from the origin: a point abaft the beam
    further off than the 4 m standoff repels by default and not with ``astern_repels`` false; a
    nearer one, or one forward of the beam, repels either way; with no wall model found every point
    repels (the option is about wall following)."""
    wall = np.zeros(N_WALL)
    wall[W_FOUND], wall[W_E], wall[W_NE], wall[W_TN] = 1.0, 4.0, -1.0, 1.0
    pts_n, pts_e = np.array([point[0]]), np.array([point[1]])
    for model, astern_repels in ((wall, True), (wall, False), (np.zeros(N_WALL), False)):
        dist, north, east = np.zeros(12), np.zeros(12), np.zeros(12)
        sector_obstacles(pts_n, pts_e, np.hypot(pts_n, pts_e), 1, 0.0, 0.0, 0.0, model,
                         _sector_cfg(1.0, astern_repels), 0.0, dist, north, east)
        left_out = not astern_repels and model is wall and beyond_standoff_astern
        assert bool(np.isinf(dist).all()) == left_out


def test_while_the_wall_is_sought_only_the_followed_side_and_near_points_repel() -> None:
    """Following the starboard wall, heading north, no wall model yet (the sonar has not swept the
    followed side): a point on the far (port) side repels only once nearer than the standoff, as it
    does with a wall model, so a narrow canal's far bank does not push the vehicle onto the followed
    bank before the sonar has seen it. Points on the followed side repel; with no side (not a wall
    task) every point does. Sectors are 30 degrees wide from the bow, clockwise."""
    bearing = math.radians(-40.0)
    # the far bank 8 m off, 40 degrees to port; a post 3 m to port; a point 6 m to starboard
    pts_n = np.array([8.0 * math.cos(bearing), 0.0, 0.0])
    pts_e = np.array([8.0 * math.sin(bearing), -3.0, 6.0])
    pts_d = np.hypot(pts_n, pts_e)
    port_bow, port_beam, starboard_beam = 11, 9, 3

    def nearest(side_sign: float) -> np.ndarray:
        dist, north, east = np.zeros(12), np.zeros(12), np.zeros(12)
        sector_obstacles(pts_n, pts_e, pts_d, 3, 0.0, 0.0, 0.0, np.zeros(N_WALL), _sector_cfg(side_sign), 0.0,
                         dist, north, east)
        return dist

    starboard = nearest(1.0)
    assert starboard[starboard_beam] == 6.0 and starboard[port_beam] == 3.0  # within the standoff: it repels
    assert np.isinf(starboard[port_bow])  # the far bank, further than the standoff, does not
    no_side = nearest(0.0)
    assert (no_side[port_bow], no_side[port_beam], no_side[starboard_beam]) == (pts_d[0], 3.0, 6.0)


def test_the_search_swings_to_starboard_then_port_then_turns_round() -> None:
    """At 0.1 rad/s from a start heading of 1 rad: 60 degrees to starboard after 10.5 s, back to
    60 degrees to port after three times that, then round to port at the same rate."""
    rate = 0.1
    swing_s = SEARCH_SWING_RAD / rate
    assert math.isclose(SEARCH_SWING_RAD, math.radians(60.0))
    assert search_heading(1.0, 0.0, rate) == 1.0
    assert search_heading(1.0, 0.5 * swing_s, rate) == pytest.approx(1.0 + 0.5 * SEARCH_SWING_RAD)
    assert search_heading(1.0, swing_s, rate) == pytest.approx(1.0 + SEARCH_SWING_RAD)
    assert search_heading(1.0, 2.0 * swing_s, rate) == pytest.approx(1.0)
    assert search_heading(1.0, 3.0 * swing_s, rate) == pytest.approx(1.0 - SEARCH_SWING_RAD)
    later = [search_heading(1.0, 3.0 * swing_s + dt, rate) for dt in (10.0, 40.0)]
    assert later == pytest.approx([1.0 - SEARCH_SWING_RAD - 1.0, 1.0 - SEARCH_SWING_RAD - 4.0])


@pytest.mark.parametrize("example", ["canal_wall_following.json", "target_following.json"])
def test_until_the_sonar_finds_the_wall_or_the_target_the_start_heading_is_the_course(example: str) -> None:
    """No wall found yet (wall task) or no target acquired yet (target task, before the search):
    the carrot lies straight ahead along the start heading (40 degrees here), wherever the vehicle
    is. It used to lie along the vehicle's heading of the moment; the autopilot crabs into a cross
    current (``heading_for_course``), so each step's course became the last step's crabbed heading,
    and the vehicle turned across the canal (into the port bank under the 0.3 m/s current of the
    unseen canals, with a sonar slower to reach that side than the default)."""
    from missions import load_mission
    from missions.compile import compile_mission
    from planner.simulator import grid_layout_for, pack_config

    mission = load_mission(Path(__file__).resolve().parents[2] / "missions" / "examples" / example)
    mission = mission.model_copy(update={"start": mission.start.model_copy(update={"heading_deg": 40.0})})
    scenario = compile_mission(mission, planner_kind="fixed_fuzzy")
    cfg = pack_config(scenario, grid_layout_for(scenario))
    waypoints = np.array([[500.0, 0.0]])
    track = np.zeros(T.N_TRACK)
    track[T.T_STATUS] = T.STATUS_NONE
    for pos_n, pos_e in ((10.0, -2.0), (-30.0, 55.0)):
        goal_n, goal_e, *_, has_path = goal_geometry(cfg, 1.0, pos_n, pos_e, np.zeros(N_WALL), waypoints, 0.0,
                                                     0.0, 0.0, track, 0.0, 0.0)
        assert not has_path
        assert math.atan2(goal_e - pos_e, goal_n - pos_n) == pytest.approx(math.radians(40.0), abs=1e-12)


def test_the_wall_ahead_at_a_corner_is_left_to_the_arc_only_when_asked_and_only_a_long_one() -> None:
    """Following the starboard bank 4 m off (at east 4), heading north, the canal turning left 20 m
    ahead: the wall ahead (north 20, from the bank westwards) is the next wall to follow, and the
    corner of the 4 m offset path is (16, 0), its next leg heading west. ``arc_radius_m`` 0 (the
    default ``wall_ahead_repels``) keeps its points repelling; with the arc's radius they are left
    out, but a boat 3 m in front of it (more than ``explained_m`` out of its line) still repels, and
    so does a short face on that line (a boat's stern, with one point of the far bank on the same
    line 14 m on)."""
    wall = np.zeros(N_WALL)
    wall[W_FOUND], wall[W_E], wall[W_NE] = 1.0, 4.0, -1.0  # the bank: east 4, normal towards the water
    wall[W_TN] = 1.0
    wall[W_NEXT], wall[W_CORNER_N], wall[W_CORNER_E], wall[W_NEXT_TE] = 1.0, 16.0, 0.0, -1.0

    def nearest(pts_n: np.ndarray, pts_e: np.ndarray, arc_radius_m: float) -> np.ndarray:
        dist, north, east = np.zeros(12), np.zeros(12), np.zeros(12)
        sector_obstacles(pts_n, pts_e, np.hypot(pts_n, pts_e), pts_n.size, 0.0, 0.0, 0.0, wall,
                         _sector_cfg(1.0), arc_radius_m, dist, north, east)
        return dist

    ahead_e = np.arange(3.0, -15.0, -1.0)  # the wall ahead, from the bank's corner across the canal
    ahead_n = np.full(ahead_e.size, 20.0)
    assert nearest(ahead_n, ahead_e, 0.0)[0] == 20.0  # dead ahead, 20 m: it repels
    assert np.isinf(nearest(ahead_n, ahead_e, 10.0)).all()
    boat = nearest(np.append(ahead_n, 17.0), np.append(ahead_e, 0.0), 10.0)
    assert boat[0] == 17.0 and np.isinf(np.delete(boat, 0)).all()
    stern_e = np.array([3.0, 2.0, 1.0, 0.0, -14.0])
    assert nearest(np.full(5, 20.0), stern_e, 10.0)[0] == 20.0


def _corner_wall() -> np.ndarray:
    """The corner of the test above: the starboard bank at east 4, heading north; the offset path's
    corner (16, 0), its next leg heading west."""
    wall = np.zeros(N_WALL)
    wall[W_FOUND], wall[W_E], wall[W_NE], wall[W_TN] = 1.0, 4.0, -1.0, 1.0
    wall[W_NEXT], wall[W_CORNER_N], wall[W_CORNER_E], wall[W_NEXT_TE] = 1.0, 16.0, 0.0, -1.0
    return wall


@pytest.mark.parametrize(("boat", "clear"), [
    ((17.0, -3.0), False),  # on the next leg, 3 m past the corner: the arc leads onto it
    ((18.0, -28.0), False),  # 28 m past it (within ARC_CLEAR_AFTER_M), 2 m off the leg
    ((17.0, -33.0), True),  # 33 m past it
    ((19.0, -10.0), True),  # 3 m off the leg: the wall ahead's side of the band
    ((10.0, 1.0), False),  # on the followed offset line before the corner
    ((10.0, -3.0), True),  # 3 m off it
    ((-5.0, 0.0), True),  # behind the vehicle
])
def test_the_path_round_a_corner_is_clear_unless_a_point_lies_on_it(boat: tuple[float, float], clear: bool
                                                                     ) -> None:
    """A point within the standoff less ``explained_m`` (2.5 m) of the offset path round the corner
    (between the vehicle at the origin and the corner, and ``ARC_CLEAR_AFTER_M`` past it) is in the
    arc's way; the banks, a standoff off the path, are not."""
    assert ARC_CLEAR_AFTER_M == 30.0
    ahead_e = np.arange(3.0, -45.0, -1.0)
    bank_n = np.arange(-10.0, 20.0, 1.0)
    pts_n = np.concatenate([np.full(ahead_e.size, 20.0), bank_n, [boat[0]]])
    pts_e = np.concatenate([ahead_e, np.full(bank_n.size, 4.0), [boat[1]]])
    assert arc_path_clear(pts_n[:-1], pts_e[:-1], pts_n.size - 1, 0.0, 0.0, _corner_wall(), 1.0, 0.0, 2.5)
    assert arc_path_clear(pts_n, pts_e, pts_n.size, 0.0, 0.0, _corner_wall(), 1.0, 0.0, 2.5) == clear


@pytest.mark.parametrize(("pos", "repels"), [((0.0, 0.0), False), ((0.0, 2.0), False), ((0.0, -3.0), True),
                                             ((6.0, -3.0), True)])
def test_the_wall_ahead_is_left_to_the_arc_only_while_the_vehicle_flies_it(pos: tuple[float, float],
                                                                           repels: bool) -> None:
    """A vehicle more than the standoff less ``explained_m`` (2.5 m) off the offset path round the
    corner (back from a detour) does not fly the arc: the wall ahead repels it; within that, not.
    The arc's radius is 10 m (it starts at north 6)."""
    ahead_e = np.arange(3.0, -15.0, -1.0)
    pts_n = np.full(ahead_e.size, 20.0)
    dist, north, east = np.zeros(12), np.zeros(12), np.zeros(12)
    sector_obstacles(pts_n, ahead_e, np.hypot(pts_n - pos[0], ahead_e - pos[1]), pts_n.size, pos[0], pos[1],
                     0.0, _corner_wall(), _sector_cfg(1.0), 10.0, dist, north, east)
    assert bool(np.isfinite(dist).any()) == repels


def test_the_distance_off_the_path_round_a_corner_follows_its_lines_and_arc() -> None:
    """The offset path of the corner above with a 10 m arc: the first line (east 0) up to north 6,
    the quarter circle about (6, -10), the next line (north 16) from east -10 on."""
    wall = _corner_wall()
    inside = math.sqrt(0.5)
    for pos, want in (((0.0, 1.5), 1.5), ((16.0, -25.0), 0.0), ((14.0, -25.0), 2.0), ((6.0, -10.0), 10.0),
                      ((6.0 + 7.0 * inside, -10.0 + 7.0 * inside), 3.0),
                      ((16.0, 0.0), 10.0 * (math.sqrt(2.0) - 1.0))):
        assert corner_path_offset(wall, *pos, 10.0)[0] == pytest.approx(want, abs=1e-9), pos


def test_the_direction_of_the_path_round_a_corner_turns_from_one_line_to_the_next() -> None:
    """The same path: north on the first line, west on the next, and on the arc the tangent of a
    circle about (6, -10) flown anticlockwise, north-west at its middle; the same turned the other
    way for the mirror image (the corner turning to starboard, its arc about (6, 10))."""
    inside = math.sqrt(0.5)
    for mirror in (1.0, -1.0):
        wall = _corner_wall()
        wall[W_NEXT_TE] *= mirror
        for pos, want in (((0.0, 1.5), (1.0, 0.0)), ((14.0, -25.0), (0.0, -1.0)),
                          ((6.0 + 7.0 * inside, -10.0 + 7.0 * inside), (inside, -inside)),
                          ((6.0 + 10.0 * math.cos(0.3), -10.0 + 10.0 * math.sin(0.3)),
                           (math.sin(0.3), -math.cos(0.3)))):
            pos_m = (pos[0], mirror * pos[1])
            _, dir_n, dir_e = corner_path_offset(wall, *pos_m, 10.0)
            assert (dir_n, dir_e) == pytest.approx((want[0], mirror * want[1]), abs=1e-9), (mirror, pos)

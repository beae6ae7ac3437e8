"""The collision guard (planner.collision_guard): rollouts against worked geometry, and the courses it
lets the vehicle fly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import config_layout as L
from planner.angles import wrap_pi
from planner.collision_guard import (
    CANDIDATE_STEP_RAD,
    CRAWL_SPEED_FRACTION,
    MAX_SAMPLES,
    GuardParams,
    guard_course,
    rollout_clearance,
)
from planner.errors import PlannerError
from planner.scenario import PlannerConfig, Route, Scenario
from planner.simulator import grid_layout_for, pack_config
from planner.sonar import SonarParams
from planner.tasks import CoverageTask, WallFollowingTask, WaypointsTask
from planner.vehicle import VehicleParams
from planner.world import build_world


def _cfg() -> np.ndarray:
    scenario = Scenario(world=build_world([]), route=Route(np.array([[100.0, 0.0]])), task=WaypointsTask(),
                        vehicle=VehicleParams())
    return pack_config(scenario, grid_layout_for(scenario))


def _scratch() -> tuple[np.ndarray, np.ndarray]:
    return np.zeros(5), np.zeros((2, MAX_SAMPLES))


def _points(points: list[tuple[float, float]], pos: tuple[float, float] = (0.0, 0.0)):
    p = np.array(points, dtype=np.float64).reshape(-1, 2)
    d = np.hypot(p[:, 0] - pos[0], p[:, 1] - pos[1])
    return np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]), d


def _rollout(vs: np.ndarray, course: float, pts: list[tuple[float, float]], stop_below_m: float = 0.0,
             speed: float = 1.5) -> float:
    pn, pe, _ = _points(pts)
    state, samples = _scratch()
    return rollout_clearance(vs, course, speed, 0.0, 0.0, _cfg(), pn, pe, pn.shape[0], stop_below_m, state,
                             samples)


def test_a_straight_run_passes_a_point_abeam_at_its_lateral_offset() -> None:
    # heading north at a steady 1.5 m/s: the path is the north axis, a point 3 m east of it at 10 m
    # is passed 3 m off (samples every 0.75 m: the nearest within 0.4 m of the foot)
    vs = np.array([0.0, 0.0, 0.0, 1.5, 0.0])
    assert _rollout(vs, 0.0, [(10.0, 3.0)]) == pytest.approx(3.0, abs=0.03)
    # one turning diameter (2 v / r_max = 21.5 m at 8 deg/s) beyond the turn of 2 yaw time constants
    # (4.5 m): a point 30 m ahead is out of reach, one 24 m ahead is not
    assert _rollout(vs, 0.0, [(30.0, 0.0)]) > 3.0
    assert _rollout(vs, 0.0, [(24.0, 0.0)]) < 1.0


def test_no_points_no_clearance_limit_and_the_command_stands() -> None:
    vs = np.array([0.0, 0.0, 0.3, 1.5, 0.0])
    assert _rollout(vs, 1.0, []) == math.inf
    pn, pe, d = _points([])
    state, samples = _scratch()
    assert guard_course(vs, 1.0, 1.2, 0.0, 0.0, _cfg(), pn, pe, d, 0, 3.0, state, samples) == (1.0, 1.2)


def test_a_turn_that_sweeps_the_bow_through_an_obstacle_is_flown_the_other_way_round() -> None:
    # heading 34 deg to port, a face of points across the starboard bow 9 m ahead (the cluttered
    # transit's reef): the short turn to a course of 116 deg to starboard crosses it
    yaw = math.radians(-34.0)
    vs = np.array([0.0, 0.0, yaw, 1.2, 0.0])
    face = [(9.0 + 0.0 * k, -4.0 + 1.0 * k) for k in range(20)]
    command = math.radians(116.0)
    assert _rollout(vs, command, face, speed=1.2) < 3.0
    pn, pe, d = _points(face)
    state, samples = _scratch()
    course, speed = guard_course(vs, command, 1.2, 0.0, 0.0, _cfg(), pn, pe, d, pn.shape[0], 3.0, state,
                                 samples)
    assert speed == 1.2
    assert wrap_pi(course - yaw) < 0.0  # reached by turning to port
    assert _rollout(vs, course, face, speed=1.2) >= 3.0
    # the nearest such course to the command: the candidate one step nearer it does not keep clear
    nearer = course - math.copysign(CANDIDATE_STEP_RAD, wrap_pi(course - command))
    assert _rollout(vs, nearer, face, speed=1.2) < 3.0


def test_a_command_that_keeps_clear_is_flown_as_it_is() -> None:
    vs = np.array([0.0, 0.0, 0.0, 1.5, 0.0])
    pn, pe, d = _points([(20.0, 8.0), (40.0, -10.0)])
    state, samples = _scratch()
    assert guard_course(vs, 0.1, 1.5, 0.0, 0.0, _cfg(), pn, pe, d, 2, 3.0, state, samples) == (0.1, 1.5)


def test_boxed_in_the_guard_crawls_on_the_course_with_the_most_clearance() -> None:
    # a ring of points 5 m round the vehicle, open nowhere: no course keeps 3 m
    bearings = np.linspace(0.0, 2.0 * math.pi, 72, endpoint=False)
    ring = [(5.0 * math.cos(a), 5.0 * math.sin(a)) for a in bearings]
    vs = np.array([0.0, 0.0, 0.0, 1.5, 0.0])
    pn, pe, d = _points(ring)
    state, samples = _scratch()
    cfg = _cfg()
    course, speed = guard_course(vs, 0.0, 1.5, 0.0, 0.0, cfg, pn, pe, d, pn.shape[0], 3.0, state, samples)
    assert speed == pytest.approx(CRAWL_SPEED_FRACTION * cfg[L.C_CRUISE])
    crawl = [rollout_clearance(vs, k * CANDIDATE_STEP_RAD, speed, 0.0, 0.0, cfg, pn, pe, pn.shape[0], 0.0,
                               state, samples) for k in range(36)]
    assert _rollout(vs, course, ring, speed=speed) == pytest.approx(max(crawl))


def test_already_nearer_than_the_clearance_a_course_that_gets_no_nearer_is_kept() -> None:
    # passing a wall of points 2 m to starboard: nothing keeps 3 m, but running on parallel to it
    # brings the vehicle no nearer than now
    wall = [(float(n), 2.0) for n in range(-10, 60)]
    vs = np.array([0.0, 0.0, 0.0, 1.5, 0.0])
    pn, pe, d = _points(wall)
    state, samples = _scratch()
    cfg = _cfg()
    n = pn.shape[0]
    assert guard_course(vs, 0.0, 1.5, 0.0, 0.0, cfg, pn, pe, d, n, 3.0, state, samples) == (0.0, 1.5)


def test_the_default_clearance_is_two_safety_radii_and_bad_values_are_refused() -> None:
    assert GuardParams().clearance_for(1.5) == 3.0
    assert GuardParams(clearance_m=5.0).clearance_for(1.5) == 5.0
    with pytest.raises(PlannerError):
        GuardParams(clearance_m=0.0)


def test_the_guard_flies_with_fuzzy_and_apf_on_routes_but_not_with_los_nor_along_a_wall() -> None:
    def clearance(kind: str, task: object, guard: GuardParams | None = None) -> float:
        planner = PlannerConfig(kind=kind, guard=guard or GuardParams())  # type: ignore[arg-type]
        scenario = Scenario(world=build_world([[(0.0, 5.0), (100.0, 5.0)]]),
                            route=Route(np.array([[100.0, 0.0]])), task=task, planner=planner)  # type: ignore[arg-type]
        return float(pack_config(scenario, grid_layout_for(scenario))[L.C_GUARD_CLEARANCE])

    assert clearance("fixed_fuzzy", WaypointsTask()) == 3.0
    assert clearance("apf", WaypointsTask(), GuardParams(clearance_m=4.0)) == 4.0
    assert clearance("fixed_fuzzy", WaypointsTask(), GuardParams(enabled=False)) == 0.0
    assert clearance("los", WaypointsTask()) == 0.0
    assert clearance("fixed_fuzzy", WallFollowingTask(wall_side="starboard", wall_distance_m=4.0)) == 0.0


def test_detours_are_planned_on_route_tasks_only_and_with_the_guard() -> None:
    def half(kind: str, task: object, guard: GuardParams | None = None, range_m: float = 50.0) -> float:
        planner = PlannerConfig(kind=kind, guard=guard or GuardParams())  # type: ignore[arg-type]
        scenario = Scenario(world=build_world([[(0.0, 5.0), (100.0, 5.0)]]),
                            route=Route(np.array([[100.0, 0.0]])), task=task, planner=planner,  # type: ignore[arg-type]
                            sonar=SonarParams(range_m=range_m))
        return float(pack_config(scenario, grid_layout_for(scenario))[L.C_DETOUR_HALF])

    # five lookaheads (8 m) either side, or the sonar's reach if less
    assert half("fixed_fuzzy", WaypointsTask()) == 40.0
    assert half("fixed_fuzzy", WaypointsTask(), range_m=30.0) == 30.0
    assert half("apf", CoverageTask(area_m=np.array([[0.0, 0.0], [50.0, 0.0], [50.0, 50.0]]),
                                    lane_spacing_m=10.0)) == 40.0
    assert half("fixed_fuzzy", WaypointsTask(), GuardParams(detour=False)) == 0.0
    assert half("fixed_fuzzy", WaypointsTask(), GuardParams(enabled=False)) == 0.0
    assert half("los", WaypointsTask()) == 0.0
    assert half("fixed_fuzzy", WallFollowingTask(wall_side="starboard", wall_distance_m=4.0)) == 0.0

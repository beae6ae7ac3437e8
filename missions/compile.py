"""Compile a validated :class:`~missions.schema.Mission` into the planner's :class:`Scenario`.

Degrees become radians (through :mod:`missions.units`), lists become ``float64`` arrays, the
current of any kind becomes one :class:`CurrentField`, obstacles keep their mission order as body
numbers (walls first), and the route is finished here: a coverage task's lawnmower is generated
(after any transit waypoints the mission lists) and ``route.a_star`` plans the legs around the
*charted* walls and static obstacles. A ``PlannerError`` raised on the way comes out as a
:class:`MissionError` at the JSON path it concerns.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from missions.bundled_rules import bundled_rules
from missions.current import Current, GridCurrent, TimeSeriesCurrent, UniformCurrent
from missions.environment import AddObstacle, CircleObstacle, CurrentChange, Environment, MoveObstacle
from missions.errors import MissionError
from missions.navigation import navigation_params
from missions.planner_settings import InlineRules, PlannerSettings
from missions.schema import Mission
from missions.sonar_returns import echo_params
from missions.task import CoverageTask, TargetFollowingTask, WallFollowingTask
from missions.types import SEED_MAX
from missions.units import radians_from_degrees, rate_rad_s_from_dps, yaw_rad_from_heading_deg
from planner.collision_guard import GuardParams
from planner.current import CurrentField, GustParams
from planner.errors import PlannerError
from planner.fuzzy import FuzzyParams, FuzzyRules
from planner.potential_field import ApfParams
from planner.scenario import (
    PLANNER_KINDS,
    GridParams,
    LosParams,
    PlannerConfig,
    QLearningParams,
    Route,
    Scenario,
    SimParams,
    TrackerParams,
)
from planner.sonar import SonarParams
from planner.tasks import CoverageTask as CoverageGoal
from planner.tasks import TargetFollowingTask as TargetGoal
from planner.tasks import Task
from planner.tasks import WallFollowingTask as WallGoal
from planner.tasks import WaypointsTask as WaypointsGoal
from planner.vehicle import StartState, VehicleParams
from planner.world import TargetTrack, World, build_world

__all__ = ["compile_mission", "charted_obstacles"]

_SECTIONS = ("vehicle", "start", "sonar", "grid", "environment", "route", "task", "planner", "sim")
_LEADING_PATH = re.compile(r"^([a-z_]+(?:\.[a-z_]+)*)")


class _at:  # noqa: N801 (used as ``with _at("section"):``)
    """Turn a ``PlannerError`` into a ``MissionError`` at the path its message names, else ``section``.

    A class rather than a generator context manager: compilation enters about ten of these per
    mission, on every validation request the service answers.
    """

    __slots__ = ("section",)

    def __init__(self, section: str) -> None:
        self.section = section

    def __enter__(self) -> None:
        return None

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: object) -> None:
        if not isinstance(exc, PlannerError):
            return
        message = str(exc)
        match = _LEADING_PATH.match(message)
        path = self.section
        if match and "." in match.group(1) and match.group(1).split(".")[0] in _SECTIONS:
            path = match.group(1)
        raise MissionError.at(path, message) from exc


def _array(values: object) -> NDArray[np.float64]:
    return np.ascontiguousarray(values, dtype=np.float64)


CHANGE_RAMP_S = 1e-6  # a current change is a step: the old field up to t_s - this, the new from t_s


def _changed_current(field: CurrentField, changes: list[CurrentChange]) -> CurrentField:
    """``field`` with each change's uniform current from its time on (what was after it is dropped)."""
    times, north, east = field.times_s, field.north_mps, field.east_mps
    for change in changes:
        new_n = np.full(north.shape[1:], change.velocity_mps[0])[None]
        new_e = np.full(east.shape[1:], change.velocity_mps[1])[None]
        before = change.t_s - CHANGE_RAMP_S
        if before <= times[0]:
            times, north, east = np.array([change.t_s]), new_n, new_e
            continue
        if times.size == 1:  # a steady field is held before its one sample: it can sit at `before`, so
            # every step before the change samples it exactly (no interpolation between equal maps)
            times, north, east = np.array([before, change.t_s]), np.concatenate([north, new_n]), \
                np.concatenate([east, new_e])
            continue
        keep = times < before
        weight = np.interp(before, times, np.arange(times.size, dtype=np.float64))  # the field at `before`
        k = min(int(weight), times.size - 1)
        w = weight - k
        upper = min(k + 1, times.size - 1)
        at_n = ((1.0 - w) * north[k] + w * north[upper])[None]
        at_e = ((1.0 - w) * east[k] + w * east[upper])[None]
        times = np.concatenate([times[keep], [before, change.t_s]])
        north = np.concatenate([north[keep], at_n, new_n])
        east = np.concatenate([east[keep], at_e, new_e])
    return CurrentField(times, field.origin_m, field.cell_m, north, east, field.gust)


def _current(current: Current, changes: list[CurrentChange] | None = None) -> CurrentField:
    field = _steady_current(current)
    return _changed_current(field, changes) if changes else field


def _steady_current(current: Current) -> CurrentField:
    """The mission's current as written (no timed changes)."""
    gust = GustParams(current.gust.sigma_mps, current.gust.time_constant_s) if current.gust else None
    if isinstance(current, UniformCurrent):
        return CurrentField.uniform(current.velocity_mps, gust)
    if isinstance(current, TimeSeriesCurrent):
        return CurrentField.time_series([s.t_s for s in current.samples],
                                        [s.velocity_mps for s in current.samples], gust)
    assert isinstance(current, GridCurrent)
    north, east = _array(current.u_north_mps), _array(current.v_east_mps)
    times = _array(current.times_s) if current.times_s is not None else np.zeros(1)
    if current.times_s is None:  # steady map: one time sample
        north, east = north[None], east[None]
    return CurrentField(times, _array(current.origin_m), current.cell_m, north, east,
                        gust or GustParams())


def _world(environment: Environment, target: TargetTrack | None) -> World:
    """The truth: obstacles in mission order, then those the changes add; a moved circle is one
    body of several rows, each there from its change to the next."""
    rows: list[list[tuple[Any, ...]]] = []  # per obstacle: its circle rows in time order
    polygons: list[ArrayLike] = []
    kinds: list[str | int] = []  # per obstacle: "circle" or its polygon index
    for obstacle in environment.obstacles:
        if isinstance(obstacle, CircleObstacle):
            kinds.append("circle")
            rows.append([(obstacle.center_m, obstacle.radius_m, obstacle.velocity_mps or (0.0, 0.0),
                          -math.inf, math.inf)])
        else:
            kinds.append(len(polygons))
            rows.append([])
            polygons.append(_array(obstacle.points_m))
    for change in environment.changes:
        if isinstance(change, AddObstacle):
            added = change.obstacle
            kinds.append("circle")
            rows.append([(added.center_m, added.radius_m, added.velocity_mps or (0.0, 0.0), change.t_s,
                          math.inf)])
        elif isinstance(change, MoveObstacle):
            center, radius, velocity, t_on, _ = rows[change.index][-1]
            if t_on >= change.t_s:  # moved as it appears (or twice at once): where it goes
                rows[change.index][-1] = (change.center_m, radius, velocity, t_on, math.inf)
            else:
                rows[change.index][-1] = (center, radius, velocity, t_on, change.t_s)
                rows[change.index].append((change.center_m, radius, velocity, change.t_s, math.inf))
    circles: list[tuple[Any, ...]] = []
    order: list[tuple[str, Any]] = []
    for kind, obstacle_rows in zip(kinds, rows, strict=True):
        if kind != "circle":
            order.append(("polygon", kind))
            continue
        first = len(circles)
        circles.extend(obstacle_rows)
        order.append(("circle", first) if len(obstacle_rows) == 1 else
                     ("circles", list(range(first, len(circles)))))
    walls: list[ArrayLike] = [_array(wall.points_m) for wall in environment.walls]
    names = [wall.name or f"wall {i}" for i, wall in enumerate(environment.walls)]
    return build_world(walls, names, circles, polygons, target=target, body_order=order)


def charted_obstacles(environment: Environment) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """What A* may plan around: segments ``(S, 4) [n0, e0, n1, e1]`` of charted walls and charted
    polygons (closed), and charted static circles ``(C, 3) [n, e, radius]`` (moving ones are not on
    a chart)."""
    segments: list[NDArray[np.float64]] = []
    for wall in environment.walls:
        if wall.charted:
            points = _array(wall.points_m)
            segments.append(np.concatenate([points[:-1], points[1:]], axis=1))
    circles: list[list[float]] = []
    for obstacle in environment.obstacles:
        if not obstacle.charted:
            continue
        if isinstance(obstacle, CircleObstacle):
            if obstacle.velocity_mps is None or not any(obstacle.velocity_mps):
                circles.append([*obstacle.center_m, obstacle.radius_m])
        else:
            points = _array(obstacle.points_m)
            segments.append(np.concatenate([points, np.roll(points, -1, axis=0)], axis=1))
    return (np.concatenate(segments) if segments else np.zeros((0, 4)),
            np.array(circles, dtype=np.float64).reshape(-1, 3))


def _route(mission: Mission) -> Route:
    from planner.route import a_star_waypoints, coverage_waypoints

    start = _array(mission.start.position_m)
    waypoints = _array(mission.route.waypoints_m or []).reshape(-1, 2)
    if waypoints.shape[0] == 0 and isinstance(mission.task, TargetFollowingTask):
        waypoints = start[None]  # the target leads: no route of its own (the start, as a route of one)
    if isinstance(mission.task, CoverageTask):
        lanes_from = waypoints[-1] if waypoints.shape[0] else start
        with _at("task.area_m"):
            lanes = coverage_waypoints(_array(mission.task.area_m), mission.task.lane_spacing_m, lanes_from)
        waypoints = np.concatenate([waypoints, lanes], axis=0)
    a_star = mission.route.a_star
    if a_star is not None:
        segments, circles = charted_obstacles(mission.environment)
        with _at("route.a_star"):
            # plan from the start too; the planner's first row is the start itself
            waypoints = a_star_waypoints(np.concatenate([start[None], waypoints]), segments, circles,
                                         a_star.cell_m, a_star.clearance_m)[1:]
    with _at("route"):
        return Route(waypoints, mission.route.goal_tolerance_m)


def _target(mission: Mission) -> TargetTrack | None:
    if not isinstance(mission.task, TargetFollowingTask):
        return None
    target = mission.task.target
    with _at("task.target"):
        times = _array([sample.t_s for sample in target.track])
        return TargetTrack(times, _array([sample.position_m for sample in target.track]), target.radius_m,
                           target.target_strength_db)


def _task(mission: Mission, target: TargetTrack | None) -> Task:
    task = mission.task
    with _at("task"):
        if isinstance(task, WallFollowingTask):
            names = [wall.name for wall in mission.environment.walls]
            index = names.index(task.wall_name) if task.wall_name is not None else None
            return WallGoal(task.wall_side, task.wall_distance_m, index)
        if isinstance(task, TargetFollowingTask):
            assert target is not None
            return TargetGoal(target, task.follow_distance_m)
        if isinstance(task, CoverageTask):
            return CoverageGoal(_array(task.area_m), task.lane_spacing_m)
        return WaypointsGoal()


def _rules(settings: PlannerSettings, kind: str, rules: FuzzyRules | None,
           task_kind: str) -> FuzzyRules | None:
    if rules is not None:
        return rules
    if isinstance(settings.rules, InlineRules):
        inline = settings.rules
        with _at("planner.rules"):
            return FuzzyRules(_array(inline.centres), _array(inline.widths), _array(inline.consequents),
                              name=inline.name)
    if isinstance(settings.rules, str) and kind.endswith("_fuzzy"):
        raise MissionError.at("planner.rules", f"names the stored rule set {settings.rules!r}, which the "
                              "mission alone cannot resolve: load it and pass it as rules")
    if settings.rules is None:
        return bundled_rules(kind, task_kind)  # None for fixed_fuzzy and route tasks
    return None


def _planner(mission: Mission, kind: str, rules: FuzzyRules | None) -> PlannerConfig:
    settings = mission.planner
    if kind not in PLANNER_KINDS:
        raise MissionError.at("planner.kind", f"must be one of {', '.join(PLANNER_KINDS)}")
    task = mission.task
    with _at("planner"):
        form, sigma_m = settings.target_uncertainty, settings.target_uncertainty_sigma_m
        tracker = TrackerParams(uncertainty_form=form, uncertainty_sigma_m=sigma_m)
        if isinstance(task, TargetFollowingTask) and task.tracker_timeout_s is not None:
            with _at("task.tracker_timeout_s"):
                tracker = TrackerParams(timeout_s=task.tracker_timeout_s, uncertainty_form=form,
                                        uncertainty_sigma_m=sigma_m)
        with _at("planner.apf"):
            apf = ApfParams(**settings.apf.model_dump())
        return PlannerConfig(
            kind=kind,  # type: ignore[arg-type]  # checked against PLANNER_KINDS above
            rules=_rules(settings, kind, rules, task.kind),
            apf=apf,
            fuzzy=FuzzyParams(firing=settings.firing, consequent_form=settings.consequent_form,
                              speed_input=settings.speed_input),
            los=LosParams(lookahead_m=settings.los.lookahead_m, integral_gain=settings.los.integral_gain,
                          every_planner_on_wall=settings.los.every_planner_on_wall),
            tracker=tracker,
            q_learning=QLearningParams(**settings.q_learning.model_dump()),
            guard=GuardParams(**settings.guard.model_dump()),
            echo_bearing=settings.echo_bearing,
            wall_ahead_repels=settings.wall_ahead_repels,
            astern_repels=settings.astern_repels,
        )


def _sim(mission: Mission, seed: int | None) -> SimParams:
    if seed is None:
        seed = mission.sim.seed
    elif isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed <= SEED_MAX:
        raise MissionError.at("sim.seed", f"must be an integer in [0, {SEED_MAX}]")
    with _at("sim"):
        return SimParams(mission.sim.dt_s, mission.sim.max_time_s, int(seed))


def compile_mission(mission: Mission, *, planner_kind: str | None = None, seed: int | None = None,
                    rules: FuzzyRules | None = None) -> Scenario:
    """The planner's :class:`Scenario` for ``mission`` (SI units, radians, numpy arrays).

    Args:
        mission: a validated mission.
        planner_kind: fly this planner instead of ``mission.planner.kind``.
        seed: use this seed instead of ``mission.sim.seed``.
        rules: fuzzy rules to fly (e.g. a loaded stored rule set, or an optimiser's candidate); they
            take precedence over inline ``planner.rules``. Required when the mission names a stored
            rule set by id and a fuzzy planner flies. A mission that names no rules flies the
            bundled set of its planner and task (``missions.bundled_rules``), where one ships.

    Raises:
        MissionError: a value the planner rejects, at its JSON path (``""`` if it cannot be told).
    """
    if not isinstance(mission, Mission):
        raise TypeError(f"compile_mission takes a Mission (see missions.load_mission), not a "
                        f"{type(mission).__name__}")
    kind = planner_kind or mission.planner.kind
    vehicle, start, sonar = mission.vehicle, mission.start, mission.sonar
    with _at("vehicle"):
        vehicle_params = VehicleParams(
            length_m=vehicle.length_m, max_speed_mps=vehicle.max_speed_mps,
            cruise_speed_mps=vehicle.cruise_speed_mps,
            max_yaw_rate_rad_s=rate_rad_s_from_dps(vehicle.max_yaw_rate_dps),
            speed_time_constant_s=vehicle.speed_time_constant_s,
            yaw_time_constant_s=vehicle.yaw_time_constant_s, safety_radius_m=vehicle.safety_radius_m)
    start_state = StartState(position_m=(float(start.position_m[0]), float(start.position_m[1])),
                             depth_m=start.depth_m, yaw_rad=yaw_rad_from_heading_deg(start.heading_deg),
                             speed_mps=start.speed_mps)
    with _at("sonar"):
        sonar_params = SonarParams(
            range_m=sonar.range_m, horizontal_beam_rad=radians_from_degrees(sonar.horizontal_beam_deg),
            vertical_beam_rad=radians_from_degrees(sonar.vertical_beam_deg),
            sector_rad=radians_from_degrees(sonar.sector_deg), step_rad=radians_from_degrees(sonar.step_deg),
            range_noise_m=sonar.range_noise_m, dropout_prob=sonar.dropout_prob,
            rays_per_beam=sonar.rays_per_beam, target_scan=sonar.target_scan,
            echo=echo_params(sonar.returns))
    with _at("grid"):
        grid = GridParams(cell_m=mission.grid.cell_m, discount=mission.grid.discount)
    with _at("environment.current"):
        current = _current(mission.environment.current,
                           [c for c in mission.environment.changes if isinstance(c, CurrentChange)])
    target = _target(mission)
    with _at("environment"):
        world = _world(mission.environment, target)
    return Scenario(world=world, route=_route(mission), task=_task(mission, target), vehicle=vehicle_params,
                    start=start_state, sonar=sonar_params, grid=grid, current=current,
                    planner=_planner(mission, kind, rules), sim=_sim(mission, seed), name=mission.name,
                    navigation=navigation_params(mission.navigation))

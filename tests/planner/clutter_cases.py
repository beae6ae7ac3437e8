"""Random obstacle fields across a straight transit, for generality tests of obstacle avoidance.

A field is drawn from a Generator: rocks (circles) and blocks (rotated rectangles, like a wreck or
a reef) scattered along a route of ``length_m`` from (0, 0) on a random heading, a share of them on
the route's line itself, every two at least ``gap_m`` apart (so there is always a way through), none
near the start or the goal. Helpers return planner Scenarios directly (no JSON).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from planner.current import CurrentField
from planner.scenario import PlannerConfig, Route, Scenario, SimParams
from planner.tasks import WaypointsTask
from planner.vehicle import StartState
from planner.world import build_world

GAP_M = 15.0
CLEAR_ENDS_M = 25.0


def _rectangle(centre: NDArray[np.float64], length_m: float, width_m: float,
               angle_rad: float) -> NDArray[np.float64]:
    u = np.array([math.cos(angle_rad), math.sin(angle_rad)])
    v = np.array([-u[1], u[0]])
    return np.array([centre + sx * 0.5 * length_m * u + sy * 0.5 * width_m * v
                     for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))])


def _gap(a: tuple[NDArray[np.float64], float], b: tuple[NDArray[np.float64], float]) -> float:
    """Gap between two obstacles given as (centre, bounding radius): a lower bound."""
    return float(np.linalg.norm(a[0] - b[0])) - a[1] - b[1]


def clutter_field(rng: np.random.Generator, length_m: float = 300.0, n_obstacles: int = 9,
                  on_line_share: float = 0.4, gap_m: float = GAP_M) -> tuple[list, list, NDArray[np.float64]]:
    """``(circles, polygons, goal_m)`` of a random field; circles as ``build_world`` takes them."""
    heading = rng.uniform(-math.pi, math.pi)
    along_u = np.array([math.cos(heading), math.sin(heading)])
    across_u = np.array([-along_u[1], along_u[0]])
    goal = length_m * along_u
    placed: list[tuple[NDArray[np.float64], float]] = []
    circles: list = []
    polygons: list = []
    tries = 0
    while len(placed) < n_obstacles and tries < 5000:
        tries += 1
        along = rng.uniform(CLEAR_ENDS_M + 10.0, length_m - CLEAR_ENDS_M - 10.0)
        across = rng.uniform(-3.0, 3.0) if rng.uniform() < on_line_share else rng.uniform(-35.0, 35.0)
        centre = along * along_u + across * across_u
        block = rng.uniform() < 0.35
        if block:
            size = (rng.uniform(10.0, 24.0), rng.uniform(5.0, 14.0))
            radius = 0.5 * math.hypot(*size)
        else:
            radius = rng.uniform(2.0, 6.0)
        if min(np.linalg.norm(centre), np.linalg.norm(centre - goal)) < CLEAR_ENDS_M + radius:
            continue
        if any(_gap((centre, radius), other) < gap_m for other in placed):
            continue
        placed.append((centre, radius))
        if block:
            polygons.append(_rectangle(centre, size[0], size[1], rng.uniform(0.0, math.pi)))
        else:
            circles.append((centre, radius, (0.0, 0.0)))
    return circles, polygons, goal


def clutter_scenario(field_seed: int, kind: str = "fixed_fuzzy", current_mps: float = 0.1,
                     **field_args: float) -> Scenario:
    """A transit through ``clutter_field(default_rng(field_seed))`` under a current of
    ``current_mps`` across the route."""
    circles, polygons, goal = clutter_field(np.random.default_rng(field_seed), **field_args)
    heading = math.atan2(goal[1], goal[0])
    across = current_mps * np.array([-math.sin(heading), math.cos(heading)])
    length = float(np.linalg.norm(goal))
    return Scenario(
        world=build_world([], circles=circles, polygons=polygons),
        route=Route(np.array([[0.0, 0.0], goal]), goal_tolerance_m=5.0),
        task=WaypointsTask(),
        start=StartState(position_m=(0.0, 0.0), yaw_rad=heading, speed_mps=1.0),
        current=CurrentField.uniform((float(across[0]), float(across[1]))),
        planner=PlannerConfig(kind=kind),  # type: ignore[arg-type]
        sim=SimParams(dt_s=0.2, max_time_s=3.0 * length / 1.5 + 120.0),
        name=f"clutter-{field_seed}",
    )


def crossing_scenario(field_seed: int, speed_mps: float, kind: str = "fixed_fuzzy", n_boats: int = 2,
                      cruise_mps: float = 1.4) -> Scenario:
    """``clutter_scenario(field_seed)`` with ``n_boats`` boats (circles of 1.5-4 m) crossing the
    route at ``speed_mps``, each within 30 degrees of square to it, from either side, timed to
    reach the route's line within 15 s of the vehicle arriving there at ``cruise_mps``. At
    ``speed_mps = 0`` the same boats lie still on the line, where the moving ones would meet it."""
    scenario = clutter_scenario(field_seed, kind=kind)
    circles, polygons, goal = clutter_field(np.random.default_rng(field_seed))
    rng = np.random.default_rng((field_seed, 1))  # a stream of its own: the field stays the same
    length = float(np.linalg.norm(goal))
    along_u = goal / length
    across_u = np.array([-along_u[1], along_u[0]])
    boats = []
    for _ in range(n_boats):
        along = rng.uniform(CLEAR_ENDS_M + 55.0, length - CLEAR_ENDS_M - 55.0)
        side = rng.choice([-1.0, 1.0])
        skew = rng.uniform(-math.pi / 6.0, math.pi / 6.0)
        heading_u = -side * (math.cos(skew) * across_u + math.sin(skew) * along_u)
        meet_s = along / cruise_mps + rng.uniform(-15.0, 15.0)
        centre = along * along_u - heading_u * speed_mps * meet_s
        boats.append((centre, rng.uniform(1.5, 4.0), tuple(speed_mps * heading_u)))
    world = build_world([], circles=list(circles) + boats, polygons=polygons)
    return dataclasses.replace(scenario, world=world, name=f"{scenario.name}-crossing-{speed_mps:g}")

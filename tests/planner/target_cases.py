"""Target tracks of several shapes, for generality tests of target following (planner Scenarios)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.current import CurrentField, GustParams
from planner.scenario import PlannerConfig, Route, Scenario, SimParams
from planner.sonar import SonarParams
from planner.tasks import TargetFollowingTask
from planner.vehicle import StartState
from planner.world import TargetTrack, build_world


def curving_track(speed_mps: float, duration_s: float, turn_rates_dps: list[tuple[float, float]],
                  start_m: tuple[float, float] = (10.0, 0.0), heading_deg: float = 0.0,
                  dt_s: float = 2.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A track at constant speed whose turn rate changes at ``(t_s, rate_dps)`` breakpoints."""
    n = int(duration_s / dt_s) + 1
    times = np.arange(n) * dt_s
    pos = np.zeros((n, 2))
    pos[0] = start_m
    heading = math.radians(heading_deg)
    for k in range(1, n):
        rate = 0.0
        for t0, r in turn_rates_dps:
            if times[k - 1] >= t0:
                rate = r
        heading += math.radians(rate) * dt_s
        pos[k] = pos[k - 1] + speed_mps * dt_s * np.array([math.cos(heading), math.sin(heading)])
    return times, pos


def target_scenario(times: NDArray[np.float64], positions: NDArray[np.float64], *,
                    follow_m: float = 8.5, current_mps: tuple[float, float] = (0.0, 0.0),
                    kind: str = "fixed_fuzzy", seed: int = 0, sector_deg: float = 120.0,
                    range_m: float = 30.0) -> Scenario:
    track = TargetTrack(times, positions, 1.0)
    return Scenario(
        world=build_world([], target=track),
        route=Route(np.zeros((1, 2)), 5.0),
        task=TargetFollowingTask(track, follow_m),
        start=StartState((0.0, 0.0), 5.0, math.atan2(positions[1, 1] - positions[0, 1],
                                                      positions[1, 0] - positions[0, 0]), 1.0),
        sonar=SonarParams(range_m=range_m, sector_rad=math.radians(sector_deg)),
        current=CurrentField.uniform(current_mps, GustParams(0.03, 30.0)),
        planner=PlannerConfig(kind=kind),
        sim=SimParams(0.2, float(times[-1]), seed),
        name="target",
    )

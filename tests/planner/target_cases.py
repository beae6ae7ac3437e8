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


def stop_and_go_track(speed_mps: float = 1.0, leg_s: float = 60.0, stop_s: float = 60.0,
                      turn_deg: float = 30.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Three straight legs at ``speed_mps``, the target still for ``stop_s`` between them (a diver
    or a vehicle that pauses), the second leg turned ``turn_deg`` off the first and the third back."""
    times = [0.0]
    pos = [np.array([10.0, 0.0])]
    for heading_deg in (0.0, turn_deg, 0.0):
        h = math.radians(heading_deg)
        times += [times[-1] + leg_s, times[-1] + leg_s + stop_s]
        end = pos[-1] + speed_mps * leg_s * np.array([math.cos(h), math.sin(h)])
        pos += [end, end]
    return np.array(times[:-1]), np.array(pos[:-1])


# target tracks of other shapes than the shipped example, for generalisation checks
UNSEEN_TRACKS = {
    "s_curve_1.0": curving_track(1.0, 400.0, [(60.0, 1.5), (150.0, -1.5), (260.0, 1.0)]),
    "fast_1.5": curving_track(1.5, 300.0, [(50.0, 2.0), (120.0, -2.0)]),
    "turn_back_1.5": curving_track(1.5, 300.0, [(80.0, 6.0), (110.0, 0.0)]),
    "turn_back_left_1.0": curving_track(1.0, 300.0, [(60.0, -4.0), (105.0, 0.0), (180.0, 3.0)]),
    "slow_tight_0.6": curving_track(0.6, 400.0, [(40.0, 3.0), (160.0, -3.0), (280.0, 2.0)]),
    "straight_1.2": curving_track(1.2, 300.0, []),
}


def unseen_track_scenarios() -> dict[str, Scenario]:
    """Each unseen track without and with a 0.3 m/s cross current."""
    return {f"{name} cross {cross}": target_scenario(times, positions, current_mps=(0.0, cross))
            for name, (times, positions) in UNSEEN_TRACKS.items() for cross in (0.0, 0.3)}

"""Target tracks of several shapes, for generality tests of target following (planner Scenarios)."""

from __future__ import annotations

import dataclasses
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


def crossing_boat(times: NDArray[np.float64], positions: NDArray[np.float64], meet_s: float, miss_m: float,
                  speed_mps: float, radius_m: float = 2.0) -> tuple[NDArray[np.float64], float,
                                                                     NDArray[np.float64]]:
    """A boat (a circle moving at constant velocity) crossing the target's track at right angles,
    its centre on the track ``miss_m`` ahead of the target's at ``meet_s``: ``(centre at t = 0,
    radius, velocity)``, as ``build_world`` takes circles."""
    north = np.interp(meet_s, times, positions[:, 0])
    east = np.interp(meet_s, times, positions[:, 1])
    k = min(int(np.searchsorted(times, meet_s)), times.shape[0] - 1)
    d = positions[k] - positions[k - 1]
    along = d / np.hypot(d[0], d[1])
    across = np.array([-along[1], along[0]])
    meet_m = np.array([north, east]) + miss_m * along
    velocity = speed_mps * across
    return meet_m - velocity * meet_s, radius_m, velocity


def crossing_scenario(times: NDArray[np.float64], positions: NDArray[np.float64], *, meet_s: float,
                      miss_m: float, boat_speed_mps: float, walls: list[NDArray[np.float64]] | None = None,
                      kind: str = "fixed_fuzzy", current_mps: tuple[float, float] = (0.0, 0.0)) -> Scenario:
    """``target_scenario`` with a boat crossing the target's track (``crossing_boat``) and, if
    given, walls (a quay or a canal's banks)."""
    base = target_scenario(times, positions, kind=kind, current_mps=current_mps)
    track = base.task.target
    boat = crossing_boat(times, positions, meet_s, miss_m, boat_speed_mps)
    return dataclasses.replace(base, world=build_world(walls or [], circles=[boat], target=track),
                               name="target crossing")


# a boat crossing near the target (4-6 m ahead of it, 0.8-1.5 m/s), in open water and in a canal
# 40 m wide; the target's tracks differ from the shipped mission's
CROSSING_CASES = {
    "open, boat 1.0 m/s 4 m ahead": dict(track=curving_track(1.0, 250.0, [(60.0, 1.5), (150.0, -1.5)]),
                                         meet_s=100.0, miss_m=4.0, boat_speed_mps=1.0),
    "open, boat 1.5 m/s 6 m ahead": dict(track=curving_track(1.2, 250.0, [(40.0, -2.0), (120.0, 1.0)]),
                                         meet_s=80.0, miss_m=6.0, boat_speed_mps=1.5),
    "canal, boat 0.8 m/s 5 m ahead": dict(track=curving_track(1.0, 250.0, []), meet_s=120.0, miss_m=5.0,
                                          boat_speed_mps=0.8,
                                          walls=[np.array([[-20.0, -20.0], [400.0, -20.0]]),
                                                 np.array([[-20.0, 20.0], [400.0, 20.0]])]),
}


def crossing_scenarios(kind: str = "fixed_fuzzy") -> dict[str, Scenario]:
    """``CROSSING_CASES`` as Scenarios flown by ``kind``."""
    out = {}
    for name, case in CROSSING_CASES.items():
        times, positions = case["track"]
        out[name] = crossing_scenario(times, positions, meet_s=case["meet_s"], miss_m=case["miss_m"],
                                      boat_speed_mps=case["boat_speed_mps"], walls=case.get("walls"),
                                      kind=kind)
    return out

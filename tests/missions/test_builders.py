"""Mission builders (``missions.builders``): the canal's banks and start against plane geometry, the
target's track against the circle a constant turn rate draws, and both flown to their end."""

from __future__ import annotations

import math

import numpy as np
import pytest

from missions.builders import BANK_OVERRUN_M, CanalSpec, TargetSpec, build_canal, build_target
from missions.compile import compile_mission
from missions.errors import validation_errors
from planner.run_metrics import compute_metrics
from planner.simulator import simulate


def _distance_to_polyline(point: np.ndarray, line: np.ndarray) -> float:
    """Shortest distance from ``point`` to the polyline ``line`` (plane geometry)."""
    best = math.inf
    for a, b in zip(line[:-1], line[1:], strict=True):
        ab = b - a
        t = float(np.clip(np.dot(point - a, ab) / np.dot(ab, ab), 0.0, 1.0))
        best = min(best, float(np.hypot(*(point - (a + t * ab)))))
    return best


def _side(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """> 0 when ``point`` is to starboard of travel from ``a`` to ``b`` (north-east axes)."""
    d, p = b - a, point - a
    return float(d[0] * p[1] - d[1] * p[0])


@pytest.mark.parametrize("side", ["starboard", "port"])
def test_canal_banks_lie_half_a_width_from_the_centreline(side: str) -> None:
    centre = np.array([[0.0, 0.0], [150.0, 0.0], [250.0, 60.0], [250.0, 200.0]])
    mission = build_canal(CanalSpec(centreline_m=[tuple(p) for p in centre], width_m=24.0, wall_side=side,
                                    wall_distance_m=5.0))
    walls = {w.name: np.asarray(w.points_m) for w in mission.environment.walls}
    overrun = centre.copy()  # the centreline run on past both ends, as the banks are
    overrun[0] -= [BANK_OVERRUN_M, 0.0]
    overrun[-1] += [0.0, BANK_OVERRUN_M]
    followed, other = walls[f"{side} bank"], walls[f"{'port' if side == 'starboard' else 'starboard'} bank"]
    assert mission.task.wall_name == f"{side} bank" and mission.task.wall_side == side
    for bank in (followed, other):
        for k in range(len(overrun) - 1):  # each bank leg parallel to its centreline leg, 12 m off
            a, b = overrun[k], overrun[k + 1]
            for vertex in bank[k : k + 2]:
                assert abs(_side(vertex, a, b)) / np.hypot(*(b - a)) == pytest.approx(12.0, abs=0.02)
    sign = 1.0 if side == "starboard" else -1.0
    assert sign * _side(followed[1], centre[0], centre[1]) > 0 > sign * _side(other[1], centre[0], centre[1])
    start = np.asarray(mission.start.position_m)
    assert _distance_to_polyline(start, followed) == pytest.approx(5.0, abs=0.02)
    assert _distance_to_polyline(start, other) == pytest.approx(19.0, abs=0.02)
    assert mission.start.heading_deg == 0.0  # the first leg runs north
    np.testing.assert_allclose(followed[0], [-BANK_OVERRUN_M, sign * 12.0], atol=0.01)  # past the start
    goal = np.asarray(mission.route.waypoints_m[-1])
    assert _distance_to_polyline(goal, followed) == pytest.approx(5.0, abs=0.02)


def test_a_target_turning_steadily_draws_a_circle_of_radius_speed_over_rate() -> None:
    spec = TargetSpec(speed_mps=1.2, turn_rate_dps=2.0, duration_s=120.0, heading_deg=90.0,
                      start_distance_m=10.0)
    track = np.array([s.position_m for s in build_target(spec).task.target.track])
    radius = 1.2 / math.radians(2.0)
    centre = np.array([0.0, 10.0]) + radius * np.array([-1.0, 0.0])  # heading east, turning to starboard
    np.testing.assert_allclose(np.hypot(*(track - centre).T), radius, atol=0.02)
    straight = build_target(TargetSpec(speed_mps=0.8, duration_s=100.0)).task.target.track
    assert straight[-1].t_s == 100.0 and straight[-1].position_m == pytest.approx((10.0 + 80.0, 0.0))


def test_a_weaving_target_reverses_its_turn_every_half_period() -> None:
    spec = TargetSpec(turn_rate_dps=3.0, weave_period_s=40.0, duration_s=80.0)
    track = build_target(spec).task.target.track
    points = np.array([s.position_m for s in track])
    legs = np.diff(points, axis=0)
    turns = np.sign(legs[:-1, 0] * legs[1:, 1] - legs[:-1, 1] * legs[1:, 0])  # + to starboard
    assert list(turns[:3]) == [1, 1, 1] and list(turns[4:7]) == [-1, -1, -1] and turns[8] == 1


def test_bad_builder_input_names_the_field() -> None:
    cases = [
        (dict(centreline_m=[(0, 0), (100, 0)], width_m=10.0, wall_distance_m=12.0), "wall_distance_m"),
        (dict(centreline_m=[(0, 0), (0, 0), (100, 0)]), "centreline_m[1]"),
        (dict(centreline_m=[(0, 0)]), "centreline_m"),
        (dict(centreline_m=[(0, 0), (100, 0)], width_m=float("nan")), "width_m"),
    ]
    for fields, path in cases:
        with pytest.raises(ValueError) as caught:
            CanalSpec(**fields)  # type: ignore[arg-type]
        assert [e["path"] for e in validation_errors(caught.value)] == [path]  # type: ignore[arg-type]


@pytest.mark.parametrize("spec", [
    CanalSpec(centreline_m=[(0, 0), (150, 0), (250, 60), (400, 60)], width_m=24.0),
    CanalSpec(centreline_m=[(0, 0), (200, -40)], wall_side="port", width_m=16.0, current_mps=(0.1, -0.1)),
], ids=["bends", "port"])
def test_a_built_canal_is_flown_to_its_goal(spec: CanalSpec) -> None:
    result = simulate(compile_mission(build_canal(spec)), rngs=[np.random.default_rng(s) for s in range(3)],
                      record_pings=False)
    for b in range(3):
        metrics = compute_metrics(result, b)
        assert metrics["reached_goal"] and metrics["collisions"] == 0
        assert metrics["wall_distance_rmse_m"] < 1.2, metrics


def test_a_built_target_is_held_in_the_band() -> None:
    spec = TargetSpec(speed_mps=1.0, turn_rate_dps=1.5, weave_period_s=160.0, duration_s=200.0)
    mission = build_target(spec)
    result = simulate(compile_mission(mission), rngs=[np.random.default_rng(s) for s in range(3)],
                      record_pings=False)
    for b in range(3):
        metrics = compute_metrics(result, b)
        assert metrics["target_band_frac"] > 0.9 and metrics["track_losses"] == 0, metrics

"""Mechanically scanned sonar (planner.sonar): ping period from the sound speed, parameter
validation, the head's sweep (bounce within the sector, or round and round at 360 degrees) and the
sweep held to a window on a tracked target."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.errors import PlannerError
from planner.sonar import (
    SCAN_MIN_HALF_RAD,
    SOUND_SPEED_MPS,
    SonarParams,
    advance_head,
    advance_head_within,
    beam_offsets,
    target_scan_window,
)


@pytest.mark.parametrize(("range_m", "min_period_s", "expected_s"),
                         [(60.0, 0.0, 0.08), (150.0, 0.0, 0.2), (7.5, 0.0, 0.01), (60.0, 0.5, 0.5),
                          (60.0, 0.05, 0.08), (300.0, 0.4, 0.4)])
def test_ping_period_is_two_way_travel_time(range_m: float, min_period_s: float, expected_s: float) -> None:
    assert SOUND_SPEED_MPS == 1500.0
    params = SonarParams(range_m=range_m, min_ping_period_s=min_period_s)
    assert params.ping_period_s == pytest.approx(expected_s, rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"range_m": 0.0}, "sonar.range_m"),
        ({"range_m": -5.0}, "sonar.range_m"),
        ({"sector_rad": 0.0}, "sonar.sector"),
        ({"sector_rad": 2.0 * math.pi + 0.01}, "sonar.sector"),
        ({"step_rad": 0.0}, "sonar.step"),
        ({"sector_rad": math.radians(10.0), "step_rad": math.radians(12.0)}, "sonar.step"),
        ({"dropout_prob": 1.0}, "sonar.dropout_prob"),
        ({"dropout_prob": -0.1}, "sonar.dropout_prob"),
        ({"range_noise_m": -0.1}, "sonar.range_noise_m"),
        ({"horizontal_beam_rad": 0.0}, "beam width"),
        ({"rays_per_beam": 0}, "sonar.rays_per_beam"),
        ({"rays_per_beam": 17}, "sonar.rays_per_beam"),
    ],
)
def test_sonar_params_validation(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(PlannerError, match=match):
        SonarParams(**kwargs)


@pytest.mark.parametrize(("sector_deg", "full"), [(180.0, False), (359.0, False), (360.0, True)])
def test_full_circle_flag(sector_deg: float, full: bool) -> None:
    assert SonarParams(sector_rad=math.radians(sector_deg)).full_circle is full


def _sweep(sector_deg: float, step_deg: float, pings: int) -> np.ndarray:
    params = SonarParams(sector_rad=math.radians(sector_deg), step_rad=math.radians(step_deg))
    angle, direction = 0.0, 1.0
    angles = [angle]
    for _ in range(pings):
        angle, direction = advance_head(angle, direction, params.step_rad, 0.5 * params.sector_rad,
                                        params.full_circle)
        angles.append(angle)
    return np.array(angles)


@pytest.mark.parametrize(("sector_deg", "step_deg"), [(180.0, 1.8), (90.0, 0.9), (120.0, 3.0), (60.0, 6.0)])
def test_sector_sweep_bounces_at_the_edges(sector_deg: float, step_deg: float) -> None:
    cycle = round(2.0 * sector_deg / step_deg)  # pings per back-and-forth cycle
    angles = _sweep(sector_deg, step_deg, 3 * cycle)
    half = math.radians(0.5 * sector_deg)
    step = math.radians(step_deg)
    assert np.all(np.abs(angles) <= half + 1e-9)  # never beyond the half sector
    assert angles.max() == pytest.approx(half, abs=1e-9)
    assert angles.min() == pytest.approx(-half, abs=1e-9)
    np.testing.assert_allclose(np.abs(np.diff(angles)), step, atol=1e-9)  # one step per ping, no dwell
    # 0 -> +half, bounce, -> -half, bounce, -> 0: first return to the start heading forward after `cycle`
    quarter = cycle // 4
    assert angles[quarter] == pytest.approx(half, abs=1e-9)
    assert angles[3 * quarter] == pytest.approx(-half, abs=1e-9)
    np.testing.assert_allclose(angles[cycle:], angles[:-cycle], atol=1e-9)
    returns = [k for k in range(1, len(angles) - 1) if abs(angles[k]) < 1e-9 and angles[k + 1] > angles[k]]
    assert returns[0] == cycle


def test_paper_sonar_sweep_is_200_pings_per_cycle() -> None:
    angles = _sweep(180.0, 1.8, 200)
    assert np.degrees(angles[50]) == pytest.approx(90.0, abs=1e-9)
    assert np.degrees(angles[51]) == pytest.approx(88.2, abs=1e-9)
    assert np.degrees(angles[150]) == pytest.approx(-90.0, abs=1e-9)
    assert angles[200] == pytest.approx(0.0, abs=1e-9)


def test_full_circle_wraps_in_minus_pi_to_pi() -> None:
    angles = _sweep(360.0, 1.8, 1000)
    assert np.all((angles >= -math.pi) & (angles < math.pi))
    steps = (np.diff(angles) + math.pi) % (2.0 * math.pi) - math.pi  # always one step forward
    np.testing.assert_allclose(steps, math.radians(1.8), atol=1e-9)
    np.testing.assert_allclose(angles[200::200], 0.0, atol=1e-9)  # one revolution per 200 pings


def test_full_circle_keeps_direction() -> None:
    assert advance_head(3.1, 1.0, 0.1, math.pi, True) == pytest.approx((3.2 - 2.0 * math.pi, 1.0))
    assert advance_head(0.0, -1.0, 0.1, math.pi, True) == pytest.approx((0.1, -1.0))


@pytest.mark.parametrize(("width_deg", "rays", "expected_deg"),
                         [(3.0, 1, [0.0]), (3.0, 3, [-1.5, 0.0, 1.5]), (6.0, 4, [-3.0, -1.0, 1.0, 3.0])])
def test_beam_offsets_span_the_beam(width_deg: float, rays: int, expected_deg: list[float]) -> None:
    out = np.empty(rays)
    beam_offsets(math.radians(width_deg), rays, out)
    np.testing.assert_allclose(np.degrees(out), expected_deg, atol=1e-12)


@pytest.mark.parametrize(("sector_deg", "step_deg", "range_m"), [(120.0, 1.8, 30.0), (180.0, 1.8, 60.0),
                                                                 (90.0, 3.0, 100.0), (360.0, 1.8, 30.0)])
def test_revisit_is_the_longest_gap_between_passes_over_a_bearing(sector_deg: float, step_deg: float,
                                                                    range_m: float) -> None:
    """Sweeping the head ping by ping, the longest gap between two pings on one bearing (over
    every bearing of the sector) is ``revisit_s``: the sweep there and back, for a bearing at an edge
    of the sector; a turn of the circle for a full-circle sonar. To within two pings: a sector of
    120 degrees is not a whole number of 1.8-degree steps, and the head bounces at its edges."""
    params = SonarParams(range_m=range_m, sector_rad=math.radians(sector_deg),
                         step_rad=math.radians(step_deg))
    cycle = round((360.0 if params.full_circle else 2.0 * sector_deg) / step_deg)
    angles = _sweep(sector_deg, step_deg, 4 * cycle)
    longest = 0
    for bearing in np.unique(np.round(angles, 9)):
        pings = np.flatnonzero(np.abs(np.angle(np.exp(1j * (angles - bearing)))) < 1e-6)
        longest = max(longest, int(np.diff(pings).max()))
    assert abs(longest * params.ping_period_s - params.revisit_s) <= 2.0 * params.ping_period_s


def test_the_target_scan_window_spans_the_target_and_the_bow() -> None:
    # dead ahead at 8.5 m, 5 m of extent (radius, uncertainty and margin): +- atan(5 / 8.5)
    centre, half = target_scan_window(0.0, 8.5, 5.0)
    assert (centre, half) == pytest.approx((0.0, math.atan2(5.0, 8.5)))
    # 60 degrees to starboard at 10 m: from 10 degrees to port of the bow to 60 + 26.57 degrees
    centre, half = target_scan_window(math.radians(60.0), 10.0, 5.0)
    lo, hi = -10.0, 60.0 + math.degrees(math.atan2(5.0, 10.0))
    assert (math.degrees(centre), math.degrees(half)) == pytest.approx((0.5 * (lo + hi), 0.5 * (hi - lo)))
    # far off and small: still the bow's +- 10 degrees, with the target inside
    centre, half = target_scan_window(math.radians(-3.0), 200.0, 2.0)
    assert (centre, half) == pytest.approx((0.0, SCAN_MIN_HALF_RAD))


@pytest.mark.parametrize(("start_deg", "full_circle"), [(-90.0, False), (90.0, False), (0.0, False),
                                                          (170.0, True), (-120.0, True)])
def test_the_head_goes_to_the_window_and_sweeps_across_it(start_deg: float, full_circle: bool) -> None:
    """From anywhere the head steps towards a window of +- 20 degrees round 30 degrees (the shorter
    way round a circle), never more than a step a ping, then sweeps to and fro across it: every
    later ping within the window (to a step), each pass from edge to edge, 40 / 1.8 steps (to a
    step and a half: it turns at the last step within)."""
    step = math.radians(1.8)
    centre, half = math.radians(30.0), math.radians(20.0)
    angle, direction = math.radians(start_deg), 1.0
    angles = [angle]
    for _ in range(300):
        angle, direction = advance_head_within(angle, direction, step, math.radians(90.0), full_circle,
                                               centre, half)
        angles.append(angle)
    moves = np.abs(np.angle(np.exp(1j * np.diff(angles))))
    assert np.allclose(moves, step)
    rel = np.angle(np.exp(1j * (np.array(angles) - centre)))
    first_in = int(np.flatnonzero(np.abs(rel) <= half + 1e-9)[0])
    # the shorter way: no more steps than the angle to the window's near edge, plus one
    gap = max(abs(math.remainder(math.radians(start_deg) - centre, 2.0 * math.pi)) - half, 0.0)
    assert first_in <= gap / step + 1
    later = rel[first_in:]
    assert np.all(np.abs(later) <= half + step + 1e-9)
    turns = np.flatnonzero(np.diff(np.sign(np.diff(later))) != 0) + 1
    assert len(turns) >= 10
    assert np.all(np.abs(np.diff(turns) - 2.0 * half / step) <= 1.5)  # the head turns short of an edge


def test_a_window_partly_outside_a_sector_sweeps_only_the_part_inside() -> None:
    step, limit = math.radians(1.8), math.radians(60.0)
    angle, direction = 0.0, 1.0
    seen = []
    for _ in range(400):
        angle, direction = advance_head_within(angle, direction, step, limit, False, math.radians(55.0),
                                               math.radians(20.0))
        seen.append(angle)
    later = np.degrees(seen[40:])
    assert later.max() <= 60.0 + 1e-9 and later.min() >= 35.0 - 1.8 - 1e-9
    assert later.max() > 60.0 - 1.8 and later.min() < 35.0 + 1.8

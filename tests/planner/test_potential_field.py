"""APF force laws (planner.potential_field): attraction layers of eq 9 in both forms, the
velocity-relative Khatib repulsion of eqs 5 / 12, and parameter validation."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planner import config_layout as L
from planner.errors import PlannerError
from planner.potential_field import ATTRACTION_FORMS, ApfParams, attraction_magnitude, repulsion_magnitude
from planner.simulator import grid_layout_for, pack_config
from planner.tasks import TARGET_BAND_ABOVE_M
from tests.planner.target_cases import curving_track, target_scenario

FAST = settings(max_examples=200, deadline=None)
CONVENTIONAL = ATTRACTION_FORMS["conventional"]
AS_PRINTED = ATTRACTION_FORMS["as_printed"]
GAIN = st.floats(0.01, 100.0)
RADIUS = st.floats(0.1, 100.0)


@pytest.mark.parametrize(
    ("k", "d", "gamma", "form", "expected"),
    [
        (2.0, 3.0, 10.0, CONVENTIONAL, 6.0),  # inside: k d
        (2.0, 10.0, 10.0, CONVENTIONAL, 20.0),  # at the switch
        (2.0, 25.0, 10.0, CONVENTIONAL, 20.0),  # outside: conic, k gamma
        (2.0, 3.0, 10.0, AS_PRINTED, 6.0),
        (2.0, 25.0, 10.0, AS_PRINTED, 1250.0),  # outside: k d^2
        (0.5, 0.0, 1.0, CONVENTIONAL, 0.0),
    ],
)
def test_attraction_values(k: float, d: float, gamma: float, form: int, expected: float) -> None:
    assert attraction_magnitude(k, d, gamma, form) == pytest.approx(expected, rel=1e-12)


@FAST
@given(GAIN, st.floats(0.0, 1.0), RADIUS)
def test_conventional_attraction_inside_and_outside(k: float, frac: float, gamma: float) -> None:
    inside = frac * gamma
    outside = gamma * (1.0 + 10.0 * frac) + 1e-9
    assert attraction_magnitude(k, inside, gamma, CONVENTIONAL) == pytest.approx(k * inside, rel=1e-12)
    assert attraction_magnitude(k, outside, gamma, CONVENTIONAL) == pytest.approx(k * gamma, rel=1e-12)


@FAST
@given(GAIN, RADIUS)
def test_conventional_attraction_continuous_at_gamma(k: float, gamma: float) -> None:
    eps = 1e-9 * gamma
    left = attraction_magnitude(k, gamma - eps, gamma, CONVENTIONAL)
    right = attraction_magnitude(k, gamma + eps, gamma, CONVENTIONAL)
    assert left == pytest.approx(k * gamma, rel=1e-8)
    assert right == pytest.approx(left, rel=1e-8)


@FAST
@given(GAIN, RADIUS, st.floats(0.0, 1.0))
def test_as_printed_attraction(k: float, gamma: float, frac: float) -> None:
    inside = frac * gamma
    outside = gamma * (1.0 + frac) + 1e-6
    assert attraction_magnitude(k, inside, gamma, AS_PRINTED) == pytest.approx(k * inside, rel=1e-12)
    assert attraction_magnitude(k, outside, gamma, AS_PRINTED) == pytest.approx(k * outside**2, rel=1e-12)


@FAST
@given(GAIN, RADIUS)
def test_as_printed_attraction_jumps_at_gamma(k: float, gamma: float) -> None:
    """Left limit k gamma, right limit k gamma^2: the jump is k (gamma^2 - gamma), zero only at gamma = 1."""
    left = attraction_magnitude(k, gamma, gamma, AS_PRINTED)
    right = attraction_magnitude(k, math.nextafter(gamma, math.inf), gamma, AS_PRINTED)
    assert right - left == pytest.approx(k * (gamma**2 - gamma), rel=1e-6, abs=1e-9 * k * gamma)


def test_as_printed_is_continuous_only_at_unit_gamma() -> None:
    k = 3.0
    left = attraction_magnitude(k, 1.0, 1.0, AS_PRINTED)
    right = attraction_magnitude(k, math.nextafter(1.0, 2.0), 1.0, AS_PRINTED)
    assert right - left == pytest.approx(0.0, abs=1e-12)
    jump = attraction_magnitude(k, 2.000001, 2.0, AS_PRINTED) - attraction_magnitude(k, 2.0, 2.0, AS_PRINTED)
    assert jump == pytest.approx(k * (4.0 - 2.0), rel=1e-5)


@pytest.mark.parametrize(
    ("k_rep", "d", "d_max", "xi", "v", "expected"),
    [
        (6.0, 2.0, 8.0, 0.0, 1.0, 6.0 * (0.5 - 0.125)),  # eq 5
        (6.0, 2.0, 8.0, 0.5, 2.0, 6.0 * 2.0 * (0.5 - 0.125)),  # eq 12: (1 + xi v)
        (1.0, 1.0, 4.0, 0.0, 0.0, 0.75),
        (6.0, 8.0, 8.0, 0.5, 2.0, 0.0),  # at d_max
        (6.0, 20.0, 8.0, 0.5, 2.0, 0.0),  # beyond
        (1.0, 0.01, 4.0, 0.0, 0.0, 1.0 / 0.05 - 0.25),  # distance floored at 5 cm
    ],
)
def test_repulsion_values(k_rep: float, d: float, d_max: float, xi: float, v: float, expected: float) -> None:
    assert repulsion_magnitude(k_rep, d, d_max, xi, v) == pytest.approx(expected, rel=1e-12, abs=1e-15)


@FAST
@given(GAIN, st.floats(0.05, 100.0), st.floats(0.1, 100.0), st.floats(0.0, 2.0), st.floats(0.0, 5.0))
def test_repulsion_formula(k_rep: float, d: float, d_max: float, xi: float, v: float) -> None:
    expected = k_rep * (1.0 + xi * v) * (1.0 / d - 1.0 / d_max) if d < d_max else 0.0
    assert repulsion_magnitude(k_rep, d, d_max, xi, v) == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert repulsion_magnitude(k_rep, d, d_max, 0.0, v) == pytest.approx(
        repulsion_magnitude(k_rep, d, d_max, xi, 0.0), rel=1e-12, abs=1e-12)  # eq 12 -> eq 5


@FAST
@given(GAIN, st.floats(0.1, 100.0), st.floats(0.0, 2.0), st.floats(0.0, 5.0))
def test_repulsion_vanishes_continuously_at_d_max(k_rep: float, d_max: float, xi: float, v: float) -> None:
    assert repulsion_magnitude(k_rep, d_max, d_max, xi, v) == 0.0
    inside = repulsion_magnitude(k_rep, d_max * (1.0 - 1e-9), d_max, xi, v)
    assert 0.0 <= inside <= k_rep * (1.0 + xi * v) * 2e-9 / d_max


@FAST
@given(GAIN, st.floats(0.0, 200.0), st.floats(0.0, 200.0), st.floats(0.1, 100.0), st.floats(0.0, 2.0),
       st.floats(0.0, 5.0))
def test_repulsion_non_increasing_in_distance(k_rep: float, d1: float, d2: float, d_max: float, xi: float,
                                              v: float) -> None:
    assume(d1 != d2)
    near, far = min(d1, d2), max(d1, d2)
    f_near = repulsion_magnitude(k_rep, near, d_max, xi, v)
    f_far = repulsion_magnitude(k_rep, far, d_max, xi, v)
    assert f_near >= f_far >= 0.0
    if 0.05 <= near < far < d_max:
        assert f_near > f_far  # strictly decreasing above the floor


def test_apf_params_defaults() -> None:
    params = ApfParams()
    assert params.attraction_code == CONVENTIONAL
    assert ApfParams(attraction_form="as_printed").attraction_code == AS_PRINTED


@pytest.mark.parametrize(("follow_m", "band_edge_m"), [(8.5, 10.0), (15.0, 16.5), (5.0, 6.5)])
def test_the_target_layer_is_the_follow_band_s_outer_edge_unless_set(follow_m: float,
                                                                      band_edge_m: float) -> None:
    """SPEC's band for the paper's 8.5 m is 7.5 to 10 m: the target's quadratic layer ends where the
    band does (10 m, the radius every run before had), and moves with the follow distance; a
    radius set in the mission stands. The simulator packs the layer of the scenario's task."""
    assert follow_m + TARGET_BAND_ABOVE_M == band_edge_m
    assert ApfParams().target_layer_m(follow_m) == band_edge_m
    assert ApfParams(gamma_target_m=10.0).target_layer_m(follow_m) == 10.0
    times, positions = curving_track(1.0, 60.0, [])
    for apf, expected_m in ((ApfParams(), band_edge_m), (ApfParams(gamma_target_m=7.0), 7.0)):
        scenario = target_scenario(times, positions, follow_m=follow_m)
        scenario = replace(scenario, planner=replace(scenario.planner, apf=apf))
        assert pack_config(scenario, grid_layout_for(scenario))[L.C_GAMMA_TARGET] == expected_m


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"k_rep": -1.0}, "k_rep"), ({"k_att": -0.1}, "k_att"), ({"xi": -0.5}, "xi"),
        ({"d_max_m": 0.0}, "d_max_m"), ({"gamma_goal_m": -1.0}, "gamma_goal_m"),
        ({"gamma_target_m": 0.0}, "gamma_target_m"), ({"lambda_goal": 1.01}, "lambda_goal"),
        ({"lambda_goal": -0.01}, "lambda_goal"), ({"attraction_form": "quadratic"}, "attraction_form"),
    ],
)
def test_apf_params_validation(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(PlannerError, match=match):
        ApfParams(**kwargs)  # type: ignore[arg-type]

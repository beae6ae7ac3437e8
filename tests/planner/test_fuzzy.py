"""Takagi-Sugeno rule firing (planner.fuzzy): normalisation, type-2 reduces to type-1, Gaussian
products against hand-computed values, the fixed rule base's situations, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.errors import PlannerError
from planner.fuzzy import (
    DONT_CARE_WIDTH,
    N_CONSEQUENTS,
    N_INPUTS,
    N_RULES,
    FuzzyParams,
    FuzzyRules,
    fire_rules,
    fire_rules_batch,
    fixed_rules,
)

FAST = settings(max_examples=200, deadline=None)
INPUTS = st.lists(st.floats(0.0, 1.0), min_size=N_INPUTS, max_size=N_INPUTS)
FIRING = st.sampled_from(["type1", "interval_type2"])
CONSEQUENTS = np.tile([1.0, 10.0, 5.0, 0.3, 0.5, 1.0], (N_RULES, 1))
DONT_CARE = 2.0 * DONT_CARE_WIDTH


def _random_rules(seed: int) -> FuzzyRules:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0.0, 1.0, size=(N_RULES, N_INPUTS))
    widths = rng.uniform(0.05, 1.0, size=(N_RULES, N_INPUTS))
    widths[rng.random(size=widths.shape) < 0.3] = DONT_CARE
    return FuzzyRules(centres, widths, CONSEQUENTS)


def _all_dont_care() -> tuple[np.ndarray, np.ndarray]:
    return np.full((N_RULES, N_INPUTS), 0.5), np.full((N_RULES, N_INPUTS), DONT_CARE)


@FAST
@given(st.lists(INPUTS, min_size=1, max_size=8), FIRING, st.floats(0.0, 0.9), st.integers(0, 2**32 - 1))
def test_strengths_are_normalised(xs: list[list[float]], firing: str, spread: float, seed: int) -> None:
    params = FuzzyParams(firing=firing, type2_spread=spread)  # type: ignore[arg-type]
    for rules in (fixed_rules(), _random_rules(seed)):
        strengths = fire_rules_batch(np.array(xs), rules, params)
        assert strengths.shape == (len(xs), N_RULES)
        assert np.all(strengths >= 0.0)
        np.testing.assert_allclose(strengths.sum(axis=1), 1.0, atol=1e-12)


@FAST
@given(st.lists(INPUTS, min_size=1, max_size=8), st.integers(0, 2**32 - 1))
def test_type2_with_zero_spread_is_type1(xs: list[list[float]], seed: int) -> None:
    for rules in (fixed_rules(), _random_rules(seed)):
        type1 = fire_rules_batch(np.array(xs), rules, FuzzyParams(firing="type1"))
        type2 = fire_rules_batch(np.array(xs), rules, FuzzyParams(firing="interval_type2", type2_spread=0.0))
        np.testing.assert_allclose(type2, type1, rtol=1e-12, atol=1e-15)


def test_scalar_kernel_matches_batch() -> None:
    x = np.linspace(0.0, 1.0, N_INPUTS)
    rules = fixed_rules()
    out = np.empty(N_RULES)
    fire_rules(x, rules.centres, rules.widths, 1, 0.2, out)
    np.testing.assert_array_equal(out, fire_rules_batch(x, rules, FuzzyParams(firing="interval_type2"))[0])


@FAST
@given(INPUTS, FIRING)
def test_all_dont_care_rules_fire_equally(x: list[float], firing: str) -> None:
    centres, widths = _all_dont_care()
    rules = FuzzyRules(centres, widths, CONSEQUENTS)
    strengths = fire_rules_batch(np.array(x), rules, FuzzyParams(firing=firing))  # type: ignore[arg-type]
    np.testing.assert_allclose(strengths, 1.0 / N_RULES, atol=1e-15)


def test_dont_care_rule_fires_like_a_perfect_match() -> None:
    """Rule 0 ignores every input (strength 1); rule 1 matches x exactly (exp(0) = 1); the others are
    far off (strength ~ 0): normalised, rules 0 and 1 share the weight equally."""
    x = np.array([0.1, 0.9, 0.4, 0.3, 0.7, 0.2, 0.6, 0.5, 0.8])
    centres = np.full((N_RULES, N_INPUTS), 10.0)
    widths = np.full((N_RULES, N_INPUTS), 0.1)
    widths[0] = DONT_CARE_WIDTH + 1.0
    centres[1] = x
    strengths = fire_rules_batch(x, FuzzyRules(centres, widths, CONSEQUENTS), FuzzyParams())[0]
    np.testing.assert_allclose(strengths[:2], 0.5, atol=1e-12)
    np.testing.assert_allclose(strengths[2:], 0.0, atol=1e-12)


@pytest.mark.parametrize("x_value", [0.0, 0.5, 0.55, 1.0])
def test_gaussian_membership_against_hand_computation(x_value: float) -> None:
    """Rule 0 has one active input (c = 0.2, s = 0.1), the other 7 rules fire 1:
    type-1 w0 = exp(-(x - c)^2 / (2 s^2)), out0 = w0 / (w0 + 7); type-2 averages the normalised
    strengths with widths s (1 -/+ spread)."""
    centres, widths = _all_dont_care()
    centres[0, 3], widths[0, 3] = 0.2, 0.1
    rules = FuzzyRules(centres, widths, CONSEQUENTS)
    x = np.full(N_INPUTS, 0.5)
    x[3] = x_value
    w0 = math.exp(-((x_value - 0.2) ** 2) / (2 * 0.1**2))
    type1 = fire_rules_batch(x, rules, FuzzyParams())[0]
    assert type1[0] == pytest.approx(w0 / (w0 + 7.0), rel=1e-12)
    np.testing.assert_allclose(type1[1:], 1.0 / (w0 + 7.0), rtol=1e-12)
    lo = math.exp(-((x_value - 0.2) ** 2) / (2 * (0.1 * 0.8) ** 2))
    hi = math.exp(-((x_value - 0.2) ** 2) / (2 * (0.1 * 1.2) ** 2))
    type2 = fire_rules_batch(x, rules, FuzzyParams(firing="interval_type2", type2_spread=0.2))[0]
    assert type2[0] == pytest.approx(0.5 * (lo / (lo + 7.0) + hi / (hi + 7.0)), rel=1e-12)


def test_no_rule_firing_falls_back_to_rule_zero() -> None:
    centres = np.full((N_RULES, N_INPUTS), 1000.0)
    widths = np.full((N_RULES, N_INPUTS), 0.05)
    rules = FuzzyRules(centres, widths, CONSEQUENTS)
    strengths = fire_rules_batch(np.zeros(N_INPUTS), rules, FuzzyParams())[0]
    np.testing.assert_array_equal(strengths, np.eye(N_RULES)[0])


# ---- the fixed rule base ------------------------------------------------------------------------------

@pytest.mark.parametrize("firing", ["type1", "interval_type2"])
def test_fixed_rules_all_far_cruise_is_strongest(firing: str) -> None:
    strengths = fire_rules_batch(np.ones(N_INPUTS), fixed_rules(), FuzzyParams(firing=firing))[0]  # type: ignore[arg-type]
    assert strengths[0] == strengths.max()  # tied with rule 7 ("fast", rel_speed = 1)
    half_speed = np.ones(N_INPUTS)
    half_speed[8] = 0.5
    strengths = fire_rules_batch(half_speed, fixed_rules(), FuzzyParams(firing=firing))[0]  # type: ignore[arg-type]
    assert int(np.argmax(strengths)) == 0
    assert strengths[0] > 2.0 * np.partition(strengths, -2)[-2]


@pytest.mark.parametrize("firing", ["type1", "interval_type2"])
@pytest.mark.parametrize("rel_speed", [0.0, 0.3, 0.5])
def test_fixed_rules_front_near_front_blocked_is_strongest(firing: str, rel_speed: float) -> None:
    x = np.ones(N_INPUTS)
    x[3] = 0.05
    x[8] = rel_speed
    strengths = fire_rules_batch(x, fixed_rules(), FuzzyParams(firing=firing))[0]  # type: ignore[arg-type]
    assert int(np.argmax(strengths)) == 1


def test_fixed_rules_front_near_at_full_speed() -> None:
    x = np.ones(N_INPUTS)
    x[3] = 0.05
    strengths = fire_rules_batch(x, fixed_rules(), FuzzyParams())[0]
    assert int(np.argmax(strengths)) == 1


@pytest.mark.parametrize(("input_index", "rule"), [(2, 2), (4, 3)])
def test_fixed_rules_single_situations(input_index: int, rule: int) -> None:
    """front-left near -> rule 2, front-right near -> rule 3 (at half speed)."""
    x = np.ones(N_INPUTS)
    x[8] = 0.5
    x[input_index] = 0.0
    strengths = fire_rules_batch(x, fixed_rules(), FuzzyParams())[0]
    assert int(np.argmax(strengths)) == rule


def test_fixed_rules_shapes() -> None:
    rules = fixed_rules()
    assert rules.centres.shape == rules.widths.shape == (N_RULES, N_INPUTS)
    assert rules.consequents.shape == (N_RULES, N_CONSEQUENTS)
    assert rules.name == "fixed"


# ---- validation ---------------------------------------------------------------------------------------

def _valid() -> dict[str, np.ndarray]:
    rules = fixed_rules()
    return {"centres": rules.centres.copy(), "widths": rules.widths.copy(),
            "consequents": rules.consequents.copy()}


def _bad(kind: str) -> dict[str, np.ndarray]:
    kwargs = _valid()
    if kind == "centres_shape":
        kwargs["centres"] = np.zeros((N_RULES, N_INPUTS - 1))
    elif kind == "widths_shape":
        kwargs["widths"] = np.ones((N_RULES + 1, N_INPUTS))
    elif kind == "consequents_shape":
        kwargs["consequents"] = np.ones((N_RULES, N_CONSEQUENTS + 1))
    elif kind == "negative_width":
        kwargs["widths"][2, 3] = -0.1
    elif kind == "zero_width":
        kwargs["widths"][0, 0] = 0.0
    elif kind == "nan_centre":
        kwargs["centres"][1, 1] = math.nan
    elif kind == "lambda_high":
        kwargs["consequents"][4, 4] = 1.5
    elif kind == "lambda_low":
        kwargs["consequents"][4, 4] = -0.1
    elif kind == "d_max_zero":
        kwargs["consequents"][0, 2] = 0.0
    elif kind == "negative_gain":
        kwargs["consequents"][3, 1] = -1.0
    return kwargs


@pytest.mark.parametrize(
    ("kind", "match"),
    [("centres_shape", "centres and widths"), ("widths_shape", "centres and widths"),
     ("consequents_shape", "consequents"), ("negative_width", "widths > 0"), ("zero_width", "widths > 0"),
     ("nan_centre", "finite"), ("lambda_high", "lambda"), ("lambda_low", "lambda"),
     ("d_max_zero", "d_max_m"), ("negative_gain", "gains")],
)
def test_fuzzy_rules_validation(kind: str, match: str) -> None:
    with pytest.raises(PlannerError, match=match):
        FuzzyRules(**_bad(kind))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"sense_range_m": 0.0}, "sense_range_m"), ({"goal_scale_m": -1.0}, "goal_scale_m"),
     ({"firing": "type3"}, "firing"), ({"type2_spread": 1.0}, "type2_spread"),
     ({"type2_spread": -0.1}, "type2_spread")],
)
def test_fuzzy_params_validation(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(PlannerError, match=match):
        FuzzyParams(**kwargs)  # type: ignore[arg-type]


def test_firing_codes() -> None:
    assert FuzzyParams(firing="type1").firing_code == 0
    assert FuzzyParams(firing="interval_type2").firing_code == 1

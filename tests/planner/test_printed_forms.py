"""The paper's forms of eqs 11 and 12, selectable beside ours (planner.fuzzy, planner.potential_field):
the printed repulsion against its formula, and each switch acting only through what it changes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from missions import load_mission
from missions.compile import compile_mission
from missions.rules_file import inline_rules
from planner.fuzzy import fixed_rules
from planner.potential_field import repulsion_magnitude, repulsion_magnitude_as_printed
from planner.simulator import simulate

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"


def test_the_printed_repulsion_is_eq_12() -> None:
    # k_rep (xi |v_a - v_c| / d - 1 / d_max): 2 (1.5 x 1.2 / 4 - 1 / 10) = 0.7
    assert repulsion_magnitude_as_printed(2.0, 4.0, 10.0, 1.5, 1.2) == pytest.approx(0.7)
    assert repulsion_magnitude_as_printed(2.0, 10.0, 10.0, 1.5, 1.2) == 0.0  # nothing from d_max on
    # slow, or far inside d_max: it pulls (xi v < d / d_max); ours never does, and vanishes at d_max
    assert repulsion_magnitude_as_printed(2.0, 8.0, 10.0, 1.0, 0.5) == pytest.approx(2.0 * (0.5 / 8.0 - 0.1))
    assert repulsion_magnitude(2.0, 8.0, 10.0, 1.0, 0.5) > 0.0
    assert repulsion_magnitude(2.0, 10.0 - 1e-9, 10.0, 1.0, 0.5) == pytest.approx(0.0, abs=1e-9)


def _fly(data: dict[str, Any], **planner: Any) -> np.ndarray:
    data = json.loads(json.dumps(data))
    data.setdefault("planner", {}).update(planner)
    scenario = compile_mission(load_mission(data), seed=0)
    return simulate(scenario, rngs=[np.random.default_rng(0)]).trajectory(0)


def test_the_printed_consequents_move_the_vehicle_only_through_obstacles_or_a_stop() -> None:
    """Eq 12 as printed scales every rule's attraction by the same |v_a - v_c|: in open water the
    course (the force's direction) is the same while the vehicle moves, so the survey flown from a
    moving start is the same run; with obstacles the printed repulsion changes it."""
    survey = json.loads((EXAMPLES / "coverage_survey.json").read_text())
    assert survey["start"]["speed_mps"] > 0.0 and not survey["environment"]["obstacles"]
    ours = _fly(survey)
    printed = _fly(survey, consequent_form="as_printed")
    np.testing.assert_allclose(printed, ours, rtol=1e-9, atol=1e-9)
    transit = json.loads((EXAMPLES / "cluttered_transit.json").read_text())
    assert not np.array_equal(_fly(transit), _fly(transit, consequent_form="as_printed"), equal_nan=True)


def test_the_current_speed_input_acts_only_through_the_rules_that_read_it() -> None:
    """Eq 11's speed input as the current's speed: the hand-written rules read the ninth input in
    one rule (``fast``), so in a cross current the run changes; rules that read it nowhere fly the
    same run whichever speed it carries."""
    canal = json.loads((EXAMPLES / "canal_wall_following.json").read_text())
    assert not np.array_equal(_fly(canal), _fly(canal, speed_input="current_speed"), equal_nan=True)
    deaf = inline_rules(fixed_rules())
    deaf["widths"] = [[*row[:8], 100.0] for row in deaf["widths"]]  # > 50: don't care
    np.testing.assert_array_equal(_fly(canal, rules=deaf),
                                  _fly(canal, rules=deaf, speed_input="current_speed"))


def test_the_forms_are_named_in_the_mission_and_refused_when_unknown() -> None:
    from missions.errors import MissionError

    canal = json.loads((EXAMPLES / "canal_wall_following.json").read_text())
    canal.setdefault("planner", {})["consequent_form"] = "as printed"
    with pytest.raises(MissionError) as error:
        load_mission(canal)
    assert error.value.errors[0]["path"] == "planner.consequent_form"


def _tracked_row(radius_m: float) -> np.ndarray:
    """A followed track's row, held since a fix at t = 3 s, whose filter radius is ``radius_m``."""
    from planner import target_tracker as T

    track = np.zeros(T.N_TRACK)
    track[T.T_STATUS] = T.STATUS_TRACKING
    track[T.T_LAST] = 3.0
    track[T.T_PN] = track[T.T_PE] = (0.5 * radius_m) ** 2  # two standard deviations: radius_m
    track[T.T_UR_PRINTED] = 1.0
    track[T.T_UR_FIX] = -np.inf
    return track


def test_eqs_7_8_as_printed_are_the_matrix_recursion() -> None:
    """``Theta_tr(t) = M1 Theta_tr(t-1) + M2 X(t-1) + M3`` with the printed M1, M2, M3, written out
    with numpy on the same draws; Theta_Ur(t) = r_ref / (r_ref + radius(t-1))."""
    from planner import target_tracker as T

    r_ref, sigma = 5.0, 0.03
    track = _tracked_row(radius_m=1.2)
    T.step_printed_uncertainty(track, 0.0, sigma, r_ref)  # the fix restarts the state
    state = np.array([1.2, 0.0, 0.0])
    assert track[[T.T_UR_RADIUS, T.T_UR_RATE, T.T_UR_THIRD]] == pytest.approx(state)
    assert T.uncertainty_rate(track, r_ref) == pytest.approx(r_ref / (r_ref + 1.2))
    draws = np.random.default_rng(7).standard_normal(200)
    for x in draws:
        theta_ur = r_ref / (r_ref + max(state[0], 0.0))
        m1 = np.array([[1.0, theta_ur, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        state = m1 @ state + np.array([0.0, 1.0, 1.0]) * sigma * x + np.array([0.0, 0.0, theta_ur])
        T.step_printed_uncertainty(track, x, sigma, r_ref)
        np.testing.assert_allclose(track[[T.T_UR_RADIUS, T.T_UR_RATE, T.T_UR_THIRD]], state, rtol=1e-12,
                                   atol=1e-12)
    assert T.uncertainty_rate(track, r_ref) == pytest.approx(r_ref / (r_ref + max(state[0], 0.0)))
    track[T.T_LAST] = 9.0  # a new fix: back to the filter's radius, no rate
    T.step_printed_uncertainty(track, 1.0, sigma, r_ref)
    assert track[[T.T_UR_RADIUS, T.T_UR_RATE, T.T_UR_THIRD]] == pytest.approx([1.2, 0.0, 0.0])


def test_a_target_mission_flies_eqs_7_8_as_printed() -> None:
    """The switch gives Theta_Ur (recorded) from the printed recursion: with sigma 0 the rate stays 0
    and Theta_Ur holds between fixes; with sigma > 0 it wanders, the same for the same seed, and the
    vehicle still follows the target."""
    from planner.run_metrics import compute_metrics
    from planner.state import H_THETA_UR, H_TRACK

    data = json.loads((EXAMPLES / "target_following.json").read_text())
    kalman = _fly(data)
    still = _fly(data, target_uncertainty="as_printed", target_uncertainty_sigma_m=0.0)
    tracked = kalman[:, H_TRACK] == 1.0
    assert np.ptp(kalman[tracked, H_THETA_UR]) > 0.05  # the filter's spread breathes between passes
    held = still[:, H_TRACK] == 1.0
    changes = np.count_nonzero(np.diff(still[held, H_THETA_UR]) != 0.0)
    assert changes < 0.5 * np.count_nonzero(np.diff(kalman[tracked, H_THETA_UR]) != 0.0)
    walking = [_fly(data, target_uncertainty="as_printed", target_uncertainty_sigma_m=0.05) for _ in range(2)]
    np.testing.assert_array_equal(walking[0], walking[1])
    assert not np.array_equal(walking[0][:, H_THETA_UR], still[:, H_THETA_UR])
    printed = {**data, "planner": {"target_uncertainty": "as_printed"}}
    scenario = compile_mission(load_mission(printed), seed=0)
    assert compute_metrics(simulate(scenario, rngs=[np.random.default_rng(0)]), 0)["target_band_frac"] > 0.8

"""The bundled rule sets: trained only on the shipped examples, flown by ``aco_pso_fuzzy`` and
``pso_fuzzy`` when a mission names no rules, and better than the hand-written rules on the seeds
and missions they never saw (``aco_pso_fuzzy``: canals and target tracks of other shapes, the other
wall, cross currents, a boat moored along the followed bank), with no collision, also past smaller
boats moored along the followed bank under a current onto it. docs/RESULTS.md has the per-case
figures, also where they are worse (a 90-degree corner towards the followed starboard wall)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from missions import Mission, load_mission
from missions.bundled_rules import BUNDLED_TASKS, bundled_rule_file, bundled_rules
from missions.compile import compile_mission
from missions.rules_file import load_rules, mission_sha256
from planner.errors import PlannerError
from planner.fuzzy import FuzzyRules, fixed_rules
from planner.run_metrics import compute_metrics
from planner.scenario import Scenario
from planner.simulator import rules_for, simulate
from tests.planner.canal_cases import (
    MOORED_BOAT_LAYOUTS,
    canal_scenario,
    moored_boats_scenario,
    unseen_canal_scenarios,
)
from tests.planner.target_cases import UNSEEN_TRACKS, target_scenario, unseen_track_scenarios

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
EXAMPLE_OF_TASK = {"wall_following": "canal_wall_following.json", "target_following": "target_following.json"}
KINDS = ("aco_pso_fuzzy", "pso_fuzzy")
PAPER = Path(__file__).resolve().parents[2] / "docs" / "experiments" / "paper"
ALSO_TRAINED_ON = {"wall_following": [],
                   "target_following": ["train_target_weave.json", "train_target_current.json"]}
EVALUATION_SEEDS = set(range(0, 4)) | set(range(100, 110))
WIN_SHARE = 0.6  # of the paired episodes on missions never seen


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("task", BUNDLED_TASKS)
def test_bundled_set_was_trained_only_on_its_example_and_training_missions(kind: str, task: str) -> None:
    """The shipped example of the task, and for targets the experiment's two training tracks (not
    among its evaluation missions; the experiment trains rule sets of its own)."""
    path = bundled_rule_file(kind, task)
    assert path is not None and path.is_file()
    _, document = load_rules(str(path))
    provenance = document.provenance
    example = load_mission(EXAMPLES / EXAMPLE_OF_TASK[task])
    assert provenance.mission_sha256 == mission_sha256(example)
    also = [mission_sha256(load_mission(PAPER / "missions" / name)) for name in ALSO_TRAINED_ON[task]]
    assert [m.mission_sha256 for m in provenance.also_trained_on] == also
    plan = json.loads((PAPER / "plan.json").read_text())
    evaluated = {mission_sha256(load_mission(PAPER / name)) for name in plan["evaluate"]}
    assert not evaluated & set(also)
    assert provenance.planner_kind == kind
    assert provenance.evaluations == provenance.population * provenance.iterations
    assert len(provenance.fitness_history) == provenance.iterations
    assert provenance.fitness_history[-1] == pytest.approx(provenance.best_fitness)
    assert not EVALUATION_SEEDS & set(provenance.seeds)  # the seeds judged on were never trained on


def test_a_mission_s_hash_does_not_see_defaults_written_out_nor_fields_left_at_them() -> None:
    # the provenance hash must survive the format gaining a field (planner.guard did, after the
    # bundled sets were trained): a mission that writes a default out hashes as one that does not
    data = json.loads((EXAMPLES / "cluttered_transit.json").read_text())
    plain = mission_sha256(Mission.model_validate(data))
    data["planner"]["guard"] = {"enabled": True, "clearance_m": None}
    assert mission_sha256(Mission.model_validate(data)) == plain
    data["planner"]["guard"] = {"enabled": False}
    assert mission_sha256(Mission.model_validate(data)) != plain


@pytest.mark.parametrize("task", BUNDLED_TASKS)
def test_the_examples_fly_as_they_were_trained_with_the_follow_band_s_target_layer(task: str) -> None:
    """The sets were trained when ``planner.apf.gamma_target_m`` defaulted to 10 m; it now defaults
    to the follow band's outer edge (null), which is 10 m for the shipped target mission (8.5 m;
    a wall task has no target to pull), so each example flies exactly as it did in training (the
    provenance's mission hash, of the canonical JSON with defaults filled in, was restated for the
    new default)."""
    example = load_mission(EXAMPLES / EXAMPLE_OF_TASK[task])
    assert example.planner.apf.gamma_target_m is None
    pinned = example.model_copy(update={"planner": example.planner.model_copy(
        update={"apf": example.planner.apf.model_copy(update={"gamma_target_m": 10.0})})})
    rules = bundled_rules("aco_pso_fuzzy", task)
    assert rules is not None
    flown = [simulate(compile_mission(m), rngs=[np.random.default_rng(100)], rules=[rules],
                      record_pings=False) for m in (example, pinned)]
    assert np.array_equal(flown[0].trajectory(0), flown[1].trajectory(0), equal_nan=True)


@pytest.mark.parametrize("kind", KINDS)
def test_missions_without_rules_fly_the_bundled_set(kind: str) -> None:
    canal = load_mission(EXAMPLES / "canal_wall_following.json")
    scenario = compile_mission(canal, planner_kind=kind)
    expected = bundled_rules(kind, "wall_following")
    assert expected is not None
    flown = rules_for(scenario)
    assert flown is not None and np.array_equal(flown.consequents, expected.consequents)
    assert compile_mission(canal, planner_kind="fixed_fuzzy").planner.rules is None  # fixed stays fixed
    transit = compile_mission(load_mission(EXAMPLES / "cluttered_transit.json"), planner_kind=kind)
    with pytest.raises(PlannerError, match="planner.rules"):
        rules_for(transit)


def _metrics(scenario: Scenario, rules: FuzzyRules, seeds: tuple[int, ...]) -> list[dict]:
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in seeds], rules=[rules] * len(seeds),
                      record_pings=False)
    return [compute_metrics(result, b) for b in range(len(seeds))]


def _paired(scenarios: list[Scenario], rules: FuzzyRules, seeds: tuple[int, ...]
            ) -> tuple[list[dict], list[dict]]:
    fixed, tuned = [], []
    for scenario in scenarios:
        fixed += _metrics(scenario, fixed_rules(), seeds)
        tuned += _metrics(scenario, rules, seeds)
    return fixed, tuned


ERROR_KEY = {"wall_following": "wall_distance_rmse_m", "target_following": "target_distance_rmse_m"}


def _better_on_example(kind: str, task: str) -> tuple[FuzzyRules, list[dict], list[dict]]:
    """The bundled set beats the hand-written one on its example with seeds never trained on."""
    rules = bundled_rules(kind, task)
    assert rules is not None
    example = compile_mission(load_mission(EXAMPLES / EXAMPLE_OF_TASK[task]))
    fixed, tuned = _paired([example], rules, tuple(range(100, 110)))
    key = ERROR_KEY[task]
    assert np.median([m[key] for m in tuned]) < np.median([m[key] for m in fixed])
    return rules, fixed, tuned


def _better_on_unseen(rules: FuzzyRules, scenarios: list[Scenario], key: str) -> list[dict]:
    unseen_fixed, unseen_tuned = _paired(scenarios, rules, (0, 1, 2))
    before = np.array([m[key] for m in unseen_fixed])
    after = np.array([m[key] for m in unseen_tuned])
    assert np.mean(after < before) >= WIN_SHARE
    # the median pair improves (a median pooled over cases of different difficulty would instead
    # rank whichever case sits in the middle: with the wall turn limit, 81 % of the canal pairs
    # improve while the pooled median of the canal shapes moves 0.697 -> 0.711 m)
    assert np.median(after / before) < 1.0
    return unseen_tuned


def test_bundled_aco_pso_wall_rules_beat_the_hand_written_ones_on_canals_never_seen() -> None:
    rules, fixed, tuned = _better_on_example("aco_pso_fuzzy", "wall_following")
    canals = list(unseen_canal_scenarios().values())  # the moored boat too
    unseen = _better_on_unseen(rules, canals, ERROR_KEY["wall_following"])
    assert all(m["collisions"] == 0 and m["reached_goal"] for m in fixed + tuned + unseen)


def test_bundled_aco_pso_target_rules_beat_the_hand_written_ones_on_tracks_never_seen() -> None:
    """Under the default sensing the set was trained with (dead-reckoned, unlabelled echoes), on the
    target example and two training tracks of the experiment's (trained on the example alone under
    that sensing, a set won only 48 % of the pairs at the follow distances of the next test)."""
    rules, fixed, tuned = _better_on_example("aco_pso_fuzzy", "target_following")
    band = "target_band_frac"
    assert np.median([m[band] for m in tuned]) >= np.median([m[band] for m in fixed])
    tracks = list(unseen_track_scenarios().values())
    unseen = _better_on_unseen(rules, tracks, ERROR_KEY["target_following"])
    assert all(m["collisions"] == 0 and m["track_losses"] == 0 for m in tuned + unseen)
    # and in band about as long on every unseen track (the median of its seeds, within 0.02);
    # before the carrot led the station point, these rules weaved after a sharp turn back (band
    # 0.87-0.91 against the hand-written rules' 0.93-0.96). Since a pass of the beam is one contact
    # (``target_tracker.end_contact_burst``; the rules were trained before it) the slow, tight
    # track under a cross current is in band 0.990 of the time against the hand-written 1.000.
    seeds = (0, 1, 2)
    for k, scenario in enumerate(tracks):
        fixed_band = np.median([m[band] for m in _metrics(scenario, fixed_rules(), seeds)])
        tuned_band = np.median([m[band] for m in unseen[3 * k:3 * k + 3]])
        assert tuned_band >= fixed_band - 0.02, scenario.name


def test_bundled_aco_pso_target_rules_at_follow_distances_never_seen() -> None:
    """Trained at 8.5 m; followed at 5, 12 and 15 m on the unseen tracks. Nearer than trained, the
    set beats the hand-written rules (60 % of the pairs, the median pair better); further, it holds
    the range about as well (the median pair within 10 %), and never loses the track. (It beat them
    at every distance until the target's own echoes stopped being obstacle points, which took the
    hand-written rules' range RMSE at 12-15 m down to 0.15-0.85 m: retrained since, the set wins
    100 % of the pairs at 5 m, 50 % at 12 m, 28 % at 15 m, median ratios 0.93, 1.01, 1.05. With the
    target's layer fixed at 10 m the tuned set won 11 of 27 pairs at 15 m on a wider set of tracks,
    since there the target pulled from its conic layer.)"""
    rules = bundled_rules("aco_pso_fuzzy", "target_following")
    assert rules is not None
    key = ERROR_KEY["target_following"]
    for follow_m in (5.0, 12.0, 15.0):
        tracks = [target_scenario(times, positions, follow_m=follow_m)
                  for times, positions in UNSEEN_TRACKS.values()]
        if follow_m < 8.5:
            unseen = _better_on_unseen(rules, tracks, key)
        else:
            fixed, unseen = _paired(tracks, rules, (0, 1, 2))
            ratio = np.array([m[key] for m in unseen]) / np.array([m[key] for m in fixed])
            assert np.median(ratio) <= 1.1, follow_m
        assert all(m["collisions"] == 0 and m["track_losses"] == 0 for m in unseen)


@pytest.mark.parametrize("kind", KINDS)
def test_bundled_wall_rules_pass_smaller_boats_that_hide_the_bank(kind: str) -> None:
    """Boats smaller than a line fit's reach hide the bank behind them, and the line through a
    boat's aft arc runs across the canal into that bank: the reference turns there only into water
    the sonar has seen. (Before it had to, these rules touched a boat or the bank behind it on 42 and
    37 of 180 runs of such canals; here 20 runs each.)"""
    rules = bundled_rules(kind, "wall_following")
    assert rules is not None
    seeds = (0, 1, 2, 3, 4)
    for layout in MOORED_BOAT_LAYOUTS:
        for side in ("starboard", "port"):
            for metrics in _metrics(moored_boats_scenario(side, layout), rules, seeds):
                assert metrics["collisions"] == 0, (layout, side)
                assert metrics["reached_goal"], (layout, side)


@pytest.mark.parametrize("task", BUNDLED_TASKS)
def test_bundled_pso_rules_beat_the_hand_written_ones_on_their_example_with_unseen_seeds(task: str) -> None:
    _, _, tuned = _better_on_example("pso_fuzzy", task)
    assert all(m["collisions"] == 0 for m in tuned)


@pytest.mark.parametrize("kind", KINDS)
def test_bundled_wall_rules_round_right_angle_corners_both_ways(kind: str) -> None:
    """An 18 m canal turning 90 degrees to starboard, to port and to starboard again, its starboard
    bank followed at 4 m (dead-reckoned, unlabelled echoes). Rounding the end of the bank at a
    corner towards it, the vehicle swings wide and the next reach's far bank comes within 2.5
    standoffs ahead, across the bow; followed from the vehicle's side it leads back the way the
    vehicle came, and taken up, it led the ACO-PSO set through that bank on 1 of 16 seeds (seed 2).
    A line that turns the vehicle back does not take over from the end being rounded, however near
    (``wall_following.perceive_wall``): every seed reaches the goal without touching a bank."""
    rules = bundled_rules(kind, "wall_following")
    assert rules is not None
    centre = np.array([[0.0, 0.0], [90.0, 0.0], [90.0, 70.0], [170.0, 70.0], [170.0, 150.0]])
    scenario = canal_scenario(centre, 18.0, "starboard", kind=kind)
    for metrics in _metrics(scenario, rules, tuple(range(16))):
        assert metrics["collisions"] == 0
        assert metrics["reached_goal"]

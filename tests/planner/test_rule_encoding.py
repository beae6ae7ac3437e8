"""Rule vectors <-> rule bases, and the frozen fitness formulas."""

from __future__ import annotations

import numpy as np
import pytest

from planner.errors import PlannerError
from planner.fitness import episode_fitness
from planner.fuzzy import DONT_CARE_WIDTH, fixed_rules
from planner.rule_encoding import CONSEQUENT_BOUNDS, OPEN_WATER_RULES, WIDTH_BOUNDS, RuleEncoding
from planner.tasks import TargetFollowingTask, WallFollowingTask, WaypointsTask
from planner.world import TargetTrack


def test_fixed_template_gives_78_dimensions_and_round_trips() -> None:
    encoding = RuleEncoding.default()
    assert encoding.size == 2 * 15 + 8 * 6 == 78
    assert encoding.bounds().shape == (78, 2)
    rules = encoding.decode(encoding.encode(fixed_rules()))
    np.testing.assert_array_equal(rules.centres, fixed_rules().centres)
    np.testing.assert_array_equal(rules.widths, fixed_rules().widths)
    np.testing.assert_array_equal(rules.consequents, fixed_rules().consequents)


def test_decode_keeps_dont_care_inputs_and_respects_bounds() -> None:
    encoding = RuleEncoding.default()
    box = encoding.bounds()
    rng = np.random.default_rng(3)
    for vector in rng.uniform(box[:, 0], box[:, 1], size=(20, box.shape[0])):
        rules = encoding.decode(vector)
        np.testing.assert_array_equal(rules.widths >= DONT_CARE_WIDTH, ~encoding.used)
        used = encoding.used
        assert np.all(rules.widths[used] >= WIDTH_BOUNDS[0])
        for c, (lo, hi) in enumerate(CONSEQUENT_BOUNDS):
            assert np.all((rules.consequents[:, c] >= lo) & (rules.consequents[:, c] <= hi))
        np.testing.assert_allclose(encoding.encode(rules), vector)


@pytest.mark.parametrize("scope", ["all", "open_water", "cautious"])
def test_a_population_decodes_row_by_row_into_the_template(scope: str) -> None:
    """The whole population is decoded at once; each rule base is its row's (encode gives the row
    back) and everything the encoding does not hold is the template's."""
    encoding = RuleEncoding.for_scope(scope)
    box = encoding.bounds()
    population = np.random.default_rng(7).uniform(box[:, 0], box[:, 1], size=(9, box.shape[0]))
    decoded = encoding.decode_population(population)
    assert len(decoded) == 9
    template = encoding.template
    for row, rules in zip(population, decoded, strict=True):
        np.testing.assert_array_equal(encoding.encode(rules), row)
        if not encoding.antecedents:
            np.testing.assert_array_equal(rules.centres, template.centres)
            np.testing.assert_array_equal(rules.widths, template.widths)
        if encoding.tuned is not None:
            fixed = [p for p in range(template.consequents.shape[0]) if p not in encoding.tuned]
            np.testing.assert_array_equal(rules.consequents[fixed], template.consequents[fixed])
    single = encoding.decode(population[4])
    np.testing.assert_array_equal(single.consequents, decoded[4].consequents)
    with pytest.raises(PlannerError, match=f"needs {encoding.size}"):
        encoding.decode_population(population[:, 1:])


def test_bad_vectors_are_clear_errors() -> None:
    encoding = RuleEncoding.default()
    with pytest.raises(PlannerError, match="needs 78"):
        encoding.decode(np.zeros(77))
    other = fixed_rules()
    widths = other.widths.copy()
    widths[0, 0] = 0.3  # rule 0 now uses input 0: another structure
    with pytest.raises(PlannerError, match="structure"):
        encoding.encode(type(other)(other.centres, widths, other.consequents))


WALL = WallFollowingTask("starboard", 4.0)
TARGET = TargetFollowingTask(TargetTrack(np.array([0.0, 10.0]), np.zeros((2, 2))), 8.5)
BASE = {"collisions": 0, "reached_goal": True, "duration_s": 500.0, "heading_rate_rms_dps": 1.0,
        "path_length_m": 700.0, "track_losses": None}
SLOW = 5.0 * (1.0 - 700.0 / 500.0 / 2.0)  # cruise 2 m/s, 1.4 m/s made good


@pytest.mark.parametrize(("task", "extra", "expected"), [
    (WALL, {"wall_distance_rmse_m": 0.5}, 0.5 + SLOW + 0.2 * 1.0),
    (WALL, {"wall_distance_rmse_m": 0.5, "collisions": 2, "reached_goal": False},
     0.5 + 100.0 + 20.0 + SLOW + 0.2),
    (WALL, {"wall_distance_rmse_m": None}, 20.0 + SLOW + 0.2),
    (WALL, {"wall_distance_rmse_m": 0.5, "path_length_m": 1500.0}, 0.5 + 0.0 + 0.2),
    (TARGET, {"target_distance_rmse_m": 0.4, "target_band_frac": 0.9, "track_losses": 1},
     0.4 + 10.0 * 0.1 + 20.0),
    (TARGET, {"target_distance_rmse_m": None, "target_band_frac": None, "track_losses": 0}, 20.0 + 10.0),
    (WaypointsTask(), {}, 0.01 * 700 + SLOW),
])
def test_episode_fitness_follows_the_frozen_formulas(task, extra: dict, expected: float) -> None:
    assert episode_fitness(task, BASE | extra, 2.0) == pytest.approx(expected)


@pytest.mark.parametrize("task", [WALL, TARGET, WaypointsTask()])
@pytest.mark.parametrize(("mean_speed", "penalty"), [(1.50, 0.0), (1.43, 0.0), (1.57, 0.0),
                                                     (1.35, 50.0 * 0.05), (1.65, 50.0 * 0.05),
                                                     (0.75, 50.0 * 0.45)])
def test_an_episode_off_the_speed_the_mission_asks_pays_beyond_five_percent(task, mean_speed: float,
                                                                            penalty: float) -> None:
    """Asked 1.5 m/s: within 5 % either way nothing; 10 % slower or faster 50 x (0.1 - 0.05); half
    speed 50 x 0.45; in place of the slowness term (which a target task never had)."""
    metrics = BASE | {"wall_distance_rmse_m": 0.5, "target_distance_rmse_m": 0.4, "target_band_frac": 0.9,
                      "track_losses": 0, "mean_speed_mps": mean_speed}
    slowness = 0.0 if task is TARGET else SLOW
    plain = episode_fitness(task, metrics, 2.0) - slowness
    assert episode_fitness(task, metrics, 2.0, 1.5) - plain == pytest.approx(penalty)


@pytest.mark.parametrize("task", [WALL, TARGET, WaypointsTask()])
@pytest.mark.parametrize(("min_clearance", "penalty"), [(4.0, 0.0), (2.5, 0.0), (2.0, 10.0 * 0.5),
                                                        (1.0, 10.0 * 1.5), (-0.5, 10.0 * 3.0), (None, 0.0)])
def test_the_clearance_term_charges_each_metre_short_of_the_margin(task, min_clearance: float | None,
                                                                  penalty: float) -> None:
    """Safety radius 1.5 m, margin 1 m: a hull centre 2.5 m or further from everything pays
    nothing, 2 m pays 10 x 0.5; inside an obstacle (negative clearance) it goes on growing; with
    nothing in the world (no clearance) nothing. Without the option, the paper's fitness."""
    metrics = BASE | {"wall_distance_rmse_m": 0.5, "target_distance_rmse_m": 0.4, "target_band_frac": 0.9,
                      "track_losses": 0, "min_clearance_m": min_clearance}
    plain = episode_fitness(task, metrics, 2.0)
    assert episode_fitness(task, metrics, 2.0, clearance=(1.5, 1.0)) - plain == pytest.approx(penalty)
    assert episode_fitness(task, metrics, 2.0, 1.4, clearance=(1.5, 1.0)) - episode_fitness(
        task, metrics, 2.0, 1.4) == pytest.approx(penalty)


@pytest.mark.parametrize("trust", [0.05, 0.15, 1.0])
def test_trust_region_is_a_box_around_the_template_inside_the_full_box(trust: float) -> None:
    encoding = RuleEncoding.default()
    full = encoding.bounds()
    box = encoding.bounds(trust)
    template = encoding.encode(encoding.template)
    assert np.all(box[:, 0] >= full[:, 0]) and np.all(box[:, 1] <= full[:, 1])
    assert np.all(box[:, 0] <= template) and np.all(template <= box[:, 1])
    span = full[:, 1] - full[:, 0]
    assert np.all(box[:, 1] - box[:, 0] <= 2.0 * trust * span + 1e-12)
    # unclipped sides reach exactly trust x range from the template
    inner = (template - trust * span > full[:, 0])
    np.testing.assert_allclose(box[inner, 0], template[inner] - trust * span[inner])
    if trust == 1.0:
        np.testing.assert_array_equal(box, full)


@pytest.mark.parametrize("trust", [0.0, -0.1, 1.5])
def test_trust_outside_zero_one_is_a_clear_error(trust: float) -> None:
    with pytest.raises(PlannerError, match="trust"):
        RuleEncoding.default().bounds(trust)


def test_open_water_scope_moves_only_the_open_water_consequents() -> None:
    encoding = RuleEncoding.for_scope("open_water")
    template = encoding.template
    assert encoding.size == 3 * 6 == encoding.bounds().shape[0]
    rng = np.random.default_rng(3)
    box = encoding.bounds()
    vector = rng.uniform(box[:, 0], box[:, 1])
    rules = encoding.decode(vector)
    np.testing.assert_array_equal(rules.centres, template.centres)
    np.testing.assert_array_equal(rules.widths, template.widths)
    frozen = [p for p in range(8) if p not in OPEN_WATER_RULES]
    np.testing.assert_array_equal(rules.consequents[frozen], template.consequents[frozen])
    np.testing.assert_allclose(rules.consequents[list(OPEN_WATER_RULES)].reshape(-1), vector)
    np.testing.assert_allclose(encoding.encode(rules), vector)
    assert RuleEncoding.for_scope("all").size == 78
    with pytest.raises(PlannerError, match="scope"):
        RuleEncoding.for_scope("obstacles")


def test_cautious_scope_never_lowers_the_written_caution() -> None:
    encoding = RuleEncoding.for_scope("cautious")
    template = encoding.template
    assert encoding.size == 8 * 6
    box = encoding.bounds()
    rules = encoding.decode(np.random.default_rng(4).uniform(box[:, 0], box[:, 1]))
    np.testing.assert_array_equal(rules.centres, template.centres)
    np.testing.assert_array_equal(rules.widths, template.widths)
    assert np.all(rules.consequents[:, 1] >= template.consequents[:, 1])  # k_rep
    assert np.all(rules.consequents[:, 2] >= template.consequents[:, 2])  # d_max_m
    assert np.all(rules.consequents[:, 5] <= template.consequents[:, 5])  # speed_factor
    assert np.any(rules.consequents != template.consequents)

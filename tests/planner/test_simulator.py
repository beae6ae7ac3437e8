"""Closed-loop simulator: determinism, batch independence, episode ends, results without NaN."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from planner.errors import PlannerError
from planner.fuzzy import fixed_rules
from planner.metrics import METRIC_KEYS
from planner.run_metrics import compute_metrics
from planner.scenario import PlannerConfig, QLearningParams
from planner.simulator import SimWorkspace, simulate
from planner.state import H_N, H_NAV_N
from tests.planner.canal_cases import canal_scenario, smooth_centre
from tests.planner.target_cases import curving_track, target_scenario


@pytest.fixture(scope="module")
def short_canal():
    centre = smooth_centre(260.0, [(80.0, 30.0, 80.0)])
    scenario = canal_scenario(centre, 20.0, "starboard", current_mps=(0.1, -0.1), gust_sigma_mps=0.05)
    return replace(scenario, sim=replace(scenario.sim, max_time_s=120.0))


def test_same_seed_gives_identical_history_and_metrics(short_canal):
    first = simulate(short_canal, rngs=[np.random.default_rng(7)])
    second = simulate(short_canal, rngs=[np.random.default_rng(7)])
    np.testing.assert_array_equal(first.history, second.history)
    np.testing.assert_array_equal(first.grid_occupied, second.grid_occupied)
    assert compute_metrics(first) == compute_metrics(second)


def test_different_seeds_give_different_noise(short_canal):
    a = simulate(short_canal, rngs=[np.random.default_rng(1)]).trajectory()
    b = simulate(short_canal, rngs=[np.random.default_rng(2)]).trajectory()
    assert not np.array_equal(a, b)


def test_a_vehicle_does_not_depend_on_the_rest_of_its_batch(short_canal):
    alone = simulate(short_canal, rngs=[np.random.default_rng(5)])
    batch = simulate(short_canal, rngs=[np.random.default_rng(s) for s in (3, 5, 9)])
    np.testing.assert_array_equal(alone.trajectory(0), batch.trajectory(1))
    assert compute_metrics(alone, 0) == compute_metrics(batch, 1)


@pytest.mark.parametrize("chunk_steps", [1, 7, 5, 260])
def test_the_frame_rate_never_changes_a_run(short_canal, chunk_steps):
    """A caller watching every step (the live view) sees the run a headless caller gets."""
    headless = simulate(short_canal, rngs=[np.random.default_rng(s) for s in (3, 5)])
    frames: list[int] = []
    watched = simulate(short_canal, rngs=[np.random.default_rng(s) for s in (3, 5)], chunk_steps=chunk_steps,
                       on_frame=lambda p: frames.append(p.step) is None)
    for b in range(2):
        np.testing.assert_array_equal(headless.trajectory(b), watched.trajectory(b))
    np.testing.assert_array_equal(headless.grid_occupied, watched.grid_occupied)
    assert frames[-1] == int(watched.n_rows.max() - 1) or frames[-1] == short_canal.sim.n_steps
    assert all(step % 5 == 0 for step in frames[:-1])


def test_per_vehicle_rule_bases_match_single_runs(short_canal):
    rules = fixed_rules()
    bolder = replace(rules, consequents=rules.consequents * np.array([1.0, 0.5, 1.0, 1.0, 1.0, 1.2]))
    batch = simulate(short_canal, rngs=[np.random.default_rng(0), np.random.default_rng(0)],
                     rules=[rules, bolder])
    single = simulate(short_canal, rngs=[np.random.default_rng(0)], rules=[bolder])
    np.testing.assert_array_equal(batch.trajectory(1), single.trajectory(0))
    assert not np.array_equal(batch.trajectory(0), batch.trajectory(1))


def test_generators_in_one_state_share_their_draws_and_end_as_if_each_drew(short_canal):
    """Common random numbers: twins (seed 0 twice, seed 4 once between them) draw once; each run is
    the one its Generator flies alone, and each Generator ends where drawing alone leaves it. A
    Generator given twice draws for its two vehicles in turn, as before."""
    rules = fixed_rules()
    bolder = replace(rules, consequents=rules.consequents * np.array([1.0, 0.5, 1.0, 1.0, 1.0, 1.2]))
    rngs = [np.random.default_rng(0), np.random.default_rng(4), np.random.default_rng(0)]
    batch = simulate(short_canal, rngs=rngs, rules=[rules, rules, bolder])
    for b, (seed, rule_base) in enumerate(((0, rules), (4, rules), (0, bolder))):
        alone_rng = np.random.default_rng(seed)
        alone = simulate(short_canal, rngs=[alone_rng], rules=[rule_base])
        np.testing.assert_array_equal(batch.trajectory(b), alone.trajectory(0))
        assert rngs[b].random() == alone_rng.random()
    shared = np.random.default_rng(6)
    twice = simulate(short_canal, rngs=[shared, shared])
    assert not np.array_equal(twice.trajectory(0), twice.trajectory(1))


def test_a_stream_outside_the_draws_is_refused(short_canal, monkeypatch):
    """The kernel reads each vehicle's draws from its stream's row, and compiled code checks no
    index: a row past the drawn blocks is refused with an error rather than read (a batch of two
    runs on the thread pool, one alone)."""
    import planner.simulator as simulator

    def past_the_end(sources):
        drawing = np.flatnonzero(sources == np.arange(sources.shape[0]))
        return drawing, np.full(sources.shape[0], drawing.shape[0], dtype=np.int64)

    monkeypatch.setattr(simulator, "_stream_rows", past_the_end)
    for n_vehicles in (1, 2):
        with pytest.raises(ValueError, match="streams must give each vehicle a row"):
            simulate(short_canal, rngs=[np.random.default_rng(0) for _ in range(n_vehicles)])


def test_twins_share_their_exploration_draws_when_learning(short_canal):
    """With fuzzy Q-learning on, the exploration draws come from the shared stream too: twins (seed 3
    twice, seed 5 between them) each fly the run their Generator flies alone."""
    learning = replace(short_canal, planner=replace(short_canal.planner,
                                                    q_learning=QLearningParams(enabled=True, epsilon=0.3)))
    batch = simulate(learning, rngs=[np.random.default_rng(s) for s in (3, 5, 3)])
    for b, seed in enumerate((3, 5, 3)):
        alone = simulate(learning, rngs=[np.random.default_rng(seed)])
        np.testing.assert_array_equal(batch.trajectory(b), alone.trajectory(0))
        np.testing.assert_array_equal(batch.final_state["q_learning"][b], alone.final_state["q_learning"][0])
    assert not np.array_equal(batch.trajectory(0), batch.trajectory(1))


def test_metrics_have_every_key_and_are_json_safe(short_canal):
    metrics = compute_metrics(simulate(short_canal))
    assert tuple(metrics) == METRIC_KEYS
    text = json.dumps(metrics, allow_nan=False)
    assert json.loads(text) == metrics
    assert metrics["target_band_frac"] is None  # not a target task


def test_pings_are_registered_at_ping_time_with_the_sonar_period(short_canal):
    result = simulate(short_canal, record_pings=True)
    pings = result.pings[0]
    period = short_canal.sonar.ping_period_s
    np.testing.assert_allclose(np.diff(pings[:, 0]), period, rtol=1e-9, atol=1e-9)
    dropouts = np.mean(pings[:, 6] == 2.0)
    assert dropouts == pytest.approx(short_canal.sonar.dropout_prob, abs=0.01)
    # the sonar position of each ping lies on the path the vehicle believes it flew (dead reckoning,
    # the default), between the two steps around it
    history = result.trajectory()
    k = np.searchsorted(history[:, 0], pings[:, 0], side="right") - 1
    frac = (pings[:, 0] - history[k, 0]) / short_canal.sim.dt_s
    believed_n = history[:, H_NAV_N]
    expected_n = believed_n[k] + frac * (believed_n[k + 1] - believed_n[k])
    assert np.abs(history[:, H_NAV_N] - history[:, H_N]).max() > 0.01  # not the truth
    np.testing.assert_allclose(pings[:, 1], expected_n, atol=1e-9)


def test_on_frame_can_stop_the_run(short_canal):
    seen = []

    def stop_after_first(progress):
        seen.append(progress.step)
        return False

    result = simulate(short_canal, on_frame=stop_after_first, chunk_steps=50)
    assert seen == [50]
    assert result.stopped
    assert result.n_rows[0] == 51


def test_wall_run_ends_at_the_goal():
    centre = np.array([[0.0, 0.0], [150.0, 0.0]])
    scenario = canal_scenario(centre, 20.0, "port")
    result = simulate(scenario)
    metrics = compute_metrics(result)
    assert metrics["reached_goal"]
    final = result.trajectory()[-1]
    goal = scenario.route.goal_m
    assert math.hypot(final[1] - goal[0], final[2] - goal[1]) <= scenario.route.goal_tolerance_m
    assert metrics["duration_s"] < scenario.sim.max_time_s


def test_target_run_ends_with_the_track():
    times, positions = curving_track(1.0, 120.0, [(40.0, 2.0)])
    scenario = target_scenario(times, positions)
    metrics = compute_metrics(simulate(scenario))
    assert metrics["duration_s"] == pytest.approx(120.0)
    assert metrics["track_losses"] == 0
    assert metrics["reached_goal"]


def test_optimised_planner_without_rules_is_a_clear_error(short_canal):
    scenario = replace(short_canal, planner=PlannerConfig(kind="aco_pso_fuzzy"))
    with pytest.raises(PlannerError, match="planner.rules"):
        simulate(scenario)


def test_batch_needs_one_rule_base_per_vehicle(short_canal):
    with pytest.raises(PlannerError, match="one rule base per Generator"):
        simulate(short_canal, rngs=[np.random.default_rng(0)] * 2, rules=[fixed_rules()])


def test_a_reused_workspace_gives_the_runs_of_fresh_memory(short_canal):
    """Batches of different sizes and missions through one workspace: each equals a fresh run (the
    second batch of the same shape reuses the grids reset tile by tile, the others a full refill)."""
    workspace = SimWorkspace()
    times, positions = curving_track(1.0, 60.0, [(20.0, 2.0)])
    target = target_scenario(times, positions)
    for scenario, seeds in ((short_canal, (0, 1, 2)), (short_canal, (7, 8, 9)), (target, (4,)),
                            (short_canal, (5, 6))):
        fresh = simulate(scenario, rngs=[np.random.default_rng(s) for s in seeds], record_pings=False)
        reused = simulate(scenario, rngs=[np.random.default_rng(s) for s in seeds], record_pings=False,
                          workspace=workspace)
        np.testing.assert_array_equal(reused.n_rows, fresh.n_rows)
        np.testing.assert_array_equal(reused.history, fresh.history)
        np.testing.assert_array_equal(reused.grid_occupied, fresh.grid_occupied)
        np.testing.assert_array_equal(reused.grid_empty, fresh.grid_empty)


def test_a_reused_workspace_refills_the_rows_a_longer_run_wrote(short_canal):
    """The history is refilled only as far as the last run of its shape wrote. Runs stopped after 40
    and 10 steps, one that raised in its frame callback after 60, one stopped after 10 again and one
    left to its end: each equals a run in fresh memory (NaN past its rows)."""
    workspace = SimWorkspace()

    def stop_after(steps):
        return lambda progress: progress.step < steps

    def fail_after(progress):
        if progress.step >= 60:
            raise RuntimeError("viewer gone")
        return True

    def compare(on_frame):
        fresh = simulate(short_canal, rngs=[np.random.default_rng(1)], on_frame=on_frame, chunk_steps=5)
        reused = simulate(short_canal, rngs=[np.random.default_rng(1)], on_frame=on_frame, chunk_steps=5,
                          workspace=workspace)
        np.testing.assert_array_equal(reused.n_rows, fresh.n_rows)
        np.testing.assert_array_equal(reused.history, fresh.history)

    compare(stop_after(40))
    compare(stop_after(10))
    with pytest.raises(RuntimeError):
        simulate(short_canal, rngs=[np.random.default_rng(2)], workspace=workspace, on_frame=fail_after,
                 chunk_steps=5)
    compare(stop_after(10))
    compare(None)


def test_a_waypoint_is_reached_inside_its_circle_or_once_passed() -> None:
    """Leg from the start (0, 0) to waypoint 0 at (100, 0), then on to (100, 30), acceptance 5 m:
    inside the circle counts; so does any point past the line x = 100 square to the first leg (30 m
    to the side too), or past y = 30 on the second leg; short of those lines, outside the circle,
    does not."""
    from planner.task_progress import waypoint_reached

    waypoints = np.array([[100.0, 0.0], [100.0, 30.0], [0.0, 30.0]])
    first = [((96.0, 2.0), True), ((99.9, 30.0), False), ((100.0, 30.0), True), ((120.0, -10.0), True),
             ((90.0, 0.0), False)]
    for (pos_n, pos_e), expected in first:
        assert waypoint_reached(waypoints, 0, 0.0, 0.0, pos_n, pos_e, 5.0) is expected
    second = [((100.0, 26.0), True), ((80.0, 29.9), False), ((80.0, 30.5), True)]
    for (pos_n, pos_e), expected in second:
        assert waypoint_reached(waypoints, 1, 0.0, 0.0, pos_n, pos_e, 5.0) is expected

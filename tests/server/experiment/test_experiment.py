"""The experiment runner: its statistics against scipy and the textbook, the plan's refusals, and a
small plan end to end from the CLI and the API (the same results; a resumed run equals an
uninterrupted one; the paired tests equal scipy's on independently flown seeds)."""

from __future__ import annotations

import asyncio
import json
import shutil
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.stats import wilcoxon

from missions import load_mission
from missions.builders import CanalSpec, build_canal
from server.analysis.comparison import fly_seeds
from server.cli import main
from server.experiment.driver import drive_experiment, experiment_progress, new_state
from server.experiment.plan import PlanError, load_plan
from server.experiment.results import experiment_results
from server.experiment.statistics import holm, mean_interval, paired_p_value
from server.experiment.work import evaluation_units, planned_episodes, unit_mission, variants
from tests.server.api_helpers import wait_until_over
from tests.server.conftest import Clients

EXAMPLES = Path(__file__).resolve().parents[3] / "missions" / "examples"


def test_holm_adjusts_as_the_step_down_rule_says() -> None:
    # sorted 0.005, 0.01, 0.03, 0.04 of m = 4: 4 x 0.005, 3 x 0.01, max(0.03, 2 x 0.03), max(0.06, 1 x 0.04)
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([None, 0.5, 0.9]) == [None, 1.0, 1.0]  # capped at 1; None is not counted


def test_the_bootstrap_interval_of_a_mean_is_the_normal_one_for_normal_data() -> None:
    rng = np.random.default_rng(3)
    values = rng.normal(10.0, 2.0, 400)
    mean, (low, high) = mean_interval(values.tolist(), np.random.default_rng(0))
    half = 1.96 * values.std(ddof=1) / np.sqrt(values.size)  # the analytic 95 % half width
    assert mean == pytest.approx(values.mean())
    assert low == pytest.approx(mean - half, abs=0.15 * half) and high == pytest.approx(
        mean + half, abs=0.15 * half
    )
    assert mean_interval([0.0, 0.0, 0.0], np.random.default_rng(0)) == (0.0, (0.0, 0.0))


def test_the_paired_test_is_scipys_and_says_none_without_enough_pairs() -> None:
    a, b = [1.0, 2.5, 3.1, 4.0, 5.2, 6.6], [1.2, 2.0, 3.0, 4.4, 5.0, 6.0]
    assert paired_p_value(a, b) == pytest.approx(wilcoxon(a, b).pvalue)
    assert paired_p_value(a[:4], b[:4]) is None
    assert paired_p_value(a, a) is None
    assert paired_p_value([*a, None], [*b, 1.0]) == pytest.approx(wilcoxon(a, b).pvalue)


def _canal(name: str, centreline: list[tuple[float, float]], width_m: float = 20.0) -> dict[str, Any]:
    mission = build_canal(CanalSpec(name=name, centreline_m=centreline, width_m=width_m))
    return mission.model_dump(mode="json", exclude_defaults=True)


SMALL_OPTIMISER = {"methods": ["aco_pso"], "seeds": 2, "population": 4, "iterations": 2, "episodes": 1}


def _write_plan(folder: Path, **plan: Any) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    missions = {
        "train.json": _canal("train-canal", [(0.0, 0.0), (50.0, 0.0)]),
        "bend.json": _canal("eval-bend", [(0.0, 0.0), (35.0, 0.0), (35.0, 30.0)]),
        "narrow.json": _canal("eval-narrow", [(0.0, 0.0), (40.0, 8.0)], width_m=16.0),
    }
    for name, data in missions.items():
        (folder / name).write_text(json.dumps(data))
    body = {
        "format": "auv-experiment/1",
        "train": ["train.json"],
        "evaluate": ["bend.json", "narrow.json"],
        "planners": ["fixed_fuzzy", "aco_pso_fuzzy", "los", "carrot"],
        "optimiser": SMALL_OPTIMISER,
        "eval_seeds": 6,
        "ablations": ["no_repulsion", "random_rules"],
        **plan,
    }
    path = folder / "plan.json"
    path.write_text(json.dumps(body))
    return path


def test_a_plan_that_evaluates_on_what_it_trains_on_is_refused(tmp_path: Path) -> None:
    path = _write_plan(tmp_path, evaluate=["bend.json", "train.json"])
    with pytest.raises(PlanError) as same_file:
        load_plan(path)
    assert same_file.value.errors[0]["path"] == "evaluate[1]"
    shutil.copy(tmp_path / "train.json", tmp_path / "copy.json")  # another file, the same mission
    with pytest.raises(PlanError) as same_hash:
        load_plan(_write_plan(tmp_path, evaluate=["copy.json"]))
    assert "SHA-256" in same_hash.value.errors[0]["message"]
    with pytest.raises(PlanError) as no_method:
        load_plan(_write_plan(tmp_path, planners=["pso_fuzzy"]))
    assert "optimiser.methods" in str(no_method.value)
    with pytest.raises(PlanError) as bad_sweep:
        load_plan(_write_plan(tmp_path, sweeps={"sonar.range_m": [60, -5]}))
    assert bad_sweep.value.errors[0]["path"] == "sweeps.sonar.range_m[1]"


def test_a_sweep_value_that_is_an_object_sets_several_fields_of_it_at_once(tmp_path: Path) -> None:
    """``{"planner": [{...}]}`` merges the object into each evaluation mission's ``planner`` (its own
    fields kept, the batch's planner kind set after); a field the contract does not know is refused
    with the sweep's path."""
    both = {"wall_ahead_repels": False, "astern_repels": False}
    path = _write_plan(tmp_path, sweeps={"planner": [both]})
    bend = json.loads((tmp_path / "bend.json").read_text())
    (tmp_path / "bend.json").write_text(json.dumps({**bend, "planner": {"echo_bearing": "range_slope"}}))
    request = load_plan(path)
    los = next(v for v in variants(request["plan"]) if v.label == "los")
    flown = {}
    for unit in evaluation_units(request):
        if unit["variant"] == "los" and unit["mission_index"] == 0:
            flown[unit["setting"]] = json.loads(unit_mission(request, unit, los, None))
    assert flown["base"]["planner"] == {"echo_bearing": "range_slope", "kind": "los"}
    swept = flown['planner={"astern_repels": false, "wall_ahead_repels": false}']
    assert swept["planner"] == {"echo_bearing": "range_slope", **both, "kind": "los"}
    settings = load_mission(swept).planner
    assert (settings.wall_ahead_repels, settings.astern_repels) == (False, False)
    assert settings.echo_bearing == "range_slope"
    with pytest.raises(PlanError) as unknown:
        load_plan(_write_plan(tmp_path, sweeps={"planner": [{"astern_repels": False, "no_such_field": 1}]}))
    assert unknown.value.errors[0]["path"] == "sweeps.planner[0]"


def test_the_wall_integral_ablation_switches_it_off_for_every_planner_but_los(tmp_path: Path) -> None:
    request = load_plan(_write_plan(tmp_path, ablations=["no_wall_integral"]))
    plan = request["plan"]
    labels = [v.label for v in variants(plan)]
    assert [label for label in labels if label.endswith("/no_wall_integral")] == [
        "fixed_fuzzy/no_wall_integral", "aco_pso_fuzzy/no_wall_integral", "carrot/no_wall_integral"]
    unit = next(u for u in evaluation_units(request) if u["variant"] == "carrot/no_wall_integral")
    variant = next(v for v in variants(plan) if v.label == "carrot/no_wall_integral")
    ablated = load_mission(json.loads(unit_mission(request, unit, variant, None)))
    assert ablated.planner.los.every_planner_on_wall is False
    base = load_mission(json.loads(request["evaluate"][unit["mission_index"]]["text"]))
    # it changes the flight: the carrot without the integral holds the wall farther off
    with_integral = fly_seeds(base, "carrot", [0])[0]["wall_distance_rmse_m"]
    without = fly_seeds(ablated, "carrot", [0])[0]["wall_distance_rmse_m"]
    assert without != with_integral


def test_a_plan_with_a_clearance_margin_trains_with_it(tmp_path: Path) -> None:
    """``optimiser.clearance_margin_m`` goes to every optimisation (another piece than without it);
    without it the plan, the optimisations and their pieces read as before the option; out of
    bounds it is refused at its path."""
    from server.experiment.reuse import piece_signatures
    from server.experiment.work import optimisation_units

    plain = load_plan(_write_plan(tmp_path / "plain"))
    with_margin = {**SMALL_OPTIMISER, "clearance_margin_m": 1.0}
    margin = load_plan(_write_plan(tmp_path / "margin", optimiser=with_margin))
    assert "clearance_margin_m" not in plain["plan"]["optimiser"]
    assert margin["plan"]["optimiser"]["clearance_margin_m"] == 1.0
    assert all("clearance_margin_m" not in u["request"] for u in optimisation_units(plain))
    assert all(u["request"]["clearance_margin_m"] == 1.0 for u in optimisation_units(margin))
    before, after = piece_signatures(plain), piece_signatures(margin)
    assert all(before[k] != after[k] for k in before if k.startswith("opt/"))
    with pytest.raises(PlanError) as far:
        load_plan(_write_plan(tmp_path / "far", optimiser={**SMALL_OPTIMISER, "clearance_margin_m": 25.0}))
    assert far.value.errors[0]["path"] == "optimiser.clearance_margin_m"


def test_a_plan_tunes_what_its_optimiser_tune_says(tmp_path: Path) -> None:
    """``optimiser.tune`` is each optimisation's scope (``RuleEncoding.for_scope``); ``all``, the
    default, reads as plans written before the option did (the same pieces)."""
    from server.experiment.reuse import piece_signatures
    from server.experiment.work import optimisation_units

    plain = load_plan(_write_plan(tmp_path / "plain"))
    same = load_plan(_write_plan(tmp_path / "same", optimiser={**SMALL_OPTIMISER, "tune": "all"}))
    scoped = {**SMALL_OPTIMISER, "tune": "cautious"}
    cautious = load_plan(_write_plan(tmp_path / "cautious", optimiser=scoped))
    assert "tune" not in plain["plan"]["optimiser"] and same["plan"] == plain["plan"]
    assert piece_signatures(same) == piece_signatures(plain)
    assert {u["request"]["tune"] for u in optimisation_units(plain)} == {"all"}
    assert {u["request"]["tune"] for u in optimisation_units(cautious)} == {"cautious"}
    assert cautious["plan"]["optimiser"]["tune"] == "cautious"
    with pytest.raises(PlanError) as bad:
        load_plan(_write_plan(tmp_path / "bad", optimiser={**SMALL_OPTIMISER, "tune": "most"}))
    assert bad.value.errors[0]["path"] == "optimiser.tune"
    # the report's set-up says so (and, with neither option, reads as before them)
    from server.experiment.report import report_markdown

    docs = Path(__file__).resolve().parents[3] / "docs" / "experiments"
    for folder, said in (("obstacles_cautious", "; tuning scope cautious\n"),
                         ("obstacles", " per candidate\n")):
        results = json.loads((docs / folder / "results.json").read_text())
        assert said in report_markdown(results)


def test_a_plan_tunes_each_task_kind_as_its_tune_by_task_says(tmp_path: Path) -> None:
    """``optimiser.tune_by_task`` gives one task kind's rule sets their own scope: the cautious scope
    for a canal's (its obstacles' caution), the paper's for a target's. Each optimisation is then the
    piece a plan of that one scope flies (so ``--reuse`` takes it from there)."""
    from server.experiment.reuse import piece_signatures
    from server.experiment.work import optimisation_units

    target = json.loads((EXAMPLES / "target_following.json").read_text())
    both = {"train": ["train.json", "target_train.json"], "evaluate": ["bend.json", "target_eval.json"],
            "ablations": []}

    def plan(name: str, **optimiser: Any) -> dict[str, Any]:
        (tmp_path / name).mkdir()
        (tmp_path / name / "target_train.json").write_text(json.dumps(target))
        unseen = {**target, "name": "target-unseen", "description": "the example, another name"}
        (tmp_path / name / "target_eval.json").write_text(json.dumps(unseen))
        return load_plan(_write_plan(tmp_path / name, optimiser={**SMALL_OPTIMISER, **optimiser}, **both))

    by_task = plan("by_task", tune_by_task={"wall_following": "cautious"})
    scopes = {(u["task_kind"], u["request"]["tune"]) for u in optimisation_units(by_task)}
    assert scopes == {("wall_following", "cautious"), ("target_following", "all")}
    assert "tune" not in by_task["plan"]["optimiser"]
    signatures = set(piece_signatures(by_task).items())
    plain = set(piece_signatures(plan("plain")).items())
    cautious = set(piece_signatures(plan("cautious", tune="cautious")).items())
    assert {k for k, _ in signatures & plain if k.startswith("opt/")} == {
        u["key"] for u in optimisation_units(by_task) if u["task_kind"] == "target_following"}
    assert {k for k, _ in signatures & cautious if k.startswith("opt/")} == {
        u["key"] for u in optimisation_units(by_task) if u["task_kind"] == "wall_following"}
    # the other way round: the scope for every kind but the one named
    flipped = plan("flipped", tune="cautious", tune_by_task={"target_following": "all"})
    assert {(u["task_kind"], u["request"]["tune"]) for u in optimisation_units(flipped)} == scopes
    assert "tune_by_task" not in plan("plain_again")["plan"]["optimiser"]  # none: as plans written before
    from server.experiment.report import _optimiser_options

    assert _optimiser_options(flipped["plan"]["optimiser"]) == (
        "; tuning scope all on target_following, cautious otherwise")
    with pytest.raises(PlanError) as bad:
        plan("bad", tune_by_task={"walls": "cautious"})
    assert bad.value.errors[0]["path"].startswith("optimiser.tune_by_task")


def test_the_cli_refuses_a_bad_plan_with_a_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write_plan(tmp_path, evaluate=["train.json"])
    assert main(["experiment", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "invalid experiment plan" in err and "evaluate[0]" in err and "Traceback" not in err


async def _run(
    request: dict[str, Any], pool: Executor, stop_after: int | None = None, checkpoint: bytes | None = None
) -> tuple[dict[str, Any] | None, bytes | None]:
    loop = asyncio.get_running_loop()
    saved: list[bytes] = []

    async def submit(fn: Any, *args: Any) -> Any:
        return await asyncio.wrap_future(pool.submit(fn, *args), loop=loop)

    def save(_progress: dict[str, Any], blob: bytes) -> bool:
        saved.append(blob)
        return stop_after is None or len(saved) < stop_after

    state = await drive_experiment(request, submit, save, workers=2, checkpoint=checkpoint, chunk_s=0.05,
                                   save_every_s=0.0)
    return state, (saved[-1] if saved else None)


def test_a_small_plan_end_to_end(tmp_path: Path, pool: Executor) -> None:
    path = _write_plan(tmp_path)
    out = tmp_path / "out"
    assert main(["experiment", str(path), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    results = json.loads((out / "results.json").read_text())
    assert (out / "report.md").read_text().startswith("# Experiment report")
    assert sorted(p.name for p in (out / "figures").iterdir()) == ["mission_0.png", "mission_1.png"]
    # the fixed names, and n: evaluation seeds for a baseline, optimiser seeds for a trained planner
    row = next(
        r
        for r in results["results"]
        if r["planner"] == "los"
        and r["mission"] == "eval-bend"
        and r["metric"] == "wall_distance_rmse_m"
        and r["setting"] == "base"
    )
    assert set(row) >= {"planner", "mission", "metric", "mean", "ci95", "n"} and row["n"] == 6
    trained = next(
        r for r in results["results"] if r["planner"] == "aco_pso_fuzzy" and r["setting"] == "base"
    )
    assert trained["n"] == 2 and trained["episodes"] == 12
    assert [(r["method"], r["seed"]) for r in results["optimiser_runs"]] == [("aco_pso", 0), ("aco_pso", 1)]
    # a comparison's p is scipy's Wilcoxon on the same seeds flown here, another way (the
    # hand-written rules against LOS: on a wall the carrot shares LOS's integral and flies its runs)
    mission = json.loads((tmp_path / "bend.json").read_text())
    fixed = fly_seeds(load_mission(mission), "fixed_fuzzy", list(range(6)))
    los = fly_seeds(load_mission(mission), "los", list(range(6)))
    comparison = next(
        c
        for c in results["comparisons"]
        if c["a"] == "fixed_fuzzy"
        and c["b"] == "los"
        and c["mission"] == "eval-bend"
        and c["metric"] == "wall_distance_rmse_m"
    )
    key = "wall_distance_rmse_m"
    assert comparison["p"] == pytest.approx(wilcoxon([m[key] for m in fixed], [m[key] for m in los]).pvalue)
    assert comparison["mean_difference"] == pytest.approx(
        np.mean([a[key] - b[key] for a, b in zip(fixed, los, strict=True)])
    )
    assert comparison["p_holm"] >= comparison["p"]
    assert row["mean"] == pytest.approx(np.mean([m[key] for m in los]))
    # the same plan driven in pieces, stopped after three checkpoints and resumed: the same results
    request = load_plan(path)
    # the size check's count (no pieces laid out) is the pieces' count
    assert planned_episodes(request) == experiment_progress(request, new_state(None))["evaluations_total"]
    stopped, blob = asyncio.run(_run(request, pool, stop_after=3))
    assert stopped is None and blob is not None
    resumed, _ = asyncio.run(_run(request, pool, checkpoint=blob))
    assert resumed is not None
    assert _without_clock(experiment_results(request, resumed)) == _without_clock(results)


def _without_clock(results: dict[str, Any]) -> dict[str, Any]:
    """The results less what depends on when and how fast the optimisers ran."""
    runs = [
        {**r, "training_time_s": None, "rules": {**r["rules"], "name": None}}
        for r in results["optimiser_runs"]
    ]
    return {**results, "optimiser_runs": runs}


def test_an_experiment_job_over_the_api(clients: Clients, tmp_path: Path) -> None:
    client = clients.open()
    _write_plan(tmp_path)
    plan = json.loads((tmp_path / "plan.json").read_text())
    stored = client.post("/api/missions", json=json.loads((tmp_path / "train.json").read_text())).json()["id"]
    plan["train"] = [stored]
    plan["evaluate"] = [json.loads((tmp_path / "bend.json").read_text())]
    plan["ablations"] = []
    bad = client.post("/api/jobs", json={"kind": "experiment", "plan": {**plan, "evaluate": [stored]}})
    assert bad.status_code == 422 and bad.json()["detail"][0]["path"] == "plan.evaluate[0]", bad.text
    submitted = client.post("/api/jobs", json={"kind": "experiment", "plan": plan})
    assert submitted.status_code == 202, submitted.text
    job = wait_until_over(client, f"/api/jobs/{submitted.json()['id']}", timeout_s=300.0)
    assert job["status"] == "succeeded", job["error"]
    assert job["kind"] == "experiment" and job["title"].startswith("experiment: fixed_fuzzy")
    progress = job["progress"]
    assert progress["evaluations_done"] == progress["evaluations_total"] == 2 * 4 * 2 + 6 * 3 + 12
    # too big for one job: refused before any work is laid out
    huge = {**plan, "eval_seeds": 200, "sweeps": {"sonar.range_m": list(range(20, 32))}}
    huge["optimiser"] = {**plan["optimiser"], "seeds": 100, "population": 200, "iterations": 1000}
    too_big = client.post("/api/jobs", json={"kind": "experiment", "plan": huge})
    assert too_big.status_code == 422 and too_big.json()["detail"][0]["path"] == "plan", too_big.text
    result = job["result"]
    assert result["report_md"].startswith("# Experiment report")
    assert {r["planner"] for r in result["results"]} == {"fixed_fuzzy", "aco_pso_fuzzy", "los", "carrot"}
    # a stored mission is named by its id too (names need not be unique); an inline one has none
    assert result["train"][0]["mission_id"] == stored and "mission_id" not in result["evaluate"][0]


def test_an_experiment_job_takes_the_pieces_an_earlier_job_finished(clients: Clients, tmp_path: Path) -> None:
    """``reuse``: a job of a plan grown by a sweep starts with every piece of the earlier job's plan
    done (its progress and title say so), flies only the sweep, and reports the earlier job's rows
    as they were; an unknown job, or one flown by other code, is refused at ``reuse``."""
    from server.experiment.reuse import piece_signatures

    client = clients.open()
    _write_plan(tmp_path, ablations=[])
    plan = json.loads((tmp_path / "plan.json").read_text())
    plan["train"] = [json.loads((tmp_path / "train.json").read_text())]
    plan["evaluate"] = [json.loads((tmp_path / "bend.json").read_text())]
    first = client.post("/api/jobs", json={"kind": "experiment", "plan": plan})
    assert first.status_code == 202, first.text
    first_job = wait_until_over(client, f"/api/jobs/{first.json()['id']}", timeout_s=300.0)
    assert first_job["status"] == "succeeded", first_job["error"]
    grown = {**plan, "sweeps": {"sonar.range_noise_m": [0.3]}}
    unknown = client.post("/api/jobs", json={"kind": "experiment", "plan": grown, "reuse": "j_nothing"})
    assert unknown.status_code == 422 and unknown.json()["detail"][0]["path"] == "reuse", unknown.text

    second = client.post("/api/jobs", json={"kind": "experiment", "plan": grown, "reuse": first_job["id"]})
    assert second.status_code == 202, second.text
    shared = first_job["progress"]["evaluations_total"]
    assert second.json()["progress"]["evaluations_done"] == shared  # taken, not flown
    assert second.json()["progress"]["evaluations_total"] > shared
    store = client.app.state.studio.store  # type: ignore[attr-defined]
    pieces = len(piece_signatures(store.job_work(first_job["id"])["request"]))
    assert f"{pieces} finished pieces taken from job {first_job['id']}" in second.json()["title"]
    second_job = wait_until_over(client, f"/api/jobs/{second.json()['id']}", timeout_s=300.0)
    assert second_job["status"] == "succeeded", second_job["error"]
    rows = second_job["result"]["results"]
    for row in first_job["result"]["results"]:  # a row's interval depends on its own values alone
        assert row in rows
    assert any(r["setting"] == "sonar.range_noise_m=0.3" for r in rows)

    # flown by other code: its pieces may differ
    state = json.loads(store.job_work(first_job["id"])["checkpoint"])
    with store.transaction() as db:
        db.execute("UPDATE jobs SET checkpoint = ? WHERE id = ?",
                   (json.dumps({**state, "code": "0" * 64}).encode(), first_job["id"]))
    other = client.post("/api/jobs", json={"kind": "experiment", "plan": grown, "reuse": first_job["id"]})
    assert other.status_code == 422, other.text
    problem = other.json()["detail"][0]
    assert problem["path"] == "reuse" and "other code" in problem["message"]


@pytest.mark.parametrize(("metric", "a", "difference", "p_holm", "verdict"), [
    ("wall_distance_rmse_m", "aco_pso_fuzzy", -0.1, 0.01, "better"),  # a - b < 0: a smaller error
    ("wall_distance_rmse_m", "carrot", -0.1, 0.01, "worse"),  # the baseline's error is smaller
    ("target_band_frac", "aco_pso_fuzzy", 0.05, 0.01, "better"),  # more of the time in the band
    ("target_band_frac", "aco_pso_fuzzy", -0.05, 0.01, "worse"),
    ("wall_distance_rmse_m", "aco_pso_fuzzy", -0.1, 0.2, "no difference"),  # not after Holm
    ("collisions", "aco_pso_fuzzy", 0.0, None, "no difference"),
])
def test_the_report_calls_a_difference_only_where_holm_does(metric: str, a: str, difference: float,
                                                            p_holm: float | None, verdict: str) -> None:
    from server.experiment.report import _verdict

    b = "carrot" if a == "aco_pso_fuzzy" else "aco_pso_fuzzy"
    comparison = {"a": a, "b": b, "metric": metric, "mean_difference": difference, "p_holm": p_holm}
    assert _verdict(comparison, "aco_pso_fuzzy") == verdict


@pytest.mark.parametrize(("verdicts", "expected"), [
    (["better", "no difference"], "better"),
    (["worse", "no difference"], "worse"),
    (["better", "worse"], "mixed"),
    (["no difference", "no difference"], "no difference"),
])
def test_a_missions_verdict_weighs_every_compared_metric(verdicts: list[str], expected: str) -> None:
    from server.experiment.report import mission_verdict

    assert mission_verdict(verdicts) == expected


def test_the_report_compares_on_every_metric_of_a_task_not_the_first_alone() -> None:
    """A target mission on which the paper's planner holds the band less (the first metric) but
    the range closer (the second): both rows, a paragraph for each, and the mission called mixed."""
    from server.experiment.report import report_markdown

    def comparison(metric: str, difference: float) -> dict[str, Any]:
        return {"a": "aco_pso_fuzzy", "b": "los", "mission": "track", "metric": metric, "p": 0.001,
                "p_holm": 0.004, "n": 20, "mean_difference": difference, "speed_ratio": 1.0,
                "speed_mismatch": False}

    results = {
        "plan": {"planners": ["aco_pso_fuzzy", "los"], "ablations": [], "eval_seeds": 20,
                 "optimiser": {"methods": ["aco_pso"], "seeds": 2, "population": 4, "iterations": 2,
                               "episodes": 1}},
        "train": [{"name": "train"}], "evaluate": [{"name": "track", "task_kind": "target_following"}],
        "settings": ["base"], "results": [], "optimiser_runs": [],
        "comparisons": [comparison("target_band_frac", -0.01), comparison("target_distance_rmse_m", -0.2)],
    }
    report = report_markdown(results)
    row = "| aco_pso_fuzzy | track | {} | los | {} | 0.004 | {} | matched |"
    assert row.format("target_band_frac", "-0.01", "worse") in report
    assert row.format("target_distance_rmse_m", "-0.2", "better") in report
    assert "better than a baseline in 1 of 2 comparisons, worse in 1" in report
    assert "| aco_pso_fuzzy | los | 0 | 0 | 1 (track) | 0 |" in report
    assert "On track, target_distance_rmse_m: aco_pso_fuzzy is lower than los by 0.2" in report


def test_a_rows_interval_depends_on_its_values_its_key_and_the_seed_only() -> None:
    """A plan extended by a sweep (more rows drawn before a row) leaves the row's interval as it was."""
    from server.experiment.results import row_rng
    from server.experiment.statistics import mean_interval

    values = [0.31, 0.52, 0.40, 0.47, 0.35, 0.61, 0.44, 0.38]
    key = ("los", "canal", "base", "wall_distance_rmse_m")
    alone = mean_interval(values, row_rng(0, *key))
    for other in (("carrot", "canal", "base", "wall_distance_rmse_m"), ("los", "canal", "sweep", "x")):
        mean_interval(values, row_rng(0, *other))
    assert mean_interval(values, row_rng(0, *key)) == alone
    assert mean_interval(values, row_rng(1, *key))[1] != alone[1]  # another seed, other resamples
    assert alone[0] == pytest.approx(np.mean(values)) and alone[1][0] < alone[0] < alone[1][1]


@pytest.mark.parametrize("folder", ["paper", "paper_cautious", "paper_cautious_walls", "obstacles",
                                    "obstacles_cautious"])
def test_the_shipped_results_are_those_of_the_shipped_plan_and_missions(folder: str) -> None:
    """docs/experiments/*: results.json was made by plan.json on the missions as they are now (a
    mission edited, or the plan changed, without the experiment run again fails here)."""
    from server.experiment.work import settings

    paper = Path(__file__).resolve().parents[3] / "docs" / "experiments" / folder
    request = load_plan(paper / "plan.json")
    results = json.loads((paper / "results.json").read_text())
    assert results["plan"] == request["plan"]
    for part in ("train", "evaluate"):
        assert [m["sha256"] for m in results[part]] == [m["sha256"] for m in request[part]], part
    assert results["settings"] == [label for label, _, _ in settings(request["plan"])]
    figures = sorted(p.name for p in (paper / "figures").iterdir())
    assert figures == sorted(f"mission_{k}.png" for k in range(len(request["evaluate"])))
    # the report is the one these results write (nothing edited by hand, nothing left stale)
    from server.experiment.report import report_markdown

    names = [f"figures/mission_{k}.png" for k in range(len(request["evaluate"]))]
    assert (paper / "report.md").read_text() == report_markdown(results, names)


def test_an_extended_plan_takes_the_pieces_it_shares_and_gets_a_fresh_runs_results(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A plan grown by two sweeps (one of them an object; its evaluation missions listed the other way
    round) takes every piece of the plan before it from that one's folder (``--reuse``), flies the
    rest, and ends with the results a fresh run of it gives; a folder flown by other code is refused
    with a line."""
    from server.experiment.reuse import piece_signatures

    first = _write_plan(tmp_path / "first")
    grown = _write_plan(tmp_path / "grown", evaluate=["narrow.json", "bend.json"],
                        sweeps={"sonar.range_noise_m": [0.3],
                                "planner": [{"wall_ahead_repels": False, "astern_repels": False}]})
    flags = ["--workers", "2", "--quiet"]
    assert main(["experiment", str(first), "--out", str(tmp_path / "a"), *flags]) == 0
    before, after = piece_signatures(load_plan(first)), piece_signatures(load_plan(grown))
    shared = set(before.values()) & set(after.values())
    assert main(["experiment", str(grown), "--out", str(tmp_path / "b"), "--reuse", str(tmp_path / "a"),
                 "--workers", "2"]) == 0
    assert f"{len(shared)} finished piece(s) taken" in capsys.readouterr().err
    # the progress counts the pieces taken as done
    saved_b = json.loads((tmp_path / "b" / "checkpoint.json").read_text())
    progress = experiment_progress(load_plan(grown), saved_b["state"])
    assert progress["evaluations_done"] == progress["evaluations_total"]
    assert len(shared) == len(before) < len(after)  # every piece of the first plan, and more
    assert main(["experiment", str(grown), "--out", str(tmp_path / "fresh"), *flags]) == 0
    reused = json.loads((tmp_path / "b" / "results.json").read_text())
    fresh = json.loads((tmp_path / "fresh" / "results.json").read_text())
    assert _without_clock(reused) == _without_clock(fresh)
    assert any(r["setting"] == 'sonar.range_noise_m=0.3' for r in reused["results"])
    assert any(r["setting"] == 'planner={"astern_repels": false, "wall_ahead_repels": false}'
               for r in reused["results"])
    # flown by other code: its pieces may differ
    saved = json.loads((tmp_path / "a" / "checkpoint.json").read_text())
    (tmp_path / "a" / "checkpoint.json").write_text(json.dumps({**saved, "code": "0" * 64}))
    capsys.readouterr()
    assert main(["experiment", str(grown), "--out", str(tmp_path / "c"), "--reuse", str(tmp_path / "a")]) == 2
    assert "other code" in capsys.readouterr().err

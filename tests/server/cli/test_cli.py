"""``auv-studio validate`` and ``run``: results on stdout, clear errors and exit codes on bad input."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from missions.trajectory_export import TRAJECTORY_COLUMNS
from planner.rule_encoding import RuleEncoding
from server.cli import main

EXAMPLES = Path(__file__).resolve().parents[3] / "missions" / "examples"
TARGET = EXAMPLES / "target_following.json"


def _short_target(tmp_path: Path, **changes: object) -> Path:
    doc = json.loads(TARGET.read_text())
    doc["sim"]["max_time_s"] = 40.0
    doc.update(changes)
    path = tmp_path / "mission.json"
    path.write_text(json.dumps(doc))
    return path


def test_validate_accepts_every_example(capsys: pytest.CaptureFixture[str]) -> None:
    for path in sorted(EXAMPLES.glob("*.json")):
        assert main(["validate", str(path)]) == 0
    assert "valid auv-mission/1" in capsys.readouterr().out


def test_run_json_prints_the_result(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(_short_target(tmp_path)), "--json", "--quiet", "--seed", "3"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["status"] == "succeeded"
    assert result["seed"] == 3
    assert result["planner"] == "fixed_fuzzy"
    assert {"reached_goal", "collisions", "target_band_frac", "grid_iou"} <= set(result["metrics"])


def test_same_seed_same_metrics_and_planner_override(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    path = str(_short_target(tmp_path))
    runs = []
    for planner in ("los", "los", "apf"):
        assert main(["run", path, "--json", "--quiet", "--seed", "1", "--planner", planner]) == 0
        runs.append(json.loads(capsys.readouterr().out))
    assert runs[0]["metrics"] == runs[1]["metrics"]
    assert runs[2]["planner"] == "apf"


def test_an_optimised_planner_without_rules_runs_the_bundled_set(tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    path = str(_short_target(tmp_path))
    results = {}
    for planner in ("fixed_fuzzy", "pso_fuzzy"):
        assert main(["run", path, "--json", "--quiet", "--seed", "1", "--planner", planner]) == 0
        results[planner] = json.loads(capsys.readouterr().out)
    assert results["pso_fuzzy"]["planner"] == "pso_fuzzy"
    assert results["pso_fuzzy"]["metrics"] != results["fixed_fuzzy"]["metrics"]
    transit = Path(__file__).resolve().parents[3] / "missions" / "examples" / "cluttered_transit.json"
    assert main(["run", str(transit), "--planner", "pso_fuzzy", "--quiet"]) == 2
    assert "planner.rules" in capsys.readouterr().err


def test_run_writes_the_trajectory_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "trajectory.csv"
    assert main(["run", str(_short_target(tmp_path)), "--quiet", "--out", str(out)]) == 0
    assert "target_band_frac" in capsys.readouterr().out
    rows = list(csv.reader(io.StringIO(out.read_text())))
    assert tuple(rows[0]) == TRAJECTORY_COLUMNS
    assert len(rows) == 1 + 40.0 / 0.2 + 1  # header, start row, one row per step
    heading = [float(r[TRAJECTORY_COLUMNS.index("heading_deg")]) for r in rows[1:]]
    assert all(0.0 <= h < 360.0 for h in heading)


@pytest.mark.parametrize(("change", "path_in_message"), [
    ({"sim": {"dt_s": 0.2, "max_time_s": 40.0, "seed": 0, "speed": 3}}, "sim.speed"),
    ({"vehicle": {"max_speed_mps": -1.0}}, "vehicle.max_speed_mps"),
    ({"format": "auv-mission/9"}, "format"),
])
def test_bad_mission_exits_2_naming_the_field(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                              change: dict, path_in_message: str) -> None:
    path = _short_target(tmp_path, **change)
    for command in ("validate", "run"):
        assert main([command, str(path)]) == 2
        err = capsys.readouterr().err
        assert path_in_message in err
        assert "Traceback" not in err


def test_nan_and_missing_file_are_clear_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = TARGET.read_text().replace('"follow_distance_m": 8.5', '"follow_distance_m": NaN')
    assert "NaN" in text
    bad = tmp_path / "nan.json"
    bad.write_text(text)
    assert main(["run", str(bad)]) == 2
    assert "task.follow_distance_m" in capsys.readouterr().err
    assert main(["validate", str(tmp_path / "absent.json")]) == 2
    assert "absent.json" in capsys.readouterr().err


def test_console_entry_point_runs_as_a_process(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "server", "run", str(_short_target(tmp_path)), "--json"],
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["metrics"]["track_losses"] == 0
    assert "step" in done.stderr  # progress goes to stderr


def test_optimize_writes_a_rule_set_that_run_flies(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    from missions.rules_file import load_rules

    mission = _short_target(tmp_path)
    out = tmp_path / "rules.json"
    assert main(["optimize", str(mission), "--method", "pso", "--population", "4", "--iterations", "2",
                 "--episodes", "1", "--seed", "5", "--trust", "0.1", "--tune", "open_water",
                 "--out", str(out), "--quiet"]) == 0
    assert "best fitness" in capsys.readouterr().out
    rules, document = load_rules(out)
    provenance = document.provenance
    assert (provenance.method, provenance.population, provenance.evaluations) == ("pso", 4, 8)
    assert (provenance.trust, provenance.tune) == (0.1, "open_water")
    encoding = RuleEncoding.for_scope("open_water")
    box = encoding.bounds(0.1)
    vector = encoding.encode(rules)
    assert np.all(vector >= box[:, 0] - 1e-12) and np.all(vector <= box[:, 1] + 1e-12)
    assert len(provenance.fitness_history) == 2 and provenance.planner_kind == "pso_fuzzy"
    assert provenance.pso_constants == "standard"  # the default (planner.optimise.pso says why)
    assert main(["run", str(mission), "--rules", str(out), "--json", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["planner"] == "pso_fuzzy"
    # eq 15 as printed on request: another search from the same seed, and said so. On a short canal:
    # on the short target mission neither search beats its first best in a few iterations (the
    # target is barely acquired in 40 s), and both return it
    canal = tmp_path / "canal.json"
    doc = json.loads((EXAMPLES / "canal_wall_following.json").read_text())
    doc["sim"]["max_time_s"] = 40.0
    canal.write_text(json.dumps(doc))
    found = {}
    for constants in ("standard", "paper"):
        path = tmp_path / f"{constants}.json"
        assert main(["optimize", str(canal), "--method", "pso", "--population", "4", "--iterations", "3",
                     "--episodes", "1", "--seed", "5", "--trust", "0.1", "--tune", "open_water",
                     "--pso-constants", constants, "--out", str(path), "--quiet"]) == 0
        other, other_document = load_rules(path)
        assert other_document.provenance.pso_constants == constants
        found[constants] = (encoding.encode(other), other_document.provenance.fitness_history)
    assert not np.array_equal(found["standard"][0], found["paper"][0])
    assert main(["optimize", str(mission), "--method", "aco", "--pso-constants", "paper", "--quiet"]) == 2
    assert "pso, aco_pso" in capsys.readouterr().err
    # the fitness's clearance term on request: said so in the provenance (absent without it); a
    # margin out of bounds refused
    margin = tmp_path / "margin.json"
    assert main(["optimize", str(canal), "--method", "pso", "--population", "4", "--iterations", "1",
                 "--episodes", "1", "--seed", "5", "--clearance-margin", "3", "--out", str(margin),
                 "--quiet"]) == 0
    assert load_rules(margin)[1].provenance.clearance_margin_m == 3.0
    assert load_rules(path)[1].provenance.clearance_margin_m is None
    for bad in ("-1", "21", "nan"):
        assert main(["optimize", str(canal), "--clearance-margin", bad, "--quiet"]) == 2
        assert "--clearance-margin must be in 0 .. 20 m" in capsys.readouterr().err


def test_optimize_trains_one_rule_set_on_several_missions(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    from missions import load_mission
    from missions.rules_file import load_rules, mission_sha256

    first = _short_target(tmp_path)
    second = tmp_path / "other.json"
    doc = json.loads(first.read_text())
    doc["name"] = "target-in-a-cross-current"
    doc["environment"]["current"] = {"kind": "uniform", "velocity_mps": [0.0, 0.3]}
    second.write_text(json.dumps(doc))
    out = tmp_path / "rules.json"
    assert main(["optimize", str(first), str(second), "--method", "pso", "--population", "4",
                 "--iterations", "1", "--episodes", "1", "--out", str(out), "--quiet"]) == 0
    assert "target-in-a-cross-current" in capsys.readouterr().out
    provenance = load_rules(out)[1].provenance
    assert provenance.mission_sha256 == mission_sha256(load_mission(first))
    assert [(m.mission_name, m.mission_sha256) for m in provenance.also_trained_on] == [
        ("target-in-a-cross-current", mission_sha256(load_mission(second)))]
    # missions of different task kinds cannot share a rule set: a clear error, nothing written
    out.unlink()
    canal = EXAMPLES / "canal_wall_following.json"
    assert main(["optimize", str(first), str(canal), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "share a task kind" in err and "wall_following" in err and not out.exists()
    # a bad file among several is named
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "auv-mission/1"}))
    assert main(["optimize", str(first), str(bad), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "name" in err and not out.exists()


def test_bad_rules_file_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "rules.json"
    bad.write_text(json.dumps({"format": "auv-rules/1", "name": "x"}))
    assert main(["run", str(_short_target(tmp_path)), "--rules", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "provenance" in err and "Traceback" not in err
    assert main(["optimize", str(_short_target(tmp_path)), "--trust", "0"]) == 2
    assert "--trust must be in (0, 1]" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:  # argparse: out-of-range population
        main(["optimize", str(_short_target(tmp_path)), "--population", "2"])
    assert info.value.code == 2
    assert "population must be in 4 .. 1000" in capsys.readouterr().err


def test_compare_pairs_seeds_and_reports_median_iqr(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    path = str(_short_target(tmp_path))
    assert main(["compare", path, "--seeds", "5", "--planners", "fixed_fuzzy,los", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["seeds"] == [0, 1, 2, 3, 4]
    by_planner = {p["planner"]: p for p in report["planners"]}
    assert set(by_planner) == {"fixed_fuzzy", "los"}
    bands = [run["target_band_frac"] for run in by_planner["los"]["per_seed"]]
    assert by_planner["los"]["median"]["target_band_frac"] == pytest.approx(float(np.median(bands)))
    q1, q3 = np.percentile(bands, [25, 75])
    assert by_planner["los"]["iqr"]["target_band_frac"] == pytest.approx(q3 - q1)
    # mean speeds side by side: the ratio to fixed_fuzzy's, flagged beyond 5 %
    speeds = {k: np.median([r["mean_speed_mps"] for r in p["per_seed"]]) for k, p in by_planner.items()}
    ratio = speeds["los"] / speeds["fixed_fuzzy"]
    assert by_planner["los"]["speed_ratio_vs_fixed"] == pytest.approx(ratio)
    assert by_planner["los"]["speed_mismatch"] == (abs(ratio - 1.0) > 0.05)
    assert by_planner["fixed_fuzzy"]["speed_ratio_vs_fixed"] == 1.0
    # the same seed is the same run: compare's fixed_fuzzy seed 3 equals a plain run with seed 3
    assert main(["run", path, "--seed", "3", "--json", "--quiet"]) == 0
    single = json.loads(capsys.readouterr().out)["metrics"]
    assert by_planner["fixed_fuzzy"]["per_seed"][3] == single


def test_compare_flies_every_planner_with_rules_by_default(tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    # the paper's comparison: the target task has bundled PSO and ACO-PSO sets, so all six fly; the
    # optimised ones with the bundled sets (the same runs as naming them)
    path = str(_short_target(tmp_path))
    assert main(["compare", path, "--seeds", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    by_planner = {p["planner"]: p for p in report["planners"]}
    assert list(by_planner) == ["fixed_fuzzy", "pso_fuzzy", "aco_pso_fuzzy", "apf", "los", "carrot"]
    assert main(["compare", path, "--seeds", "2", "--planners", "aco_pso_fuzzy", "--json"]) == 0
    named = json.loads(capsys.readouterr().out)["planners"][0]
    assert named["per_seed"] == by_planner["aco_pso_fuzzy"]["per_seed"]
    assert by_planner["aco_pso_fuzzy"]["per_seed"] != by_planner["fixed_fuzzy"]["per_seed"]
    # no set ships for route tasks: left out, and said so
    transit = Path(__file__).resolve().parents[3] / "missions" / "examples" / "cluttered_transit.json"
    short = json.loads(transit.read_text())
    short["sim"] = {**short.get("sim", {}), "max_time_s": 20.0}
    short_transit = tmp_path / "transit.json"
    short_transit.write_text(json.dumps(short))
    assert main(["compare", str(short_transit), "--seeds", "1", "--json"]) == 0
    captured = capsys.readouterr()
    planners = [p["planner"] for p in json.loads(captured.out)["planners"]]
    assert planners == ["fixed_fuzzy", "apf", "los", "carrot"]
    assert "left out pso_fuzzy, aco_pso_fuzzy" in captured.err and "--rules" in captured.err


def test_compare_needs_rules_for_optimised_planners(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    transit = Path(__file__).resolve().parents[3] / "missions" / "examples" / "cluttered_transit.json"
    assert main(["compare", str(transit), "--planners", "aco_pso_fuzzy"]) == 2
    assert "--rules" in capsys.readouterr().err  # no bundled set for route tasks
    assert main(["compare", str(_short_target(tmp_path)), "--planners", "magic"]) == 2
    assert "unknown planner magic" in capsys.readouterr().err


def test_compare_writes_the_figure_plots(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from server.analysis.plots import PLOT_FILES

    out = tmp_path / "plots"
    assert main(["compare", str(_short_target(tmp_path)), "--seeds", "1", "--planners", "fixed_fuzzy,los",
                 "--plot", str(out)]) == 0
    assert "plots:" in capsys.readouterr().err
    for name in PLOT_FILES:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_bench_reports_vehicle_steps_per_second(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mission = str(_short_target(tmp_path))
    assert main(["bench", mission, "--batch", "1", "--batch", "3", "--repeats", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "batch    1: 200 vehicle-steps" in lines[1]
    assert "batch    3: 600 vehicle-steps" in lines[2]


def test_bench_json_gives_steps_per_second_by_batch(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    mission = str(_short_target(tmp_path))
    assert main(["bench", mission, "--batch", "1", "--batch", "3", "--repeats", "1", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert sorted(payload["steps_per_s"]) == ["1", "3"]
    for batch, steps in (("1", 200), ("3", 600)):  # 40 s of mission at 0.2 s steps, per vehicle
        assert payload["steps_per_s"][batch] == pytest.approx(steps / payload["wall_s"][batch])


def test_help_loads_neither_numpy_nor_the_planner() -> None:
    """``--help`` answers from the parser alone: the heavy modules load only for a command."""
    probe = ("import sys\nfrom server.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n"
             "    pass\nheavy = ('numpy', 'numba', 'pydantic', 'planner.simulator')\n"
             "print(sorted(m for m in heavy if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60,
                          check=True)
    assert "usage: auv-studio" in done.stdout
    assert done.stdout.strip().splitlines()[-1] == "[]"


def test_compile_finds_the_kernels_a_bench_compiled(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    # bench flies one vehicle (the serial kernel) and a batch of two (the parallel one)
    assert main(["bench", str(_short_target(tmp_path)), "--batch", "2", "--repeats", "1"]) == 0
    capsys.readouterr()
    assert main(["compile"]) == 0
    assert capsys.readouterr().out == "auv-studio: the simulator's kernels are compiled (cached)\n"


def test_help_shows_the_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["optimize", "--help"])
    text = capsys.readouterr().out
    assert "(default: 60)" in text and "(default: 150)" in text and "(default: aco_pso)" in text
    assert "(default: None)" not in text


def test_a_reader_that_goes_away_is_no_traceback() -> None:
    """``auv-studio ... | head`` closes the pipe early: the command stops quietly."""
    with subprocess.Popen([sys.executable, "-m", "server", "validate", str(TARGET)],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE) as process:
        assert process.stdout is not None and process.stderr is not None
        process.stdout.close()  # before the command has written anything
        err = process.stderr.read().decode()
        process.wait(timeout=60)
    assert process.returncode == 1
    assert "Traceback" not in err and "BrokenPipe" not in err, err


def test_the_progress_bar_ends_full_with_why_it_stopped(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    doc = json.loads((EXAMPLES / "cluttered_transit.json").read_text())
    path = tmp_path / "transit.json"
    path.write_text(json.dumps(doc))
    assert main(["run", str(path)]) == 0
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[-1].startswith("[" + "#" * 30 + "] 100.0% goal reached after ")
    steps = int(lines[-1].split("after ")[1].split()[0])
    assert steps < round(doc["sim"]["max_time_s"] / doc["sim"].get("dt_s", 0.2))  # it ended early


def test_optimize_takes_the_evaporation_rate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--evaporation RHO`` is eq 17's rho: the optimisation equals ``optimise_rules`` with that rho
    in-process, and the rule set's provenance records it; it is refused for PSO and outside [0, 1)."""
    from missions import load_mission
    from missions.rules_file import load_rules
    from planner.rule_optimisation import optimise_rules, training_seeds
    from server.jobs.tasks import optimisation_scenario

    mission = _short_target(tmp_path)
    scenario = optimisation_scenario(load_mission(mission), None)
    for rho in (0.2, 0.95):
        out = tmp_path / f"rules-{rho}.json"
        assert main(["optimize", str(mission), "--population", "8", "--iterations", "4", "--episodes", "1",
                     "--seed", "3", "--evaporation", str(rho), "--out", str(out), "--quiet"]) == 0
        provenance = load_rules(out)[1].provenance
        assert provenance.evaporation == rho and provenance.method == "aco_pso"
    _, reference = optimise_rules(scenario, method="aco_pso", population=8, iterations=4,
                                  seeds=training_seeds(3, 1), rng=np.random.default_rng(3), evaporation=0.95)
    assert provenance.best_fitness == reference.cost
    capsys.readouterr()
    for bad in (["--method", "pso", "--evaporation", "0.5"], ["--evaporation", "1.0"],
                ["--evaporation", "-0.1"]):
        assert main(["optimize", str(mission), "--quiet", *bad]) == 2
        assert "--evaporation is eq 17's rho of --method aco_pso, in [0, 1)" in capsys.readouterr().err

"""An experiment job in the studio: the jobs page lists it with its progress, and a finished one
gives its report and results as files, the same as the API's answer."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from playwright.sync_api import Browser

from tests.server.api_helpers import Service
from tests.server.experiment.test_experiment import _canal

pytestmark = pytest.mark.slow  # a real browser and service


def test_a_finished_experiment_gives_its_report_and_results(service: Service, browser: Browser) -> None:
    plan = {"format": "auv-experiment/1",
            "train": [_canal("train-canal", [(0.0, 0.0), (50.0, 0.0)])],
            "evaluate": [_canal("eval-bend", [(0.0, 0.0), (35.0, 0.0), (35.0, 30.0)])],
            "planners": ["fixed_fuzzy", "aco_pso_fuzzy", "carrot"],
            "optimiser": {"methods": ["aco_pso"], "seeds": 2, "population": 4, "iterations": 1,
                          "episodes": 1},
            "eval_seeds": 5}
    submitted = service.http.post("/api/jobs", json={"kind": "experiment", "plan": plan})
    assert submitted.status_code == 202, submitted.text
    job = service.wait_until_over(f"/api/jobs/{submitted.json()['id']}")
    assert job["status"] == "succeeded", job["error"]

    page = browser.new_page(viewport={"width": 1600, "height": 1000}, bypass_csp=True, accept_downloads=True)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"http://127.0.0.1:{service.port}/")
    page.click("#jobs-open")
    row = f"#jobs-table tr[data-job-id={json.dumps(job['id'])}]"
    page.wait_for_selector(row)
    assert "experiment: fixed_fuzzy, aco_pso_fuzzy, carrot on 1 missions" in page.text_content(row)
    total = job["progress"]["evaluations_total"]
    assert f"{total}/{total}" in page.text_content(row)
    files = {}
    for name in ("report.md", "results.json"):
        with page.expect_download() as info:
            page.click(f"{row} button:text-is('{name}')")
        assert info.value.suggested_filename == name
        files[name] = Path(info.value.path()).read_text()
    assert files["report.md"] == job["result"]["report_md"]
    assert json.loads(files["results.json"]) == {k: v for k, v in job["result"].items() if k != "report_md"}
    assert "## The paper's planner against the baselines" in files["report.md"]

    # the figures: per evaluation mission, every planner's median of the result's bands drawn
    page.click(f"{row} button:text-is('Figures')")
    page.wait_for_selector("#experiment-figures[open]")
    result = job["result"]
    for k, mission in enumerate(result["evaluate"]):
        bands = [b for b in result["bands"] if b["mission"] == mission["name"]]
        assert {b["planner"] for b in bands} == {"fixed_fuzzy", "aco_pso_fuzzy", "carrot"}
        for key in ("distance_m", "heading_deg"):
            known = sum(v is not None for b in bands for v in b[key]["p50"])
            canvas = f"#exp-figures-body section[data-mission='{k}'] canvas[data-series={key}]"
            assert page.get_attribute(canvas, "data-points") == str(known) and known > 0
    with page.expect_download() as info:
        page.click("#exp-figures-body section[data-mission='0'] button[data-format=png] >> nth=0")
    assert info.value.suggested_filename == "eval-bend-distance.png"
    assert Path(info.value.path()).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with page.expect_download() as info:
        page.click("#exp-figures-body section[data-mission='0'] button[data-format=svg] >> nth=1")
    assert info.value.suggested_filename == "eval-bend-heading.svg"
    svg = Path(info.value.path()).read_text()
    assert svg.startswith("<svg") and svg.count("fill-opacity") >= 3  # a shaded band per planner
    assert errors == []


def test_an_experiment_set_up_in_the_studio_and_extended_from_its_job(service: Service,
                                                                      browser: Browser) -> None:
    """The experiment form sends a plan over saved missions; a refused one shows the problem's path;
    "Extend" on the finished job opens its plan again, and the job sent from there (one sweep more)
    takes the first one's finished pieces and flies only the sweep, over the saved missions the first
    one flew (not another of the same name)."""
    ids = {}
    for name, centreline in (("form-train", [(0.0, 0.0), (50.0, 0.0)]),
                             ("form-eval", [(0.0, 0.0), (35.0, 0.0), (35.0, 30.0)])):
        stored = service.http.post("/api/missions", json=_canal(name, centreline))
        assert stored.status_code == 201, stored.text
        ids[name] = stored.json()["id"]
    # another saved mission of the same name: "Extend" must pick the one the job flew, by its id
    other = service.http.post("/api/missions", json=_canal("form-eval", [(0.0, 0.0), (40.0, 0.0)]))
    assert other.status_code == 201, other.text
    page = browser.new_page(viewport={"width": 1600, "height": 1000}, bypass_csp=True)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"http://127.0.0.1:{service.port}/")
    page.wait_for_selector(f"#missions li[data-mission-id={json.dumps(ids['form-eval'])}]")
    page.click("#experiment-open")
    page.select_option("#exp-train", [ids["form-train"]])
    page.select_option("#exp-evaluate", [ids["form-train"]])  # the same mission on both sides
    for box in page.query_selector_all("#exp-planners input"):
        box.set_checked(box.get_attribute("value") in ("fixed_fuzzy", "aco_pso_fuzzy", "carrot"))
    for field, value in (("#exp-opt-seeds", "2"), ("#exp-population", "4"), ("#exp-iterations", "1"),
                         ("#exp-episodes", "1"), ("#exp-eval-seeds", "4"), ("#exp-seed", "7"),
                         ("#exp-clearance", "1")):
        page.fill(field, value)
    page.select_option("#exp-tune-wall_following", "cautious")  # a scope for the canal's rule sets
    page.click("#exp-submit")
    page.wait_for_function("document.querySelector('#exp-status').textContent.includes('evaluate[0]')")
    page.select_option("#exp-evaluate", [ids["form-eval"]])
    page.click("#exp-submit")
    page.wait_for_selector("#jobs[open]")
    jobs = service.http.get("/api/jobs").json()["items"]
    assert len(jobs) == 1 and jobs[0]["kind"] == "experiment"
    first = service.wait_until_over(f"/api/jobs/{jobs[0]['id']}")
    assert first["status"] == "succeeded", first["error"]
    assert first["result"]["plan"]["planners"] == ["fixed_fuzzy", "aco_pso_fuzzy", "carrot"]
    assert first["result"]["plan"]["optimiser"]["population"] == 4 and first["result"]["plan"]["seed"] == 7
    assert first["result"]["plan"]["optimiser"]["clearance_margin_m"] == 1.0
    assert first["result"]["plan"]["optimiser"]["tune_by_task"] == {"wall_following": "cautious"}
    assert "tune" not in first["result"]["plan"]["optimiser"]  # left at all: written as before the option
    flown = [(m["name"], m["mission_id"]) for m in first["result"]["evaluate"]]
    assert flown == [("form-eval", ids["form-eval"])]

    row = f"#jobs-table tr[data-job-id={json.dumps(first['id'])}][data-status=succeeded]"
    page.wait_for_selector(row)
    page.click(f"{row} button:text-is('Extend')")
    page.wait_for_selector("#experiment[open]")
    assert page.input_value("#exp-reuse") == first["id"]
    assert page.input_value("#exp-population") == "4"
    assert page.input_value("#exp-seed") == "7"  # a piece's outcome depends on it
    assert page.input_value("#exp-clearance") == "1"  # and on the fitness the rules were trained with
    assert page.input_value("#exp-tune-wall_following") == "cautious"  # and on what they could move
    assert page.input_value("#exp-tune-target_following") == ""
    chosen = page.eval_on_selector_all("#exp-evaluate option:checked", "os => os.map(o => o.value)")
    assert chosen == [ids["form-eval"]]
    switches = '{"wall_ahead_repels": false, "astern_repels": false}'  # an object: several fields at once
    page.fill("#exp-sweeps", f"sonar.range_noise_m = 0.3\nplanner = {switches}")
    page.click("#exp-submit")
    page.wait_for_selector("#jobs[open]")
    second_id = next(j["id"] for j in service.http.get("/api/jobs").json()["items"] if j["id"] != first["id"])
    second = service.wait_until_over(f"/api/jobs/{second_id}")
    assert second["status"] == "succeeded", second["error"]
    assert f"taken from job {first['id']}" in second["title"]
    assert second["result"]["plan"]["sweeps"] == {"sonar.range_noise_m": [0.3],
                                                  "planner": [json.loads(switches)]}
    for result_row in first["result"]["results"]:  # the pieces taken: the same rows
        assert result_row in second["result"]["results"]
    # extended again, the form shows the object sweep as it was written (its JSON)
    row = f"#jobs-table tr[data-job-id={json.dumps(second['id'])}][data-status=succeeded]"
    page.wait_for_selector(row)
    page.click(f"{row} button:text-is('Extend')")
    page.wait_for_selector("#experiment[open]")
    shown = page.input_value("#exp-sweeps").splitlines()
    compact = json.dumps(json.loads(switches), separators=(",", ":"))
    assert shown == ["sonar.range_noise_m = 0.3", f"planner = {compact}"]
    assert errors == []

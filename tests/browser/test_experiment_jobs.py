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
    assert errors == []

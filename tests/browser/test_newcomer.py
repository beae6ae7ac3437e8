"""The newcomer's path through the studio, in a real browser against a real service: open an example,
run it, compare two planners and read the table, replay one seed, export the seeds as CSV, start and
cancel an optimisation from the jobs page, export figures as PNG and SVG, make a mission with the
builder, rename a rule set, and see a transit without a distance plot.

Every number the page shows is checked against the API's own answer for the same job or run.
"""

from __future__ import annotations

import csv
import io
import json
import re
import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from playwright.sync_api import Browser, Page

from tests.browser.session import ARTIFACTS
from tests.server.api_helpers import Service

pytestmark = pytest.mark.slow  # a real browser and service: about two minutes
RULES = Path(__file__).resolve().parents[2] / "missions" / "rules"
SVG = "{http://www.w3.org/2000/svg}"


def _change(page: Page, selector: str, value: str) -> None:
    page.fill(selector, value)
    page.dispatch_event(selector, "change")


def _download(page: Page, selector: str) -> tuple[str, bytes]:
    with page.expect_download() as info:
        page.click(selector)
    download = info.value
    return download.suggested_filename, Path(download.path()).read_bytes()


def _open_and_run(page: Page, example: str, max_time_s: str) -> str:
    page.click(f"li[data-example={example}]")
    page.wait_for_function(f"S.doc && S.doc.name === {json.dumps(example.replace('_', '-'))}")
    _change(page, "#field-sim-max_time_s", max_time_s)
    page.click("#run")
    page.wait_for_function("/^succeeded/.test(document.getElementById('run-status').textContent)",
                           timeout=120_000)
    run_id = page.get_attribute("#run-status", "data-run-id")
    assert run_id
    return run_id


def _compare_two_planners(page: Page, service: Service) -> dict:
    page.click("#save")  # a stored mission: the comparison names it
    page.wait_for_selector("#save-state[data-state=saved]")
    assert page.eval_on_selector_all("#sweep-planners input:checked", "bs => bs.map(b => b.value)") == [
        "fixed_fuzzy", "los"]
    _change(page, "#sweep-seeds", "5")
    page.click("#sweep")
    page.wait_for_selector("#compare-table tbody tr[data-planner=los]", timeout=120_000)
    jobs = [j for j in service.http.get("/api/jobs").json()["items"] if j["kind"] == "sweep"]
    job = service.http.get(f"/api/jobs/{jobs[-1]['id']}").json()
    mission = job["result"]["missions"][0]
    assert mission["columns"][0] == "wall_distance_rmse_m"
    header = page.eval_on_selector_all("#compare-table thead th", "ths => ths.map(t => t.textContent)")
    assert header == ["planner", *mission["columns"], "p vs fixed", ""]
    for entry in mission["planners"]:
        shown = page.text_content(f"#compare-table tr[data-planner={entry['planner']}] "
                                  "td[data-metric=wall_distance_rmse_m]")
        median, iqr = entry["median"]["wall_distance_rmse_m"], entry["iqr"]["wall_distance_rmse_m"]
        assert shown == f"{median:.3f} [{iqr:.3f}]"
        speed = page.text_content(f"#compare-table tr[data-planner={entry['planner']}] "
                                  "td[data-metric=mean_speed_mps]")
        assert speed is not None and speed.startswith(f"{entry['median']['mean_speed_mps']:.3f}")
    assert "Wilcoxon" in page.text_content("#compare-note")
    return job


def _replay_a_seed_and_export_csv(page: Page, service: Service, job: dict) -> None:
    page.click("#seeds-box summary")
    page.click("#seed-table tr[data-planner=los][data-seed='2'] button")
    cell = "#seed-table tr[data-planner=los][data-seed='2'] td:nth-child(6)"
    page.wait_for_function(f"S.runId === document.querySelector(\"{cell}\").textContent", timeout=120_000)
    run = service.http.get(f"/api/runs/{page.evaluate('S.runId')}").json()
    los = next(p for p in job["result"]["missions"][0]["planners"] if p["planner"] == "los")
    assert (run["planner"], run["seed"]) == ("los", 2) and run["metrics"] == los["per_seed"][2]
    assert page.text_content(cell) == run["id"]
    name, data = _download(page, "#sweep-csv")
    assert name == f"sweep-{job['id']}.csv"
    rows = list(csv.DictReader(io.StringIO(data.decode())))
    assert len(rows) == 2 * 5
    flown = [r for r in rows if r["run_id"]]
    assert [(r["planner"], r["seed"], r["run_id"]) for r in flown] == [("los", "2", run["id"])]


def _start_and_cancel_an_optimisation(page: Page, service: Service) -> None:
    _change(page, "#opt-population", "20")
    _change(page, "#opt-iterations", "1000")
    page.click("#optimise")
    page.wait_for_function("/about \\d+ s left/.test(document.getElementById('opt-status').textContent)",
                           timeout=120_000)
    page.click("#jobs-open")
    row = "#jobs-table tr[data-status=running]"
    page.wait_for_selector(row)
    assert "aco_pso rules for canal-wall-following: population 20 x 1000" in page.text_content(row)
    eta = f"document.querySelector('{row} td:nth-child(4)').textContent"
    page.wait_for_function(f"/about \\d+ s/.test({eta})", timeout=30_000)
    page.click(f"{row} button:has-text('Cancel')")
    page.wait_for_selector("#jobs-table tr[data-status=cancelled]", timeout=30_000)
    page.wait_for_selector("#opt-status[data-status=cancelled]", timeout=30_000)
    statuses = {j["kind"]: j["status"] for j in service.http.get("/api/jobs").json()["items"]}
    assert statuses == {"sweep": "succeeded", "optimize": "cancelled"}
    page.click("#jobs-close")


def _export_figures(page: Page) -> None:
    name, png = _download(page, ".fig-export[data-figure=plot-speed] button[data-format=png]")
    assert name == "canal-wall-following-speed.png" and png[:8] == b"\x89PNG\r\n\x1a\n"
    assert struct.unpack(">II", png[16:24]) == (460, 170)  # the IHDR's width and height
    name, svg = _download(page, ".fig-export[data-figure=plot-speed] button[data-format=svg]")
    assert name == "canal-wall-following-speed.svg"
    root = ET.fromstring(svg)
    assert root.tag == f"{SVG}svg" and root.get("width") == "460"
    texts = [t.text for t in root.iter(f"{SVG}text")]
    assert "time (s)" in texts
    lines = [p.get("d", "") for p in root.iter(f"{SVG}path") if p.get("stroke") == "#e8590c"]  # the run
    vertices = sum(len(re.findall(r"[ML]", d)) for d in lines)  # the curves, point for point
    assert vertices == int(page.get_attribute("#plot-speed", "data-points") or 0) > 100
    name, svg = _download(page, ".fig-export[data-figure=chart] button[data-format=svg]")
    chart = ET.fromstring(svg)
    assert name == "canal-wall-following-chart.svg" and len(list(chart.iter(f"{SVG}path"))) > 10


def test_the_newcomers_path(service: Service, browser: Browser) -> None:
    rules = json.loads((RULES / "wall_following.aco_pso.json").read_text())
    rules_id = service.http.post("/api/rules", json=rules).json()["id"]
    page = browser.new_page(viewport={"width": 1600, "height": 1000}, bypass_csp=True, accept_downloads=True)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"http://127.0.0.1:{service.port}/")

    _open_and_run(page, "canal_wall_following", "150")
    assert not page.is_hidden("#distance-box")
    job = _compare_two_planners(page, service)
    _replay_a_seed_and_export_csv(page, service, job)
    _start_and_cancel_an_optimisation(page, service)
    _export_figures(page)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "studio-compare-planners.png"), full_page=True)

    # rename the uploaded rule set from the run bar
    page.select_option("#rules", rules_id)
    page.once("dialog", lambda dialog: dialog.accept("canal rules, mine"))
    page.click("#rules-rename")
    page.wait_for_function(f"S.rulesNames && S.rulesNames[{json.dumps(rules_id)}] === 'canal rules, mine'")
    assert service.http.get(f"/api/rules/{rules_id}").json()["name"] == "canal rules, mine"

    # make a target mission with the builder: the editor opens it, unsaved, and it runs
    page.select_option("#build-kind", "target")
    # the builder's default, from its schema
    assert page.get_attribute("#build-speed_mps", "placeholder") == "1"
    _change(page, "#build-turn_rate_dps", "2")
    _change(page, "#build-duration_s", "60")
    page.on("dialog", lambda dialog: dialog.accept())  # discard the open mission's edits
    page.click("#build")
    page.wait_for_function("S.doc && S.doc.name === 'target' && S.doc.task.kind === 'target_following'")
    page.wait_for_selector("#save-state[data-state=unsaved]")
    assert page.evaluate("S.doc.task.target.track.length") == 13  # every 5 s over 60 s

    # a transit: no wall or target, so no distance plot
    _open_and_run(page, "cluttered_transit", "60")
    page.wait_for_selector("#distance-box", state="hidden")
    assert errors == []

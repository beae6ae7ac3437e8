"""The studio in a real browser: Debian's chromium driven by Playwright against a real server process.

A new user's path: open the studio, open the canal example, move a waypoint in the editor, save,
run, and see the trajectory replay in 3-D and the plots fill. A screenshot of the finished run is
kept in ``test-artifacts/`` (``AUV_STUDIO_ARTIFACTS`` to choose the folder).
"""

from __future__ import annotations

import time

import pytest
from playwright.sync_api import Browser, Page

from tests.browser.session import ARTIFACTS
from tests.server.api_helpers import Service, example

# a real browser against a real service process: about 2.5 minutes (./scripts/test --quick skips it)
pytestmark = pytest.mark.slow
# The tests read the page's state with Playwright's string expressions, which the studio's
# Content-Security-Policy (no eval) would refuse: they bypass it, and
# test_the_studio_works_under_its_content_security_policy checks the page under it.


def _change(page: Page, selector: str, value: str) -> None:
    page.fill(selector, value)
    page.dispatch_event(selector, "change")


def test_open_edit_save_run_and_watch(service: Service, browser: Browser) -> None:
    page = browser.new_page(viewport={"width": 1600, "height": 1000}, bypass_csp=True)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"http://127.0.0.1:{service.port}/")
    page.click("li[data-example=canal_wall_following]")
    page.wait_for_function("document.getElementById('field-name')?.value === 'canal-wall-following'")
    page.wait_for_selector("#save-state[data-state=unsaved]")  # an example is not stored until saved

    _change(page, "#field-sim-max_time_s", "150")  # a short run keeps the test quick
    _change(page, "#wp-1-north", "980")  # move the last waypoint 20 m south
    page.wait_for_function("S.doc.route.waypoints_m[1][0] === 980")
    # the collision guard's switch: on unless the mission says otherwise
    assert page.is_checked("#field-planner-guard-enabled")
    page.uncheck("#field-planner-guard-enabled")
    page.wait_for_function("S.doc.planner.guard.enabled === false")
    assert page.is_checked("#field-planner-wall_ahead_repels")  # at a corner: on unless said otherwise
    page.uncheck("#field-planner-wall_ahead_repels")
    page.wait_for_function("S.doc.planner.wall_ahead_repels === false")
    assert page.is_checked("#field-planner-astern_repels")
    page.uncheck("#field-planner-astern_repels")
    page.wait_for_function("S.doc.planner.astern_repels === false")
    # where on its beam an echo is put: the schema's default until chosen
    assert page.input_value("#field-planner-echo_bearing") == "axis"
    page.select_option("#field-planner-echo_bearing", "range_slope")
    page.wait_for_function("S.doc.planner.echo_bearing === 'range_slope'")
    page.click("#save")
    page.wait_for_selector("#save-state[data-state=saved]")
    stored = service.http.get("/api/missions").json()["items"]
    assert [m["name"] for m in stored] == ["canal-wall-following"]
    mission = service.http.get(f"/api/missions/{stored[0]['id']}").json()["mission"]
    assert mission["route"]["waypoints_m"][1] == [980, -120] and mission["sim"]["max_time_s"] == 150
    assert mission["planner"]["guard"]["enabled"] is False
    assert mission["planner"]["wall_ahead_repels"] is False and mission["planner"]["astern_repels"] is False
    assert mission["planner"]["echo_bearing"] == "range_slope"

    # a bad value is refused at its field, and the run button waits for a valid mission
    _change(page, "#field-vehicle-max_speed_mps", "-1")
    page.wait_for_selector(".error[data-path='vehicle.max_speed_mps']:has-text('greater than 0')")
    _change(page, "#field-vehicle-max_speed_mps", "2.57")
    page.wait_for_function("document.querySelectorAll('#errors li').length === 0")
    page.click("#save")  # the edit back is an edit: save it (a new revision) so the run names the mission
    page.wait_for_selector("#save-state[data-state=saved]")
    assert service.http.get(f"/api/missions/{stored[0]['id']}").json()["revision"] == 2

    page.click("#run")
    page.wait_for_function(
        "document.getElementById('run-status').textContent.startsWith('succeeded')", timeout=120_000
    )
    run_id = page.get_attribute("#run-status", "data-run-id")
    run = service.http.get(f"/api/runs/{run_id}").json()
    assert run["status"] == "succeeded" and run["mission_id"] == stored[0]["id"]
    # the plots hold the run: speed at every step, heading but where it wraps through north, wall
    # distance where the wall was sensed
    page.wait_for_function("Number(document.getElementById('plot-speed').dataset.points) > 0")
    assert int(page.get_attribute("#plot-speed", "data-points") or 0) == run["steps"] + 1
    assert int(page.get_attribute("#plot-heading", "data-points") or 0) > 0.95 * run["steps"]
    assert int(page.get_attribute("#plot-distance", "data-points") or 0) > run["steps"] // 2
    # the 3-D view replays it: the scene advances and a client is connected through the app
    session = page.evaluate("S.session")  # the tab's own scene
    deadline = time.monotonic() + 60
    while True:
        live = service.http.get(f"/api/live?session={session}").json()
        if live["run_id"] == run_id and live["frames_sent"] > 20 and live["clients"] >= 1:
            break
        assert time.monotonic() < deadline, live
        time.sleep(0.5)
    page.wait_for_function("document.getElementById('clock').textContent.split(' / ')[0] !== '0.0'")
    time.sleep(4)  # software WebGL: let a few frames render
    canvas = page.frame_locator("#view3d").locator("canvas").first
    assert canvas.bounding_box() is not None
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "studio-finished-run.png"))
    assert errors == []


def test_optimise_one_rule_set_on_two_saved_missions(service: Service, browser: Browser) -> None:
    """The optimise panel offers the other saved missions of the open mission's task kind (not the
    open one, not another kind); the job it starts trains on the chosen ones too, and the stored
    rule set's provenance names them."""
    http = service.http
    ids = {}
    for name, doc in (("canal-a", example("canal_wall_following", max_time_s=30.0)),
                      ("canal-b", example("canal_wall_following", max_time_s=30.0)),
                      ("target", example("target_following", max_time_s=30.0))):
        ids[name] = http.post("/api/missions", json={**doc, "name": name}).json()["id"]
    page = browser.new_page(viewport={"width": 1600, "height": 1000}, bypass_csp=True)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"http://127.0.0.1:{service.port}/")
    page.click(f"li[data-mission-id={ids['canal-a']}]")
    page.wait_for_function("document.getElementById('field-name')?.value === 'canal-a'")
    page.wait_for_function("!document.getElementById('optimise').disabled")  # the mission has opened
    offered = page.eval_on_selector_all("#opt-also option", "os => os.map(o => [o.value, o.textContent])")
    assert offered == [[ids["canal-b"], "canal-b"]]
    page.select_option("#opt-also", [ids["canal-b"]])
    _change(page, "#opt-population", "4")
    _change(page, "#opt-iterations", "1")
    _change(page, "#opt-clearance", "1.5")  # the fitness's clearance term, said in the provenance
    page.click("#optimise")
    page.wait_for_function(
        "document.getElementById('opt-status').textContent.startsWith('succeeded')", timeout=180_000
    )
    jobs = [j for j in http.get("/api/jobs").json()["items"] if j["kind"] == "optimize"]
    assert len(jobs) == 1
    job = http.get(f"/api/jobs/{jobs[0]['id']}").json()
    assert job["status"] == "succeeded"
    assert job["result"]["evaluations"] == 4  # candidates, each scored on both missions
    provenance = http.get(f"/api/rules/{job['result']['rules_id']}").json()["provenance"]
    assert provenance["mission_name"] == "canal-a"
    assert [m["mission_name"] for m in provenance["also_trained_on"]] == ["canal-b"]
    assert provenance["clearance_margin_m"] == 1.5
    _change(page, "#opt-clearance", "")  # empty: none, the paper's fitness
    # a longer one says how long it has left, and Cancel stops it
    _change(page, "#opt-population", "20")
    _change(page, "#opt-iterations", "1000")  # minutes of work: cancelled long before its end
    page.select_option("#opt-also", [])
    page.click("#optimise")
    page.wait_for_function("/about \\d+ s left/.test(document.getElementById('opt-status').textContent)",
                           timeout=120_000)
    page.click("#opt-cancel")
    page.wait_for_selector("#opt-status[data-status=cancelled]", timeout=30_000)
    assert page.is_disabled("#opt-cancel")
    longer = [j for j in http.get("/api/jobs").json()["items"] if j["id"] != jobs[0]["id"]]
    assert [j["status"] for j in longer] == ["cancelled"]
    assert errors == []


def test_names_from_the_api_show_as_text_never_as_markup(service: Service, browser: Browser) -> None:
    """A mission's name is the user's text: the library shows it as written and runs none of it."""
    name = '<img src=x onerror="window.__injected = 1">canal'
    stored = service.http.post("/api/missions", json={**example("canal_wall_following"), "name": name})
    assert stored.status_code == 201
    page = browser.new_page(bypass_csp=True)
    page.goto(f"http://127.0.0.1:{service.port}/")
    page.wait_for_selector("#missions li")
    assert page.text_content("#missions li") == name + "wall_following, rev 1"
    assert page.locator("#missions li img").count() == 0
    assert page.evaluate("window.__injected === undefined")


def test_the_studio_works_under_its_content_security_policy(service: Service, browser: Browser) -> None:
    """The page as a user gets it, policy enforced: the library loads, an example opens into the
    editor, the chart and the 3-D view, and the browser reports no policy violation."""
    for k in range(205):  # more than one page of the API: the studio lists them all (F10)
        doc = {**example("cluttered_transit"), "name": f"survey {k:03d}"}
        assert service.http.post("/api/missions", json=doc).status_code == 201
    page = browser.new_page(viewport={"width": 1600, "height": 1000})
    messages: list[str] = []
    errors: list[str] = []
    page.on("console", lambda m: messages.append(m.text))
    page.on("pageerror", lambda e: errors.append(str(e)))
    response = page.goto(f"http://127.0.0.1:{service.port}/")
    assert response is not None and "script-src 'self'" in response.headers["content-security-policy"]
    page.click("li[data-example=cluttered_transit]")
    page.wait_for_selector("#save-state[data-state=unsaved]")
    page.wait_for_selector("#field-name")
    page.wait_for_selector("#chart:not([data-waypoints='0'])")
    page.wait_for_selector("#waypoints tbody tr")
    assert page.input_value("#field-name") == "cluttered-transit"
    # a field the mission leaves out shows its default and range (from the API's schema)
    page.wait_for_selector("#field-vehicle-cruise_speed_mps[placeholder='1.5']")
    title = page.get_attribute("#field-vehicle-cruise_speed_mps", "title") or ""
    assert "default 1.5 (omitted" in title and "range 0 .. 20" in title
    assert page.input_value("#field-vehicle-cruise_speed_mps") == ""  # omitted stays omitted
    page.wait_for_selector("#missions[data-count='205']")
    page.fill("#mission-filter", "survey 20")
    page.wait_for_selector("#missions[data-count='5']")  # survey 200 .. survey 204
    assert not [m for m in messages if "Content Security Policy" in m], messages
    assert errors == []

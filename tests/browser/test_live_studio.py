"""Two viewers in two browsers (Playwright contexts: no shared storage or cookies): each tab has its
own 3-D scene; a live run flown in one streams into that tab's scene, its clock and its chart, and
never disturbs the other (issue 28 items 1 and 2)."""

from __future__ import annotations

import time

import pytest
from playwright.sync_api import Browser, Page

from tests.browser.session import ARTIFACTS
from tests.server.api_helpers import Service

pytestmark = pytest.mark.slow  # a real browser against a real service process


def _open_example(page: Page, port: int, stem: str, name: str) -> str:
    page.goto(f"http://127.0.0.1:{port}/")
    page.click(f"li[data-example={stem}]")
    page.wait_for_function(f"document.getElementById('field-name')?.value === '{name}'")
    page.wait_for_function("Boolean(S.session)")
    return str(page.evaluate("S.session"))


def _wait_for(service: Service, url: str, ok: object, timeout_s: float = 60.0) -> dict[str, object]:
    deadline = time.monotonic() + timeout_s
    while True:
        state = service.http.get(url).json()
        if callable(ok) and ok(state):
            return dict(state)
        assert time.monotonic() < deadline, state
        time.sleep(0.3)


def test_two_viewers_and_a_live_run(service: Service, browser: Browser) -> None:
    one, two = browser.new_context(viewport={"width": 1600, "height": 1000}, bypass_csp=True), \
        browser.new_context(viewport={"width": 1600, "height": 1000}, bypass_csp=True)
    errors: list[str] = []
    page_a, page_b = one.new_page(), two.new_page()
    for page in (page_a, page_b):
        page.on("pageerror", lambda e: errors.append(str(e)))
    a = _open_example(page_a, service.port, "target_following", "target-following")
    b = _open_example(page_b, service.port, "canal_wall_following", "canal-wall-following")
    assert a != b
    # each tab's viser client is bound to its own session, showing its own mission
    for session, name in ((a, "target-following"), (b, "canal-wall-following")):
        _wait_for(service, f"/api/live?session={session}",
                  lambda s, n=name: s["clients"] == 1 and s["mission_name"] == n)
    listed = {s["id"]: s for s in service.http.get("/api/live/sessions").json()["sessions"]}
    assert listed[a]["mission_name"] == "target-following"
    assert listed[b]["mission_name"] == "canal-wall-following"

    # A flies its mission live at 1x: the clock, the run status and the chart follow it as it flies
    page_a.fill("#field-sim-max_time_s", "60")
    page_a.dispatch_event("#field-sim-max_time_s", "change")
    page_a.wait_for_function("S.doc.sim.max_time_s === 60")
    page_a.select_option("#speed", "1")
    page_a.check("#live")
    page_a.click("#run")
    page_a.wait_for_function("document.getElementById('clock').textContent.endsWith('s live')",
                             timeout=60_000)
    state = _wait_for(service, f"/api/live?session={a}", lambda s: s["live"] and s["frames_sent"] > 10)
    run_id = str(state["run_id"])
    page_a.wait_for_function("Number(document.getElementById('chart').dataset.live) > 3")
    page_a.click("#play")  # pause the live run
    _wait_for(service, f"/api/runs/{run_id}", lambda r: r["live"]["paused"])
    page_a.click("#play")  # and resume it
    _wait_for(service, f"/api/runs/{run_id}", lambda r: not r["live"]["paused"])
    # the operator adds an obstacle ahead and sets a current: recorded at the run's time
    assert page_a.is_visible("#live-changes")
    page_a.fill("#chg-obstacle", "40, 2, 1.5")
    page_a.click("#chg-add")
    page_a.fill("#chg-current-e", "0.2")
    page_a.click("#chg-current")
    changed = _wait_for(service, f"/api/runs/{run_id}", lambda r: len(r["live"]["changes"]) == 2)
    kinds = [c["kind"] for c in changed["live"]["changes"]]
    assert kinds == ["add_obstacle", "current"]
    assert changed["live"]["changes"][0]["obstacle"]["center_m"] == [40.0, 2.0]
    page_a.wait_for_function("/at \\d+\\.\\d s/.test(document.getElementById('chg-status').textContent)")
    time.sleep(3)  # software WebGL: let a few frames render
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page_a.screenshot(path=str(ARTIFACTS / "studio-live-run.png"))
    page_a.click("#stop")  # end it here: kept as flown so far
    page_a.wait_for_function(
        "document.getElementById('run-status').textContent.startsWith('stopped')", timeout=60_000)
    record = service.http.get(f"/api/runs/{run_id}").json()
    assert record["status"] == "succeeded" and record["stopped"] is True and 5 < record["steps"] < 300
    page_a.wait_for_function("Number(document.getElementById('plot-speed').dataset.points) > 0")
    assert int(page_a.get_attribute("#plot-speed", "data-points") or 0) == record["steps"] + 1

    # B's tab saw none of it: its scene still shows its canal, no run
    state_b = service.http.get(f"/api/live?session={b}").json()
    assert state_b["run_id"] is None and state_b["mission_name"] == "canal-wall-following"
    assert state_b["clients"] == 1 and state_b["frames_sent"] == 0
    page_b.screenshot(path=str(ARTIFACTS / "studio-second-viewer.png"))
    assert errors == []
    one.close()
    two.close()

"""The service keeps answering while a mission's checks run (issue 28, F4): A* round charted
obstacles and the compile step run off the event loop, and a mission whose legs need more search
than the total budget is a 422 at ``route.a_star``, not minutes of CPU (F4 measured 17.8 s for 20
legs)."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.server.api_helpers import Service

pytestmark = pytest.mark.slow  # a real service process


def _legs_round_buoys(n_legs: int) -> dict[str, Any]:
    """Legs of 100 m north, each across a charted buoy: every leg needs an A* search at 0.1 m cells."""
    return {
        "format": "auv-mission/1",
        "name": f"{n_legs} buoys",
        "start": {"position_m": [0, 0]},
        "environment": {
            "obstacles": [
                {"shape": "circle", "center_m": [100 * k + 50, 0], "radius_m": 5, "charted": True}
                for k in range(n_legs)
            ]
        },
        "route": {
            "waypoints_m": [[100 * (k + 1), 0] for k in range(n_legs)],
            "a_star": {"cell_m": 0.1, "clearance_m": 1.0},
        },
        "task": {"kind": "waypoints"},
        "grid": {"cell_m": 5.0},
    }


@pytest.fixture
def service(tmp_path: Path) -> Any:
    started = Service(tmp_path / "data", tmp_path / "service.log")
    yield started
    started.kill_group()


def test_health_answers_while_a_mission_is_checked(service: Service) -> None:
    done: dict[str, float] = {}

    def validate() -> None:
        with httpx.Client(base_url=service.http.base_url, timeout=60.0) as http:
            response = http.post("/api/missions/validate", json=_legs_round_buoys(3))
            assert response.status_code == 200, response.text
        done["validate"] = time.monotonic()

    worker = threading.Thread(target=validate)
    worker.start()
    time.sleep(0.3)  # the search has begun
    assert service.http.get("/api/health").status_code == 200
    done["health"] = time.monotonic()
    worker.join()
    assert done["health"] < done["validate"]  # answered during the search, not after it


def test_a_mission_beyond_the_search_budget_is_refused(service: Service) -> None:
    response = service.http.post("/api/missions/validate", json=_legs_round_buoys(8))
    assert response.status_code == 422
    problem = response.json()["detail"][0]
    assert problem["path"].startswith("route.a_star") and "over the legs" in problem["message"]

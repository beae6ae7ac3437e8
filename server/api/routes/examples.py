"""``/api/examples``: the missions that ship with the studio (read-only; store a copy to edit it)."""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path
from typing import Any

from fastapi import APIRouter

import missions
from missions.schema import load_mission
from server.api.errors import ApiError, error_responses
from server.api.models import ExampleList, ExampleSummary, Id

router = APIRouter(prefix="/api/examples", tags=["examples"])

EXAMPLES_DIR = Path(missions.__file__).resolve().parent / "examples"


@lru_cache(maxsize=1)
def bundled_examples() -> dict[str, tuple[ExampleSummary, dict[str, Any]]]:
    """File stem -> (summary, document) of every bundled example, read once."""
    out = {}
    for path in sorted(EXAMPLES_DIR.glob("*.json")):
        document = json.loads(path.read_text())
        mission = load_mission(document)
        out[path.stem] = (
            ExampleSummary(
                name=path.stem,
                mission_name=mission.name,
                description=mission.description,
                task_kind=mission.task.kind,
                planner_kind=mission.planner.kind,
            ),
            document,
        )
    return out


@router.get("", response_model=ExampleList, summary="List the bundled example missions")
async def list_examples() -> ExampleList:
    return ExampleList(items=[summary for summary, _ in bundled_examples().values()])


@router.get("/{name}", responses=error_responses(404, 422), summary="One bundled example (auv-mission/1)")
async def read_example(name: Id) -> dict[str, Any]:
    found = bundled_examples().get(name)
    if found is None:
        raise ApiError(404, f"no example {name}; see GET /api/examples")
    return found[1]

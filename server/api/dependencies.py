"""What routes need: the studio's state (store, runner, settings), a fast mission body, the queue limit."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Literal

from fastapi import Depends, Request
from pydantic import ValidationError

from missions.errors import ErrorItem, MissionError, describe_errors
from missions.schema import Mission, load_mission
from server.api.errors import ApiError
from server.jobs.runner import JobRunner
from server.live.runs import LiveRuns
from server.live.view import LiveView
from server.settings import Settings
from server.store import Store

__all__ = [
    "Studio",
    "get_studio",
    "StudioDep",
    "refuse_if_busy",
    "mission_body",
    "MissionBody",
    "MISSION_BODY_DOC",
]


@dataclass
class Studio:
    """The running service's parts, on ``app.state.studio``."""

    settings: Settings
    store: Store
    runner: JobRunner
    live: LiveView | None = None
    live_runs: LiveRuns = field(default_factory=LiveRuns)


async def get_studio(request: Request) -> Studio:
    studio: Studio = request.app.state.studio
    return studio


StudioDep = Annotated[Studio, Depends(get_studio)]


def refuse_if_full(studio: Studio, table: Literal["runs", "jobs"]) -> None:
    """409 when the store already holds ``settings.max_runs`` runs (``max_jobs`` jobs)."""
    limit = studio.settings.max_runs if table == "runs" else studio.settings.max_jobs
    if studio.store.count(table) >= limit:
        raise ApiError(409, f"the store holds its limit of {limit} {table}: delete finished ones "
                       f"(DELETE /api/{table}/{{id}}) or serve with --retention-days")


def refuse_if_busy(studio: Studio) -> None:
    """429 when the queue already holds ``settings.max_active`` runs and jobs."""
    if studio.store.active_count() >= studio.settings.max_active:
        raise ApiError(
            429,
            f"{studio.settings.max_active} runs and jobs are queued or running; retry later",
            headers={"Retry-After": "5"},
        )


async def mission_body(request: Request) -> Mission:
    """The request body as an ``auv-mission/1`` mission (422 with each problem's path otherwise).

    Parsed and validated in one pass by pydantic's JSON parser; only a body that parser cannot read
    (NaN or Infinity literals, broken JSON, not UTF-8) takes the standard-library path, which reports
    non-finite numbers at their JSON path.
    """
    body = await request.body()
    try:
        return Mission.model_validate_json(body)
    except ValidationError as exc:
        errors = exc.errors(include_input=False, include_url=False)
        if not any(e["type"] == "json_invalid" for e in errors):
            raise _body_problems(describe_errors(errors)) from None
    try:
        return load_mission(body)
    except MissionError as exc:
        raise _body_problems(exc.errors) from None


def _body_problems(errors: list[ErrorItem]) -> ApiError:
    return ApiError(422, [{"in": "body", "path": e["path"], "message": e["message"]} for e in errors[:100]])


MissionBody = Annotated[Mission, Depends(mission_body)]
MISSION_BODY_DOC = {
    "requestBody": {
        "required": True,
        "description": "an auv-mission/1 document",
        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Mission"}}},
    }
}

"""``/api/missions``: stored missions (create, list, read, replace, delete) and validation.

Each stored mission has a ``revision`` (also its ``ETag``); ``PUT`` and ``DELETE`` with
``If-Match: "<revision>"`` fail with 412 when someone else saved in between.
"""

from __future__ import annotations

import asyncio
import json
from typing import Annotated

from fastapi import APIRouter, Body, Header, Response

from missions.builders import CanalSpec, TargetSpec, build_canal, build_target
from missions.errors import MissionError
from missions.rules_file import load_rules
from missions.schema import Mission
from server.api.dependencies import MISSION_BODY_DOC, MissionBody, StudioDep
from server.api.errors import ApiError, error_responses, mission_problems, problem
from server.api.mission_refs import flyable, mission_text, resolve_rules
from server.api.models import BuiltMission, Id, MissionPage, MissionRecord, MissionSummary, ValidationReport
from server.api.routes.paging import Cursor, Limit, list_page
from server.store import Store

router = APIRouter(prefix="/api/missions", tags=["missions"])

IfMatch = Annotated[str | None, Header(max_length=100, description='"<revision>" the change is based on')]


def _checked(mission: Mission, store: Store) -> Mission:
    """422 unless the mission compiles (a rule set it names by id must be stored)."""
    rules = None
    if isinstance(mission.planner.rules, str):
        text, _ = resolve_rules(store, mission.planner.rules, "planner.rules")
        rules = load_rules(json.loads(text))[0]
    try:
        flyable(mission, rules=rules)
    except MissionError as exc:
        raise mission_problems(exc) from None
    return mission


def _revision(if_match: str | None) -> int | None:
    if if_match is None or if_match.strip() == "*":
        return None
    text = if_match.strip().removeprefix("W/").strip('"')
    if not text.isdigit() or len(text) > 12:
        raise problem("header", "if-match", 'must be "<revision>" as in the ETag of GET')
    return int(text)


def _record_json(row: dict[str, object]) -> str:
    head = {k: row[k] for k in ("id", "name", "task_kind", "revision", "created_at", "updated_at")}
    return json.dumps(head, separators=(",", ":"))[:-1] + ',"mission":' + str(row["body"]) + "}"


def _record_response(row: dict[str, object], status_code: int = 200) -> Response:
    headers = {"ETag": f'"{row["revision"]}"'}
    if status_code == 201:
        headers["Location"] = f"/api/missions/{row['id']}"
    return Response(
        _record_json(row), status_code=status_code, media_type="application/json", headers=headers
    )


@router.post(
    "",
    status_code=201,
    response_model=MissionRecord,
    responses=error_responses(401, 409, 413, 422),
    summary="Store a mission",
    openapi_extra=MISSION_BODY_DOC,
)
async def create_mission(mission: MissionBody, studio: StudioDep) -> Response:
    await asyncio.to_thread(_checked, mission, studio.store)  # A* and compile: off the event loop
    if studio.store.count("missions") >= studio.settings.max_missions:
        raise ApiError(
            409, f"the store holds its limit of {studio.settings.max_missions} missions; delete some"
        )
    row = studio.store.insert_mission(mission.name, mission.task.kind, mission_text(mission))
    return _record_response(row, 201)


@router.post(
    "/build",
    response_model=BuiltMission,
    responses=error_responses(401, 413, 422),
    summary="Make a valid canal or target mission from a few numbers (not stored: edit it, then save)",
)
async def build_mission(spec: Annotated[CanalSpec | TargetSpec, Body(discriminator="kind")]) -> Response:
    try:  # numbers each valid alone may still make an unusable mission (too large a grid)
        mission = build_canal(spec) if isinstance(spec, CanalSpec) else build_target(spec)
    except MissionError as exc:
        raise mission_problems(exc, "(the mission made)") from None
    return Response(json.dumps({"mission": mission.model_dump(mode="json", exclude_unset=True)}),
                    media_type="application/json")


@router.get("", response_model=MissionPage, responses=error_responses(422), summary="List stored missions")
async def list_missions(studio: StudioDep, limit: Limit = 50, cursor: Cursor = None) -> MissionPage:
    page = list_page(lambda: studio.store.missions(limit, cursor))
    return MissionPage(items=[MissionSummary(**item) for item in page.items], next_cursor=page.next_cursor)


@router.post(
    "/validate",
    response_model=ValidationReport,
    responses=error_responses(401, 413, 422),
    summary="Check a mission without storing it",
    openapi_extra=MISSION_BODY_DOC,
)
async def validate_mission(mission: MissionBody, studio: StudioDep) -> ValidationReport:
    await asyncio.to_thread(_checked, mission, studio.store)  # A* and compile: off the event loop
    return ValidationReport(
        valid=True, name=mission.name, task_kind=mission.task.kind, planner_kind=mission.planner.kind
    )


@router.get(
    "/{mission_id}",
    response_model=MissionRecord,
    responses=error_responses(404, 422),
    summary="Read a stored mission",
)
async def read_mission(mission_id: Id, studio: StudioDep) -> Response:
    row = studio.store.mission(mission_id)
    if row is None:
        raise ApiError(404, f"no mission {mission_id}")
    return _record_response(row)


@router.put(
    "/{mission_id}",
    response_model=MissionRecord,
    responses=error_responses(401, 404, 412, 413, 422),
    summary="Replace a stored mission (a new revision)",
    openapi_extra=MISSION_BODY_DOC,
)
async def replace_mission(
    mission_id: Id, mission: MissionBody, studio: StudioDep, if_match: IfMatch = None
) -> Response:
    expected = _revision(if_match)
    await asyncio.to_thread(_checked, mission, studio.store)  # A* and compile: off the event loop
    row = studio.store.replace_mission(
        mission_id, mission.name, mission.task.kind, mission_text(mission), expected
    )
    if row == "missing":
        raise ApiError(404, f"no mission {mission_id}")
    if row == "conflict":
        raise ApiError(412, f"mission {mission_id} has changed since revision {expected}; reload it")
    return _record_response(row)


@router.delete(
    "/{mission_id}",
    status_code=204,
    responses=error_responses(401, 404, 412, 422),
    summary="Delete a stored mission (runs and jobs keep their own copy)",
)
async def delete_mission(mission_id: Id, studio: StudioDep, if_match: IfMatch = None) -> Response:
    outcome = studio.store.delete_mission(mission_id, _revision(if_match))
    if outcome == "missing":
        raise ApiError(404, f"no mission {mission_id}")
    if outcome == "conflict":
        raise ApiError(412, f"mission {mission_id} has changed; reload it before deleting")
    return Response(status_code=204)

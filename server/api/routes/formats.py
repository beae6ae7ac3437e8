"""Missions in and out of other tools' files: GeoJSON, QGroundControl plans, MOOS-IvP, CF-NetCDF currents.

- ``POST /api/missions/import?format=...`` reads the file in the body into an ``auv-mission/1``
  document (not stored: the studio opens it, a script POSTs it to ``/api/missions``).
- ``GET /api/missions/{id}/export?format=...`` and ``POST /api/missions/export?format=...``
  (an inline mission) answer the file, with what the format could not hold in ``X-Export-Warnings``
  (a JSON array).
- ``POST /api/missions/{id}/current`` reads a NetCDF forecast in the body into the stored
  mission's current and answers the changed document (not stored).

Bodies are bounded by the service's body limit (413); the conversions run off the event loop.
"""

from __future__ import annotations

import asyncio
import json
from datetime import datetime
from typing import Annotated, Any

from fastapi import APIRouter, Query, Request, Response
from pydantic import BaseModel, Field

from missions.errors import MissionError
from missions.formats import export_mission, import_mission
from missions.geodetic import parse_origin
from missions.limits import EXPORT_FORMATS, IMPORT_FORMATS
from missions.schema import Mission, load_mission
from server.api.dependencies import MISSION_BODY_DOC, MissionBody, StudioDep
from server.api.errors import ApiError, error_responses, mission_problems, problem
from server.api.models import Id

router = APIRouter(prefix="/api/missions", tags=["formats"])

ImportFormat = Annotated[
    str, Query(pattern="^(" + "|".join(IMPORT_FORMATS) + ")$", description="geojson | qgc-plan | qgc-wpl")
]
ExportFormat = Annotated[
    str,
    Query(
        pattern="^(" + "|".join(EXPORT_FORMATS) + ")$",
        description="geojson | qgc-plan | qgc-wpl | moos (.bhv) | moos-config (.moos)",
    ),
]
FILE_BODY_DOC = {
    "requestBody": {
        "required": True,
        "description": "the file, as it was written",
        "content": {"application/octet-stream": {"schema": {"type": "string", "format": "binary"}}},
    }
}


class ImportReport(BaseModel):
    """A mission read from a file, and what the import skipped, chose or guessed."""

    mission: dict[str, Any] = Field(description="an auv-mission/1 document")
    warnings: list[str]


def _stored_mission(studio: Any, mission_id: str, where: str) -> Mission:
    row = studio.store.mission(mission_id)
    if row is None:
        raise (
            ApiError(404, f"no mission {mission_id}")
            if where == "path"
            else problem("query", where, f"no mission {mission_id}")
        )
    return load_mission(str(row["body"]))


def _file_problems(exc: MissionError) -> ApiError:
    return ApiError(
        422, [{"in": "body", "path": e["path"], "message": e["message"]} for e in exc.errors[:100]]
    )


def _report(mission: Mission, warnings: tuple[str, ...]) -> ImportReport:
    return ImportReport(mission=mission.model_dump(mode="json", exclude_unset=True), warnings=list(warnings))


@router.post(
    "/import",
    response_model=ImportReport,
    responses=error_responses(401, 404, 413, 422),
    summary="Read a GeoJSON, QGC .plan or QGC WPL 110 file into a mission (not stored)",
    openapi_extra=FILE_BODY_DOC,
)
async def import_file(
    request: Request,
    studio: StudioDep,
    format: ImportFormat,  # noqa: A002 (the API's name)
    origin: Annotated[
        str | None, Query(max_length=80, description="LAT,LON[,ALT]: tie the local frame here")
    ] = None,
    base_mission_id: Annotated[Id | None, Query(description="lay the file over this stored mission")] = None,
    name: Annotated[str | None, Query(min_length=1, max_length=200)] = None,
) -> ImportReport:
    try:
        chosen = parse_origin(origin) if origin is not None else None
    except ValueError as exc:
        raise problem("query", "origin", str(exc)) from None
    base = _stored_mission(studio, base_mission_id, "base_mission_id") if base_mission_id else None
    data = await request.body()
    try:
        imported = await asyncio.to_thread(
            import_mission, data, format, origin=chosen, base=base, name=name or "imported"
        )
    except MissionError as exc:
        raise _file_problems(exc) from None
    return _report(imported.mission, imported.warnings)


def _file_response(mission: Mission, format_name: str) -> Response:
    try:
        exported = export_mission(mission, format_name)
    except MissionError as exc:
        raise mission_problems(exc, "mission") from None
    headers = {
        "Content-Disposition": f'attachment; filename="{exported.filename}"',
        "X-Export-Warnings": json.dumps(list(exported.warnings), ensure_ascii=True),
    }
    return Response(exported.text, media_type=exported.media_type, headers=headers)


_EXPORT_RESPONSES = {
    **error_responses(404, 422),
    200: {
        "description": "the file",
        "content": {"application/geo+json": {}, "application/json": {}, "text/plain": {}},
    },
}


@router.get(
    "/{mission_id}/export", responses=_EXPORT_RESPONSES, summary="A stored mission as another tool's file"
)
async def export_stored(mission_id: Id, studio: StudioDep, format: ExportFormat) -> Response:  # noqa: A002
    mission = _stored_mission(studio, mission_id, "path")
    return await asyncio.to_thread(_file_response, mission, format)


@router.post(
    "/export",
    responses={**_EXPORT_RESPONSES, **error_responses(401, 413)},
    summary="A mission in the body as another tool's file",
    openapi_extra=MISSION_BODY_DOC,
)
async def export_inline(mission: MissionBody, format: ExportFormat) -> Response:  # noqa: A002
    return await asyncio.to_thread(_file_response, mission, format)


@router.post(
    "/{mission_id}/current",
    response_model=ImportReport,
    responses=error_responses(401, 404, 413, 422),
    summary="A stored mission with its current read from a CF-NetCDF forecast (not stored)",
    openapi_extra=FILE_BODY_DOC,
)
async def import_current(
    mission_id: Id,
    request: Request,
    studio: StudioDep,
    start_time: Annotated[
        str | None,
        Query(
            max_length=40, description="ISO 8601 UTC time of mission t = 0 (default: the file's first time)"
        ),
    ] = None,
) -> ImportReport:
    from missions.formats.netcdf_current import current_from_netcdf

    start = None
    if start_time is not None:
        try:
            start = datetime.fromisoformat(start_time)
        except ValueError:
            raise problem(
                "query", "start_time", "must be an ISO 8601 time, e.g. 2026-12-01T06:00:00Z"
            ) from None
    mission = _stored_mission(studio, mission_id, "path")
    data = await request.body()
    try:
        imported = await asyncio.to_thread(current_from_netcdf, data, mission, start=start)
    except MissionError as exc:
        raise _file_problems(exc) from None
    return _report(imported.mission, imported.warnings)

"""``/api/runs``: fly a mission once (202, then poll), read its metrics and trajectory.

A run flies a snapshot of the mission (and rule set) taken at submission. ``DELETE`` cancels a run
that is queued or running and removes one that is over.
"""

from __future__ import annotations

import asyncio
import json
import math
from typing import Annotated, Any, Literal

import numpy as np
from fastapi import APIRouter, Query, Response

from missions.formats.trajectory_geo import geo_table_csv, trajectory_geojson
from missions.geodetic import GeoFrame
from missions.schema import load_mission
from missions.trajectory_export import TRAJECTORY_COLUMNS
from server.api_errors import ApiError, error_responses, problem
from server.api_models import Id, RunPage, RunRecord, RunRequest
from server.compile_state import waiting_note
from server.dependencies import StudioDep, refuse_if_busy
from server.mission_refs import check_compiles, resolve_mission, resolve_rules
from server.routes.paging import Cursor, Limit, list_page
from server.store import ACTIVE_STATUSES
from server.worker_tasks import decode_table

router = APIRouter(prefix="/api/runs", tags=["runs"])


def run_record(row: dict[str, Any]) -> RunRecord:
    summary = row.get("summary") or {}
    return RunRecord(
        id=row["id"],
        status=row["status"],
        mission_id=row["mission_id"],
        mission_name=row["mission_name"],
        planner=row["planner"],
        seed=row["seed"],
        rules_id=row["rules_id"],
        metrics=row["metrics"],
        steps=summary.get("steps"),
        wall_time_s=summary.get("wall_time_s"),
        error=row["error"],
        note=waiting_note(row["status"]),
        created_at=row["created_at"],
        started_at=row["started_at"],
        finished_at=row["finished_at"],
    )


@router.post(
    "",
    status_code=202,
    response_model=RunRecord,
    responses=error_responses(401, 413, 422, 429),
    summary="Fly a mission (stored or inline) once",
)
async def submit_run(body: RunRequest, studio: StudioDep, response: Response) -> RunRecord:
    refuse_if_busy(studio)
    store = studio.store
    ref = resolve_mission(
        store, body.mission_id, body.mission, "mission_id" if body.mission_id else "mission"
    )
    planner = body.planner
    rules_text = None
    if body.rules_id is not None:
        rules_text, document = resolve_rules(store, body.rules_id, "rules_id")
        planner = planner or document["provenance"]["planner_kind"]
        if not planner.endswith("_fuzzy"):
            raise problem("body", "rules_id", f"a rule set flies with a fuzzy planner, not {planner}")
    elif isinstance(ref.mission.planner.rules, str):
        rules_text, _ = resolve_rules(
            store,
            ref.mission.planner.rules,
            "mission.planner.rules" if ref.mission_id is None else "mission_id",
        )
    planner = planner or ref.mission.planner.kind
    seed = ref.mission.sim.seed if body.seed is None else body.seed
    await asyncio.to_thread(check_compiles, ref, planner, rules_text)  # A* and compile: off the event loop
    row = store.insert_run(
        {
            "mission_id": ref.mission_id,
            "mission_name": ref.mission.name,
            "mission": ref.text,
            "planner": planner,
            "seed": seed,
            "rules_id": body.rules_id,
            "rules": rules_text,
        }
    )
    studio.runner.notify()
    response.headers["Location"] = f"/api/runs/{row['id']}"
    stored = store.run(row["id"])
    assert stored is not None
    return run_record(stored)


@router.get("", response_model=RunPage, responses=error_responses(422), summary="List runs (oldest first)")
async def list_runs(
    studio: StudioDep,
    limit: Limit = 50,
    cursor: Cursor = None,
    mission_id: Annotated[Id | None, Query(description="only runs of this mission")] = None,
) -> RunPage:
    page = list_page(lambda: studio.store.runs(limit, cursor, mission_id))
    return RunPage(items=[run_record(item) for item in page.items], next_cursor=page.next_cursor)


@router.get(
    "/{run_id}",
    response_model=RunRecord,
    responses=error_responses(404, 422),
    summary="A run's status and metrics",
)
async def read_run(run_id: Id, studio: StudioDep) -> RunRecord:
    row = studio.store.run(run_id)
    if row is None:
        raise ApiError(404, f"no run {run_id}")
    return run_record(row)


@router.delete(
    "/{run_id}",
    responses={
        **error_responses(401, 404, 422),
        200: {"model": RunRecord, "description": "The run was cancelled"},
        204: {"description": "The finished run was deleted"},
    },
    summary="Cancel an active run, or delete a finished one",
)
async def delete_run(run_id: Id, studio: StudioDep) -> Response:
    row = studio.store.run(run_id)
    if row is None:
        raise ApiError(404, f"no run {run_id}")
    if row["status"] in ACTIVE_STATUSES and studio.store.cancel_run(run_id) == "cancelled":
        studio.runner.cancel(run_id)
        cancelled = studio.store.run(run_id)
        assert cancelled is not None
        return Response(run_record(cancelled).model_dump_json(), media_type="application/json")
    if studio.store.delete_run(run_id) == "missing":
        raise ApiError(404, f"no run {run_id}")
    return Response(status_code=204)


def _trajectory_json(run_id: str, table: np.ndarray) -> str:
    series = {
        name: [v if math.isfinite(v) else None for v in table[:, k].tolist()]
        for k, name in enumerate(TRAJECTORY_COLUMNS)
    }
    return json.dumps(
        {
            "run_id": run_id,
            "rows": int(table.shape[0]),
            "columns": list(TRAJECTORY_COLUMNS),
            "series": series,
        },
        separators=(",", ":"),
        allow_nan=False,
    )


@router.get(
    "/{run_id}/trajectory",
    responses={
        **error_responses(404, 409, 422),
        200: {
            "description": "JSON: an array per column (degrees; null: undefined); CSV: a header row "
            "(lat_deg, lon_deg after east_m when the mission has an origin); GeoJSON: a LineString "
            "Feature with per-vertex times_s",
            "content": {"application/json": {}, "text/csv": {}, "application/geo+json": {}},
        },
    },
    summary="A finished run's trajectory",
)
async def read_trajectory(
    run_id: Id, studio: StudioDep, format: Literal["json", "csv", "geojson"] = "json"  # noqa: A002 (the API's name)
) -> Response:
    row = studio.store.run(run_id)
    if row is None:
        raise ApiError(404, f"no run {run_id}")
    blob = studio.store.run_trajectory(run_id)
    if row["status"] != "succeeded" or blob is None:
        raise ApiError(409, f"run {run_id} is {row['status']}; only a succeeded run has a trajectory")
    table = await asyncio.to_thread(decode_table, blob)
    if format == "json":  # tens of MB for a long run: serialised off the event loop
        text = await asyncio.to_thread(_trajectory_json, run_id, table)
        return Response(text, media_type="application/json")
    work = studio.store.run_work(run_id)
    if work is None:
        raise ApiError(404, f"no run {run_id}")
    return await asyncio.to_thread(_trajectory_file, row, str(work["mission"]), table, format)


def _trajectory_file(row: dict[str, Any], mission_text: str, table: np.ndarray, format_name: str) -> Response:
    """CSV (with lat/lon columns when the mission has an origin) or a GeoJSON LineString Feature."""
    mission = load_mission(mission_text)
    frame = GeoFrame.from_origin(mission.origin) if mission.origin is not None else None
    if format_name == "csv":
        return Response(
            geo_table_csv(table, frame),
            media_type="text/csv",
            headers={"Content-Disposition": f'attachment; filename="{row["id"]}.csv"'},
        )
    if frame is None:
        raise problem("query", "format", "GeoJSON needs the mission's origin (lat/lon); this mission has "
                      "none: use csv or json")
    feature = trajectory_geojson(table, frame, run_id=row["id"], mission=row["mission_name"],
                                 planner=row["planner"], seed=row["seed"])
    return Response(
        json.dumps(feature, separators=(",", ":"), allow_nan=False),
        media_type="application/geo+json",
        headers={"Content-Disposition": f'attachment; filename="{row["id"]}.geojson"'},
    )

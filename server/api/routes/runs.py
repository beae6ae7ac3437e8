"""``/api/runs``: fly a mission once (202, then poll), read its metrics and trajectory.

A run flies a snapshot of the mission (and rule set) taken at submission. ``DELETE`` cancels a run
that is queued or running and removes one that is over.
"""

from __future__ import annotations

import asyncio
import json
import math
from collections.abc import AsyncIterator
from typing import Annotated, Any, Literal

import numpy as np
from fastapi import APIRouter, Body, Query, Response
from fastapi.responses import StreamingResponse

from missions.errors import MissionError
from missions.formats.trajectory_geo import geo_table_csv, trajectory_geojson
from missions.geodetic import GeoFrame
from missions.schema import Mission, load_mission
from missions.trajectory_export import TRAJECTORY_COLUMNS
from planner.scenario import Scenario
from server.api.dependencies import Studio, StudioDep, refuse_if_busy, refuse_if_full
from server.api.errors import ApiError, error_responses, problem
from server.api.mission_refs import MissionRef, check_compiles, mission_text, resolve_mission, resolve_rules
from server.api.models import Id, LiveChange, LiveRunState, RunPage, RunRecord, RunRequest
from server.api.routes.paging import Cursor, Limit, list_page
from server.compile_state import waiting_note
from server.jobs.tasks import decode_table, run_scenario
from server.live.runs import MAX_LIVE_RUNS, LiveRun
from server.store import ACTIVE_STATUSES

router = APIRouter(prefix="/api/runs", tags=["runs"])
EVENT_KEEPALIVE_S = 15.0  # a comment line this often keeps proxies from closing a quiet stream


def run_record(row: dict[str, Any], live: LiveRun | None = None) -> RunRecord:
    summary = row.get("summary") or {}
    return RunRecord(
        stopped=summary.get("stopped"),
        live=None if live is None else LiveRunState(**live.describe()),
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
    responses=error_responses(401, 409, 413, 422, 429),
    summary="Fly a mission (stored or inline) once",
)
async def submit_run(body: RunRequest, studio: StudioDep, response: Response) -> RunRecord:
    refuse_if_busy(studio)
    refuse_if_full(studio, "runs")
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
    if body.live:
        return await _start_live_run(studio, body, ref, planner, seed, rules_text, response)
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


async def _start_live_run(studio: Studio, body: RunRequest, ref: MissionRef, planner: str, seed: int,
                          rules_text: str | None, response: Response) -> RunRecord:
    """Fly the run now in the service's process (``server.live.runs``), shown in the session's scene."""
    session = None
    if body.session_id is not None:
        if studio.live is None or (session := studio.live.session(body.session_id)) is None:
            raise problem("body", "session_id", f"no live session {body.session_id}: POST /api/live/sessions")
    if studio.live_runs.flying() >= MAX_LIVE_RUNS:
        raise ApiError(429, f"{MAX_LIVE_RUNS} live runs are flying; stop one or retry later",
                       headers={"Retry-After": "5"})
    scenario = await asyncio.to_thread(run_scenario, ref.text, planner, seed, rules_text)
    store = studio.store
    row = store.insert_run({"mission_id": ref.mission_id, "mission_name": ref.mission.name,
                            "mission": ref.text, "planner": planner, "seed": seed, "rules_id": body.rules_id,
                            "rules": rules_text})
    store.start_run(row["id"])  # no await since the insert: the queue's runner never sees it queued

    def ended(run_id: str, outcome: dict[str, Any] | None, error: str | None) -> None:
        changed = run.mission if run.flown_changes else None  # the mission flown, with the operator's changes
        text = None if changed is None else mission_text(changed)
        if outcome is None:
            store.finish_run(run_id, "failed", error=error, mission=text)
            return
        summary = {**outcome["summary"], "changes": run.flown_changes}
        store.finish_run(run_id, "succeeded", metrics=outcome["metrics"], summary=summary,
                         trajectory=outcome["trajectory"], replay=outcome["replay"], mission=text)

    def compile_run(mission: Mission) -> Scenario:
        return run_scenario(mission_text(mission), planner, seed, rules_text)

    run = LiveRun(row["id"], scenario, math.inf if body.speed == "max" else float(body.speed), ended,
                  mission=ref.mission, compile_run=compile_run)
    studio.live_runs.add(run)
    if session is not None:
        session.watch(run.run_id, run.source, ref.mission, scenario)
    run.start()
    response.headers["Location"] = f"/api/runs/{row['id']}"
    stored = store.run(row["id"])
    assert stored is not None
    return run_record(stored, run)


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
    return run_record(row, studio.live_runs.get(run_id))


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
        live = studio.live_runs.get(run_id)
        if live is not None:
            live.stop()  # cancelled: what it flew is not stored
        cancelled = studio.store.run(run_id)
        assert cancelled is not None
        return Response(run_record(cancelled).model_dump_json(), media_type="application/json")
    if studio.store.delete_run(run_id) == "missing":
        raise ApiError(404, f"no run {run_id}")
    return Response(status_code=204)


def _flying(studio: Studio, run_id: str) -> LiveRun:
    if studio.store.run(run_id) is None:
        raise ApiError(404, f"no run {run_id}")
    live = studio.live_runs.get(run_id)
    if live is None or live.over:
        raise ApiError(409, f"run {run_id} is not a live run in flight")
    return live


def _controlled(studio: Studio, run_id: str, live: LiveRun) -> RunRecord:
    row = studio.store.run(run_id)
    assert row is not None
    return run_record(row, live)


@router.post("/{run_id}/pause", response_model=RunRecord, responses=error_responses(401, 404, 409, 422),
             summary="Hold a live run where it is")
async def pause_run(run_id: Id, studio: StudioDep) -> RunRecord:
    live = _flying(studio, run_id)
    live.pause()
    return _controlled(studio, run_id, live)


@router.post("/{run_id}/resume", response_model=RunRecord, responses=error_responses(401, 404, 409, 422),
             summary="Go on flying a paused live run")
async def resume_run(run_id: Id, studio: StudioDep) -> RunRecord:
    live = _flying(studio, run_id)
    live.resume()
    return _controlled(studio, run_id, live)


@router.post("/{run_id}/stop", response_model=RunRecord, responses=error_responses(401, 404, 409, 422),
             summary="End a live run here: it is stored as flown so far (summary.stopped)")
async def stop_run(run_id: Id, studio: StudioDep) -> RunRecord:
    live = _flying(studio, run_id)
    live.stop()
    await asyncio.to_thread(live.join, 30.0)
    return _controlled(studio, run_id, live)


@router.post(
    "/{run_id}/changes",
    response_model=RunRecord,
    responses=error_responses(401, 404, 409, 413, 422),
    summary="Change a live run's world now: its current, or add or move a circle obstacle",
)
async def change_run(run_id: Id, change: Annotated[LiveChange, Body(discriminator="kind")],
                     studio: StudioDep) -> RunRecord:
    """The change is recorded at the run's time (``live.changes``, and ``environment.changes`` of the
    mission the run stores) and acts from then on; a rerun of the stored mission is this run."""
    live = _flying(studio, run_id)
    try:
        live.change(change.model_dump(mode="json", exclude_unset=True))
    except RuntimeError:
        raise ApiError(409, f"run {run_id} is not a live run in flight") from None
    except MissionError as exc:
        problems = [{"in": "body", "path": _change_path(e["path"]), "message": e["message"]}
                    for e in exc.errors]
        raise ApiError(422, problems) from None
    return _controlled(studio, run_id, live)


def _change_path(mission_path: str) -> str:
    """``environment.changes[3].index`` -> ``index`` (the change's own field)."""
    head, _, rest = mission_path.partition("].")
    return rest if head.startswith("environment.changes[") else mission_path


@router.get(
    "/{run_id}/events",
    responses={**error_responses(404, 422),
               200: {"description": "server-sent events: `step` (t_s, position_m, heading_deg, speed_mps, "
                                    "metrics so far) for a live run as it flies, `status` on a pause, "
                                    "resume or change of a queued run's status, and `end` (status, "
                                    "metrics, stopped) last",
                     "content": {"text/event-stream": {}}}},
    summary="A run's events as it flies (server-sent events)",
)
async def run_events(run_id: Id, studio: StudioDep) -> StreamingResponse:
    if studio.store.run(run_id) is None:
        raise ApiError(404, f"no run {run_id}")
    live = studio.live_runs.get(run_id)
    events = _live_events(studio, live) if live is not None else _stored_events(studio, run_id)
    return StreamingResponse(events, media_type="text/event-stream",
                             headers={"Cache-Control": "no-store", "X-Accel-Buffering": "no"})


def _sse(kind: str, data: dict[str, Any]) -> str:
    return f"event: {kind}\ndata: {json.dumps(data, separators=(',', ':'), allow_nan=False)}\n\n"


def _end_of(row: dict[str, Any]) -> dict[str, Any]:
    summary = row.get("summary") or {}
    return {"status": row["status"], "error": row["error"], "metrics": row["metrics"],
            "stopped": bool(summary.get("stopped"))}


async def _live_events(studio: Studio, live: LiveRun) -> AsyncIterator[str]:
    subscriber = live.subscribe(asyncio.get_running_loop())
    try:
        if live.over:  # it ended before we listened: what the store has
            row = studio.store.run(live.run_id)
            if row is not None:
                yield _sse("end", _end_of(row))
            return
        while True:
            event = await subscriber.next(EVENT_KEEPALIVE_S)
            if event is None:
                yield ": keepalive\n\n"
                continue
            kind, data = event
            yield _sse(kind, data)
            if kind == "end":
                return
    finally:
        live.unsubscribe(subscriber)


async def _stored_events(studio: Studio, run_id: str) -> AsyncIterator[str]:
    """A run of the queue: its status as it changes, then ``end``."""
    last = None
    waited_s = 0.0
    while True:
        row = studio.store.run(run_id)
        if row is None:
            return
        if row["status"] not in ACTIVE_STATUSES:
            yield _sse("end", _end_of(row))
            return
        if row["status"] != last:
            last = row["status"]
            yield _sse("status", {"status": last})
            waited_s = 0.0
        elif waited_s >= EVENT_KEEPALIVE_S:
            yield ": keepalive\n\n"
            waited_s = 0.0
        await asyncio.sleep(0.5)
        waited_s += 0.5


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

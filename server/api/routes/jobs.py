"""``/api/jobs``: long work (rule optimisation, planner sweeps, experiments) with progress, cancel and resume.

``POST`` returns 202 at once; the job runs in chunks on the executor. ``GET /{id}`` shows status,
progress (evaluations done of total, best fitness so far, its history) and the result;
``/{id}/events`` streams the same as server-sent events until the job is over. ``DELETE`` cancels a
job that is not over, and removes one that is. A job the service was running when it stopped is
``interrupted``; ``POST /{id}/resume`` continues it from its last checkpoint.

An ``Idempotency-Key`` header makes a retried submission return the job the first one made.
"""

from __future__ import annotations

import asyncio
import csv
import hashlib
import io
import json
from collections.abc import AsyncIterable
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Body, Depends, Header, Query, Response
from fastapi.sse import EventSourceResponse, ServerSentEvent

from missions.schema import Mission
from planner.rule_optimisation import PLANNER_OF_METHOD
from server.api.dependencies import Studio, StudioDep, get_studio, refuse_if_busy, refuse_if_full
from server.api.errors import ApiError, error_responses, problem
from server.api.mission_refs import MissionRef, check_compiles, resolve_mission, resolve_rules
from server.api.models import (
    MAX_EXPERIMENT_EPISODES,
    ExperimentJobRequest,
    Id,
    JobPage,
    JobProgress,
    JobRecord,
    JobRequest,
    OptimizeJobRequest,
    RunRecord,
    SweepJobRequest,
    SweepRunRequest,
)
from server.api.routes.paging import Cursor, Limit, list_page
from server.api.routes.runs import run_record
from server.compile_state import waiting_note
from server.experiment.driver import experiment_progress, new_state
from server.experiment.plan import PlanError, PlanMission, experiment_request, mission_entry
from server.experiment.reuse import take_pieces
from server.experiment.work import planned_episodes
from server.jobs.runner import sweep_progress
from server.store import ACTIVE_STATUSES, Status

router = APIRouter(prefix="/api/jobs", tags=["jobs"])

SWEEP_BATCH_SEEDS = 8
OPTIMISED_KINDS = frozenset(PLANNER_OF_METHOD.values())


def job_record(row: dict[str, Any]) -> JobRecord:
    return JobRecord(
        id=row["id"],
        kind=row["kind"],
        title=row.get("title") or "",
        status=row["status"],
        progress=JobProgress(**row["progress"]),
        result=row["result"],
        error=row["error"],
        note=waiting_note(row["status"]),
        created_at=row["created_at"],
        started_at=row["started_at"],
        finished_at=row["finished_at"],
        updated_at=row["updated_at"],
    )


def job_title(request: dict[str, Any]) -> str:
    """A job in a line: what it flies, on which missions, how much."""
    if request["kind"] == "experiment":
        plan = request["plan"]
        reused = request.get("reused")
        return (f"experiment: {', '.join(plan['planners'])} on {len(request['evaluate'])} missions, "
                f"trained on {len(request['train'])}; {plan['optimiser']['seeds']} optimiser seeds, "
                f"{plan['eval_seeds']} evaluation seeds"
                + (f"; {reused['pieces']} finished pieces taken from job {reused['job']}" if reused else ""))
    if request["kind"] == "optimize":
        names = ", ".join([request["mission_name"], *(f"+{len(request['also_missions'])} more"
                                                     for _ in request["also_missions"][:1])])
        return (f"{request['method']} rules for {names}: population {request['population']} x "
                f"{request['iterations']} iterations, {request['episodes']} episode(s)")
    names = ", ".join(entry["mission_name"] for entry in request["missions"])
    return f"sweep of {', '.join(request['planners'])} on {names}: {len(request['seeds'])} seeds"


def _optimisation(studio: Studio, body: OptimizeJobRequest) -> tuple[dict[str, Any], dict[str, Any]]:
    ref = resolve_mission(
        studio.store, body.mission_id, body.mission, "mission_id" if body.mission_id else "mission"
    )
    check_compiles(ref, "fixed_fuzzy")  # every candidate flies the mission with a fuzzy planner
    also = []
    for k, mission_id in enumerate(body.also_mission_ids):
        other = resolve_mission(studio.store, mission_id, None, f"also_mission_ids[{k}]")
        check_compiles(other, "fixed_fuzzy")
        if other.mission.task.kind != ref.mission.task.kind:
            raise problem("body", other.path, f"a {other.mission.task.kind} mission cannot share rules with "
                                              f"the {ref.mission.task.kind} mission being optimised")
        also.append(other)
    request = {
        "kind": "optimize",
        "mission": ref.text,
        "mission_id": ref.mission_id,
        "mission_name": ref.mission.name,
        "method": body.method,
        "population": body.population,
        "iterations": body.iterations,
        "seed": body.seed,
        "episodes": body.episodes,
        "train_time_s": body.train_time_s,
        "trust": body.trust,
        "tune": body.tune,
        "evaporation": body.evaporation,
        "pso_constants": body.pso_constants,
        "clearance_margin_m": body.clearance_margin_m,
        "also_missions": [other.text for other in also],
        "also_mission_ids": [other.mission_id for other in also],
    }
    progress: dict[str, Any] = {
        "evaluations_done": 0,
        "evaluations_total": body.population * body.iterations,
        "iteration": 0,
        "iterations": body.iterations,
        "best_fitness": None,
        "history": [],
    }
    return request, progress


def _mission_rules(studio: Studio, ref: MissionRef, given: dict[str, str], planner: str) -> str | None:
    if planner in given:
        return given[planner]
    if planner.endswith("_fuzzy") and isinstance(ref.mission.planner.rules, str):
        return resolve_rules(studio.store, ref.mission.planner.rules, f"{ref.path}.planner.rules")[0]
    return None


def _sweep(studio: Studio, body: SweepJobRequest) -> tuple[dict[str, Any], dict[str, Any]]:
    given: dict[str, str] = {}
    for kind, rules_id in body.rules.items():
        if kind not in OPTIMISED_KINDS:
            raise problem(
                "body", f"rules.{kind}", f"only {', '.join(sorted(OPTIMISED_KINDS))} fly stored rules"
            )
        given[kind] = resolve_rules(studio.store, rules_id, f"rules.{kind}")[0]
    seeds = body.seed_list()
    entries, batches = [], []
    for index, item in enumerate(body.missions):
        ref = resolve_mission(
            studio.store,
            item if isinstance(item, str) else None,
            item if isinstance(item, Mission) else None,
            f"missions[{index}]",
        )
        rules, rules_ids = {}, {}
        for planner in body.planners:
            text = _mission_rules(studio, ref, given, planner)
            check_compiles(ref, planner, text)
            if text is not None:
                rules[planner] = text
                rules_ids[planner] = body.rules.get(planner) or ref.mission.planner.rules
            for start in range(0, len(seeds), SWEEP_BATCH_SEEDS):
                batches.append(
                    {"mission": index, "planner": planner, "seeds": seeds[start : start + SWEEP_BATCH_SEEDS]}
                )
        entries.append(
            {
                "mission": ref.text,
                "mission_id": ref.mission_id,
                "mission_name": ref.mission.name,
                "task_kind": ref.mission.task.kind,
                "rules": rules,
                "rules_ids": rules_ids,
            }
        )
    request = {
        "kind": "sweep",
        "missions": entries,
        "planners": list(body.planners),
        "seeds": seeds,
        "batches": batches,
    }
    return request, sweep_progress(request, {})


def _experiment(studio: Studio,
                body: ExperimentJobRequest) -> tuple[dict[str, Any], dict[str, Any], bytes | None]:
    sides: dict[str, list[PlanMission]] = {"train": [], "evaluate": []}
    for side in sides:
        for index, item in enumerate(getattr(body.plan, side)):
            ref = resolve_mission(studio.store, item if isinstance(item, str) else None,
                                  item if isinstance(item, Mission) else None, f"plan.{side}[{index}]")
            check_compiles(ref, "fixed_fuzzy")
            sides[side].append(mission_entry(ref.mission, ref.mission_id or "inline", ref.mission_id))
    try:
        request = experiment_request(body.plan, sides["train"], sides["evaluate"])
    except PlanError as exc:
        raise ApiError(422, [{"in": "body", "path": f"plan.{e['path']}", "message": e["message"]}
                             for e in exc.errors]) from None
    episodes = planned_episodes(request)  # counted before any piece is laid out
    if episodes > MAX_EXPERIMENT_EPISODES:
        raise problem("body", "plan", f"the plan flies {episodes} episodes; at most "
                                      f"{MAX_EXPERIMENT_EPISODES} in one job")
    state = new_state(None)
    if body.reuse is None:
        return request, experiment_progress(request, state), None
    request["reused"] = {"job": body.reuse, "pieces": _take_pieces(studio, body.reuse, request, state)}
    return request, experiment_progress(request, state), json.dumps(state, allow_nan=False).encode()


def _take_pieces(studio: Studio, job_id: str, request: dict[str, Any], state: dict[str, Any]) -> int:
    """Copy into ``state`` the pieces experiment job ``job_id`` finished that ``request`` flies the
    same way (``server.experiment.reuse``); how many. 422 at ``reuse`` when they cannot be taken."""
    work = studio.store.job_work(job_id)
    if work is None or work["kind"] != "experiment":
        raise problem("body", "reuse", f"no experiment job {job_id}")
    if work["checkpoint"] is None:
        raise problem("body", "reuse", f"job {job_id} has finished no piece yet")
    old_state = json.loads(work["checkpoint"])
    try:
        return take_pieces(request, state, work["request"], old_state, old_state.get("code"))
    except ValueError as exc:
        raise problem("body", "reuse", f"job {job_id} {exc}") from None


IdempotencyKey = Annotated[
    str | None,
    Header(min_length=1, max_length=200, description="retries with the same key return the same job"),
]


@router.post(
    "",
    status_code=202,
    response_model=JobRecord,
    responses=error_responses(401, 409, 413, 422, 429),
    summary="Submit an optimisation, a sweep or an experiment",
)
async def submit_job(
    body: Annotated[JobRequest, Body()],
    studio: StudioDep,
    response: Response,
    idempotency_key: IdempotencyKey = None,
) -> JobRecord:
    digest = hashlib.sha256(body.model_dump_json().encode()).hexdigest()
    if idempotency_key is not None:
        seen = studio.store.job_by_idempotency_key(idempotency_key)
        if seen is not None:
            return _replayed(seen, digest, response)
    refuse_if_busy(studio)
    refuse_if_full(studio, "jobs")
    # the missions' checks (A*, compile) run off the event loop
    checkpoint = None  # an experiment's pieces taken from another job ("reuse")
    if isinstance(body, OptimizeJobRequest):
        request, progress = await asyncio.to_thread(_optimisation, studio, body)
    elif isinstance(body, ExperimentJobRequest):
        request, progress, checkpoint = await asyncio.to_thread(_experiment, studio, body)
    else:
        request, progress = await asyncio.to_thread(_sweep, studio, body)
    row, created = studio.store.insert_job(
        body.kind, request, progress, digest, idempotency_key, job_title(request), checkpoint
    )
    if not created:
        return _replayed(row, digest, response)
    studio.runner.notify()
    response.headers["Location"] = f"/api/jobs/{row['id']}"
    return job_record(row)


def _replayed(row: dict[str, Any], digest: str, response: Response) -> JobRecord:
    if row["request_sha256"] != digest:
        raise ApiError(409, "this Idempotency-Key was used for a different request")
    response.headers["Location"] = f"/api/jobs/{row['id']}"
    response.headers["Idempotent-Replayed"] = "true"
    return job_record(row)


@router.get("", response_model=JobPage, responses=error_responses(422), summary="List jobs (oldest first)")
async def list_jobs(
    studio: StudioDep,
    limit: Limit = 50,
    cursor: Cursor = None,
    status: Annotated[Status | None, Query(description="only jobs in this status")] = None,
) -> JobPage:
    page = list_page(lambda: studio.store.jobs(limit, cursor, status))
    return JobPage(items=[job_record(item) for item in page.items], next_cursor=page.next_cursor)


async def existing_job(job_id: Id, studio: StudioDep) -> dict[str, Any]:
    row = studio.store.job(job_id)
    if row is None:
        raise ApiError(404, f"no job {job_id}")
    return row


ExistingJob = Annotated[dict[str, Any], Depends(existing_job)]


@router.get(
    "/{job_id}",
    response_model=JobRecord,
    responses=error_responses(404, 422),
    summary="A job's status, progress and result",
)
async def read_job(row: ExistingJob) -> JobRecord:
    return job_record(row)


@router.delete(
    "/{job_id}",
    responses={
        **error_responses(401, 404, 422),
        200: {"model": JobRecord, "description": "The job was cancelled"},
        204: {"description": "The finished job was deleted"},
    },
    summary="Cancel a job that is not over, or delete one that is",
)
async def delete_job(row: ExistingJob, studio: StudioDep) -> Response:
    job_id = row["id"]
    if studio.store.cancel_job(job_id) == "cancelled":
        studio.runner.cancel(job_id)
        cancelled = studio.store.job(job_id)
        assert cancelled is not None
        return Response(job_record(cancelled).model_dump_json(), media_type="application/json")
    if studio.store.delete_job(job_id) == "missing":
        raise ApiError(404, f"no job {job_id}")
    return Response(status_code=204)


@router.post(
    "/{job_id}/resume",
    status_code=202,
    response_model=JobRecord,
    responses=error_responses(401, 404, 409, 422, 429),
    summary="Continue an interrupted job",
)
async def resume_job(row: ExistingJob, studio: StudioDep) -> JobRecord:
    refuse_if_busy(studio)
    outcome = studio.store.resume_job(row["id"])
    if outcome == "not_interrupted":
        raise ApiError(409, f"job {row['id']} is {row['status']}; only an interrupted job resumes")
    studio.runner.notify()
    resumed = studio.store.job(row["id"])
    assert resumed is not None
    return job_record(resumed)


def _finished_sweep(job_id: str, studio: Studio) -> dict[str, Any]:
    work = studio.store.job_work(job_id)
    row = studio.store.job(job_id)
    if work is None or row is None:
        raise ApiError(404, f"no job {job_id}")
    if row["kind"] != "sweep" or row["status"] != "succeeded":
        raise ApiError(409, f"job {job_id} is {'a ' + row['status'] if row['kind'] == 'sweep' else 'an'} "
                            f"{row['kind']}; only a succeeded sweep has seeds to fly again")
    request: dict[str, Any] = work["request"]
    return request


@router.post(
    "/{job_id}/runs",
    status_code=202,
    response_model=RunRecord,
    responses={**error_responses(401, 404, 409, 422, 429), 200: {"model": RunRecord,
                                                                 "description": "made before: that run"}},
    summary="Fly one seed of a finished sweep again as a stored run (to replay its trajectory)",
)
async def sweep_seed_run(
    row: ExistingJob, body: SweepRunRequest, studio: StudioDep, response: Response
) -> RunRecord:
    """The run of ``seed`` for ``planner`` on the sweep's mission ``mission``: the same mission text,
    planner, rule set and seed, so its metrics are the sweep's for that seed. Asked again, the same
    run (200); the sweep's result names it in its ``runs``."""
    request = _finished_sweep(row["id"], studio)
    if body.mission >= len(request["missions"]):
        raise problem("body", "mission", f"the sweep has {len(request['missions'])} mission(s)")
    if body.planner not in request["planners"]:
        raise problem("body", "planner", f"the sweep flew {', '.join(request['planners'])}")
    if body.seed not in request["seeds"]:
        raise problem("body", "seed", "the sweep did not fly this seed")
    entry = request["missions"][body.mission]
    fields = {
        "mission_id": entry["mission_id"],
        "mission_name": entry["mission_name"],
        "mission": entry["mission"],
        "planner": body.planner,
        "seed": body.seed,
        "rules_id": entry.get("rules_ids", {}).get(body.planner),
        "rules": entry["rules"].get(body.planner),
    }
    refuse_if_busy(studio)
    refuse_if_full(studio, "runs")
    made = studio.store.sweep_seed_run(row["id"], body.mission, body.planner, body.seed, fields)
    if made is None:
        raise ApiError(409, f"job {row['id']} has no result for this seed")
    run, created = made
    if created:
        studio.runner.notify()
    else:
        response.status_code = 200
    response.headers["Location"] = f"/api/runs/{run['id']}"
    return run_record(run)


def sweep_rows(result: dict[str, Any]) -> tuple[list[str], list[dict[str, Any]]]:
    """A sweep's result as one row per mission, planner and seed: its run (if flown) and metrics."""
    rows = []
    for index, mission in enumerate(result["missions"]):
        for entry in mission["planners"]:
            for run, metrics in zip(entry["runs"], entry["per_seed"], strict=True):
                rows.append({"mission": index, "mission_id": mission["mission_id"],
                             "mission_name": mission["mission_name"], "planner": entry["planner"],
                             "seed": run["seed"], "run_id": run["run_id"], **metrics})
    columns = list(dict.fromkeys(key for row in rows for key in row))
    return columns, rows


@router.get(
    "/{job_id}/seeds",
    responses={
        **error_responses(404, 409, 422),
        200: {"description": "JSON `{columns, rows}`, or CSV with a header row (empty cell: none)",
              "content": {"application/json": {}, "text/csv": {}}},
    },
    summary="A finished sweep's seeds: a row per mission, planner and seed, with its run id and metrics",
)
async def sweep_seeds(
    row: ExistingJob, studio: StudioDep, format: Literal["json", "csv"] = "json"  # noqa: A002 (the API's name)
) -> Response:
    _finished_sweep(row["id"], studio)
    columns, rows = sweep_rows(row["result"])
    if format == "json":
        return Response(json.dumps({"columns": columns, "rows": rows}, allow_nan=False),
                        media_type="application/json")
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: "" if v is None else v for k, v in r.items()} for r in rows)
    return Response(text.getvalue(), media_type="text/csv",
                    headers={"Content-Disposition": f'attachment; filename="sweep-{row["id"]}.csv"'})


POLL_S = 0.25


@router.get(
    "/{job_id}/events",
    response_class=EventSourceResponse,
    responses=error_responses(404, 422, json_refs=True),
    summary="Progress as server-sent events (event: progress, then status when over)",
)
async def job_events(
    row: ExistingJob, studio: Annotated[Studio, Depends(get_studio)]
) -> AsyncIterable[ServerSentEvent]:
    job_id, version = row["id"], -1
    while True:
        current = studio.store.job(job_id)
        if current is None:  # deleted meanwhile
            return
        if current["version"] != version:
            version = current["version"]
            over = current["status"] not in ACTIVE_STATUSES
            yield ServerSentEvent(
                data=job_record(current).model_dump(mode="json"),
                event="status" if over else "progress",
                id=str(version),
            )
            if over:
                return
        await asyncio.sleep(POLL_S)

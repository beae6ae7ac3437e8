"""The live view through the app's own origin: viser's page at ``/viser/``, its websocket relayed at
``/viser``, and ``/api/live`` to drive the scene (show and edit a mission, play, pause, seek and
compare runs).

viser listens on loopback only and checks nothing; the relay is where the checks are: the socket
must come from this origin (a page elsewhere cannot open it) and, when the studio has a token, carry
it (``auv_studio_token`` cookie or ``?token=``).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import secrets
from functools import lru_cache
from typing import Annotated, Any, Literal
from urllib.parse import urlsplit

from fastapi import APIRouter, Response, WebSocket, WebSocketDisconnect
from pydantic import BaseModel, Field
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from missions.schema import Mission
from server.api_errors import ApiError, error_responses, problem
from server.api_models import Id, MissionChoice, StrictBody
from server.dependencies import Studio, StudioDep
from server.live_view import VISER_PAGE, EditMode, LiveView, speed_value
from server.mission_refs import resolve_mission
from server.replay import decode_replay
from server.worker_tasks import decode_table

router = APIRouter(tags=["live view"])
log = logging.getLogger("auv_studio.live")

MAX_COMPARE = 6


class ShowRequest(MissionChoice):
    """The mission to show and edit: stored (``mission_id``) or inline (``mission``)."""


class ModeRequest(StrictBody):
    mode: EditMode


Speed = Literal[1, 10, "max"]


class PlayRequest(StrictBody):
    run_id: Id
    speed: Speed = 1


class ControlRequest(StrictBody):
    playing: bool | None = None
    speed: Speed | None = None
    t_s: Annotated[float, Field(ge=0.0, le=1e7, allow_inf_nan=False)] | None = None


class CompareRequest(StrictBody):
    run_ids: Annotated[list[Id], Field(min_length=1, max_length=MAX_COMPARE)]


class LiveState(BaseModel):
    mode: str
    mission_name: str | None
    draft_revision: int
    run_id: str | None
    t_s: float | None
    duration_s: float | None
    playing: bool
    speed: float | str | None
    frames_sent: int
    compare_run_ids: list[str]
    clients: int


class Draft(BaseModel):
    revision: int
    mission: dict[str, Any] | None
    edited_in_3d: bool = Field(description="the latest revision came from an edit in the 3-D view")


def _live(studio: Studio) -> LiveView:
    if studio.live is None:
        raise ApiError(409, "this studio runs without the live view")
    return studio.live


@lru_cache(maxsize=1)
def _viser_page() -> bytes:
    """viser's client page with our panel tidy-up script in its head."""
    page = VISER_PAGE.read_bytes()
    return page.replace(b"</head>", b'<script src="/studio/viser_panel.js"></script></head>', 1)


@router.get("/viser/", include_in_schema=False)
async def viser_page() -> Response:
    return Response(_viser_page(), media_type="text/html")


@router.get(
    "/api/live", response_model=LiveState, responses=error_responses(409), summary="The live view's state"
)
async def live_state(studio: StudioDep) -> LiveState:
    return LiveState(**_live(studio).state())


@router.post(
    "/api/live/show",
    response_model=LiveState,
    responses=error_responses(401, 409, 413, 422),
    summary="Show a mission in 3-D for editing (its draft starts a new revision)",
)
async def show(body: ShowRequest, studio: StudioDep) -> LiveState:
    live = _live(studio)
    ref = resolve_mission(
        studio.store, body.mission_id, body.mission, "mission_id" if body.mission_id else "mission"
    )
    live.show_mission(json.loads(ref.text))
    return LiveState(**live.state())


@router.get(
    "/api/live/draft",
    response_model=Draft,
    responses=error_responses(409),
    summary="The mission as edited in 3-D (revision grows with every edit)",
)
async def draft(studio: StudioDep) -> Draft:
    revision, mission, edited_in_3d = _live(studio).draft()
    return Draft(revision=revision, mission=mission, edited_in_3d=edited_in_3d)


@router.post(
    "/api/live/mode",
    response_model=LiveState,
    responses=error_responses(401, 409, 422),
    summary="What a click in the 3-D view does",
)
async def set_mode(body: ModeRequest, studio: StudioDep) -> LiveState:
    live = _live(studio)
    live.set_mode(body.mode)
    return LiveState(**live.state())


def _finished_run(studio: Studio, run_id: str, path: str) -> tuple[Any, Any, Mission, dict[str, Any]]:
    found = studio.store.run_replay(run_id)
    row = studio.store.run(run_id)
    if found is None or row is None:
        raise problem("body", path, f"run {run_id} is not a succeeded run with a replay")
    trajectory, replay, mission_text = found
    return decode_table(trajectory), decode_replay(replay), Mission.model_validate_json(mission_text), row


@router.post(
    "/api/live/play",
    response_model=LiveState,
    responses=error_responses(401, 409, 422),
    summary="Replay a finished run from its start at 1x, 10x or as fast as frames go",
)
async def play(body: PlayRequest, studio: StudioDep) -> LiveState:
    live = _live(studio)
    table, replay, mission, _ = _finished_run(studio, body.run_id, "run_id")
    live.play(body.run_id, table, replay, mission, speed_value(body.speed))
    return LiveState(**live.state())


@router.post(
    "/api/live/control",
    response_model=LiveState,
    responses=error_responses(401, 409, 422),
    summary="Pause, resume, change speed or seek the replay",
)
async def control(body: ControlRequest, studio: StudioDep) -> LiveState:
    live = _live(studio)
    if live.state()["run_id"] is None:
        raise ApiError(409, "nothing is playing: POST /api/live/play first")
    live.control(
        playing=body.playing, speed=None if body.speed is None else speed_value(body.speed), t_s=body.t_s
    )
    return LiveState(**live.state())


@router.post(
    "/api/live/compare",
    response_model=LiveState,
    responses=error_responses(401, 409, 422),
    summary="Overlay several runs' trajectories (on the first run's mission)",
)
async def compare(body: CompareRequest, studio: StudioDep) -> LiveState:
    live = _live(studio)
    runs = []
    mission: Mission | None = None
    for k, run_id in enumerate(body.run_ids):
        table, _, run_mission, row = _finished_run(studio, run_id, f"run_ids[{k}]")
        mission = mission or run_mission
        runs.append((run_id, f"{row['planner']} seed {row['seed']}", table))
    assert mission is not None
    live.compare(mission, runs)
    return LiveState(**live.state())


def _same_origin(websocket: WebSocket) -> bool:
    origin = websocket.headers.get("origin")
    if origin is None:  # not a browser (a script or a test): nothing to forge
        return True
    return urlsplit(origin).netloc == websocket.headers.get("host", "")


def _token_ok(websocket: WebSocket, token: str | None) -> bool:
    if token is None:
        return True
    given = websocket.cookies.get("auv_studio_token") or websocket.query_params.get("token") or ""
    return secrets.compare_digest(given.encode(), token.encode())


@router.websocket("/viser")
async def relay(websocket: WebSocket) -> None:
    """Bytes both ways between the browser and the loopback viser server."""
    studio: Studio = websocket.app.state.studio
    protocol = next((p for p in websocket.scope.get("subprotocols", []) if p.startswith("viser-v")), None)
    if (
        studio.live is None
        or protocol is None
        or not _same_origin(websocket)
        or not _token_ok(websocket, studio.settings.token)
    ):
        await websocket.close(code=1008)
        return
    try:
        upstream = await connect(
            f"ws://127.0.0.1:{studio.live.port}",
            subprotocols=[protocol],  # type: ignore[list-item]
            max_size=None,
            compression=None,
            open_timeout=5,
        )
    except (OSError, TimeoutError):
        await websocket.close(code=1011)
        return
    await websocket.accept(subprotocol=protocol)

    async def downstream() -> None:
        async for message in upstream:
            if isinstance(message, bytes):
                await websocket.send_bytes(message)
            else:
                await websocket.send_text(message)

    async def upstream_pump() -> None:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text", ""))

    tasks = [asyncio.create_task(downstream()), asyncio.create_task(upstream_pump())]
    # a tab that closes ends one side mid-send: that is the end of the relay, not an error to log
    gone = (asyncio.CancelledError, ConnectionClosed, RuntimeError, WebSocketDisconnect, OSError)
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(*gone):
                await task
        with contextlib.suppress(*gone):
            await upstream.close()
        with contextlib.suppress(*gone):
            await websocket.close()

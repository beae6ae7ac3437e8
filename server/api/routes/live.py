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

from fastapi import APIRouter, Query, Response, WebSocket, WebSocketDisconnect
from pydantic import BaseModel, Field
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from missions.schema import Mission
from server.api.dependencies import Studio, StudioDep
from server.api.errors import ApiError, error_responses, problem
from server.api.mission_refs import resolve_mission
from server.api.models import Id, MissionChoice, StrictBody
from server.jobs.tasks import decode_table
from server.live.replay import decode_replay
from server.live.view import (
    DEFAULT_SESSION,
    MAX_SESSIONS,
    SESSION_ID_PATTERN,
    VISER_PAGE,
    CameraView,
    EditMode,
    LiveSession,
    LiveView,
    speed_value,
)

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


class CameraRequest(StrictBody):
    view: CameraView | None = Field(None, description="top: from above, north up; orbit: tilted")
    follow: bool | None = Field(None, description="the camera follows the vehicle of the run shown")


class CompareRequest(StrictBody):
    run_ids: Annotated[list[Id], Field(min_length=1, max_length=MAX_COMPARE)]


class LiveState(BaseModel):
    id: str = Field(description="the session (a viewer's scene)")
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
    live: bool = Field(description="the run shown is flying now (a live run), not a replay")
    view: CameraView
    follow: bool
    clients: int = Field(description="browser tabs showing this session's scene (0 or 1)")


class SessionSummary(BaseModel):
    id: str
    mission_name: str | None
    run_id: str | None
    mode: str


class SessionList(BaseModel):
    sessions: list[SessionSummary]


class NewSession(BaseModel):
    id: str
    viser_socket: str = Field(description="the websocket path viser's page at /viser/ connects to "
                                          "(its ?websocket= parameter, on this origin)")


SessionParam = Annotated[
    str | None,
    Query(pattern=SESSION_ID_PATTERN, description="the viewer's session (POST /api/live/sessions); "
          f"default: the shared {DEFAULT_SESSION!r} one"),
]


class Draft(BaseModel):
    revision: int
    mission: dict[str, Any] | None
    edited_in_3d: bool = Field(description="the latest revision came from an edit in the 3-D view")


def _live(studio: Studio) -> LiveView:
    if studio.live is None:
        raise ApiError(409, "this studio runs without the live view")
    return studio.live


def _session(studio: Studio, session_id: str | None) -> LiveSession:
    session = _live(studio).session(session_id)
    if session is None:
        raise ApiError(404, f"no live session {session_id} (they end when the service restarts): "
                       "POST /api/live/sessions for a new one")
    return session


@router.post(
    "/api/live/sessions",
    status_code=201,
    response_model=NewSession,
    responses=error_responses(401, 409, 429),
    summary="A scene of its own for one viewer (a browser tab)",
)
async def new_session(studio: StudioDep) -> NewSession:
    session = _live(studio).create_session()
    if session is None:
        raise ApiError(429, f"{MAX_SESSIONS} live sessions have a tab open; close one and retry",
                       headers={"Retry-After": "5"})
    return NewSession(id=session.id, viser_socket=f"/viser?session={session.id}")


@router.get(
    "/api/live/sessions",
    response_model=SessionList,
    responses=error_responses(409),
    summary="The viewers' sessions and what each shows",
)
async def list_sessions(studio: StudioDep) -> SessionList:
    fields = ("id", "mission_name", "run_id", "mode")
    return SessionList(sessions=[SessionSummary(**{k: state[k] for k in fields})
                                 for state in _live(studio).sessions()])


@lru_cache(maxsize=1)
def _viser_page() -> bytes:
    """viser's client page with our panel tidy-up script in its head."""
    page = VISER_PAGE.read_bytes()
    return page.replace(b"</head>", b'<script src="/studio/viser_panel.js"></script></head>', 1)


@router.get("/viser/", include_in_schema=False)
async def viser_page() -> Response:
    return Response(_viser_page(), media_type="text/html")


@router.get(
    "/api/live", response_model=LiveState, responses=error_responses(404, 409, 422),
    summary="The live view's state",
)
async def live_state(studio: StudioDep, session: SessionParam = None) -> LiveState:
    return LiveState(**_session(studio, session).state())


@router.post(
    "/api/live/show",
    response_model=LiveState,
    responses=error_responses(401, 404, 409, 413, 422),
    summary="Show a mission in 3-D for editing (its draft starts a new revision)",
)
async def show(body: ShowRequest, studio: StudioDep, session: SessionParam = None) -> LiveState:
    live = _session(studio, session)
    ref = resolve_mission(
        studio.store, body.mission_id, body.mission, "mission_id" if body.mission_id else "mission"
    )
    live.show_mission(json.loads(ref.text))
    return LiveState(**live.state())


@router.get(
    "/api/live/draft",
    response_model=Draft,
    responses=error_responses(404, 409, 422),
    summary="The mission as edited in 3-D (revision grows with every edit)",
)
async def draft(studio: StudioDep, session: SessionParam = None) -> Draft:
    revision, mission, edited_in_3d = _session(studio, session).draft()
    return Draft(revision=revision, mission=mission, edited_in_3d=edited_in_3d)


@router.post(
    "/api/live/mode",
    response_model=LiveState,
    responses=error_responses(401, 404, 409, 422),
    summary="What a click in the 3-D view does",
)
async def set_mode(body: ModeRequest, studio: StudioDep, session: SessionParam = None) -> LiveState:
    live = _session(studio, session)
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
    responses=error_responses(401, 404, 409, 422),
    summary="Replay a finished run from its start at 1x, 10x or as fast as frames go",
)
async def play(body: PlayRequest, studio: StudioDep, session: SessionParam = None) -> LiveState:
    live = _session(studio, session)
    table, replay, mission, _ = _finished_run(studio, body.run_id, "run_id")
    live.play(body.run_id, table, replay, mission, speed_value(body.speed))
    return LiveState(**live.state())


@router.post(
    "/api/live/control",
    response_model=LiveState,
    responses=error_responses(401, 404, 409, 422),
    summary="Pause, resume, change speed or seek the replay",
)
async def control(body: ControlRequest, studio: StudioDep, session: SessionParam = None) -> LiveState:
    live = _session(studio, session)
    if live.state()["run_id"] is None:
        raise ApiError(409, "nothing is playing: POST /api/live/play first")
    if live.state()["live"]:
        raise ApiError(409, "a live run is shown: pause, resume or stop it at /api/runs/{id}/pause, "
                       "/resume, /stop")
    live.control(
        playing=body.playing, speed=None if body.speed is None else speed_value(body.speed), t_s=body.t_s
    )
    return LiveState(**live.state())


@router.post(
    "/api/live/camera",
    response_model=LiveState,
    responses=error_responses(401, 404, 409, 422),
    summary="Top-down or orbit view (framed on what is shown), and follow the vehicle or not",
)
async def camera(body: CameraRequest, studio: StudioDep, session: SessionParam = None) -> LiveState:
    live = _session(studio, session)
    live.set_camera(view=body.view, follow=body.follow)
    return LiveState(**live.state())


@router.post(
    "/api/live/compare",
    response_model=LiveState,
    responses=error_responses(401, 404, 409, 422),
    summary="Overlay several runs' trajectories (on the first run's mission)",
)
async def compare(body: CompareRequest, studio: StudioDep, session: SessionParam = None) -> LiveState:
    live = _session(studio, session)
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
    session_id = websocket.query_params.get("session") or DEFAULT_SESSION
    if (
        studio.live is None
        or protocol is None
        or not _same_origin(websocket)
        or not _token_ok(websocket, studio.settings.token)
        or studio.live.session(session_id) is None
    ):
        await websocket.close(code=1008)
        return
    try:
        upstream = await connect(
            f"ws://127.0.0.1:{studio.live.port}{studio.live.upstream_path(session_id)}",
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

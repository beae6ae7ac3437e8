"""``create_app(settings)``: the studio's FastAPI application.

The lifespan owns the store, the job runner and the executor: on start it opens the SQLite file,
marks what a previous process left running as ``interrupted``, makes the executor and starts the
runner; on stop it leaves running work ``interrupted`` (resumable) and shuts the executor down.
Tests may hand in an executor of their own, which the app then uses and does not shut down.
"""

from __future__ import annotations

import asyncio
import gc
import logging
from collections.abc import AsyncIterator
from concurrent.futures import Executor
from contextlib import asynccontextmanager
from functools import partial
from pathlib import Path

import fastapi_offline
from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException
from starlette.responses import Response
from starlette.types import Scope

import web_assets
from server.api.dependencies import Studio
from server.api.errors import install_error_handlers
from server.api.hardening import LOOPBACK_HOSTS, Hardening
from server.api.routes import examples, formats, health, jobs, live, missions, rules, runs
from server.api.write_guard import WriteGuard
from server.jobs.executors import make_executor
from server.jobs.runner import JobRunner
from server.live.view import LiveView
from server.settings import Settings
from server.store import Store

__all__ = ["create_app"]

log = logging.getLogger("auv_studio")

WEB_ASSETS = Path(web_assets.__file__).resolve().parent
DOCS_ASSETS = Path(fastapi_offline.__file__).resolve().parent / "static"  # Swagger UI 5, package data

DESCRIPTION = """Plan, simulate and compare AUV missions (`auv-mission/1`).

Errors: 422 lists every problem as `{"in", "path", "message"}` (the JSON path inside the body);
other errors carry one sentence in `detail`. Long work (runs, jobs) answers 202 with a `Location`
to poll; statuses are `queued`, `running`, `succeeded`, `failed`, `cancelled`, `interrupted`.
When the service has a token, every write needs `Authorization: Bearer <token>`."""


class StudioFiles(StaticFiles):
    """The studio's page assets only: HTML, JavaScript and CSS (not the package's Python files)."""

    async def get_response(self, path: str, scope: Scope) -> Response:
        if Path(path).suffix not in (".html", ".js", ".css"):
            raise HTTPException(status_code=404)
        return await super().get_response(path, scope)


def create_app(settings: Settings | None = None, *, executor: Executor | None = None) -> FastAPI:
    """The studio application for ``settings`` (default: ``Settings.from_env()``)."""
    settings = settings or Settings.from_env()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = Store(settings.database_path)
        runs_left, jobs_left = store.mark_interrupted()
        if runs_left or jobs_left:
            log.warning(
                "%d runs and %d jobs were running when the service last stopped: interrupted",
                runs_left,
                jobs_left,
            )
        runner = JobRunner(store, settings, partial(make_executor, settings), executor)
        await runner.start()
        live = None
        if settings.live_view:
            live = LiveView()
            await asyncio.to_thread(live.start)
        app.state.studio = Studio(settings, store, runner, live)
        # Everything imported so far (numpy, scipy, numba, pydantic schemas) lives as long as the
        # process: keep it out of the collector's reach, or each full collection walks it and stalls
        # the event loop (the p99 of a request).
        gc.collect()
        gc.freeze()
        try:
            yield
        finally:
            await asyncio.to_thread(app.state.studio.live_runs.stop_all)  # they end into the store
            if live is not None:
                await asyncio.to_thread(live.stop)
            await runner.stop()
            store.close()

    app = FastAPI(
        title="AUV Mission Studio",
        version="1",
        description=DESCRIPTION,
        lifespan=lifespan,
        docs_url=None,  # served below from local files, not a CDN
        redoc_url=None,
    )  # the body limit is server.api.hardening's (a JSON 413, declared or counted)
    install_error_handlers(app)
    if settings.token is not None:
        app.add_middleware(WriteGuard, token=settings.token)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(settings.cors_origins),
            allow_methods=["GET", "POST", "PUT", "DELETE"],
            allow_headers=["Authorization", "Content-Type", "If-Match", "Idempotency-Key"],
            expose_headers=["Location", "ETag"],
        )
    for module in (health, missions, formats, examples, runs, jobs, rules, live):
        app.include_router(module.router)

    app.add_middleware(Hardening, allowed_hosts=(*LOOPBACK_HOSTS, settings.host, *settings.allowed_hosts),
                       max_body_bytes=settings.max_body_bytes)
    app.mount("/studio", StudioFiles(directory=WEB_ASSETS), name="studio")
    app.mount("/docs-assets", StaticFiles(directory=DOCS_ASSETS), name="docs-assets")

    @app.get("/docs", include_in_schema=False)
    async def api_docs() -> HTMLResponse:
        return get_swagger_ui_html(openapi_url="/openapi.json", title="AUV Mission Studio API",
                                   swagger_js_url="/docs-assets/swagger-ui-bundle.js",
                                   swagger_css_url="/docs-assets/swagger-ui.css",
                                   swagger_favicon_url="/docs-assets/favicon.png")
    if settings.tiles_dir is not None:  # the chart's offline basemap; StaticFiles keeps requests inside it
        app.mount("/tiles", StaticFiles(directory=settings.tiles_dir), name="tiles")

    @app.get("/", include_in_schema=False)
    async def studio_page() -> FileResponse:
        return FileResponse(WEB_ASSETS / "index.html", media_type="text/html")

    return app

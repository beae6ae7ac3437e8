"""``/api/health``: is the service up, which executor it uses, how much work is waiting."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from fastapi import APIRouter

from server.api.dependencies import StudioDep
from server.api.models import Health

router = APIRouter(prefix="/api", tags=["health"])

try:
    _VERSION = version("auv-mission-studio")
except PackageNotFoundError:  # running from a source tree that was never installed
    _VERSION = "0+unknown"


@router.get("/health", response_model=Health, summary="Liveness and the work queue")
async def health(studio: StudioDep) -> Health:
    return Health(
        status="ok",
        version=_VERSION,
        executor=studio.settings.executor,
        workers=studio.settings.workers,
        queued_or_running=studio.store.active_count(),
        tiles=studio.settings.tiles_dir is not None,
    )

"""What every route needs: the studio's state (store, runner, settings) and the write guard."""

from __future__ import annotations

import secrets
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from server.api_errors import ApiError
from server.job_runner import JobRunner
from server.settings import Settings
from server.store import Store

__all__ = ["Studio", "get_studio", "StudioDep", "require_token_for_writes", "refuse_if_busy", "SAFE_METHODS"]

SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
_bearer = HTTPBearer(auto_error=False, description="required on writes when AUV_STUDIO_TOKEN is set")


@dataclass
class Studio:
    """The running service's parts, on ``app.state.studio``."""

    settings: Settings
    store: Store
    runner: JobRunner


def get_studio(request: Request) -> Studio:
    studio: Studio = request.app.state.studio
    return studio


StudioDep = Annotated[Studio, Depends(get_studio)]


async def require_token_for_writes(
    request: Request, credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]
) -> None:
    """With a token configured, a write without ``Authorization: Bearer <token>`` gets 401."""
    token = request.app.state.studio.settings.token
    if token is None or request.method in SAFE_METHODS:
        return
    given = "" if credentials is None else credentials.credentials
    if not secrets.compare_digest(given.encode(), token.encode()):
        raise ApiError(
            401,
            "this studio requires a bearer token for writes (Authorization: Bearer ...)",
            headers={"WWW-Authenticate": "Bearer"},
        )


def refuse_if_busy(studio: Studio) -> None:
    """429 when the queue already holds ``settings.max_active`` runs and jobs."""
    if studio.store.active_count() >= studio.settings.max_active:
        raise ApiError(
            429,
            f"{studio.settings.max_active} runs and jobs are queued or running; retry later",
            headers={"Retry-After": "5"},
        )

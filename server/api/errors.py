"""Errors as the API reports them: 422 with each problem's place, other 4xx with one sentence.

FastAPI's own 422 handler echoes the offending input; a NaN in the body then crashes it into a 500
(NOTES 7). Ours reports ``{"in", "path", "message"}`` per problem and never the input. Anything
unexpected is logged and answered with a JSON 500 without a traceback.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Iterable, Mapping
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from missions.errors import MissionError, describe_errors

__all__ = ["install_error_handlers", "ApiError", "problem", "mission_problems", "error_responses"]

log = logging.getLogger("auv_studio.api")

# Tags pydantic inserts into an error location for a union member; they are not part of the JSON path.
_UNION_MEMBERS = frozenset(
    {
        "optimize",
        "sweep",
        "Mission",
        "str",
        "int",
        "constrained-str",
        "constrained-int",
        "list[constrained-int]",
        "list[int]",
        "function-after[_checks(), OptimizeJobRequest]",
        "function-after[_checks(), SweepJobRequest]",
        "function-after[_fits(), CanalSpec]",
    }
)
# Tags of a body that is itself a union (POST /api/missions/build): dropped only right after "body",
# as "target" is also a mission's field
_BODY_UNION_MEMBERS = frozenset({"canal", "target"})


class ApiError(Exception):
    """A 4xx the handlers answer: ``detail`` is a sentence, or problems for a 422."""

    def __init__(
        self, status_code: int, detail: str | list[dict[str, str]], headers: Mapping[str, str] | None = None
    ) -> None:
        super().__init__(detail if isinstance(detail, str) else "invalid request")
        self.status_code = status_code
        self.detail = detail
        self.headers = dict(headers or {})


def problem(location: str, path: str, message: str) -> ApiError:
    """A 422 for one problem at ``path`` of ``location`` (``body``, ``query``, ...)."""
    return ApiError(422, [{"in": location, "path": path, "message": message}])


def mission_problems(exc: MissionError, prefix: str = "") -> ApiError:
    """A 422 for a mission's problems, their paths under ``prefix`` (e.g. ``mission``)."""
    items = []
    for e in exc.errors:
        path = e["path"]
        if prefix:
            path = f"{prefix}.{path}" if path and not path.startswith("[") else f"{prefix}{path}"
        items.append({"in": "body", "path": path, "message": e["message"]})
    return ApiError(422, items)


def _clean_location(loc: Iterable[Any]) -> tuple[str, tuple[str | int, ...]]:
    parts = list(loc)
    where = str(parts[0]) if parts else "body"
    after = parts[2:] if len(parts) > 1 and parts[1] in _BODY_UNION_MEMBERS else parts[1:]
    rest = tuple(p for p in after if not (isinstance(p, str) and p in _UNION_MEMBERS))
    if where not in ("body", "query", "path", "header", "cookie"):
        where, rest = "body", tuple(parts)
    return where, rest


def _request_problems(exc: RequestValidationError) -> list[dict[str, str]]:
    out = []
    for error in exc.errors():
        where, rest = _clean_location(error.get("loc", ()))
        described = describe_errors(
            [
                {
                    "loc": rest,
                    "type": error.get("type", ""),
                    "msg": error.get("msg", ""),
                    "ctx": error.get("ctx"),
                }
            ]
        )[0]
        path = described["path"]
        if error.get("type") == "json_invalid":
            path = ""  # pydantic puts the character offset there
        out.append({"in": where, "path": path, "message": described["message"]})
    return out[:100]


async def _on_request_validation(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    return JSONResponse({"detail": _request_problems(exc)}, status_code=422)


def _answer(exc: ApiError) -> JSONResponse:
    return JSONResponse({"detail": exc.detail}, status_code=exc.status_code, headers=exc.headers)


async def _on_api_error(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ApiError)
    return _answer(exc)


async def _on_mission_error(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, MissionError)
    return _answer(mission_problems(exc))


def _allowed_methods(request: Request) -> str:
    """Every method the API documents at the request's path (Starlette names only the first
    route's: ``GET`` for ``/api/runs/{id}``, which also answers ``DELETE``)."""
    methods: set[str] = set()
    for template, item in request.app.openapi()["paths"].items():
        pattern = "^" + re.sub(r"\\{[^/]+?\\}", "[^/]+", re.escape(template)) + "$"
        if re.match(pattern, request.url.path):
            methods |= {method.upper() for method in item if method.upper() in _HTTP_METHODS}
    return ", ".join(sorted(methods))


async def _on_http_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    if exc.status_code == 400:  # FastAPI's only 400: a body it cannot decode (not UTF-8, bad form data)
        return _answer(problem("body", "", "the body cannot be read as JSON (it must be UTF-8 text)"))
    if exc.status_code == 405:
        allowed = _allowed_methods(request)
        return JSONResponse({"detail": f"{request.method} is not allowed here; allowed: {allowed}"},
                            status_code=405, headers={"Allow": allowed})
    return JSONResponse(
        {"detail": str(exc.detail)}, status_code=exc.status_code, headers=getattr(exc, "headers", None)
    )


async def _on_unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unexpected error on %s %s", request.method, request.url.path, exc_info=exc)
    return JSONResponse({"detail": "internal error (logged on the server)"}, status_code=500)


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(RequestValidationError, _on_request_validation)
    app.add_exception_handler(ApiError, _on_api_error)
    app.add_exception_handler(MissionError, _on_mission_error)
    app.add_exception_handler(StarletteHTTPException, _on_http_error)
    app.add_exception_handler(Exception, _on_unexpected)


_HTTP_METHODS = frozenset({"GET", "PUT", "POST", "DELETE", "PATCH", "OPTIONS", "HEAD", "TRACE"})
_DESCRIPTIONS = {
    401: "A write without the bearer token this service requires",
    404: "No such resource",
    409: "Conflicts with the resource's state",
    412: "If-Match names another revision",
    413: "Body larger than the service accepts",
    415: "Body not sent as application/json",
    422: "Invalid request: each problem with its place",
    429: "Too much work queued; retry later",
}


def error_responses(*codes: int, json_refs: bool = False) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` for the error codes an operation can answer.

    ``json_refs``: for an operation whose success is not JSON (e.g. an event stream), name the
    error bodies' JSON media type explicitly instead of the operation's own.
    """
    from server.api.models import Problem, ValidationProblem

    out: dict[int | str, dict[str, Any]] = {}
    if 413 in codes and 415 not in codes:  # an operation with a body: server.api.hardening checks its type
        codes = (*codes, 415)
    for code in codes:
        model = ValidationProblem if code == 422 else Problem
        if json_refs:
            ref = {"$ref": f"#/components/schemas/{model.__name__}"}
            out[code] = {"description": _DESCRIPTIONS[code], "content": {"application/json": {"schema": ref}}}
        else:
            out[code] = {"description": _DESCRIPTIONS[code], "model": model}
    return out

"""What the service checks before routing, against the web it runs beside (issue 28, F1, F3, F9, F10).

One plain ASGI middleware, answering in JSON like every other error:

- Host: only the loopback names, the bound address and ``--allowed-host`` names reach the app
  (400 otherwise), so a DNS-rebinding page cannot talk to the studio as if it were its own origin.
- Content-Type: a body sent to ``/api`` must be JSON (``application/json`` or ``+json``), 415
  otherwise, so that a page's no-cors ``text/plain`` POST cannot plant a mission; the two file
  uploads (``/api/missions/import``, ``/api/missions/{id}/current``) take any type.
- Size: a ``Content-Length`` above the body limit is 413 before a byte is read; a body without
  one (chunked) is counted as it is read, and 413 once it passes the limit.
- Headers on every answer: ``X-Content-Type-Options: nosniff``; ``X-Frame-Options: DENY``
  (``SAMEORIGIN`` for ``/viser/``, which the studio frames); on the studio page and its assets a
  Content-Security-Policy without inline script.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable
from typing import Any

from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

__all__ = ["Hardening", "STUDIO_CSP", "LOOPBACK_HOSTS"]

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
STUDIO_CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; "
    "connect-src 'self'; frame-src 'self'; object-src 'none'; base-uri 'none'; "
    "form-action 'none'; frame-ancestors 'none'"
)
_UPLOADS = re.compile(r"^/api/missions/(import|[^/]+/current)$")
_WRITES = frozenset({"POST", "PUT", "PATCH", "DELETE"})


def _header(scope: Scope, name: bytes) -> bytes | None:
    for key, value in scope.get("headers", ()):
        if key == name:
            return bytes(value)
    return None


def _host_name(raw: bytes | None) -> str:
    """The host of a ``Host`` header, without its port (``[::1]:8000`` -> ``::1``)."""
    text = (raw or b"").decode("latin-1").strip().lower()
    if text.startswith("["):
        return text[1 : text.find("]")] if "]" in text else text
    return text.rsplit(":", 1)[0] if text.count(":") == 1 else text


def _is_json(content_type: bytes | None) -> bool:
    media = (content_type or b"").split(b";", 1)[0].strip().lower()
    return media == b"application/json" or (media.startswith(b"application/") and media.endswith(b"+json"))


class Hardening:
    def __init__(self, app: ASGIApp, allowed_hosts: Iterable[str], max_body_bytes: int) -> None:
        self.app = app
        self.allowed = frozenset(h.strip("[]").lower() for h in allowed_hosts)
        self.max_body_bytes = max_body_bytes

    def _refusal(self, scope: Scope) -> tuple[int, str] | None:
        if _host_name(_header(scope, b"host")) not in self.allowed:
            return 400, "this studio answers only to its own host names (loopback, or --allowed-host)"
        if scope["type"] != "http" or scope["method"] not in _WRITES:
            return None
        length = _header(scope, b"content-length")
        if length is not None and length.isdigit() and int(length) > self.max_body_bytes:
            return 413, f"the body is larger than {self.max_body_bytes} bytes"
        has_body = (length is not None and length not in (b"", b"0")) or _header(scope, b"transfer-encoding")
        path = scope.get("path", "")
        if (
            has_body
            and path.startswith("/api/")
            and not _UPLOADS.match(path)
            and not _is_json(_header(scope, b"content-type"))
        ):
            return 415, "the body must be JSON: send it with Content-Type: application/json"
        return None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        refusal = self._refusal(scope)
        if refusal is not None:
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008})
                return
            status, detail = refusal
            body = json.dumps({"detail": detail}).encode()
            await send(
                {
                    "type": "http.response.start",
                    "status": status,
                    "headers": [
                        (b"content-type", b"application/json"),
                        (b"content-length", str(len(body)).encode()),
                        *_SECURITY_HEADERS,
                    ],
                }
            )
            await send({"type": "http.response.body", "body": body})
            return
        if scope["type"] == "websocket":
            await self.app(scope, receive, send)
            return
        extra = _headers_for(scope.get("path", ""))
        received = 0

        async def counted_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_body_bytes:  # the app's error handler answers it in JSON
                    raise HTTPException(413, f"the body is larger than {self.max_body_bytes} bytes")
            return message

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", []), *extra]}
            await send(message)

        await self.app(scope, counted_receive, send_with_headers)


_SECURITY_HEADERS: list[tuple[bytes, bytes]] = [
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
]


def _headers_for(path: str) -> list[Any]:
    if path.startswith("/viser"):
        return [(b"x-content-type-options", b"nosniff"), (b"x-frame-options", b"SAMEORIGIN")]
    if path == "/" or path.startswith("/studio/"):
        return [*_SECURITY_HEADERS, (b"content-security-policy", STUDIO_CSP.encode())]
    return list(_SECURITY_HEADERS)

"""The service's HTTP/1.1 protocol: uvicorn's httptools one, with a deadline for a request's headers.

uvicorn times out an idle kept-alive connection but not one that is sending its headers: a client
that opens connections and trickles a header byte now and then (slowloris) keeps each one forever
and can run the service out of file descriptors. Here every connection must deliver a request's
headers within ``timeout_s`` of opening, or of the previous response's end, or it is closed.
A request's body and a websocket's messages are not limited by it (uploads and the 3-D view may be
slow and long).
"""

from __future__ import annotations

import asyncio
import logging
from typing import Any

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

__all__ = ["header_deadline_protocol", "HEADER_TIMEOUT_S"]

HEADER_TIMEOUT_S = 10.0
log = logging.getLogger("auv_studio.http")


class _HeaderDeadlineProtocol(HttpToolsProtocol):
    timeout_s = HEADER_TIMEOUT_S
    _header_timer: asyncio.TimerHandle | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm()

    def on_headers_complete(self) -> None:
        self._disarm()  # before an upgrade hands the connection to the websocket protocol
        super().on_headers_complete()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if not self.transport.is_closing():
            self._arm()  # the next request on this kept-alive connection

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm()
        super().connection_lost(exc)

    def _arm(self) -> None:
        self._disarm()
        self._header_timer = self.loop.call_later(self.timeout_s, self._headers_too_slow)

    def _disarm(self) -> None:
        if self._header_timer is not None:
            self._header_timer.cancel()
            self._header_timer = None

    def _headers_too_slow(self) -> None:
        self._header_timer = None
        if not self.transport.is_closing():
            log.warning("closed a connection from %s: no request headers within %g s", self.client,
                        self.timeout_s)
            self.transport.close()


def header_deadline_protocol(timeout_s: float = HEADER_TIMEOUT_S) -> type[Any]:
    """The protocol class to give ``uvicorn.run(http=...)``, with its header deadline."""
    return type("HeaderDeadlineProtocol", (_HeaderDeadlineProtocol,), {"timeout_s": float(timeout_s)})

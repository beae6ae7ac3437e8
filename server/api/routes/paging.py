"""Cursor pagination shared by every listing: ``?limit=&cursor=`` in, ``next_cursor`` out."""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated

from fastapi import Query

from server.api.errors import problem
from server.api.models import MAX_PAGE
from server.store import Page

__all__ = ["Cursor", "Limit", "list_page"]

Cursor = Annotated[str | None, Query(max_length=32, description="next_cursor of the previous page")]
Limit = Annotated[int, Query(ge=1, le=MAX_PAGE, description="items per page")]


def list_page(read: Callable[[], Page]) -> Page:
    """The page ``read`` returns; a cursor this service did not issue is a 422 at ``cursor``."""
    try:
        return read()
    except ValueError as exc:
        raise problem("query", "cursor", str(exc)) from None

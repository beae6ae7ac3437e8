"""Rewrite the generated part of a docs page: the lines between a script's begin and end markers."""

from __future__ import annotations

from pathlib import Path

__all__ = ["replace_between"]


def replace_between(doc: Path, begin: str, end: str, lines: list[str]) -> None:
    """Put ``lines`` between the markers ``begin`` and ``end`` of ``doc`` (the rest stays as it is)."""
    text = doc.read_text()
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    doc.write_text(head + begin + "\n".join(["", *lines, ""]) + "\n" + end + tail)

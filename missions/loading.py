"""Turn what a user hands in (a path, JSON text, bytes or a mapping) into parsed JSON data.

JSON is parsed with the standard library so that ``NaN``, ``Infinity`` and overflowing numbers
(``1e999``) become floats that strict validation then rejects *at their JSON path*, rather than a
parse error for the whole document. Duplicate keys are an error (the standard parser would keep the
last one silently).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from missions.errors import MissionError

__all__ = ["parse_mission_source", "parse_json_text"]

_MAX_PATH_CHARS = 4096


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise MissionError.at("", f"duplicate key {key[:60]!r} in a JSON object")
        out[key] = value
    return out


def parse_json_text(text: str | bytes) -> Any:
    """Parse JSON text; every failure becomes a :class:`MissionError` (never a raw JSON error)."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise MissionError.at("", f"mission text is not UTF-8 (byte {exc.start})") from None
    try:
        return json.loads(text, object_pairs_hook=_unique_keys)
    except json.JSONDecodeError as exc:
        where = f"line {exc.lineno} column {exc.colno}"
        raise MissionError.at("", f"invalid JSON at {where}: {exc.msg}") from None
    except RecursionError:
        raise MissionError.at("", "invalid JSON: nested too deeply") from None


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionError.at("", f"cannot read mission file {str(path)[:200]!r}: "
                              f"{type(exc).__name__}") from None


def _is_file(path: Path) -> bool:
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def _looks_like_path(text: str) -> bool:
    stripped = text.strip()
    return (bool(stripped) and stripped[0] not in "{[" and len(stripped) < _MAX_PATH_CHARS
            and "\n" not in stripped and "\0" not in stripped)


def parse_mission_source(source: Any) -> Any:
    """Parsed JSON data of ``source``: a mapping (returned as is), a path, or JSON text/bytes.

    A ``str`` is read as a file path when it names an existing file, or ends in ``.json`` or holds
    a path separator without looking like JSON; otherwise it is parsed as JSON text.
    """
    if isinstance(source, Mapping):
        return source
    if isinstance(source, os.PathLike):
        return parse_json_text(_read(Path(source)))
    if isinstance(source, bytes | bytearray):
        return parse_json_text(bytes(source))
    if isinstance(source, str):
        if _looks_like_path(source):
            path = Path(source.strip())
            if _is_file(path) or path.suffix == ".json" or os.sep in source:
                return parse_json_text(_read(path))
        return parse_json_text(source)
    raise MissionError.at("", f"cannot load a mission from a {type(source).__name__}")

"""Mission errors: every problem is reported as ``{"path", "message"}`` with a JSON path.

Paths are written the way a user reads the document: ``environment.walls[0].points_m[3]``.
pydantic's own locations also name the branch of a tagged union (``environment.current.uniform``);
those tags are dropped here. Input values are never echoed, so a NaN or a huge document never comes
back in an error.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any, TypedDict

from pydantic import ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError

__all__ = ["MissionError", "ErrorItem", "validation_errors", "describe_errors", "json_path", "located_error",
           "format_errors", "UNION_TAGS"]

Loc = tuple[str | int, ...]

# union-valued field -> the tags pydantic inserts after it in an error location
UNION_TAGS: dict[str, frozenset[str]] = {
    "current": frozenset({"uniform", "time_series", "grid"}),
    "task": frozenset({"wall_following", "target_following", "waypoints", "coverage"}),
    "obstacles": frozenset({"circle", "polygon"}),
    "changes": frozenset({"current", "add_obstacle", "move_obstacle"}),
    "rules": frozenset({"id", "inline"}),
    "u_north_mps": frozenset({"2d", "3d"}),
    "v_east_mps": frozenset({"2d", "3d"}),
}

_MESSAGES = {
    "extra_forbidden": "unknown key: auv-mission/1 has no such field",
    "missing": "required field is missing",
    "finite_number": "must be a finite number (NaN and Infinity are not allowed)",
    "tuple_type": "must be a JSON array",
    "list_type": "must be a JSON array",
    "dict_type": "must be a JSON object",
    "model_type": "must be a JSON object",
    "model_attributes_type": "must be a JSON object",
}


class ErrorItem(TypedDict):
    """One problem: where (a JSON path, "" for the whole document) and what."""

    path: str
    message: str


class MissionError(ValueError):
    """An ``auv-mission/1`` document (or its compilation) is invalid; ``errors`` lists why."""

    def __init__(self, errors: Sequence[ErrorItem]) -> None:
        self.errors: list[ErrorItem] = list(errors)
        super().__init__(format_errors(self.errors))

    @classmethod
    def at(cls, path: str, message: str) -> MissionError:
        """A single-problem error."""
        return cls([{"path": path, "message": message}])


def format_errors(errors: Iterable[ErrorItem]) -> str:
    """One line per problem: ``path: message``."""
    lines = [f"{e['path'] or '(document)'}: {e['message']}" for e in errors]
    return "invalid mission:\n  " + "\n  ".join(lines) if lines else "invalid mission"


def _is_tag(loc: Loc, i: int) -> bool:
    item = loc[i]
    if not isinstance(item, str) or i == 0:
        return False
    parent = loc[i - 1]
    if isinstance(parent, int) and i >= 2:  # list of unions: obstacles[3].<tag>
        parent = loc[i - 2]
    return isinstance(parent, str) and item in UNION_TAGS.get(parent, frozenset())


def json_path(loc: Loc) -> str:
    """JSON path of a pydantic location: ``("walls", 0, "points_m")`` -> ``walls[0].points_m``."""
    out = ""
    for i, item in enumerate(loc):
        if _is_tag(loc, i):
            continue
        if isinstance(item, int):
            out += f"[{item}]"
        else:
            out += f".{item}" if out else str(item)
    return out


def _message(error_type: str, msg: str, ctx: Mapping[str, Any]) -> str:
    if error_type in _MESSAGES:
        return _MESSAGES[error_type]
    if error_type == "json_invalid":
        return f"invalid JSON: {str(ctx.get('error', 'cannot be parsed'))[:200]}"
    if error_type == "union_tag_invalid":  # pydantic's message would echo the unknown tag
        return f"{ctx.get('discriminator', 'kind')} must be one of {ctx.get('expected_tags', '')}"
    if error_type == "union_tag_not_found":
        return f"the key {ctx.get('discriminator', 'kind')} is missing"
    return msg.removeprefix("Value error, ").removeprefix("Assertion failed, ")


def validation_errors(exc: ValidationError | MissionError) -> list[ErrorItem]:
    """Problems of a failed validation as ``[{"path", "message"}]`` (inputs are never echoed)."""
    if isinstance(exc, MissionError):
        return list(exc.errors)
    return describe_errors(exc.errors(include_url=False, include_input=False))


def describe_errors(errors: Iterable[Mapping[str, Any]]) -> list[ErrorItem]:
    """pydantic error dicts (``loc``, ``type``, ``msg``, ``ctx``) as ``[{"path", "message"}]``.

    Only the location, type and message are read, never the offending input.
    """
    return [{"path": json_path(tuple(e["loc"])), "message": _message(e["type"], e["msg"], e.get("ctx") or {})}
            for e in errors]


def located_error(problems: Sequence[tuple[Loc, str]], title: str = "Mission") -> ValidationError:
    """A ``ValidationError`` for cross-field checks, with each message at its own location.

    Raised inside a model validator, pydantic prefixes the locations with the model's own path, so a
    check on a nested model still reports the full JSON path.
    """
    details = [InitErrorDetails(type=PydanticCustomError("mission", message), loc=loc, input=None)
               for loc, message in problems]
    return ValidationError.from_exception_data(title, details)

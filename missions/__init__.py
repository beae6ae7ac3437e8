"""The mission format ``auv-mission/1``: pydantic models (:mod:`missions.schema`), the committed JSON
schema, examples, and the compile step to the planner's dataclasses (:mod:`missions.compile`).

The names below are loaded on first use, so ``python -m missions.schema`` runs cleanly.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

__all__ = ["Mission", "MissionError", "load_mission", "validation_errors", "compile_mission"]

_HOMES = {"Mission": "missions.schema", "load_mission": "missions.schema", "MissionError": "missions.errors",
          "validation_errors": "missions.errors", "compile_mission": "missions.compile"}


def __getattr__(name: str) -> Any:
    if name in _HOMES:
        return getattr(import_module(_HOMES[name]), name)
    raise AttributeError(f"module 'missions' has no attribute {name!r}")

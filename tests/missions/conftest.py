"""Shared mission documents for the missions tests."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

EXAMPLES_DIR = Path(__file__).resolve().parents[2] / "missions" / "examples"


def _minimal() -> dict[str, Any]:
    return {
        "format": "auv-mission/1",
        "name": "minimal",
        "start": {"position_m": [0, 0]},
        "route": {"waypoints_m": [[0, 0], [100, 20]]},
        "task": {"kind": "waypoints"},
    }


@pytest.fixture
def minimal() -> dict[str, Any]:
    """A fresh minimal valid mission (a waypoints task) as parsed JSON."""
    return _minimal()


@pytest.fixture
def example() -> Callable[[str], dict[str, Any]]:
    """Load a shipped example by file stem as parsed JSON."""

    def load(stem: str) -> dict[str, Any]:
        data: dict[str, Any] = json.loads((EXAMPLES_DIR / f"{stem}.json").read_text(encoding="utf-8"))
        return data

    return load

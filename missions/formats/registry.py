"""The import and export formats by name, as the CLI (``--format``), the API and the studio name them."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import PurePath
from typing import Any

from missions.formats.assembly import Imported
from missions.formats.geojson import mission_from_geojson, mission_to_geojson
from missions.formats.moos import behaviour_name, mission_to_moos_behaviour, mission_to_moos_config
from missions.formats.qgc_plan import mission_from_plan, mission_from_wpl, mission_to_plan, mission_to_wpl
from missions.limits import EXPORT_FORMATS, IMPORT_FORMATS
from missions.schema import Mission, Origin

__all__ = [
    "IMPORT_FORMATS",
    "EXPORT_FORMATS",
    "Imported",
    "Exported",
    "import_mission",
    "export_mission",
    "format_of_filename",
    "MAX_IMPORT_BYTES",
]

MAX_IMPORT_BYTES = 4 * 1024 * 1024  # a 2000-waypoint plan is ~0.6 MB

_SUFFIXES = {
    ".geojson": "geojson",
    ".plan": "qgc-plan",
    ".waypoints": "qgc-wpl",
    ".txt": "qgc-wpl",
    ".json": "geojson",
}


@dataclass(frozen=True)
class Exported:
    """An exported file: its text, media type, usual file name, and what the format could not hold."""

    text: str
    media_type: str
    filename: str
    warnings: tuple[str, ...] = ()


def _json(document: Any) -> str:
    return json.dumps(document, indent=2, allow_nan=False) + "\n"


def _geojson(mission: Mission) -> tuple[str, list[str]]:
    return _json(mission_to_geojson(mission)), []


def _plan(mission: Mission) -> tuple[str, list[str]]:
    plan, warnings = mission_to_plan(mission)
    return _json(plan), warnings


_WRITERS: dict[str, tuple[Callable[[Mission], tuple[str, list[str]]], str, str]] = {
    "geojson": (_geojson, "application/geo+json", ".geojson"),
    "qgc-plan": (_plan, "application/json", ".plan"),
    "qgc-wpl": (mission_to_wpl, "text/plain", ".waypoints"),
    "moos": (mission_to_moos_behaviour, "text/plain", ".bhv"),
    "moos-config": (mission_to_moos_config, "text/plain", ".moos"),
}
_READERS = {"geojson": mission_from_geojson, "qgc-plan": mission_from_plan, "qgc-wpl": mission_from_wpl}


def export_mission(mission: Mission, format_name: str) -> Exported:
    """The mission in ``format_name`` (one of :data:`EXPORT_FORMATS`).

    Raises:
        MissionError: at ``origin`` when the format is geodetic and the mission has no origin.
    """
    writer, media_type, suffix = _WRITERS[format_name]
    text, warnings = writer(mission)
    return Exported(text, media_type, behaviour_name(mission) + suffix, tuple(warnings))


def import_mission(
    text: str | bytes,
    format_name: str,
    *,
    origin: Origin | None = None,
    base: Mission | None = None,
    name: str = "imported",
) -> Imported:
    """A mission from a file in ``format_name`` (one of :data:`IMPORT_FORMATS`), over ``base`` if given.

    Raises:
        MissionError: naming the place in the file that cannot be represented.
    """
    return _READERS[format_name](text, origin=origin, base=base, name=name)


def format_of_filename(filename: str) -> str | None:
    """The import format a file name suggests (``.plan``, ``.geojson``, ``.waypoints``), or None."""
    return _SUFFIXES.get(PurePath(filename).suffix.lower())

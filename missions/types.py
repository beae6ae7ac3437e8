"""Constrained value types of ``auv-mission/1`` as ``Annotated`` aliases, and the strict base model.

Every number is finite (NaN and Infinity are rejected), strictly typed (``true`` or ``"5"`` is not a
number) and range-limited; every list has a maximum length. Positions are ``[north_m, east_m]`` in
the local NED frame, current vectors ``[north_mps, east_mps]`` (the direction the water flows
towards), headings degrees clockwise from north in [0, 360).
"""

from __future__ import annotations

import re
from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

__all__ = [
    "MissionModel", "FiniteFloat", "Coordinate", "Point2", "Velocity2", "VelocityComponent",
    "HeadingDeg", "SpeedMps", "PositiveSpeed", "TimeS", "Probability", "Polyline", "Polygon",
    "Name", "Seed", "polygon_area_m2", "COORDINATE_LIMIT_M", "MAX_POLYLINE_POINTS", "MAX_SAMPLES",
    "MAX_NAME_CHARS", "MAX_DESCRIPTION_CHARS", "MAX_SPEED_MPS", "MAX_CURRENT_MPS", "MAX_TIME_S", "SEED_MAX",
]

COORDINATE_LIMIT_M = 100_000.0  # local frame extent: +/- 100 km around the origin
MAX_POLYLINE_POINTS = 2000
MAX_SAMPLES = 5000  # time series and target track samples
MAX_NAME_CHARS = 200
MAX_DESCRIPTION_CHARS = 10_000
MAX_SPEED_MPS = 20.0
MAX_CURRENT_MPS = 10.0
MAX_TIME_S = 1_000_000.0
SEED_MAX = 2**32 - 1


class MissionModel(BaseModel):
    """Base of every mission model: unknown keys and non-finite numbers are errors."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


FiniteFloat = Annotated[float, Field(strict=True, allow_inf_nan=False)]
"""Any finite number (integers accepted, booleans and strings not)."""

Coordinate = Annotated[FiniteFloat, Field(ge=-COORDINATE_LIMIT_M, le=COORDINATE_LIMIT_M)]
"""One local-frame coordinate in metres."""

Point2 = tuple[Coordinate, Coordinate]
"""A position ``[north_m, east_m]``."""

VelocityComponent = Annotated[FiniteFloat, Field(ge=-MAX_CURRENT_MPS, le=MAX_CURRENT_MPS)]
Velocity2 = tuple[VelocityComponent, VelocityComponent]
"""A velocity ``[north_mps, east_mps]``."""

HeadingDeg = Annotated[FiniteFloat, Field(ge=0.0, lt=360.0)]
"""Heading in degrees clockwise from north, in [0, 360)."""

SpeedMps = Annotated[FiniteFloat, Field(ge=0.0, le=MAX_SPEED_MPS)]
PositiveSpeed = Annotated[FiniteFloat, Field(gt=0.0, le=MAX_SPEED_MPS)]

TimeS = Annotated[FiniteFloat, Field(ge=0.0, le=MAX_TIME_S)]
"""A sample time in seconds from the start of the mission."""

Probability = Annotated[FiniteFloat, Field(ge=0.0, le=1.0)]

Polyline = Annotated[list[Point2], Field(min_length=2, max_length=MAX_POLYLINE_POINTS)]
"""An open polyline of ``[north_m, east_m]`` points."""



def polygon_area_m2(points: list[Point2]) -> float:
    """Unsigned area of a simple polygon (shoelace formula), m^2."""
    total = 0.0
    for (n0, e0), (n1, e1) in zip(points, points[1:] + points[:1], strict=True):
        total += n0 * e1 - n1 * e0
    return abs(0.5 * total)


def _check_area(points: list[Point2]) -> list[Point2]:
    if polygon_area_m2(points) <= 1e-6:
        raise ValueError("polygon encloses no area (its points are repeated or collinear)")
    return points


Polygon = Annotated[list[Point2], Field(min_length=3, max_length=MAX_POLYLINE_POINTS),
                    AfterValidator(_check_area)]
"""A closed polygon with non-zero area (the last point joins back to the first; do not repeat it)."""

# control characters (NUL, newlines, escapes) and the bidirectional overrides that make a name read
# other than it is (``"invoice\u202efdp.exe"``): a name is shown as it is, so it must say what it is
_HIDDEN_CHARACTERS = "\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069"
_HIDDEN = re.compile(f"[{_HIDDEN_CHARACTERS}]")


def _visible(text: str) -> str:
    found = _HIDDEN.search(text)
    if found is not None:
        raise ValueError(f"must not contain control or bidirectional-override characters "
                         f"(U+{ord(found.group()):04X} at {found.start()})")
    return text


Name = Annotated[str, Field(strict=True, min_length=1, max_length=MAX_NAME_CHARS,
                            json_schema_extra={"pattern": f"^[^{_HIDDEN_CHARACTERS}]*$"}),
                 AfterValidator(_visible)]

Seed = Annotated[int, Field(strict=True, ge=0, le=SEED_MAX)]

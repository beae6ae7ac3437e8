"""Water current of a mission (``environment.current``): uniform, a DVL-like time series, or a grid.

All vectors are ``[north_mps, east_mps]``, the direction the water flows towards. Any kind may add a
first-order Gauss-Markov ``gust`` (stationary standard deviation ``sigma_mps`` per component).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, Tag, model_validator

from missions.errors import Loc, located_error
from missions.types import (
    MAX_SAMPLES,
    FiniteFloat,
    MissionModel,
    Point2,
    TimeS,
    Velocity2,
    VelocityComponent,
)

__all__ = ["Gust", "UniformCurrent", "CurrentSample", "TimeSeriesCurrent", "GridCurrent", "Current",
           "MAX_CURRENT_GRID_SIDE", "MAX_CURRENT_TIMES"]

MAX_CURRENT_GRID_SIDE = 256
MAX_CURRENT_TIMES = 100


class Gust(MissionModel):
    """Gauss-Markov gust added to the current, independently per component."""

    sigma_mps: Annotated[FiniteFloat, Field(ge=0.0, le=2.0, description="stationary std, m/s")]
    time_constant_s: Annotated[FiniteFloat, Field(gt=0.0, le=3600.0,
                                                  description="correlation time, s")] = 30.0


class UniformCurrent(MissionModel):
    """The same current everywhere, all the time."""

    kind: Literal["uniform"]
    velocity_mps: Velocity2 = (0.0, 0.0)
    gust: Gust | None = None


class CurrentSample(MissionModel):
    """One log sample: the current at time ``t_s``."""

    t_s: TimeS
    velocity_mps: Velocity2


def _increasing(times: list[float], loc: Any) -> list[tuple[Loc, str]]:
    """Problems where ``times`` is not strictly increasing; ``loc(i)`` locates element i."""
    return [(loc(i), f"times must be strictly increasing: {times[i]} s does not follow {times[i - 1]} s")
            for i in range(1, len(times)) if times[i] <= times[i - 1]]


class TimeSeriesCurrent(MissionModel):
    """A DVL-like log, uniform in space: linear in time, held before the first and after the last."""

    kind: Literal["time_series"]
    samples: Annotated[list[CurrentSample], Field(min_length=1, max_length=MAX_SAMPLES)]
    gust: Gust | None = None

    @model_validator(mode="after")
    def _times_increase(self) -> TimeSeriesCurrent:
        problems = _increasing([s.t_s for s in self.samples], lambda i: ("samples", i, "t_s"))
        if problems:
            raise located_error(problems)
        return self


GridRow = Annotated[list[VelocityComponent], Field(min_length=1, max_length=MAX_CURRENT_GRID_SIDE)]
Map2 = Annotated[list[GridRow], Field(min_length=1, max_length=MAX_CURRENT_GRID_SIDE)]
"""One map ``[north index][east index]``."""
Maps3 = Annotated[list[Map2], Field(min_length=1, max_length=MAX_CURRENT_TIMES)]
"""Maps over time ``[time index][north index][east index]``."""


def _depth(value: Any) -> str:
    """``"3d"`` for a list of lists of lists, else ``"2d"`` (which then reports what is wrong)."""
    if isinstance(value, list) and value and isinstance(value[0], list) and value[0] \
            and isinstance(value[0][0], list):
        return "3d"
    return "2d"


GridArray = Annotated[Annotated[Map2, Tag("2d")] | Annotated[Maps3, Tag("3d")], Discriminator(_depth)]


def _shape(array: list[Any]) -> tuple[int, ...]:
    if array and isinstance(array[0], list):
        return (len(array), *_shape(array[0]))
    return (len(array),)


def _ragged(array: list[Any], name: str) -> list[tuple[Loc, str]]:
    """Rows whose length differs from the first one's, at any depth."""
    maps = array if _depth(array) == "3d" else [array]
    prefix: Any = (lambda k: (name, k)) if maps is array else (lambda _k: (name,))
    problems: list[tuple[Loc, str]] = []
    for k, grid in enumerate(maps):
        if len(grid) != len(maps[0]):
            problems.append((prefix(k), f"has {len(grid)} rows, the first map has {len(maps[0])}"))
        for i, row in enumerate(grid):
            if len(row) != len(maps[0][0]):
                problems.append(((*prefix(k), i), f"has {len(row)} values, the first row has "
                                 f"{len(maps[0][0])}: the grid must be rectangular"))
    return problems


class GridCurrent(MissionModel):
    """A current map on a regular grid, bilinear in space (clamped at the edges).

    Node ``[i][j]`` sits at ``origin_m + [i, j] * cell_m``. Without ``times_s`` the arrays are 2-D
    ``[north][east]`` and steady; with ``times_s (T)`` they are 3-D ``[time][north][east]``, linear
    in time and held outside the sampled interval.
    """

    kind: Literal["grid"]
    origin_m: Point2
    cell_m: Annotated[FiniteFloat, Field(ge=0.05, le=50_000.0)]
    u_north_mps: GridArray
    v_east_mps: GridArray
    times_s: Annotated[list[TimeS], Field(min_length=1, max_length=MAX_CURRENT_TIMES)] | None = None
    gust: Gust | None = None

    @model_validator(mode="after")
    def _consistent(self) -> GridCurrent:
        problems = _ragged(self.u_north_mps, "u_north_mps") + _ragged(self.v_east_mps, "v_east_mps")
        if problems:
            raise located_error(problems)
        shape = _shape(self.u_north_mps)
        if _shape(self.v_east_mps) != shape:
            problems.append((("v_east_mps",), f"has shape {_shape(self.v_east_mps)}, "
                             f"u_north_mps has {shape}: they must match"))
        if self.times_s is None and len(shape) == 3:
            problems.append((("times_s",), "is required when the maps have a time axis (3-D arrays)"))
        elif self.times_s is not None:
            if len(shape) == 2:
                problems.append((("u_north_mps",), "must be 3-D [time][north][east] when times_s is given"))
            elif shape[0] != len(self.times_s):
                problems.append((("times_s",), f"has {len(self.times_s)} times but the arrays have "
                                 f"{shape[0]} maps"))
            problems += _increasing(self.times_s, lambda i: ("times_s", i))
        if problems:
            raise located_error(problems)
        return self


Current = Annotated[UniformCurrent | TimeSeriesCurrent | GridCurrent, Field(discriminator="kind")]

"""The mission's local frame on the globe: WGS-84 latitude/longitude <-> local ``[north_m, east_m]``.

A mission's ``origin`` (``lat_deg``, ``lon_deg``, ``alt_m``) is the point ``[0, 0]`` of its local
NED frame (SPEC 2). A 2-D mission point is the point of the sea surface (height ``alt_m`` above the
ellipsoid) whose NED coordinates from the origin are ``(north_m, east_m, down)``; its ``down``
(about 7.8 m at 10 km, the Earth's curvature) is dropped, depth being measured from the surface.
The conversions are pymap3d's (``geodetic2ned``, ``ned2geodetic``); the inverse holds the surface
height by a fixed-point iteration, so a point exported and imported again returns within 1e-6 m.

This module is used only at the import/export edges (``missions.formats``); the planner never
sees a latitude.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d  # type: ignore[import-untyped]
from numpy.typing import ArrayLike, NDArray

from missions.schema import Origin

__all__ = ["GeoFrame", "parse_origin"]

_SURFACE_ITERATIONS = 4  # each cuts the height error by ~(range / Earth radius); 4 leave < 1e-9 m at 100 km


@dataclass(frozen=True)
class GeoFrame:
    """The local frame of a mission tied to WGS-84 at ``origin``."""

    lat0_deg: float
    lon0_deg: float
    alt0_m: float = 0.0

    @classmethod
    def from_origin(cls, origin: Origin) -> GeoFrame:
        return cls(origin.lat_deg, origin.lon_deg, origin.alt_m)

    def origin(self) -> Origin:
        return Origin(lat_deg=self.lat0_deg, lon_deg=self.lon0_deg, alt_m=self.alt0_m)

    def to_local(
        self, lat_deg: ArrayLike, lon_deg: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(north_m, east_m)`` of surface points at ``lat_deg``, ``lon_deg`` (arrays of any shape)."""
        lat = np.asarray(lat_deg, dtype=np.float64)
        lon = np.asarray(lon_deg, dtype=np.float64)
        north_m, east_m, _ = pymap3d.geodetic2ned(
            lat, lon, np.full_like(lat, self.alt0_m), self.lat0_deg, self.lon0_deg, self.alt0_m
        )
        return _tidy(north_m), _tidy(east_m)

    def to_geodetic(
        self, north_m: ArrayLike, east_m: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(lat_deg, lon_deg)`` of the surface points at local ``north_m``, ``east_m``.

        Finds the ``down`` that puts the point on the surface: start on the tangent plane, then take
        the down of the point found, which converges because ``down`` varies slowly with position.
        """
        north = np.asarray(north_m, dtype=np.float64)
        east = np.asarray(east_m, dtype=np.float64)
        down = np.zeros_like(north)
        lat = lon = down
        for _ in range(_SURFACE_ITERATIONS):
            lat, lon, _ = pymap3d.ned2geodetic(north, east, down, self.lat0_deg, self.lon0_deg, self.alt0_m)
            _, _, down = pymap3d.geodetic2ned(
                lat, lon, np.full_like(north, self.alt0_m), self.lat0_deg, self.lon0_deg, self.alt0_m
            )
        return np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)

    def point_to_geodetic(self, point_m: tuple[float, float]) -> tuple[float, float]:
        """One ``[north_m, east_m]`` point as ``(lat_deg, lon_deg)``."""
        lat, lon = self.to_geodetic(point_m[0], point_m[1])
        return float(lat), float(lon)

    def point_to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """One ``(lat_deg, lon_deg)`` point as ``(north_m, east_m)``."""
        north, east = self.to_local(lat_deg, lon_deg)
        return float(north), float(east)


def _tidy(metres: ArrayLike) -> NDArray[np.float64]:
    """Metres rounded to the micrometre (far below the 1 mm the frame keeps), and no -0.0."""
    return np.asarray(np.round(np.asarray(metres, dtype=np.float64), 6) + 0.0, dtype=np.float64)


def parse_origin(text: str) -> Origin:
    """``"LAT,LON"`` or ``"LAT,LON,ALT"`` (degrees, metres) as an :class:`Origin`.

    Raises:
        ValueError: with a message saying what is wrong.
    """
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in (2, 3):
        raise ValueError(f"origin must be LAT,LON or LAT,LON,ALT in degrees (and metres), got {text[:80]!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"origin must be numbers LAT,LON[,ALT], got {text[:80]!r}") from None
    lat, lon = values[0], values[1]
    if not (np.isfinite(values).all() and -90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise ValueError(
            f"origin latitude must be in [-90, 90] and longitude in [-180, 180], got {text[:80]!r}"
        )
    return Origin(lat_deg=lat, lon_deg=lon, alt_m=values[2] if len(values) == 3 else 0.0)

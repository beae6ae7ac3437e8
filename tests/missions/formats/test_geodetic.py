"""The local frame on WGS-84: against a hand-checked point, an independent ECEF computation and
pymap3d's own conversions; round trips within 1 mm for points within 10 km of the origin."""

from __future__ import annotations

import math

import numpy as np
import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from missions.geodetic import GeoFrame, parse_origin
from missions.schema import Origin

WGS84_A_M = 6_378_137.0
WGS84_F = 1.0 / 298.257223563


def _ecef(lat_deg: float, lon_deg: float, h_m: float) -> np.ndarray:
    """WGS-84 geodetic -> ECEF, written out (Hofmann-Wellenhof et al., GNSS, eq. 2.29)."""
    e2 = WGS84_F * (2.0 - WGS84_F)
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = WGS84_A_M / math.sqrt(1.0 - e2 * math.sin(lat) ** 2)
    return np.array(
        [
            (n + h_m) * math.cos(lat) * math.cos(lon),
            (n + h_m) * math.cos(lat) * math.sin(lon),
            (n * (1.0 - e2) + h_m) * math.sin(lat),
        ]
    )


def _ned_by_hand(
    lat_deg: float, lon_deg: float, lat0_deg: float, lon0_deg: float, h0_m: float
) -> tuple[float, float]:
    d = _ecef(lat_deg, lon_deg, h0_m) - _ecef(lat0_deg, lon0_deg, h0_m)
    lat0, lon0 = math.radians(lat0_deg), math.radians(lon0_deg)
    north = (
        -math.sin(lat0) * math.cos(lon0) * d[0]
        - math.sin(lat0) * math.sin(lon0) * d[1]
        + math.cos(lat0) * d[2]
    )
    east = -math.sin(lon0) * d[0] + math.cos(lon0) * d[1]
    return north, east


def test_the_hand_checked_point_of_the_notes() -> None:
    """Origin (43.10, 5.93), point (43.19, 5.85): north 10001.698548 m, east -6503.139553 m."""
    north_m, east_m = GeoFrame(43.10, 5.93).point_to_local(43.19, 5.85)
    assert north_m == pytest.approx(10001.698548, abs=1e-6)
    assert east_m == pytest.approx(-6503.139553, abs=1e-6)
    assert (north_m, east_m) == pytest.approx(_ned_by_hand(43.19, 5.85, 43.10, 5.93, 0.0), abs=1e-6)


@pytest.mark.parametrize(
    "origin", [(43.10, 5.93, 0.0), (-33.86, 151.21, 12.0), (69.65, 18.96, -30.0), (0.0, 179.99, 0.0)]
)
def test_to_local_is_pymap3d_and_the_ecef_computation(origin: tuple[float, float, float]) -> None:
    frame = GeoFrame(*origin)
    rng = np.random.default_rng(7)
    lat = origin[0] + rng.uniform(-0.09, 0.09, 20)
    lon = origin[1] + rng.uniform(-0.09, 0.09, 20)
    north, east = frame.to_local(lat, lon)
    ref_n, ref_e, _ = pymap3d.geodetic2ned(lat, lon, np.full(20, origin[2]), *origin)
    np.testing.assert_allclose(north, ref_n, atol=1e-6)
    np.testing.assert_allclose(east, ref_e, atol=1e-6)
    for k in range(20):
        assert (north[k], east[k]) == pytest.approx(_ned_by_hand(lat[k], lon[k], *origin), abs=1e-5)


@settings(max_examples=200, deadline=None)
@given(
    lat0=st.floats(-80.0, 80.0),
    lon0=st.floats(-180.0, 180.0),
    alt0=st.floats(-100.0, 100.0),
    north=st.floats(-10_000.0, 10_000.0),
    east=st.floats(-10_000.0, 10_000.0),
)
def test_round_trips_within_a_millimetre(
    lat0: float, lon0: float, alt0: float, north: float, east: float
) -> None:
    frame = GeoFrame(lat0, lon0, alt0)
    lat, lon = frame.point_to_geodetic((north, east))
    assert -180.0 <= lon <= 180.0
    back = frame.point_to_local(lat, lon)
    assert math.dist(back, (north, east)) < 1e-3
    # the exported point lies on the sea surface (the origin's height), not on the tangent plane
    _, _, height = pymap3d.ned2geodetic(
        north, east, pymap3d.geodetic2ned(lat, lon, alt0, lat0, lon0, alt0)[2], lat0, lon0, alt0
    )
    assert height == pytest.approx(alt0, abs=1e-3)


def test_the_surface_is_not_the_tangent_plane() -> None:
    """10 km out the tangent plane is ~7.8 m above the surface: a point exported on it would come back
    ~12 mm off; the fixed point keeps it on the surface."""
    frame = GeoFrame(43.10, 5.93)
    lat_plane, lon_plane, height = pymap3d.ned2geodetic(10_000.0, 0.0, 0.0, 43.10, 5.93, 0.0)
    assert height == pytest.approx(7.85, abs=0.05)
    assert math.dist(frame.point_to_local(lat_plane, lon_plane), (10_000.0, 0.0)) > 5e-3
    lat, lon = frame.point_to_geodetic((10_000.0, 0.0))
    assert math.dist(frame.point_to_local(lat, lon), (10_000.0, 0.0)) < 1e-6


def test_parse_origin() -> None:
    assert parse_origin("43.1, 5.93") == Origin(lat_deg=43.1, lon_deg=5.93)
    assert parse_origin("43.1,5.93,-2").alt_m == -2.0
    for bad in ("43.1", "north,east", "91,0", "0,181", "nan,0", "1,2,3,4"):
        with pytest.raises(ValueError, match="origin"):
            parse_origin(bad)

"""Angle wrapping (planner.angles): ranges for every finite float, idempotence, angle preserved."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.angles import heading_deg_from_yaw_rad, wrap_pi, wrap_pi_array

FAST = settings(max_examples=200, deadline=None)
FINITE = st.floats(allow_nan=False, allow_infinity=False)
MODERATE = st.floats(-1e6, 1e6, allow_nan=False)  # where the float 2 pi still represents the angle


@pytest.mark.parametrize(
    ("angle_rad", "expected"),
    [
        (0.0, 0.0),
        (-1e-20, 0.0),  # (-1e-20 + pi) % 2pi rounds to pi: no wrap to pi
        (1e-20, 1e-20),
        (math.pi, -math.pi),  # [-pi, pi): pi itself maps to -pi
        (-math.pi, -math.pi),
        (2.0 * math.pi, 0.0),
        (-2.0 * math.pi, 0.0),
        (3.0 * math.pi / 2.0, -math.pi / 2.0),
        (-3.0 * math.pi / 2.0, math.pi / 2.0),
        (7.0, 7.0 - 2.0 * math.pi),
        (-7.0, -7.0 + 2.0 * math.pi),
    ],
)
def test_wrap_pi_values(angle_rad: float, expected: float) -> None:
    assert wrap_pi(angle_rad) == pytest.approx(expected, abs=1e-12)
    assert float(wrap_pi_array(angle_rad)) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("angle_rad", [-1e-20, -5e-324, 1e300, -1e300, 1.7976931348623157e308,
                                       -1.7976931348623157e308, math.nextafter(math.pi, 0.0),
                                       math.nextafter(-math.pi, 0.0), 2.0 * math.pi])
def test_wrap_pi_edge_values_in_range(angle_rad: float) -> None:
    assert -math.pi <= wrap_pi(angle_rad) < math.pi
    assert -math.pi <= float(wrap_pi_array(angle_rad)) < math.pi


@FAST
@given(FINITE)
def test_wrap_pi_range_for_every_finite_float(angle_rad: float) -> None:
    wrapped = wrap_pi(angle_rad)
    assert -math.pi <= wrapped < math.pi
    assert wrap_pi(wrapped) == wrapped  # idempotent


@FAST
@given(MODERATE)
def test_wrap_pi_preserves_the_angle(angle_rad: float) -> None:
    wrapped = wrap_pi(angle_rad)
    assert math.cos(wrapped) == pytest.approx(math.cos(angle_rad), abs=1e-8)
    assert math.sin(wrapped) == pytest.approx(math.sin(angle_rad), abs=1e-8)
    turns = (angle_rad - wrapped) / (2.0 * math.pi)
    assert turns == pytest.approx(round(turns), abs=1e-9)


@FAST
@given(st.lists(FINITE, min_size=1, max_size=50))
def test_wrap_pi_array_matches_scalar(angles: list[float]) -> None:
    array = np.array(angles).reshape(-1, 1)
    wrapped = wrap_pi_array(array)
    assert wrapped.shape == array.shape
    assert np.all((wrapped >= -math.pi) & (wrapped < math.pi))
    np.testing.assert_array_equal(wrapped.ravel(), [wrap_pi(a) for a in angles])


@pytest.mark.parametrize(
    ("yaw_rad", "heading_deg"),
    [(0.0, 0.0), (-1e-20, 0.0), (math.pi / 2.0, 90.0), (-math.pi / 2.0, 270.0), (math.pi, 180.0),
     (-math.pi, 180.0), (2.0 * math.pi, 0.0), (5.0 * math.pi / 2.0, 90.0), (math.radians(-45.0), 315.0)],
)
def test_heading_deg_values(yaw_rad: float, heading_deg: float) -> None:
    assert float(heading_deg_from_yaw_rad(yaw_rad)) == pytest.approx(heading_deg, abs=1e-9)


@FAST
@given(st.floats(-1e300, 1e300, allow_nan=False))
def test_heading_deg_in_range(yaw_rad: float) -> None:
    heading = float(heading_deg_from_yaw_rad(yaw_rad))
    assert 0.0 <= heading < 360.0


@FAST
@given(MODERATE)
def test_heading_deg_is_the_same_direction(yaw_rad: float) -> None:
    heading = math.radians(float(heading_deg_from_yaw_rad(yaw_rad)))
    assert math.cos(heading) == pytest.approx(math.cos(yaw_rad), abs=1e-8)
    assert math.sin(heading) == pytest.approx(math.sin(yaw_rad), abs=1e-8)


def test_heading_deg_vectorised_shape() -> None:
    yaw = np.array([[0.0, -1e-20], [math.pi / 2.0, -math.pi / 2.0]])
    np.testing.assert_allclose(heading_deg_from_yaw_rad(yaw), [[0.0, 0.0], [90.0, 270.0]], atol=1e-12)


def test_heading_deg_for_the_largest_finite_yaw() -> None:
    heading = float(heading_deg_from_yaw_rad(1e308))
    assert 0.0 <= heading < 360.0

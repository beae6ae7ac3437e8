"""Angle conventions: radians inside code, heading clockwise from north (NED).

Degrees exist only at the JSON/UI edge (``missions/``); these helpers are the only conversions the
planner needs.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.jit import jit

__all__ = ["wrap_pi", "wrap_pi_array", "heading_deg_from_yaw_rad"]

_TWO_PI = 2.0 * math.pi


@jit
def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi).

    An angle at most one turn outside the range (every caller in the step loop: a sum or difference
    of two wrapped angles) is wrapped by one addition or subtraction of 2 pi, which gives the same
    number as Python's remainder does (the subtraction is exact there, the addition is the one the
    remainder makes); others take the remainder (a library call, 1 % of the canal batch's time).
    """
    shifted = angle_rad + math.pi
    if 0.0 <= shifted < _TWO_PI:
        wrapped = shifted
    elif _TWO_PI <= shifted < 2.0 * _TWO_PI:
        wrapped = shifted - _TWO_PI
    elif -_TWO_PI < shifted < 0.0:
        wrapped = shifted + _TWO_PI
    else:
        wrapped = shifted % _TWO_PI
    if wrapped >= _TWO_PI:  # -1e-20 % 2pi == 2pi in floating point
        wrapped -= _TWO_PI
    return wrapped - math.pi


def wrap_pi_array(angle_rad: ArrayLike) -> NDArray[np.float64]:
    """Vectorised :func:`wrap_pi`; any shape in, same shape out."""
    wrapped = np.mod(np.asarray(angle_rad, dtype=np.float64) + math.pi, _TWO_PI)
    wrapped = np.where(wrapped >= _TWO_PI, wrapped - _TWO_PI, wrapped)
    return wrapped - math.pi


def heading_deg_from_yaw_rad(yaw_rad: ArrayLike) -> NDArray[np.float64]:
    """Heading in degrees clockwise from north, in [0, 360) (never 360 itself)."""
    wrapped = np.mod(np.asarray(yaw_rad, dtype=np.float64), _TWO_PI)  # wrap first: no overflow
    heading = np.degrees(wrapped)
    return np.where(heading >= 360.0, 0.0, heading)

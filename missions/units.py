"""The one place that turns the mission's degrees into the planner's radians (SPEC 2).

Headings are degrees clockwise from north in [0, 360) in JSON; inside the planner a yaw is radians
in [-pi, pi), same zero and sense (NED).
"""

from __future__ import annotations

import math

__all__ = ["radians_from_degrees", "yaw_rad_from_heading_deg", "rate_rad_s_from_dps"]


def radians_from_degrees(angle_deg: float) -> float:
    """An angle span (beam width, sector, step) in radians."""
    return math.radians(angle_deg)


def rate_rad_s_from_dps(rate_dps: float) -> float:
    """A turn rate in rad/s from deg/s."""
    return math.radians(rate_dps)


def yaw_rad_from_heading_deg(heading_deg: float) -> float:
    """Yaw in [-pi, pi) from a heading in degrees clockwise from north (90 -> pi/2, 270 -> -pi/2)."""
    wrapped = (math.radians(heading_deg) + math.pi) % (2.0 * math.pi)
    if wrapped >= 2.0 * math.pi:  # -1e-20 % 2pi == 2pi in floating point
        wrapped -= 2.0 * math.pi
    return wrapped - math.pi

"""Mechanically scanned imaging sonar (Tritech SeaKing-like), SPEC 4.1.

One beam of ``horizontal_beam`` x ``vertical_beam`` steps by ``step`` per ping across a sector centred
on the bow (back and forth), or round and round when the sector is 360 degrees. A ping lasts at
least the two-way travel time ``2 R / c``; each gives the first return along the beam: the beam
width is sampled by ``rays_per_beam`` rays and the nearest hit wins, then Gaussian range noise is
added and a ping is lost with ``dropout_prob``. Pings are registered with the vehicle pose at ping
time. The vertical beam is wide (20 deg) and the world is 2-D, so it only documents the sensor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner.errors import PlannerError
from planner.jit import jit

__all__ = ["SonarParams", "SOUND_SPEED_MPS", "advance_head", "beam_offsets"]

SOUND_SPEED_MPS = 1500.0


@dataclass(frozen=True)
class SonarParams:
    """Sonar geometry and noise (SI, radians)."""

    range_m: float = 60.0
    horizontal_beam_rad: float = math.radians(3.0)
    vertical_beam_rad: float = math.radians(20.0)
    sector_rad: float = math.radians(180.0)
    step_rad: float = math.radians(1.8)
    range_noise_m: float = 0.1
    dropout_prob: float = 0.02
    rays_per_beam: int = 3
    min_ping_period_s: float = 0.0

    def __post_init__(self) -> None:
        if not self.range_m > 0.0:
            raise PlannerError("sonar.range_m must be > 0")
        if not 0.0 < self.sector_rad <= 2.0 * math.pi + 1e-9:
            raise PlannerError("sonar.sector must be in (0, 360] degrees")
        if not 0.0 < self.step_rad <= self.sector_rad:
            raise PlannerError("sonar.step must be in (0, sector]")
        if not 0.0 <= self.dropout_prob < 1.0:
            raise PlannerError("sonar.dropout_prob must be in [0, 1)")
        if self.range_noise_m < 0.0 or not self.horizontal_beam_rad > 0.0:
            raise PlannerError("sonar.range_noise_m must be >= 0 and the beam width > 0")
        if not 1 <= self.rays_per_beam <= 16:
            raise PlannerError("sonar.rays_per_beam must be in [1, 16]")

    @property
    def ping_period_s(self) -> float:
        """Time between pings: the two-way travel time to full range, or longer if asked."""
        return max(2.0 * self.range_m / SOUND_SPEED_MPS, self.min_ping_period_s)

    @property
    def full_circle(self) -> bool:
        return self.sector_rad >= 2.0 * math.pi - 1e-9

    @property
    def sweep_s(self) -> float:
        """The time the head takes to sweep the sector once (a turn, for a full circle)."""
        return self.sector_rad / self.step_rad * self.ping_period_s

    @property
    def revisit_s(self) -> float:
        """The longest time between two passes of the beam over one bearing: a turn of the circle,
        or a sector's sweep there and back (a bearing at its edge)."""
        return self.sweep_s if self.full_circle else 2.0 * self.sweep_s


@jit
def advance_head(angle_rad, direction, step_rad, half_sector_rad, full_circle):
    """Next head angle (relative to the bow) and sweep direction after one ping."""
    if full_circle:
        nxt = angle_rad + step_rad
        if nxt >= math.pi:
            nxt -= 2.0 * math.pi
        return nxt, direction
    nxt = angle_rad + direction * step_rad
    if nxt > half_sector_rad + 1e-12:
        return angle_rad - step_rad, -1.0
    if nxt < -half_sector_rad - 1e-12:
        return angle_rad + step_rad, 1.0
    return nxt, direction


@jit
def beam_offsets(beam_width_rad, rays_per_beam, out):
    """Fill ``out (rays,)`` with ray angles spanning the beam width, centred on the axis."""
    if rays_per_beam == 1:
        out[0] = 0.0
        return
    for k in range(rays_per_beam):
        out[k] = beam_width_rad * (k / (rays_per_beam - 1) - 0.5)

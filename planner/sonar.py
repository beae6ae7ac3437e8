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
from dataclasses import dataclass, field

from planner import config_layout as L
from planner import target_tracker as T
from planner.angles import wrap_pi
from planner.echo_model import EchoParams
from planner.errors import PlannerError
from planner.jit import jit
from planner.state import A_HEAD, A_HEAD_DIR

__all__ = ["SonarParams", "SOUND_SPEED_MPS", "advance_head", "advance_head_within", "target_scan_window",
           "SCAN_MARGIN_M", "SCAN_MIN_HALF_RAD", "SCAN_AUTO_SWEEP_S", "TARGET_SCANS", "beam_offsets",
           "steer_head"]

SOUND_SPEED_MPS = 1500.0


@dataclass(frozen=True)
class SonarParams:
    """Sonar geometry and noise (SI, radians). ``target_scan``: following a target, whether the head
    sweeps only the water between the bow and the target while a track is held
    (``target_scan_window``; the whole sector while searching, and without a target): ``"always"``,
    ``"never"``, or ``"auto"``, where a sweep of the sector takes longer than ``SCAN_AUTO_SWEEP_S``
    (``scans_target``). ``echo``: what an echo tells the planner (``planner.echo_model``)."""

    range_m: float = 60.0
    horizontal_beam_rad: float = math.radians(3.0)
    vertical_beam_rad: float = math.radians(20.0)
    sector_rad: float = math.radians(180.0)
    step_rad: float = math.radians(1.8)
    range_noise_m: float = 0.1
    dropout_prob: float = 0.02
    rays_per_beam: int = 3
    min_ping_period_s: float = 0.0
    target_scan: str = "auto"
    echo: EchoParams = field(default_factory=EchoParams)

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
        if self.target_scan not in TARGET_SCANS:
            raise PlannerError(f"sonar.target_scan must be one of {', '.join(TARGET_SCANS)}")

    @property
    def scans_target(self) -> bool:
        """Whether, following a target, the head sweeps only the bow and the tracked target."""
        if self.target_scan == "auto":
            return self.sweep_s > SCAN_AUTO_SWEEP_S
        return self.target_scan == "always"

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


# ``target_scan = "auto"`` holds the sweep to the target where a sweep of the sector takes longer than
# this: a target turning at 5 deg/s at 1.5 m/s (0.13 m/s^2 off the straight line) runs 0.5 a t^2 = 1 m
# (the band's margin below the follow distance) wide of a constant-velocity estimate in 3.9 s. A
# faster sweep keeps the whole sector in view for the collision guard: the shipped target mission's
# 120 degrees at 30 m take 2.7 s, the defaults' 180 degrees at 60 m 8 s.
SCAN_AUTO_SWEEP_S = 3.9
TARGET_SCANS = ("auto", "always", "never")
# the scan window beyond the target: what the target and the estimate can move in one pass across
# it (seconds at 0.04-0.08 s a ping), and at least this far either side of the bow
SCAN_MARGIN_M = 3.0
SCAN_MIN_HALF_RAD = math.radians(10.0)


@jit
def target_scan_window(bearing_rad, range_m, extent_m):
    """``(centre_rad, half_width_rad)`` relative to the bow of the window the head sweeps while a
    target is tracked ``bearing_rad`` off the bow at ``range_m``: the target's angular half-width
    for ``extent_m`` (its radius, the estimate's uncertainty radius and ``SCAN_MARGIN_M``), and the
    bow, at least ``SCAN_MIN_HALF_RAD`` either side (the water the vehicle is about to enter).

    A mechanically scanned sonar revisits a bearing once per sweep: the default 180-degree sector
    at 60 m takes 8 s each way, and a target 1.5 m/s fast moves 12 m between fixes; the window of a
    target 8.5 m off (60-70 degrees) is crossed in 2-3 s (docs/RESULTS.md section 3, scanning the
    target).
    """
    half_target = math.atan2(extent_m, max(range_m, 1e-6))
    lo = min(bearing_rad - half_target, -SCAN_MIN_HALF_RAD)
    hi = max(bearing_rad + half_target, SCAN_MIN_HALF_RAD)
    return 0.5 * (lo + hi), min(0.5 * (hi - lo), math.pi)


@jit
def advance_head_within(angle_rad, direction, step_rad, half_sector_rad, full_circle, centre_rad,
                        half_width_rad):
    """``advance_head`` with the sweep held to ``centre_rad +- half_width_rad`` (relative to the bow;
    a sector sonar's within its sector): from outside the window the head steps towards it the
    shorter way round, inside it sweeps to and fro across it, one ``step_rad`` a ping."""
    rel = wrap_pi(angle_rad - centre_rad)
    if rel > half_width_rad + 1e-12:
        direction = -1.0
    elif rel < -half_width_rad - 1e-12:
        direction = 1.0
    else:
        nxt_rel = rel + direction * step_rad
        if nxt_rel > half_width_rad + 1e-12:
            direction = -1.0
        elif nxt_rel < -half_width_rad - 1e-12:
            direction = 1.0
    nxt = angle_rad + direction * step_rad
    if full_circle:
        return wrap_pi(nxt), direction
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


@jit
def _watched_track(cfg, trk, s_n, s_e):
    """Where in the tracker row ``trk`` the track starts that the head is held on, or -1: the
    followed track; without one, under unlabelled echoes, the candidate track nearest the sensor
    at ``(s_n, s_e)`` (a contact the sonar has seen and not yet confirmed: track-while-scan looks
    again at once, and a sweep's passes confirm a mover, or show a wall, in seconds, not in the
    three sweeps the whole sector takes)."""
    if cfg[L.C_SCAN_TARGET] < 0.5:
        return -1
    if trk[T.T_STATUS] == T.STATUS_TRACKING:
        return 0
    if cfg[L.C_ECHO_MODEL] < 0.5:
        return -1
    best = -1
    best_m = math.inf
    for c in range(T.N_CANDIDATES):
        start = T.CANDIDATES + c * T.TRACK_SLOT
        if trk[start + T.T_STATUS] == T.STATUS_TRACKING:
            d = math.hypot(trk[start + T.T_N] - s_n, trk[start + T.T_E] - s_e)
            if d < best_m:
                best, best_m = start, d
    return best


@jit
def steer_head(cfg, loop, trk, s_n, s_e, s_yaw, head_rad):
    """Step the head after a ping at pose ``(s_n, s_e, s_yaw)`` with the head at ``head_rad``:
    across the sector (``advance_head``), or, following a tracked target where ``cfg`` asks for it,
    across only the water between the bow and the target (``target_scan_window``; a candidate's,
    ``_watched_track``) unless that lies outside a sector sonar's sector. Writes ``loop[A_HEAD]``
    and ``loop[A_HEAD_DIR]``."""
    focus = False
    centre = 0.0
    half = 0.0
    watched = _watched_track(cfg, trk, s_n, s_e)
    if watched >= 0:
        track = trk[watched : watched + T.TRACK_SLOT]
        rel_n = track[T.T_N] - s_n
        rel_e = track[T.T_E] - s_e
        extent = cfg[L.C_TARGET_RADIUS] + T.uncertainty_radius(track) + SCAN_MARGIN_M
        bearing = wrap_pi(math.atan2(rel_e, rel_n) - s_yaw)
        centre, half = target_scan_window(bearing, math.hypot(rel_n, rel_e), extent)
        focus = cfg[L.C_FULL_CIRCLE] > 0.5 or abs(centre) - half < cfg[L.C_HALF_SECTOR]
    if focus:
        loop[A_HEAD], loop[A_HEAD_DIR] = advance_head_within(head_rad, loop[A_HEAD_DIR], cfg[L.C_HEAD_STEP],
                                                             cfg[L.C_HALF_SECTOR], cfg[L.C_FULL_CIRCLE] > 0.5,
                                                             centre, half)
    else:
        loop[A_HEAD], loop[A_HEAD_DIR] = advance_head(head_rad, loop[A_HEAD_DIR], cfg[L.C_HEAD_STEP],
                                                      cfg[L.C_HALF_SECTOR], cfg[L.C_FULL_CIRCLE] > 0.5)

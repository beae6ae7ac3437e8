"""Sense without labels: what an echo's intensity says, and the false returns a real sonar sees.

With ``EchoParams.model = "labelled"`` the simulated sonar reports the nearest hit and tells the
planner whether it came from the target (the simulator's truth): the idealised sensor the planner was
first written for, kept for comparison. ``"unlabelled"``, the default, reports what a mechanically
scanned imaging sonar's software has (Tritech SeaKing, Blue Robotics Ping360): per ping the
strongest echo above the detection threshold, its range and its intensity, and nothing else. The
planner must tell the target from walls, obstacles and false returns itself (``planner.association``).

The intensity is the sonar equation's echo excess (Urick, *Principles of Underwater Sound*, ch. 2):

    EE = FOM + TS - 2 TL(R),    TL(R) = 20 log10(R / 1 m) + alpha R,

with ``FOM = SL - NL + DI - DT`` the sonar's figure of merit and ``TS`` the target strength of what
was hit (wall, obstacle, target), plus Rayleigh fading: the echo's power is exponentially distributed
about its mean, so its level in dB is the mean's plus ``10 log10(E)``, ``E ~ Exp(1)`` (standard
deviation 5.57 dB, mean -2.51 dB). An echo is detected when ``EE > 0``: the detection probability at
a mean excess ``m`` dB is ``exp(-10^(-m / 10))``.

False returns, each with its own draws per ping:

- clutter (biologics, bubbles, the sea's volume reverberation): with ``clutter_prob`` per ping, an
  echo at a uniform range within the sonar's, its excess ``clutter_mean_db + 10 log10(E)``;
- surface multipath off walls: with ``multipath_prob``, a wall echo also arrives by the path
  bounced off the sea surface, at the apparent range ``(R + sqrt(R^2 + (2 d)^2)) / 2`` (``d`` the
  sonar's depth), ``multipath_loss_db`` weaker and with its own fading: a ghost behind the wall,
  reported when it is the stronger of the two. Its mean is ``D = loss + 40 log10(R' / R) + 2
  alpha (R' - R)`` below the direct echo's, and of two Rayleigh-faded echoes the weaker in the
  mean wins with probability ``1 / (1 + 10^(D / 10))``: near a wall (4 m off at 5 m depth, D 18
  dB) almost never, far off (40 m, D 6.3 dB) a fifth of the time, when the ghost lies 0.6 m behind.

The strongest detected echo of the ping is reported. Defaults, with where they come from:

- ``absorption_db_per_m`` 0.2: seawater at 675-750 kHz (SeaKing 675 kHz, Ping360 750 kHz),
  Francois & Garrison (1982), about 0.15-0.25 dB/m at 10-15 deg C, 35 psu.
- ``figure_of_merit_db`` 110: a wall (TS -10 dB) has a mean excess of 0 dB at about 67 m, just
  beyond the defaults' 60 m range (such sonars see a quay wall to 50-100 m); a target of -15 dB
  at 30 m has 24 dB.
- target strengths (Urick, ch. 9; Au & Hastings, *Principles of Marine Bioacoustics*): a diver or a
  small AUV -20 to -10 dB at high frequency (``TargetTrack.strength_db`` -15), a boat hull or moored
  pontoon 0 to +10 dB (``obstacle_strength_db`` 0), a rough wall seen obliquely about -10 dB per
  beam footprint (``wall_strength_db``).
- ``clutter_prob`` 0.02 and ``clutter_mean_db`` 3: a false echo every couple of seconds at 25 pings
  per second, rarely much above the threshold.
- ``multipath_prob`` 0.05, ``multipath_loss_db`` 6: a calm surface reflects nearly all (loss a few
  dB) and the longer path spreads the rest; the bounce reaches the wall's insonified patch on one
  ping in twenty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner import config_layout as L
from planner.errors import PlannerError
from planner.jit import jit

__all__ = [
    "EchoParams",
    "ECHO_MODELS",
    "ECHO_LABELLED",
    "ECHO_UNLABELLED",
    "ECHO_DRAWS",
    "HIT_NONE",
    "HIT_WALL",
    "HIT_OBSTACLE",
    "HIT_TARGET",
    "HIT_CLUTTER",
    "HIT_MULTIPATH",
    "RAYLEIGH_MEAN_DB",
    "RAYLEIGH_STD_DB",
    "mean_excess_db",
    "fading_db",
    "strength_of",
    "multipath_range_m",
    "strongest_echo",
    "target_strength_from_echo",
    "free_reach_m",
    "FREE_DETECTION_PROB",
]

ECHO_MODELS = ("labelled", "unlabelled")
ECHO_LABELLED, ECHO_UNLABELLED = 0.0, 1.0  # cfg[C_ECHO_MODEL]
# what a ray hit (the simulator's truth: only the metrics and the truth layer read it)
HIT_NONE, HIT_WALL, HIT_OBSTACLE, HIT_TARGET, HIT_CLUTTER, HIT_MULTIPATH = 0, 1, 2, 3, 4, 5
# uniform draws per ping: fading of the direct echo, clutter (occurs, range, fading), multipath
# (occurs, fading)
ECHO_DRAWS = 6
D_FADE, D_CLUTTER, D_CLUTTER_RANGE, D_CLUTTER_FADE, D_MULTIPATH, D_MULTIPATH_FADE = range(ECHO_DRAWS)
# 10 log10(E), E ~ Exp(1): mean -10 gamma / ln 10, standard deviation 10 pi / (sqrt 6 ln 10)
RAYLEIGH_MEAN_DB = -10.0 * 0.5772156649015329 / math.log(10.0)
RAYLEIGH_STD_DB = 10.0 * math.pi / (math.sqrt(6.0) * math.log(10.0))
# a ping without an echo reads the water as free only as far as a wall's mean echo reaches the
# detection threshold (free_reach_m): detected there with probability exp(-1)
FREE_DETECTION_PROB = math.exp(-1.0)


@dataclass(frozen=True)
class EchoParams:
    """The sonar's echoes (SI, dB; module docstring): ``model`` ``"unlabelled"`` (range and intensity
    only: what a real sonar gives, the default) or ``"labelled"`` (the simulator says which echo is
    the target's: the idealised sensor, kept for comparison)."""

    model: str = "unlabelled"
    figure_of_merit_db: float = 110.0
    absorption_db_per_m: float = 0.2
    wall_strength_db: float = -10.0
    obstacle_strength_db: float = 0.0
    clutter_prob: float = 0.02
    clutter_mean_db: float = 3.0
    multipath_prob: float = 0.05
    multipath_loss_db: float = 6.0

    def __post_init__(self) -> None:
        if self.model not in ECHO_MODELS:
            raise PlannerError(f"sonar.returns.model must be one of {', '.join(ECHO_MODELS)}")
        if not 0.0 <= self.clutter_prob < 1.0 or not 0.0 <= self.multipath_prob < 1.0:
            raise PlannerError("sonar.returns: clutter_prob and multipath_prob must be in [0, 1)")
        if self.absorption_db_per_m < 0.0 or self.multipath_loss_db < 0.0:
            raise PlannerError("sonar.returns: absorption and multipath loss must be >= 0")

    @property
    def unlabelled(self) -> bool:
        return self.model == "unlabelled"


@jit
def mean_excess_db(cfg, strength_db, range_m):
    """The mean echo excess (dB) of an object of target strength ``strength_db`` at ``range_m``."""
    r = max(range_m, 1.0)
    return cfg[L.C_ECHO_FOM] + strength_db - 40.0 * math.log10(r) - 2.0 * cfg[L.C_ECHO_ABSORB] * r


@jit
def fading_db(uniform_value):
    """Rayleigh fading of one echo in dB, ``10 log10(E)``, from a uniform draw in [0, 1)."""
    return 10.0 * math.log10(max(-math.log1p(-uniform_value), 1e-300))


@jit
def strength_of(cfg, hit_kind):
    """The target strength (dB) of what a ray hit."""
    if hit_kind == HIT_WALL:
        return cfg[L.C_ECHO_TS_WALL]
    if hit_kind == HIT_TARGET:
        return cfg[L.C_ECHO_TS_TARGET]
    return cfg[L.C_ECHO_TS_OBSTACLE]


@jit
def multipath_range_m(range_m, depth_m):
    """The apparent range of a wall echo at ``range_m`` that went by the sea surface (sonar at
    ``depth_m``): half the direct path plus the bounced one."""
    return 0.5 * (range_m + math.sqrt(range_m * range_m + 4.0 * depth_m * depth_m))


@jit
def strongest_echo(cfg, best_m, hit_kind, draws):
    """The echo the sonar reports of a ping whose nearest hit is ``best_m`` (inf: none) on
    ``hit_kind``, with the ping's ``ECHO_DRAWS`` uniform ``draws``: ``(range (inf: none), excess dB,
    what it came from)``."""
    max_range = cfg[L.C_SONAR_RANGE]
    range_m = math.inf
    excess = 0.0
    kind = HIT_NONE
    if best_m < math.inf:
        level = mean_excess_db(cfg, strength_of(cfg, hit_kind), best_m) + fading_db(draws[D_FADE])
        if level > 0.0 and best_m <= max_range:
            range_m, excess, kind = best_m, level, hit_kind
        if hit_kind == HIT_WALL and draws[D_MULTIPATH] < cfg[L.C_ECHO_MULTIPATH]:
            ghost_m = multipath_range_m(best_m, cfg[L.C_ECHO_DEPTH])
            level = mean_excess_db(cfg, cfg[L.C_ECHO_TS_WALL], ghost_m) - cfg[L.C_ECHO_MP_LOSS]
            level += fading_db(draws[D_MULTIPATH_FADE])
            if level > 0.0 and level > excess and ghost_m <= max_range:
                range_m, excess, kind = ghost_m, level, HIT_MULTIPATH
    if draws[D_CLUTTER] < cfg[L.C_ECHO_CLUTTER]:
        level = cfg[L.C_ECHO_CLUTTER_DB] + fading_db(draws[D_CLUTTER_FADE])
        if level > 0.0 and level > excess:
            range_m, excess, kind = draws[D_CLUTTER_RANGE] * max_range, level, HIT_CLUTTER
    return range_m, excess, kind


@jit
def target_strength_from_echo(cfg, excess_db, range_m):
    """The target strength (dB) the vehicle reads off an echo: its excess with the sonar equation's
    losses, which it knows, added back (the fading's mean stays in it, alike for every object)."""
    r = max(range_m, 1.0)
    return excess_db - cfg[L.C_ECHO_FOM] + 40.0 * math.log10(r) + 2.0 * cfg[L.C_ECHO_ABSORB] * r



def free_reach_m(echo: EchoParams, sonar_range_m: float) -> float:
    """How far a ping without an echo says the water is free (m): the range within which a wall
    (``wall_strength_db``) is detected with ``FREE_DETECTION_PROB`` or more, at most the sonar's:
    where its mean echo meets the threshold (67 m at the defaults, beyond the default 60 m range).
    Beyond it no echo is no evidence: a 100 m sonar otherwise cleared the banks 70-100 m off on
    every sweep that missed them, and the vehicle rounded a false end into water it believed seen.
    (Stopped at 53 m, where a wall is detected 9 times in 10, the default sonar saw too little
    water to turn into on the S-bends of the generality suite.)
    Detection at mean excess ``m`` is ``exp(-10^(-m/10))``, so the mean excess needed is
    ``-10 log10(-ln p)``; the mean excess falls with range, found by bisection."""
    needed_db = -10.0 * math.log10(-math.log(FREE_DETECTION_PROB))

    def excess_db(range_m: float) -> float:
        r = max(range_m, 1.0)
        loss_db = 40.0 * math.log10(r) + 2.0 * echo.absorption_db_per_m * r
        return echo.figure_of_merit_db + echo.wall_strength_db - loss_db

    if excess_db(sonar_range_m) >= needed_db:
        return sonar_range_m
    if excess_db(1.0) < needed_db:
        return 1.0
    low, high = 1.0, sonar_range_m
    for _ in range(60):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if excess_db(mid) >= needed_db else (low, mid)
    return low

"""How the vehicle knows where it is (``navigation``): dead reckoning from a DVL and an AHRS, with
optional position fixes, and a filtered current estimate; or ``ideal`` (the truth).

Units in JSON: m/s, degrees, seconds, metres. Defaults are of a 600 kHz-class DVL and a MEMS AHRS
as their makers' datasheets give them (values rounded; per step of the simulation, 5 Hz by default):

- DVL bottom track (Teledyne RDI Pathfinder / Nortek DVL1000 class): long-term accuracy about
  +/- 0.2-0.4 % of speed +/- 0.1-0.2 cm/s; single-ping noise of about 1 cm/s at 1.5 m/s. Hence
  ``velocity_noise_mps`` 0.01 per sample, ``scale_error_sigma`` 0.002 (an episode's scale error is
  drawn with this standard deviation), ``dropout_prob`` 0.01 (lost bottom lock per sample; the last
  velocity is held), ``water_track_noise_mps`` 0.02 (water track is noisier than bottom track).
  The four beams lean 30 degrees from the vertical (a Janus array), so at ``altitude_m`` (3 m: a
  small AUV working near structures) they meet the bottom 1.7 m out; nearer a wall than that a beam
  strikes the wall and bottom lock is lost with ``near_wall_dropout_prob`` (0.5) per sample.
- AHRS heading (Xsens MTi-600 / SBG Ellipse class, magnetic heading): about 0.5-1 deg RMS, nearly all
  of it an error that varies slowly (magnetic disturbance, gyro bias), not noise from one sample to
  the next: the MTi-600's gyro noise density, 0.007 deg/s/sqrt(Hz), integrates to a few thousandths of
  a degree over a 0.2 s sample. Hence ``heading_bias_sigma_deg`` 0.5 (an episode's error, held) and
  ``heading_noise_deg`` 0.05 per sample (ten times the gyro's share, for the magnetometer's fusion).
  A fibre-optic gyrocompass (e.g. iXblue Octans, 0.1 deg sec(latitude)) is ``0.01`` / ``0.1``.
- Position fixes (USBL, e.g. Sonardyne Micro-Ranger 2: about 1 % of slant range, so a few metres at a
  few hundred metres): none by default (a canal or a quay has no USBL); ``fixes: {period_s,
  noise_m}`` resets the dead-reckoned position to a fix that often.
- The current estimate: bottom track minus water track, low-pass filtered with
  ``current_filter_time_constant_s`` (20 s): a gust is seen late and noisily.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field

from missions.types import FiniteFloat, MissionModel
from planner.navigation import NavigationParams

__all__ = ["Dvl", "Ahrs", "PositionFixes", "Navigation", "navigation_params"]


class Dvl(MissionModel):
    """Doppler velocity log: bottom track (velocity over ground) and water track (through the water)."""

    velocity_noise_mps: Annotated[FiniteFloat, Field(ge=0.0, le=1.0, description="per sample, m/s")] = 0.01
    scale_error_sigma: Annotated[FiniteFloat, Field(ge=0.0, le=0.1,
                                                    description="std of an episode's scale error")] = 0.002
    dropout_prob: Annotated[FiniteFloat, Field(ge=0.0, lt=1.0,
                                               description="lost bottom lock per sample")] = 0.01
    water_track_noise_mps: Annotated[FiniteFloat, Field(ge=0.0, le=1.0, description="per sample, m/s")] = 0.02
    altitude_m: Annotated[FiniteFloat, Field(
        ge=0.0, le=200.0,
        description="height held above the bottom, m; the beams meet it altitude tan 30 deg out")] = 3.0
    near_wall_dropout_prob: Annotated[FiniteFloat, Field(
        ge=0.0, lt=1.0, description="lost bottom lock per sample with a wall within the beams' reach")] = 0.5


class Ahrs(MissionModel):
    """Attitude and heading reference: the heading the vehicle steers and dead-reckons by."""

    heading_noise_deg: Annotated[FiniteFloat, Field(ge=0.0, le=20.0, description="per sample, deg")] = 0.05
    heading_bias_sigma_deg: Annotated[FiniteFloat, Field(ge=0.0, le=20.0,
                                                         description="std of an episode's bias, deg")] = 0.5


class PositionFixes(MissionModel):
    """USBL-like fixes that reset the dead-reckoned position."""

    period_s: Annotated[FiniteFloat, Field(gt=0.0, le=100_000.0)] = 30.0
    noise_m: Annotated[FiniteFloat, Field(ge=0.0, le=1000.0)] = 2.0


class Navigation(MissionModel):
    """``dead_reckoning`` (the default: the planner reads only what the DVL and AHRS tell it) or
    ``ideal`` (the true pose and current, for comparison; docs/navigation.md)."""

    model: Literal["ideal", "dead_reckoning"] = "dead_reckoning"
    dvl: Dvl = Dvl()
    ahrs: Ahrs = Ahrs()
    fixes: PositionFixes | None = None
    current_filter_time_constant_s: Annotated[FiniteFloat, Field(gt=0.0, le=3600.0)] = 20.0


def navigation_params(navigation: Navigation) -> NavigationParams:
    """The planner's ``NavigationParams`` (SI, radians) of a mission's ``navigation``."""
    fixes = navigation.fixes
    return NavigationParams(
        model=navigation.model,
        dvl_noise_mps=navigation.dvl.velocity_noise_mps,
        dvl_scale_sigma=navigation.dvl.scale_error_sigma,
        dvl_dropout_prob=navigation.dvl.dropout_prob,
        dvl_altitude_m=navigation.dvl.altitude_m,
        dvl_near_wall_dropout_prob=navigation.dvl.near_wall_dropout_prob,
        water_track_noise_mps=navigation.dvl.water_track_noise_mps,
        ahrs_noise_rad=math.radians(navigation.ahrs.heading_noise_deg),
        ahrs_bias_sigma_rad=math.radians(navigation.ahrs.heading_bias_sigma_deg),
        fix_period_s=fixes.period_s if fixes is not None else 0.0,
        fix_noise_m=fixes.noise_m if fixes is not None else 0.0,
        current_filter_tau_s=navigation.current_filter_time_constant_s,
    )

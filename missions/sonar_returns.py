"""What the sonar's echoes tell the planner (``sonar.returns``): ``unlabelled`` (range and intensity
only, with clutter and surface multipath, as a real mechanically scanned sonar reports them) or
``labelled`` (the simulator says which echo is the target's: the idealised sensor, for comparison).

Units: dB, dB/m. The defaults and their sources are ``planner.echo_model``'s: seawater absorption at
675-750 kHz (Tritech SeaKing, Blue Robotics Ping360; Francois & Garrison 1982), target strengths of
the order Urick's *Principles of Underwater Sound* gives (a diver or small AUV -20 to -10 dB, a boat
hull 0 to +10 dB), Rayleigh fading of every echo.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from missions.types import FiniteFloat, MissionModel
from planner.echo_model import EchoParams

__all__ = ["SonarReturns", "echo_params"]

_DEFAULTS = EchoParams()


class SonarReturns(MissionModel):
    """The echo model (``planner.echo_model``). ``model`` ``unlabelled``: the planner finds the
    target among its echoes itself; ``labelled``: the simulator tells it which echo is the target's.
    ``unlabelled`` is the default: what a real sonar gives (docs/sonar_returns.md)."""

    model: Literal["labelled", "unlabelled"] = "unlabelled"
    figure_of_merit_db: Annotated[
        FiniteFloat,
        Field(
            ge=0.0, le=300.0, description="source level - noise level + directivity - detection threshold, dB"
        ),
    ] = _DEFAULTS.figure_of_merit_db
    absorption_db_per_m: Annotated[FiniteFloat, Field(ge=0.0, le=10.0, description="dB/m")] = (
        _DEFAULTS.absorption_db_per_m
    )
    wall_strength_db: Annotated[FiniteFloat, Field(ge=-100.0, le=100.0, description="dB")] = (
        _DEFAULTS.wall_strength_db
    )
    obstacle_strength_db: Annotated[FiniteFloat, Field(ge=-100.0, le=100.0, description="dB")] = (
        _DEFAULTS.obstacle_strength_db
    )
    clutter_prob: Annotated[FiniteFloat, Field(ge=0.0, lt=1.0, description="a false echo per ping")] = (
        _DEFAULTS.clutter_prob
    )
    clutter_mean_db: Annotated[
        FiniteFloat, Field(ge=-50.0, le=100.0, description="clutter's mean excess, dB")
    ] = _DEFAULTS.clutter_mean_db
    multipath_prob: Annotated[
        FiniteFloat, Field(ge=0.0, lt=1.0, description="a wall echo arrives by the sea surface instead")
    ] = _DEFAULTS.multipath_prob
    multipath_loss_db: Annotated[FiniteFloat, Field(ge=0.0, le=100.0, description="dB")] = (
        _DEFAULTS.multipath_loss_db
    )


def echo_params(returns: SonarReturns) -> EchoParams:
    """The planner's ``EchoParams`` of a mission's ``sonar.returns``."""
    return EchoParams(
        model=returns.model,
        figure_of_merit_db=returns.figure_of_merit_db,
        absorption_db_per_m=returns.absorption_db_per_m,
        wall_strength_db=returns.wall_strength_db,
        obstacle_strength_db=returns.obstacle_strength_db,
        clutter_prob=returns.clutter_prob,
        clutter_mean_db=returns.clutter_mean_db,
        multipath_prob=returns.multipath_prob,
        multipath_loss_db=returns.multipath_loss_db,
    )

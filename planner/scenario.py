"""Everything one simulated mission needs, in SI units and radians: the planner-side mirror of an
``auv-mission/1`` document (``missions.compile`` builds it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from planner.collision_guard import GuardParams
from planner.current import CurrentField
from planner.errors import PlannerError
from planner.fuzzy import FuzzyParams, FuzzyRules
from planner.kinds import PLANNER_KINDS
from planner.navigation import NavigationParams
from planner.potential_field import ApfParams
from planner.sonar import SonarParams
from planner.tasks import Task
from planner.vehicle import StartState, VehicleParams
from planner.world import World

__all__ = ["GridParams", "Route", "LosParams", "TrackerParams", "QLearningParams", "PlannerConfig",
           "SimParams", "Scenario", "PLANNER_KINDS", "MAX_STEPS", "MAX_GRID_CELLS", "ECHO_BEARINGS"]

MAX_STEPS = 200_000
MAX_GRID_CELLS = 4_000_000


@dataclass(frozen=True)
class GridParams:
    """Evidential occupancy grid (eqs 1-4) and Murphy's inverse sonar model.

    ``max_occupied`` scales region I evidence (Murphy's Max_occ). ``discount`` is Shafer's
    discounting of a cell's old evidence each time a ping updates it (0 = pure Dempster), so that
    evidence of a moved obstacle can be overturned. ``margin_m`` pads the mission's bounding box.
    """

    cell_m: float = 1.0
    max_occupied: float = 0.98
    discount: float = 0.02
    margin_m: float = 30.0
    occupied_belief: float = 0.4

    def __post_init__(self) -> None:
        if not 0.05 <= self.cell_m <= 50.0:
            raise PlannerError("grid.cell_m must be in [0.05, 50]")
        if not 0.0 < self.max_occupied < 1.0 or not 0.0 <= self.discount < 1.0:
            raise PlannerError("grid.max_occupied must be in (0, 1) and discount in [0, 1)")


@dataclass(frozen=True, eq=False)
class Route:
    """Waypoints ``(W, 2)`` [north, east] to visit in order; the last one is the goal."""

    waypoints_m: NDArray[np.float64]
    goal_tolerance_m: float = 5.0

    def __post_init__(self) -> None:
        wp = np.ascontiguousarray(self.waypoints_m, dtype=np.float64).reshape(-1, 2)
        if wp.shape[0] < 1:
            raise PlannerError("route needs at least one waypoint")
        if not self.goal_tolerance_m > 0.0:
            raise PlannerError("route.goal_tolerance_m must be > 0")
        object.__setattr__(self, "waypoints_m", wp)

    @property
    def goal_m(self) -> NDArray[np.float64]:
        return self.waypoints_m[-1]


@dataclass(frozen=True)
class LosParams:
    """(Integral) line-of-sight guidance (Fossen; Borhaug, Pavlov & Pettersen 2008).

    ``chi_d = pi_p - atan((y_e + sigma y_int) / Delta)`` with
    ``d y_int / dt = Delta y_e / ((y_e + sigma y_int)^2 + Delta^2)``.
    """

    lookahead_m: float = 8.0
    integral_gain: float = 0.2
    integral_limit_m: float = 3.0
    # wall following: the integral shifts the carrot on the wall's offset line for every planner
    # (fuzzy, APF, carrot), not only LOS: it cancels the steady offset a sonar's nearest-echo
    # ranging and the wall's curvature leave (docs/experiments.md, "The integral on the wall")
    every_planner_on_wall: bool = True

    def __post_init__(self) -> None:
        if not self.lookahead_m > 0.0 or self.integral_gain < 0.0 or self.integral_limit_m < 0.0:
            raise PlannerError("los lookahead_m must be > 0, integral_gain and limit >= 0")


@dataclass(frozen=True)
class TrackerParams:
    """Constant-velocity Kalman filter of the target and its uncertainty radius (eqs 7-8).

    ``accel_noise_mps2`` is the white-acceleration spectral density's square root,
    ``timeout_s`` the time without contact after which the track counts as lost; None (the
    default) means ``DEFAULT_TIMEOUT_S`` or ``LOST_AFTER_REVISITS`` of the sonar's longest gap
    between passes over a bearing, whichever is longer (``timeout_for``): a slow scan (a long
    range, a wide sector, a fine step) must not lose a target it has not had the time to see again.
    """

    DEFAULT_TIMEOUT_S = 12.0
    LOST_AFTER_REVISITS = 1.5

    accel_noise_mps2: float = 0.15
    measurement_noise_m: float = 0.5
    timeout_s: float | None = None
    reference_radius_m: float = 5.0
    gate_m: float = 12.0
    # Theta_Ur from the filter's spread ("kalman") or from eqs 7-8 as printed, whose X ~ N(0, sigma)
    uncertainty_form: str = "kalman"
    uncertainty_sigma_m: float = 0.02

    def __post_init__(self) -> None:
        timeout_s = self.DEFAULT_TIMEOUT_S if self.timeout_s is None else self.timeout_s
        if min(self.accel_noise_mps2, self.measurement_noise_m, timeout_s,
               self.reference_radius_m, self.gate_m) <= 0.0:
            raise PlannerError("tracker parameters must be > 0")
        if self.uncertainty_form not in ("kalman", "as_printed") or not self.uncertainty_sigma_m >= 0.0:
            raise PlannerError("tracker uncertainty_form must be kalman or as_printed, its sigma >= 0")

    def timeout_for(self, sonar: SonarParams) -> float:
        """The time without contact after which a track scanned by ``sonar`` counts as lost."""
        if self.timeout_s is not None:
            return self.timeout_s
        return max(self.DEFAULT_TIMEOUT_S, self.LOST_AFTER_REVISITS * sonar.revisit_s)


@dataclass(frozen=True)
class QLearningParams:
    """Fuzzy Q-learning switches (eqs 21-25); off unless enabled."""

    enabled: bool = False
    alpha: float = 0.1
    gamma: float = 0.9
    epsilon: float = 0.1
    learning_rate: float = 0.05


ECHO_BEARINGS = ("axis", "range_slope")


@dataclass(frozen=True)
class PlannerConfig:
    """Which planner flies and with what parameters."""

    kind: Literal["fixed_fuzzy", "pso_fuzzy", "aco_pso_fuzzy", "apf", "los", "carrot"] = "fixed_fuzzy"
    rules: FuzzyRules | None = None
    apf: ApfParams = field(default_factory=ApfParams)
    fuzzy: FuzzyParams = field(default_factory=FuzzyParams)
    los: LosParams = field(default_factory=LosParams)
    tracker: TrackerParams = field(default_factory=TrackerParams)
    q_learning: QLearningParams = field(default_factory=QLearningParams)
    guard: GuardParams = field(default_factory=GuardParams)
    # where an obstacle's echo is put: on the beam's axis, or on the edge of the beam towards which
    # the range falls from one ping to the next (planner.echoes.echo_point)
    echo_bearing: Literal["axis", "range_slope"] = "axis"
    # wall following: the wall ahead at a corner (the next wall to follow) repels as an obstacle does;
    # False leaves it to the corner carrot's arc while that is flown and clear
    # (planner.local_planner.sector_obstacles)
    wall_ahead_repels: bool = True
    # wall following: what lies abaft the beam further off than the standoff repels as the rest does;
    # False leaves it out (the vehicle is leaving it behind; planner.local_planner.sector_obstacles)
    astern_repels: bool = True

    def __post_init__(self) -> None:
        if self.kind not in PLANNER_KINDS:
            raise PlannerError(f"planner.kind must be one of {', '.join(PLANNER_KINDS)}")
        if self.echo_bearing not in ECHO_BEARINGS:
            raise PlannerError(f"planner.echo_bearing must be one of {', '.join(ECHO_BEARINGS)}")

    @property
    def is_fuzzy(self) -> bool:
        return self.kind.endswith("_fuzzy")


@dataclass(frozen=True)
class SimParams:
    """Time step, horizon and the seed of the run's random streams."""

    dt_s: float = 0.2
    max_time_s: float = 1500.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not 0.005 <= self.dt_s <= 2.0:
            raise PlannerError("sim.dt_s must be in [0.005, 2]")
        if not self.max_time_s > 0.0 or self.n_steps > MAX_STEPS:
            raise PlannerError(f"sim.max_time_s / dt_s must give at most {MAX_STEPS} steps")

    @property
    def n_steps(self) -> int:
        return int(math.ceil(self.max_time_s / self.dt_s - 1e-9))


@dataclass(frozen=True, eq=False)
class Scenario:
    """One mission, ready to simulate."""

    world: World
    route: Route
    task: Task
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    start: StartState = field(default_factory=StartState)
    sonar: SonarParams = field(default_factory=SonarParams)
    grid: GridParams = field(default_factory=GridParams)
    current: CurrentField = field(default_factory=CurrentField.none)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    sim: SimParams = field(default_factory=SimParams)
    name: str = "mission"
    navigation: NavigationParams = field(default_factory=NavigationParams)

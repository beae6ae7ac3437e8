"""Multilayer artificial potential field (paper eqs 5, 6, 9, 10, 12).

Repulsion (eq 5, Khatib): each obstacle point ``P_o`` within ``d_max`` pushes with
``k_rep (1/d - 1/d_max) (P_a - P_o)/d``; eq 12's velocity-relative form scales it by
``(1 + xi v)``: we read eq 12 so that the force still vanishes continuously at ``d_max`` and reduces
to eq 5 at ``xi = 0`` (as printed, ``xi |v| / d - 1/d_max`` jumps at ``d_max``), and take ``v`` as
the speed of approach to the point, the component of ``|v_a - v_c|`` along the bow towards it (Ge &
Cui 2002): a wall alongside repels less than an obstacle dead ahead.
Obstacle points are the nearest occupied evidence per 30 degree sector around the vehicle (at most
12), so the force does not grow with how densely the sonar sampled a wall.

Attraction (eq 9) to the goal ``P_g`` (weight ``lambda``) and the target ``P_t`` (weight
``(1 - lambda) Theta_Ur``), switching layers at ``gamma_g`` / ``gamma_t`` (by default the outer edge
of the follow band, so the target pulls alike at any follow distance). Two forms, selectable:

- ``conventional`` (default; Choset et al. 2005): quadratic potential inside the layer radius
  (force ``k d``), conic outside (force ``k gamma``): continuous at the switch;
- ``as_printed``: force magnitude ``k d`` inside and ``k d^2`` outside, as eq 9 is printed (it jumps
  from ``k gamma`` to ``k gamma^2`` at the switch unless ``gamma = 1``).

Total force eq 10: ``f = f_rep + f_att``. The planners steer along its direction, so its magnitude
needs no saturation. Each repulsion also carries a tangential part (``k_tangent``, a rotational
field, Masoud 2007) towards the goal's side of the obstacle, against the local minimum of an
obstacle dead ahead (``k_tangent = 0`` is the plain field of eqs 5 and 10).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from planner.errors import PlannerError
from planner.jit import jit
from planner.tasks import TARGET_BAND_ABOVE_M

__all__ = ["ApfParams", "ATTRACTION_FORMS", "attraction_magnitude", "repulsion_magnitude",
           "repulsion_magnitude_as_printed"]

ATTRACTION_FORMS = {"conventional": 0, "as_printed": 1}


@dataclass(frozen=True)
class ApfParams:
    """Gains of the plain APF planner. ``k_rep`` is sized so that a point at 3 m pushes about as
    hard as the goal pulls from beyond ``gamma_goal_m`` (``k_att * gamma``). ``gamma_target_m``
    None: the target's layer radius is the outer edge of the follow band (``target_layer_m``)."""

    k_rep: float = 60.0
    k_att: float = 1.0
    d_max_m: float = 15.0
    lambda_goal: float = 0.5
    gamma_goal_m: float = 10.0
    gamma_target_m: float | None = None
    xi: float = 0.5
    attraction_form: Literal["conventional", "as_printed"] = "conventional"
    k_tangent: float = 1.0

    def __post_init__(self) -> None:
        if self.k_rep < 0.0 or self.k_att < 0.0 or self.xi < 0.0 or self.k_tangent < 0.0:
            raise PlannerError("apf gains k_rep, k_att, xi, k_tangent must be >= 0")
        if not self.d_max_m > 0.0 or not self.gamma_goal_m > 0.0 or not (
                self.gamma_target_m is None or self.gamma_target_m > 0.0):
            raise PlannerError("apf d_max_m, gamma_goal_m, gamma_target_m must be > 0")
        if not 0.0 <= self.lambda_goal <= 1.0:
            raise PlannerError("apf lambda_goal must be in [0, 1]")
        if self.attraction_form not in ATTRACTION_FORMS:
            raise PlannerError(f"apf attraction_form must be one of {sorted(ATTRACTION_FORMS)}")

    @property
    def attraction_code(self) -> int:
        return ATTRACTION_FORMS[self.attraction_form]

    def target_layer_m(self, follow_distance_m: float) -> float:
        """``gamma_t`` of eq 9 for a target followed at ``follow_distance_m``: ``gamma_target_m`` if
        set, else the outer edge of the follow band (10 m at the paper's 8.5 m), so that the
        target's pull has the same shape about the follow distance whatever it is (a fixed 10 m
        put a target followed at 15 m on the conic layer, where rules tuned at 8.5 m did worse)."""
        if self.gamma_target_m is not None:
            return self.gamma_target_m
        return follow_distance_m + TARGET_BAND_ABOVE_M


@jit
def attraction_magnitude(k_att, distance_m, gamma_m, form_code):
    """Magnitude of one attraction layer of eq 9 at ``distance_m`` from its point."""
    if form_code == 0:
        return k_att * (distance_m if distance_m <= gamma_m else gamma_m)
    return k_att * (distance_m if distance_m <= gamma_m else distance_m * distance_m)


@jit
def repulsion_magnitude(k_rep, distance_m, d_max_m, xi, relative_speed_mps):
    """Magnitude of eq 5 / eq 12 repulsion from one obstacle point (0 beyond ``d_max``)."""
    if distance_m >= d_max_m:
        return 0.0
    d = max(distance_m, 0.05)
    return k_rep * (1.0 + xi * relative_speed_mps) * (1.0 / d - 1.0 / d_max_m)


@jit
def repulsion_magnitude_as_printed(k_rep, distance_m, d_max_m, xi, water_speed_mps):
    """Eq 12's repulsion as printed: ``k_rep (xi |v_a - v_c| / d - 1/d_max)`` within ``d_max``, 0
    beyond (it jumps there, and pulls towards the point when ``xi |v_a - v_c| < d / d_max``)."""
    if distance_m >= d_max_m:
        return 0.0
    d = max(distance_m, 0.05)
    return k_rep * (xi * water_speed_mps / d - 1.0 / d_max_m)

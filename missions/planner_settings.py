"""Which planner flies a mission and with what parameters (``planner``).

Defaults are read from the planner's own ``*Params`` dataclasses, so each parameter is defined once.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, StrictBool, Tag, model_validator

from missions.errors import Loc, located_error
from missions.types import FiniteFloat, MissionModel, Name, Probability
from planner.collision_guard import GuardParams
from planner.fuzzy import CONSEQUENT_NAMES, N_CONSEQUENTS, N_INPUTS, N_RULES
from planner.potential_field import ApfParams
from planner.scenario import LosParams, QLearningParams

__all__ = ["InlineRules", "ApfSettings", "QLearningSettings", "LosSettings", "GuardSettings",
           "PlannerSettings", "PlannerKind", "RuleSetId"]

_APF = ApfParams()
_LOS = LosParams()
_QL = QLearningParams()
_GUARD = GuardParams()

PlannerKind = Literal["fixed_fuzzy", "pso_fuzzy", "aco_pso_fuzzy", "apf", "los", "carrot"]

RuleSetId = Annotated[str, Field(strict=True, min_length=1, max_length=200,
                                 description="id of a stored optimised rule set")]

Centre = Annotated[FiniteFloat, Field(ge=-10.0, le=10.0)]
Width = Annotated[FiniteFloat, Field(gt=0.0, le=1000.0)]
Gain = Annotated[FiniteFloat, Field(ge=0.0, le=1000.0)]


CentreRow = Annotated[list[Centre], Field(min_length=N_INPUTS, max_length=N_INPUTS)]
WidthRow = Annotated[list[Width], Field(min_length=N_INPUTS, max_length=N_INPUTS)]
GainRow = Annotated[list[Gain], Field(min_length=N_CONSEQUENTS, max_length=N_CONSEQUENTS)]


class InlineRules(MissionModel):
    """A Takagi-Sugeno rule base written out (see ``planner.fuzzy`` for the layout)."""

    name: Name = "inline"
    centres: Annotated[list[CentreRow], Field(min_length=N_RULES, max_length=N_RULES,
                                              description="membership centres [rule][input]")]
    widths: Annotated[list[WidthRow], Field(min_length=N_RULES, max_length=N_RULES,
                                            description="membership widths [rule][input]; > 50: don't care")]
    consequents: Annotated[list[GainRow], Field(
        min_length=N_RULES, max_length=N_RULES,
        description="consequents [rule][" + ", ".join(CONSEQUENT_NAMES) + "]")]

    @model_validator(mode="after")
    def _consequent_ranges(self) -> InlineRules:
        d_max, lam = CONSEQUENT_NAMES.index("d_max_m"), CONSEQUENT_NAMES.index("lambda")
        problems: list[tuple[Loc, str]] = []
        for p, row in enumerate(self.consequents):
            if row[d_max] <= 0.0:
                problems.append((("consequents", p, d_max), "d_max_m must be > 0"))
            if row[lam] > 1.0:
                problems.append((("consequents", p, lam), "lambda must be in [0, 1]"))
        if problems:
            raise located_error(problems)
        return self


def _rules_tag(value: Any) -> str:
    return "id" if isinstance(value, str) else "inline"


Rules = Annotated[Annotated[RuleSetId, Tag("id")] | Annotated[InlineRules, Tag("inline")],
                  Discriminator(_rules_tag)]


class ApfSettings(MissionModel):
    """Gains of the multilayer potential field (eqs 5, 9, 10, 12)."""

    k_rep: Annotated[FiniteFloat, Field(ge=0.0, le=1000.0)] = _APF.k_rep
    k_att: Annotated[FiniteFloat, Field(ge=0.0, le=1000.0)] = _APF.k_att
    d_max_m: Annotated[FiniteFloat, Field(gt=0.0, le=500.0)] = _APF.d_max_m
    lambda_goal: Probability = _APF.lambda_goal
    gamma_goal_m: Annotated[FiniteFloat, Field(gt=0.0, le=1000.0)] = _APF.gamma_goal_m
    # null: the outer edge of the follow band, follow_distance_m + 1.5 m (planner.potential_field)
    gamma_target_m: Annotated[FiniteFloat, Field(gt=0.0, le=1000.0)] | None = _APF.gamma_target_m
    xi: Annotated[FiniteFloat, Field(ge=0.0, le=100.0)] = _APF.xi
    attraction_form: Literal["conventional", "as_printed"] = _APF.attraction_form
    k_tangent: Annotated[FiniteFloat, Field(ge=0.0, le=100.0)] = _APF.k_tangent


class QLearningSettings(MissionModel):
    """Online fuzzy Q-learning (eqs 21-25), off unless enabled."""

    enabled: StrictBool = _QL.enabled
    alpha: Probability = _QL.alpha
    gamma: Probability = _QL.gamma
    epsilon: Probability = _QL.epsilon
    learning_rate: Annotated[FiniteFloat, Field(gt=0.0, le=1.0)] = _QL.learning_rate


class LosSettings(MissionModel):
    """(Integral) line-of-sight guidance."""

    lookahead_m: Annotated[FiniteFloat, Field(gt=0.0, le=500.0)] = _LOS.lookahead_m
    integral_gain: Annotated[FiniteFloat, Field(ge=0.0, le=10.0)] = _LOS.integral_gain
    every_planner_on_wall: StrictBool = Field(
        _LOS.every_planner_on_wall, description="wall following: the integral shifts every planner's "
        "carrot on the wall's offset line (fuzzy, APF, carrot), not only LOS's")


class GuardSettings(MissionModel):
    """The collision guard (``planner.collision_guard``): no turn onto a course whose path comes
    nearer than ``clearance_m`` to an obstacle the sonar has seen; on route tasks, also detours
    round what is seen across a leg (``planner.detour``: A* on the occupancy grid). For the fuzzy and
    APF planners on route and target tasks (not wall following, not LOS)."""

    enabled: StrictBool = _GUARD.enabled
    clearance_m: Annotated[FiniteFloat, Field(
        gt=0.0, le=100.0, description="null: twice vehicle.safety_radius_m")] | None = _GUARD.clearance_m
    detour: Annotated[StrictBool, Field(
        description="route tasks: re-plan the carrot round obstacles seen across the leg")] = _GUARD.detour


class PlannerSettings(MissionModel):
    """The local planner; ``rules`` is an inline rule base or the id of a stored one."""

    kind: PlannerKind = "fixed_fuzzy"
    rules: Rules | None = None
    apf: ApfSettings = ApfSettings()
    firing: Literal["type1", "interval_type2"] = "type1"
    consequent_form: Literal["conventional", "as_printed"] = Field(
        "conventional", description="fuzzy rules, eq 12: conventional (attraction not scaled by speed; "
        "repulsion k_rep (1 + xi v_approach)(1/d - 1/d_max), continuous at d_max) or as_printed (attraction "
        "times |v_a - v_c|; repulsion k_rep (xi |v_a - v_c| / d - 1/d_max))")
    speed_input: Literal["water_speed", "current_speed"] = Field(
        "water_speed", description="fuzzy rules, eq 11: the ninth input, the speed through the water "
        "|v_a - v_c| or the speed of the current the vehicle estimates (over the vehicle's max speed)")
    target_uncertainty: Literal["kalman", "as_printed"] = Field(
        "kalman", description="target following, eqs 7-8: Theta_Ur = r_ref / (r_ref + radius) with the "
        "radius two standard deviations of the tracker's Kalman estimate (kalman) or eq 7's Theta_tr as "
        "printed, a radius grown by Theta_Ur times a rate walking by X ~ N(0, sigma) a step, restarted at "
        "each fix")
    target_uncertainty_sigma_m: Annotated[FiniteFloat, Field(
        ge=0.0, le=10.0, description="eq 7's sigma: the standard deviation of X, m per step")] = 0.02
    echo_bearing: Literal["axis", "range_slope"] = Field(
        "axis", description="where an obstacle's sonar echo is placed: on the beam's axis (axis), or on "
        "the edge of the beam towards which the range falls from the ping before (range_slope: the "
        "nearest echo of a surface seen obliquely comes from there; on the axis it lies in front of it)")
    wall_ahead_repels: StrictBool = Field(
        True, description="wall following: the wall ahead at a corner, which is the next wall to follow, "
        "repels as an obstacle does (true), or is left to the corner's arc (false: only what stands "
        "out of it by more than 1.5 m repels, and only while the vehicle is on the offset path round "
        "the corner and nothing else lies on it)")
    astern_repels: StrictBool = Field(
        True, description="wall following: what lies abaft the vehicle's beam further off than the "
        "standoff repels as the rest does (true), or not (false: the vehicle is leaving it behind; the "
        "corner where a bank turns away, once passed, would push the vehicle off the bank's next leg)")
    q_learning: QLearningSettings = QLearningSettings()
    los: LosSettings = LosSettings()
    guard: GuardSettings = GuardSettings()

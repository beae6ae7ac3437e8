"""Takagi-Sugeno fuzzy planner (paper eqs 11-13), type-1 or interval type-2 firing.

Inputs ``x (9,)``, all scaled to [0, 1]:

- 0-6 ``l, sfl, fl, f, fr, sfr, r``: nearest obstacle range in the sonar sectors of Figure 3,
  centred at -90, -60, -30, 0, 30, 60, 90 deg off the bow (30 deg wide), over ``sense_range_m``;
- 7 ``goal``: distance to the route's end (wall and route tasks) or the range error to the target
  (target tasks) over ``goal_scale_m``;
- 8 ``rel_speed``: ``|v_a - v_c|`` (speed through the water) over the vehicle's max speed.

Rule ``p`` fires with the product of Gaussian memberships (eq 11 antecedents)
``w_p = prod_i exp(-(x_i - c_pi)^2 / (2 s_pi^2))``; a width above ``DONT_CARE_WIDTH`` leaves input i out.
Interval type-2: lower/upper firing use widths ``s (1 -/+ type2_spread)``; each is normalised and the
two are averaged (the paper's eq 22). Each rule's consequent (eq 12) is its own set of force gains
``[k_att, k_rep, d_max_m, xi, lambda, speed_factor]``: rule ``p`` gives the force ``y_p`` of eqs
5 and 9 with those gains, and eq 13 averages the forces and speed factors with the normalised
firing strengths. The planner's outputs are the direction of the mean force (desired course) and
``speed_factor`` times the task's reference speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.jit import jit

__all__ = ["INPUT_NAMES", "CONSEQUENT_NAMES", "N_RULES", "N_INPUTS", "N_CONSEQUENTS",
           "DONT_CARE_WIDTH", "FuzzyParams", "FuzzyRules", "fixed_rules", "fire_rules",
           "fire_rules_batch"]

INPUT_NAMES = ("l", "sfl", "fl", "f", "fr", "sfr", "r", "goal", "rel_speed")
CONSEQUENT_NAMES = ("k_att", "k_rep", "d_max_m", "xi", "lambda", "speed_factor")
N_RULES = 8
N_INPUTS = len(INPUT_NAMES)
N_CONSEQUENTS = len(CONSEQUENT_NAMES)
DONT_CARE_WIDTH = 50.0
SECTOR_CENTRES_DEG = (-90.0, -60.0, -30.0, 0.0, 30.0, 60.0, 90.0)
FIRING_CODES = {"type1": 0, "interval_type2": 1}
# eq 12's consequent forces: ours (``planner.potential_field`` says why) or as printed
CONSEQUENT_FORMS = {"conventional": 0, "as_printed": 1}
# the ninth rule input (eq 11's premise, "the AUV speed is v_a and the current speed is v_c"): the
# speed through the water |v_a - v_c| (default), or the speed of the current the vehicle estimates
SPEED_INPUTS = {"water_speed": 0, "current_speed": 1}


@dataclass(frozen=True)
class FuzzyParams:
    """Scaling of the fuzzy inputs and the firing type."""

    sense_range_m: float = 20.0
    goal_scale_m: float = 30.0
    firing: Literal["type1", "interval_type2"] = "type1"
    type2_spread: float = 0.2
    consequent_form: Literal["conventional", "as_printed"] = "conventional"
    speed_input: Literal["water_speed", "current_speed"] = "water_speed"

    def __post_init__(self) -> None:
        if not self.sense_range_m > 0.0 or not self.goal_scale_m > 0.0:
            raise PlannerError("fuzzy sense_range_m and goal_scale_m must be > 0")
        if self.firing not in FIRING_CODES:
            raise PlannerError(f"fuzzy firing must be one of {sorted(FIRING_CODES)}")
        if not 0.0 <= self.type2_spread < 1.0:
            raise PlannerError("fuzzy type2_spread must be in [0, 1)")
        if self.consequent_form not in CONSEQUENT_FORMS or self.speed_input not in SPEED_INPUTS:
            raise PlannerError(f"fuzzy consequent_form must be one of {sorted(CONSEQUENT_FORMS)} and "
                               f"speed_input one of {sorted(SPEED_INPUTS)}")

    @property
    def firing_code(self) -> int:
        return FIRING_CODES[self.firing]


@dataclass(frozen=True, eq=False)
class FuzzyRules:
    """A rule base: ``centres (8, 9)``, ``widths (8, 9)`` (> 0), ``consequents (8, 6)``."""

    centres: NDArray[np.float64]
    widths: NDArray[np.float64]
    consequents: NDArray[np.float64]
    name: str = "rules"

    def __post_init__(self) -> None:
        centres = np.ascontiguousarray(self.centres, dtype=np.float64)
        widths = np.ascontiguousarray(self.widths, dtype=np.float64)
        cons = np.ascontiguousarray(self.consequents, dtype=np.float64)
        if centres.shape != (N_RULES, N_INPUTS) or widths.shape != (N_RULES, N_INPUTS):
            raise PlannerError(f"rule centres and widths must be ({N_RULES}, {N_INPUTS})")
        if cons.shape != (N_RULES, N_CONSEQUENTS):
            raise PlannerError(f"rule consequents must be ({N_RULES}, {N_CONSEQUENTS})")
        if not (np.all(np.isfinite(centres)) and np.all(np.isfinite(cons)) and np.all(widths > 0)):
            raise PlannerError("rule parameters must be finite with widths > 0")
        if np.any(cons[:, 2] <= 0.0) or np.any(cons[:, [0, 1, 3, 5]] < 0.0):
            raise PlannerError("rule gains must be >= 0 and d_max_m > 0")
        if np.any((cons[:, 4] < 0.0) | (cons[:, 4] > 1.0)):
            raise PlannerError("rule lambda must be in [0, 1]")
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "widths", widths)
        object.__setattr__(self, "consequents", cons)


def fixed_rules() -> FuzzyRules:
    """The hand-written rule base (``fixed_fuzzy``): one rule per situation of Figure 3.

    Near means a scaled range around 0 (width 0.25), far around 1 (width 0.35); unlisted inputs are
    "don't care". Repulsion gains grow with the danger the rule names; the cruise rule alone is the
    plain APF's gain set (``ApfParams`` defaults), the others add caution near obstacles.
    """
    near, far, any_ = (0.0, 0.4), (1.0, 0.35), (0.5, DONT_CARE_WIDTH * 2)
    left, sfl, fl, f, fr, sfr, right, goal, speed = range(N_INPUTS)
    table: list[tuple[dict[int, tuple[float, float]], tuple[float, ...]]] = [
        # antecedents                      k_att k_rep d_max xi  lambda speed
        ({fl: far, f: far, fr: far},       (1.0, 60.0, 15.0, 0.5, 0.5, 1.00)),  # cruise
        ({f: near},                        (1.0, 90.0, 18.0, 0.5, 0.5, 0.50)),  # front blocked
        ({fl: near, f: far},               (1.0, 75.0, 15.0, 0.5, 0.5, 0.70)),  # front-left
        ({fr: near, f: far},               (1.0, 75.0, 15.0, 0.5, 0.5, 0.70)),  # front-right
        ({left: near, sfl: near},          (1.0, 60.0, 8.0, 0.3, 0.5, 0.85)),  # left close
        ({right: near, sfr: near},         (1.0, 60.0, 8.0, 0.3, 0.5, 0.85)),  # right close
        ({goal: near},                     (1.5, 60.0, 15.0, 0.3, 0.5, 1.00)),  # goal near
        ({speed: far, f: far},             (1.0, 70.0, 18.0, 0.6, 0.5, 1.00)),  # fast, clear ahead
    ]
    centres = np.full((N_RULES, N_INPUTS), any_[0])
    widths = np.full((N_RULES, N_INPUTS), any_[1])
    consequents = np.zeros((N_RULES, N_CONSEQUENTS))
    for p, (antecedents, consequent) in enumerate(table):
        for i, (c, s) in antecedents.items():
            centres[p, i] = c
            widths[p, i] = s
        consequents[p] = consequent
    return FuzzyRules(centres, widths, consequents, name="fixed")


@jit
def fire_rules(x, centres, widths, firing_code, type2_spread, out):
    """Normalised firing strengths ``out (R,)`` of the rules for inputs ``x (I,)``.

    Type-1: ``w_p / sum w``. Interval type-2 (eq 22): mean of the normalised lower and upper
    strengths. If no rule fires (all below 1e-300), rule 0 takes all the weight.
    """
    n_rules, n_inputs = centres.shape
    if firing_code == 0:
        total = 0.0
        for p in range(n_rules):
            s = 0.0
            for i in range(n_inputs):
                w = widths[p, i]
                if w < DONT_CARE_WIDTH:
                    z = (x[i] - centres[p, i]) / w
                    s += z * z
            out[p] = math.exp(-0.5 * s)
            total += out[p]
        if total < 1e-300:
            out[:] = 0.0
            out[0] = 1.0
            return
        for p in range(n_rules):
            out[p] /= total
        return
    lo_total = 0.0
    hi_total = 0.0
    lo = np.empty(n_rules)
    hi = np.empty(n_rules)
    for p in range(n_rules):
        s_lo = 0.0
        s_hi = 0.0
        for i in range(n_inputs):
            w = widths[p, i]
            if w < DONT_CARE_WIDTH:
                d = x[i] - centres[p, i]
                w_lo = w * (1.0 - type2_spread)
                w_hi = w * (1.0 + type2_spread)
                s_lo += (d / w_lo) ** 2
                s_hi += (d / w_hi) ** 2
        lo[p] = math.exp(-0.5 * s_lo)
        hi[p] = math.exp(-0.5 * s_hi)
        lo_total += lo[p]
        hi_total += hi[p]
    if hi_total < 1e-300:
        out[:] = 0.0
        out[0] = 1.0
        return
    for p in range(n_rules):
        lo_part = lo[p] / lo_total if lo_total > 1e-300 else hi[p] / hi_total
        out[p] = 0.5 * (lo_part + hi[p] / hi_total)


def fire_rules_batch(x: NDArray[np.float64], rules: FuzzyRules, params: FuzzyParams) -> NDArray[np.float64]:
    """Normalised firing strengths for inputs ``x (B, 9)``; returns ``(B, 8)``."""
    x = np.atleast_2d(np.asarray(x, dtype=np.float64))
    out = np.empty((x.shape[0], N_RULES))
    for b in range(x.shape[0]):
        fire_rules(x[b], rules.centres, rules.widths, params.firing_code, params.type2_spread, out[b])
    return out

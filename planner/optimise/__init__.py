"""Derivative-free minimisers for the fuzzy rule base (paper eqs 14-20, SPEC 4.6).

One front door, :func:`minimise`, with the cost evaluated for a whole population at once
(``cost(X (S, N)) -> (S,)``) so that all candidates of an iteration can be simulated as one batch.
Budgets are counted in evaluations, never iterations.
"""

from planner.optimise.aco import AcoParams
from planner.optimise.hybrid import AcoPsoParams
from planner.optimise.minimise import METHODS, OptimiseProgress, OptimiseResult, OptimiseState, minimise
from planner.optimise.pso import PsoParams, constriction_factor

__all__ = ["minimise", "OptimiseResult", "OptimiseState", "OptimiseProgress", "METHODS", "PsoParams",
           "AcoParams", "AcoPsoParams", "constriction_factor"]

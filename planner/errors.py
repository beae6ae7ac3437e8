"""Errors raised at the planner's public entry points.

Expected outcomes (goal not reached, collision, track lost) are results, never exceptions.
"""

__all__ = ["PlannerError"]


class PlannerError(ValueError):
    """A parameter or input is outside what the planner accepts; the message names it."""

"""The names a mission or a command can choose among: planner kinds and rule-tuning scopes.

Import-free on purpose: the command line builds its help from these without loading numpy or numba.
"""

__all__ = ["PLANNER_KINDS", "TUNING_SCOPES"]

PLANNER_KINDS = ("fixed_fuzzy", "pso_fuzzy", "aco_pso_fuzzy", "apf", "los", "carrot")
# what the optimiser moves (``planner.rule_encoding.RuleEncoding.for_scope``)
TUNING_SCOPES = ("all", "open_water", "cautious")

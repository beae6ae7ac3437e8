"""The optimised rule sets that ship with the studio (``missions/rules/*.json``, ``auv-rules/1``).

``aco_pso_fuzzy`` and ``pso_fuzzy`` fly them when a mission names no rules: one set per planner
for wall following and one for target following, trained under the default sensing on the shipped
example of its task (``missions/examples``), the target sets also on the experiment's two training
tracks (``docs/experiments/paper/missions/train_target_*.json``), with the command in its
provenance; how well they carry over to missions they never saw is measured in ``docs/RESULTS.md``
and ``docs/sensing.md``. Route tasks (waypoints, coverage) have
no bundled set: they need ``planner.rules``.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from missions.rules_file import RuleSetFile, load_rules
from planner.fuzzy import FuzzyRules

__all__ = ["BUNDLED_RULES_DIR", "bundled_rule_file", "bundled_rules", "BUNDLED_TASKS"]

BUNDLED_RULES_DIR = Path(__file__).resolve().parent / "rules"
BUNDLED_TASKS = ("wall_following", "target_following")
_METHOD_OF_PLANNER = {"aco_pso_fuzzy": "aco_pso", "pso_fuzzy": "pso"}


def bundled_rule_file(planner_kind: str, task_kind: str) -> Path | None:
    """The bundled rule file ``planner_kind`` flies on ``task_kind`` missions, if one ships."""
    method = _METHOD_OF_PLANNER.get(planner_kind)
    if method is None or task_kind not in BUNDLED_TASKS:
        return None
    return BUNDLED_RULES_DIR / f"{task_kind}.{method}.json"


@lru_cache(maxsize=8)
def _load(path: Path) -> tuple[FuzzyRules, RuleSetFile]:
    return load_rules(str(path))


def bundled_rules(planner_kind: str, task_kind: str) -> FuzzyRules | None:
    """The bundled rule base for ``planner_kind`` on ``task_kind`` missions, or None if none ships."""
    path = bundled_rule_file(planner_kind, task_kind)
    if path is None or not path.is_file():
        return None
    return _load(path)[0]

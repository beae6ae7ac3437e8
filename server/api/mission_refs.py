"""Resolve what a request names: a stored mission or an inline one, a stored rule set.

Runs and jobs keep a snapshot of the mission (and rule set) they fly, so editing or deleting the
stored documents later never changes a result already asked for.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from missions.errors import MissionError
from missions.rules_file import load_rules
from missions.schema import Mission
from planner.errors import PlannerError
from planner.fuzzy import FuzzyRules
from planner.scenario import Scenario
from planner.simulator import rules_for
from server.api.errors import mission_problems, problem
from server.flight import compile_flight
from server.store import Store

__all__ = ["MissionRef", "resolve_mission", "resolve_rules", "mission_text", "check_compiles", "flyable"]


def mission_text(mission: Mission) -> str:
    """The document as the user gave it (fields left out stay out), compact JSON."""
    return json.dumps(
        mission.model_dump(mode="json", exclude_unset=True), separators=(",", ":"), allow_nan=False
    )


@dataclass(frozen=True)
class MissionRef:
    """A mission a request flies: the model, its stored id (None if inline), its snapshot text and
    the JSON path of the request field that named it."""

    mission: Mission
    mission_id: str | None
    text: str
    path: str


def resolve_mission(store: Store, mission_id: str | None, mission: Mission | None, path: str) -> MissionRef:
    """The mission of ``mission_id`` (422 at ``path`` if none is stored) or the inline ``mission``."""
    if mission is not None:
        return MissionRef(mission, None, mission_text(mission), path)
    assert mission_id is not None
    row = store.mission(mission_id)
    if row is None:
        raise problem("body", path, f"no stored mission has the id {mission_id!r}")
    return MissionRef(Mission.model_validate(json.loads(row["body"])), mission_id, row["body"], path)


def resolve_rules(store: Store, rules_id: str, path: str) -> tuple[str, dict[str, Any]]:
    """The stored ``auv-rules/1`` document ``rules_id`` as text and parsed (422 at ``path`` if absent)."""
    row = store.rule_set(rules_id)
    if row is None:
        raise problem("body", path, f"no stored rule set has the id {rules_id!r}")
    return row["document"], json.loads(row["document"])


def flyable(mission: Mission, planner: str | None = None, rules: FuzzyRules | None = None) -> Scenario:
    """The scenario of ``mission`` for ``planner``; MissionError if it cannot fly (e.g. an optimised
    planner without a rule set)."""
    scenario = compile_flight(mission, planner_kind=planner, rules=rules)
    if scenario.planner.kind == "fixed_fuzzy" or scenario.planner.rules is not None:
        return scenario  # nothing to look up (fixed_fuzzy flies the hand-written rules)
    try:
        rules_for(scenario)
    except PlannerError as exc:
        raise MissionError.at("planner.rules", str(exc).removeprefix("planner.rules: ")) from None
    return scenario


def check_compiles(ref: MissionRef, planner: str, rules_text: str | None = None) -> None:
    """422 unless ``ref``'s mission compiles for ``planner`` (with the rule set, if any)."""
    rules = None if rules_text is None else load_rules(json.loads(rules_text))[0]
    try:
        flyable(ref.mission, planner, rules)
    except MissionError as exc:
        if ref.mission_id is None:
            raise mission_problems(exc, prefix=ref.path) from None
        where = "; ".join(f"{e['path'] or '(document)'}: {e['message']}" for e in exc.errors)
        raise problem(
            "body", ref.path, f"stored mission {ref.mission_id} cannot fly {planner}: {where}"
        ) from None

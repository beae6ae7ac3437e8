"""Optimised rule sets on disk: ``auv-rules/1`` JSON with the rules and where they came from.

A rule set records its provenance (mission name and SHA-256 of the canonical mission JSON, method,
seed, the seeds every candidate flew, population, iterations, evaluations, best fitness and the
best-so-far fitness after each iteration), so a result can be traced and reproduced.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, ValidationError

from missions.errors import MissionError, validation_errors
from missions.limits import MAX_CLEARANCE_MARGIN_M, MAX_TRAINING_MISSIONS
from missions.loading import parse_mission_source
from missions.planner_settings import InlineRules
from missions.schema import Mission
from missions.types import FiniteFloat, MissionModel, Name
from planner.fuzzy import FuzzyRules

__all__ = ["RuleSetFile", "Provenance", "TrainingMission", "MAX_TRAINING_MISSIONS", "mission_sha256",
           "rules_document", "load_rules", "inline_rules"]

MAX_HISTORY = 10_000



class TrainingMission(MissionModel):
    """A further mission a rule set was trained on (the optimised fitness is the mean over all of
    each one's fitness relative to the hand-written rules')."""

    mission_name: Name
    mission_sha256: Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]


class Provenance(MissionModel):
    """How a rule set was made."""

    mission_name: Name
    mission_sha256: Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]
    method: Literal["aco_pso", "pso", "aco"]
    planner_kind: Literal["aco_pso_fuzzy", "pso_fuzzy"]
    seed: Annotated[int, Field(ge=0, lt=2**32)]
    seeds: Annotated[list[Annotated[int, Field(ge=0, lt=2**32)]], Field(min_length=1, max_length=100)]
    population: Annotated[int, Field(ge=2, le=10_000)]
    iterations: Annotated[int, Field(ge=1, le=100_000)]
    evaluations: Annotated[int, Field(ge=1)]
    best_fitness: FiniteFloat
    fitness_history: Annotated[list[FiniteFloat], Field(max_length=MAX_HISTORY,
                                                        description="best so far after each iteration")]
    training_time_s: Annotated[FiniteFloat, Field(ge=0.0)]
    trust: Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False,
                                  description="the search's trust region around the hand-written rules "
                                              "(None: the whole box)")] | None = None
    evaporation: Annotated[float, Field(ge=0.0, lt=1.0, allow_inf_nan=False,
                                        description="ACO-PSO's eq 17 rho, if not the default")] | None = None
    pso_constants: Literal["standard", "paper"] | None = Field(
        None, description="the particles' eq 15 constants (pso, aco_pso; absent in rule sets made before "
                          "the choice: standard)")
    clearance_margin_m: Annotated[float, Field(
        ge=0.0, le=MAX_CLEARANCE_MARGIN_M, allow_inf_nan=False,
        description="the fitness's clearance term: its margin beyond the safety radius, m (None: the paper's "
                    "fitness)")] | None = None
    tune: Literal["all", "open_water", "cautious"] = Field("all",
                                                           description="which rule parameters were optimised")
    also_trained_on: Annotated[list[TrainingMission], Field(max_length=MAX_TRAINING_MISSIONS - 1,
                                                            description="the other missions of the training "
                                                                        "(mission_* is the first)")] = []


class RuleSetFile(MissionModel):
    """``auv-rules/1``: a rule base and its provenance."""

    format: Literal["auv-rules/1"]
    name: Name
    rules: InlineRules
    provenance: Provenance


def mission_sha256(mission: Mission) -> str:
    """SHA-256 of the mission's canonical JSON: sorted keys, and fields at their defaults left out, so
    that a field the format gains (with a default) leaves the hash of every mission that does not
    set it as it was; a default written out hashes as if left out."""
    text = json.dumps(mission.model_dump(mode="json", exclude_defaults=True), sort_keys=True,
                      separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def inline_rules(rules: FuzzyRules) -> dict[str, Any]:
    """A rule base as the ``planner.rules`` inline object of a mission."""
    return {"name": rules.name, "centres": rules.centres.tolist(), "widths": rules.widths.tolist(),
            "consequents": rules.consequents.tolist()}


def rules_document(rules: FuzzyRules, provenance: dict[str, Any]) -> dict[str, Any]:
    """The validated ``auv-rules/1`` document of ``rules`` (raises MissionError if invalid)."""
    data = {"format": "auv-rules/1", "name": rules.name, "rules": inline_rules(rules),
            "provenance": provenance}
    try:
        return RuleSetFile.model_validate(data).model_dump(mode="json")
    except ValidationError as exc:
        raise MissionError(validation_errors(exc)) from None


def load_rules(source: Any) -> tuple[FuzzyRules, RuleSetFile]:
    """Read an ``auv-rules/1`` file (path, text or mapping): the rule base and the whole document."""
    data = parse_mission_source(Path(source) if isinstance(source, str) else source)
    try:
        document = RuleSetFile.model_validate(data)
    except ValidationError as exc:
        raise MissionError(validation_errors(exc)) from None
    r = document.rules
    try:
        rules = FuzzyRules(np.array(r.centres), np.array(r.widths), np.array(r.consequents),
                           name=document.name)
    except ValueError as exc:
        raise MissionError.at("rules", str(exc)) from None
    return rules, document

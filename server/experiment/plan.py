"""``auv-experiment/1``: what an experiment trains on, what it evaluates, and how much.

A plan names training missions and disjoint evaluation missions (the same file or the same mission
SHA-256 on both sides is refused: a result on the missions tuned on is not a result), the planners
to compare, the optimiser's methods, seeds and budget, the evaluation seeds, ablations and
sensitivity sweeps. Field names are fixed (other tools write and read plans); see docs/experiments.md.

Planners are the mission planner kinds, plus ``KIND+fql`` for a fuzzy kind with fuzzy Q-learning on
(eqs 21-25) over its rules. ``pso_fuzzy`` and ``aco_pso_fuzzy`` fly the rule sets the experiment
trains (method ``pso`` and ``aco_pso``, one per optimiser seed and task kind); ``fixed_fuzzy``
the hand-written rules. Ablations: ``no_repulsion`` (every planner with a repulsive layer, its
``k_rep`` 0), ``no_guard`` (the collision guard off), ``random_rules`` (a fuzzy planner on rule sets
drawn uniformly from the optimiser's box, one per optimiser seed: how much the rules matter),
``no_wall_integral`` (on a wall, the carrot of every planner but LOS without the ILOS integral:
``planner.los.every_planner_on_wall`` false).
Sweeps: a mission field's dotted path and the values it takes (``{"sonar.range_m": [50, 100, 300]}``),
each value applied to every evaluation mission and flown by every planner.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from missions.errors import ErrorItem, MissionError, validation_errors
from missions.limits import MAX_CLEARANCE_MARGIN_M
from missions.loading import parse_mission_source
from missions.rules_file import mission_sha256
from missions.schema import Mission, load_mission
from planner.kinds import PLANNER_KINDS

__all__ = [
    "PlanError",
    "ExperimentPlan",
    "OptimiserPlan",
    "PlanMission",
    "load_plan",
    "experiment_request",
    "PLAN_FORMAT",
    "METHOD_OF_PLANNER",
    "ABLATIONS",
    "planner_kind",
    "apply_setting",
    "MAX_PLAN_MISSIONS",
    "mission_entry",
    "PLANNER_NAMES",
]

PLAN_FORMAT = "auv-experiment/1"
METHOD_OF_PLANNER = {"pso_fuzzy": "pso", "aco_pso_fuzzy": "aco_pso"}
FUZZY_KINDS = ("fixed_fuzzy", "pso_fuzzy", "aco_pso_fuzzy")
PLANNER_NAMES = (*PLANNER_KINDS, *(f"{kind}+fql" for kind in FUZZY_KINDS))
ABLATIONS = ("no_repulsion", "no_guard", "random_rules", "no_wall_integral")
MAX_PLAN_MISSIONS = 32
MAX_SWEEP_VALUES = 12


class PlanError(MissionError):
    """An experiment plan is invalid; ``errors`` lists why (paths into the plan)."""

    def __str__(self) -> str:
        lines = [f"{e['path'] or '(plan)'}: {e['message']}" for e in self.errors]
        return "invalid experiment plan:\n  " + "\n  ".join(lines)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


Margin = Annotated[float, Field(ge=0.0, le=MAX_CLEARANCE_MARGIN_M, allow_inf_nan=False)]


Scope = Literal["all", "open_water", "cautious"]
TaskKind = Literal["wall_following", "target_following", "waypoints", "coverage"]


class OptimiserPlan(_Strict):
    """The optimisations: every method, every seed, on the training missions of each task kind."""

    methods: Annotated[list[Literal["aco_pso", "pso"]], Field(min_length=1, max_length=2)] = [
        "aco_pso",
        "pso",
    ]
    seeds: Annotated[int, Field(ge=1, le=100)] = 10
    population: Annotated[int, Field(ge=4, le=200)] = 60
    iterations: Annotated[int, Field(ge=1, le=1000)] = 150
    episodes: Annotated[int, Field(ge=1, le=10)] = 2
    pso_constants: Literal["standard", "paper"] | None = None  # eq 15's (planner.optimise.pso)
    # the fitness's clearance term's margin, m (planner.fitness; None: the paper's fitness)
    clearance_margin_m: Margin | None = None
    # what the optimisers move (planner.rule_encoding.RuleEncoding.for_scope; all: the paper's)
    tune: Scope = "all"
    # a scope for the rule sets of one task kind, instead of ``tune`` (the cautious scope keeps a
    # canal's obstacle caution, but leaves a target follower little to learn: docs/experiments.md)
    tune_by_task: Annotated[dict[TaskKind, Scope], Field(max_length=4)] = {}


SweepScalar = float | int | str | bool
# an object is merged into the object at the sweep's path: several fields of it set at once
SweepValue = SweepScalar | Annotated[dict[str, SweepScalar], Field(min_length=1, max_length=8)]


class ExperimentPlan(_Strict):
    """An experiment (the missions as given: paths in a file, ids or missions over the API)."""

    format: Literal["auv-experiment/1"]
    train: Annotated[list[Any], Field(min_length=1, max_length=MAX_PLAN_MISSIONS)]
    evaluate: Annotated[list[Any], Field(min_length=1, max_length=MAX_PLAN_MISSIONS)]
    planners: Annotated[list[Literal[PLANNER_NAMES]], Field(min_length=1, max_length=len(PLANNER_NAMES))]  # type: ignore[valid-type]
    optimiser: OptimiserPlan = OptimiserPlan()
    eval_seeds: Annotated[int, Field(ge=1, le=200)] = 20
    ablations: Annotated[list[Literal[ABLATIONS]], Field(max_length=len(ABLATIONS))] = []  # type: ignore[valid-type]
    sweeps: Annotated[
        dict[str, Annotated[list[SweepValue], Field(min_length=1, max_length=MAX_SWEEP_VALUES)]],
        Field(max_length=8),
    ] = {}
    seed: Annotated[int, Field(ge=0, le=2**32 - 1)] = Field(
        0, description="the experiment's own draws: random rule sets and the bootstrap"
    )

    @model_validator(mode="after")
    def _checks(self) -> ExperimentPlan:
        if len(set(self.planners)) != len(self.planners):
            raise ValueError("planners must not repeat")
        for name in self.planners:
            method = METHOD_OF_PLANNER.get(planner_kind(name))
            if method is not None and method not in self.optimiser.methods:
                raise ValueError(
                    f"planner {name} flies rules trained by {method}: add it to optimiser.methods"
                )
        return self


class PlanMission(BaseModel):
    """A mission of the plan, resolved: its name, hash, task kind and canonical JSON text."""

    name: str
    sha256: str
    task_kind: str
    text: str
    source: str  # where it came from (a path, a stored id, "inline")
    mission_id: str | None = None  # the stored mission's id (a plan sent to the API naming one)


def planner_kind(name: str) -> str:
    """The mission planner kind of a plan's planner name (``aco_pso_fuzzy+fql`` -> ``aco_pso_fuzzy``)."""
    return name.removesuffix("+fql")


def mission_entry(mission: Mission, source: str, mission_id: str | None = None) -> PlanMission:
    return PlanMission(
        mission_id=mission_id,
        name=mission.name,
        sha256=mission_sha256(mission),
        task_kind=mission.task.kind,
        text=mission.model_dump_json(exclude_defaults=True),
        source=source,
    )


def apply_setting(data: Mapping[str, Any], path: str, value: Any) -> dict[str, Any]:
    """A copy of mission ``data`` with the field at dotted ``path`` set to ``value`` (objects on the
    way made where missing); a ``value`` that is an object is merged into the object there (its
    fields set, the others kept)."""
    out = copy.deepcopy(dict(data))
    node: dict[str, Any] = out
    keys = path.split(".")
    for key in keys[:-1]:
        child = node.get(key)
        if not isinstance(child, dict):
            child = {}
            node[key] = child
        node = child
    here = node.get(keys[-1])
    # a copy: what the caller then writes into the mission must not reach the plan's sweep value
    value = copy.deepcopy(value)
    node[keys[-1]] = {**here, **value} if isinstance(value, dict) and isinstance(here, dict) else value
    return out


def experiment_request(
    plan: ExperimentPlan, train: Sequence[PlanMission], evaluate: Sequence[PlanMission]
) -> dict[str, Any]:
    """The plan as the plain data the driver works from (and a job stores): refuses overlap between
    training and evaluation, training kinds that nothing evaluates, sweep values that make an
    invalid mission (``MissionError`` with the plan's path)."""
    problems: list[ErrorItem] = []
    train_hashes = {m.sha256: k for k, m in enumerate(train)}
    train_sources = {m.source: k for k, m in enumerate(train) if m.source != "inline"}
    for k, m in enumerate(evaluate):
        same = train_hashes.get(m.sha256, train_sources.get(m.source))
        if same is not None:
            problems.append(
                {
                    "path": f"evaluate[{k}]",
                    "message": f"mission {m.name!r} is also train[{same}] "
                    "(the same file or SHA-256): evaluate on missions not trained on",
                }
            )
    trained_kinds = {m.task_kind for m in train}
    optimised = [n for n in plan.planners if planner_kind(n) in METHOD_OF_PLANNER]
    for k, m in enumerate(evaluate):
        if optimised and m.task_kind not in trained_kinds:
            problems.append(
                {
                    "path": f"evaluate[{k}]",
                    "message": f"no training mission is {m.task_kind}: "
                    f"{', '.join(optimised)} would have no rules for {m.name!r}",
                }
            )
    for path, values in plan.sweeps.items():
        for j, value in enumerate(values):
            for m in evaluate:
                try:
                    load_mission(apply_setting(json.loads(m.text), path, value))
                except MissionError as exc:
                    problems.append(
                        {"path": f"sweeps.{path}[{j}]", "message": f"{m.name}: {exc.errors[0]['message']}"}
                    )
                    break
    if problems:
        raise PlanError(problems)
    dumped = plan.model_dump(mode="json", exclude={"train", "evaluate"})
    for key, default in (("clearance_margin_m", None), ("tune", "all"), ("tune_by_task", {})):
        if dumped["optimiser"][key] == default:
            del dumped["optimiser"][key]  # as plans written before the option read
    return {
        "kind": "experiment",
        "plan": dumped,
        "train": [m.model_dump() for m in train],
        "evaluate": [m.model_dump() for m in evaluate],
    }


def load_plan(path: Path) -> dict[str, Any]:
    """Read a plan file (missions are paths relative to it) into the driver's request."""
    try:
        data = parse_mission_source(path)
    except MissionError as exc:
        raise PlanError(
            [{"path": "", "message": e["message"].replace("mission file", "plan")} for e in exc.errors]
        ) from None
    try:
        plan = ExperimentPlan.model_validate(data)
    except ValidationError as exc:
        raise PlanError(validation_errors(exc)) from None
    sides: dict[str, list[PlanMission]] = {"train": [], "evaluate": []}
    for side, entries in (("train", plan.train), ("evaluate", plan.evaluate)):
        for k, entry in enumerate(entries):
            if not isinstance(entry, str):
                raise PlanError.at(f"{side}[{k}]", "a mission file's path (relative to the plan)")
            file = (path.parent / entry).resolve()
            try:
                mission = load_mission(file)
            except MissionError as exc:
                raise PlanError(
                    [
                        {
                            "path": f"{side}[{k}]" + ("." + e["path"] if e["path"] else ""),
                            "message": e["message"],
                        }
                        for e in exc.errors
                    ]
                ) from None
            sides[side].append(mission_entry(mission, str(file)))
    return experiment_request(plan, sides["train"], sides["evaluate"])

"""Request and response bodies of the REST API (what OpenAPI documents and clients rely on).

Requests are strict (unknown keys are errors, no string-to-number coercion) and bounded (sizes,
counts and budgets), so a request that validates is one the service can carry out.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from missions.environment import CircleObstacle
from missions.limits import MAX_CLEARANCE_MARGIN_M
from missions.planner_settings import PlannerKind
from missions.rules_file import MAX_TRAINING_MISSIONS
from missions.schema import Mission
from missions.types import MissionModel, Name, Point2, Velocity2
from planner.kinds import PLANNER_KINDS
from server.experiment.plan import MAX_PLAN_MISSIONS, ExperimentPlan
from server.store import Status

__all__ = [
    "LiveRunState",
    "StrictBody",
    "MissionChoice",
    "ErrorItem",
    "ValidationProblem",
    "Problem",
    "Health",
    "MissionRecord",
    "MissionSummary",
    "MissionPage",
    "ValidationReport",
    "ExampleSummary",
    "ExampleList",
    "RunRequest",
    "RunRecord",
    "RunPage",
    "Metrics",
    "OptimizeJobRequest",
    "SweepJobRequest",
    "JobRequest",
    "JobProgress",
    "JobRecord",
    "JobPage",
    "RuleSetSummary",
    "RuleSetPage",
    "MAX_PAGE",
    "Id",
    "SEED_MAX",
]

MAX_PAGE = 200
SEED_MAX = 2**32 - 1
Id = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")]
Seed = Annotated[int, Field(ge=0, le=SEED_MAX)]
Margin = Annotated[float, Field(ge=0.0, le=MAX_CLEARANCE_MARGIN_M, allow_inf_nan=False)]
Metrics = dict[str, float | int | bool | None]


class StrictBody(BaseModel):
    """A request body: unknown keys are errors, no string-to-number coercion."""

    model_config = ConfigDict(extra="forbid", strict=True)


class MissionChoice(StrictBody):
    """A stored mission (``mission_id``) or one given inline (``mission``), exactly one of them."""

    mission_id: Id | None = None
    mission: Mission | None = None

    @model_validator(mode="after")
    def _one_mission(self) -> MissionChoice:
        if (self.mission_id is None) == (self.mission is None):
            raise ValueError("give exactly one of mission_id and mission")
        return self


class ErrorItem(BaseModel):
    """One problem with a request: where (``body``, ``query``, ``path``, ``header``), the JSON path
    inside it (``environment.walls[0].points_m``; ``""`` for the whole body), and what is wrong."""

    location: Literal["body", "query", "path", "header", "cookie"] = Field(alias="in")
    path: str
    message: str

    model_config = ConfigDict(populate_by_name=True)


class ValidationProblem(BaseModel):
    """422: every problem found (request values are never echoed back)."""

    detail: list[ErrorItem]


class Problem(BaseModel):
    """Any other error: one human-readable sentence."""

    detail: str


class Health(BaseModel):
    status: Literal["ok"]
    version: str
    executor: Literal["local", "dask"]
    workers: int
    queued_or_running: int
    tiles: bool = Field(description="an offline basemap is served at /tiles/{z}/{x}/{y}.png (serve --tiles)")


class MissionSummary(BaseModel):
    id: str
    name: str
    task_kind: str
    revision: int
    created_at: str
    updated_at: str


class MissionRecord(MissionSummary):
    """A stored mission: the ``auv-mission/1`` document as it was saved, and its bookkeeping."""

    mission: dict[str, Any]


class MissionPage(BaseModel):
    items: list[MissionSummary]
    next_cursor: str | None


class ValidationReport(BaseModel):
    """A mission that validates (and compiles for its planner)."""

    valid: Literal[True]
    name: str
    task_kind: str
    planner_kind: str


class ExampleSummary(BaseModel):
    name: str = Field(description="file stem, as in GET /api/examples/{name}")
    mission_name: str
    description: str
    task_kind: str
    planner_kind: str


class ExampleList(BaseModel):
    items: list[ExampleSummary]


class RunRequest(MissionChoice):
    """Fly a stored mission (``mission_id``) or one given inline (``mission``), exactly one of them."""

    planner: PlannerKind | None = Field(None, description="default: the mission's planner.kind")
    rules_id: Id | None = Field(
        None, description="a stored rule set (fuzzy planners); default planner: the rule set's kind"
    )
    seed: Seed | None = Field(None, description="default: the mission's sim.seed")
    live: bool = Field(False, description="fly it now in step with the clock and stream it (events at "
                                          "/api/runs/{id}/events, a viewer's 3-D scene), not in the queue")
    speed: Literal[1, 10, "max"] = Field(
        1, description="a live run's pace: times real time, or as fast as it flies")
    session_id: Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]{1,40}$")] | None = Field(
        None, description="a live run: the viewer's session (POST /api/live/sessions) that shows it in 3-D")


class LiveRunState(BaseModel):
    """Where a live run is."""

    t_s: float = Field(description="mission time flown so far")
    paused: bool
    speed: float | Literal["max"]
    over: bool
    changes: list[dict[str, Any]] = Field(default_factory=list,
                                          description="the operator's changes so far, with their times")


class LiveCurrentChange(MissionModel):  # mission types: JSON arrays as pairs
    """From now on, a uniform current of ``velocity_mps`` (north, east)."""

    kind: Literal["current"]
    velocity_mps: Velocity2


class LiveAddObstacle(MissionModel):  # mission types: JSON arrays as pairs
    """Now, a circle obstacle appears."""

    kind: Literal["add_obstacle"]
    obstacle: CircleObstacle


class LiveMoveObstacle(MissionModel):  # mission types: JSON arrays as pairs
    """Now, circle obstacle ``index`` (of the mission's obstacles, then those added) is at ``center_m``."""

    kind: Literal["move_obstacle"]
    index: Annotated[int, Field(strict=True, ge=0, lt=2000)]
    center_m: Point2


LiveChange = Annotated[LiveCurrentChange | LiveAddObstacle | LiveMoveObstacle, Field(discriminator="kind")]


class RunRecord(BaseModel):
    id: str
    status: Status
    mission_id: str | None
    mission_name: str
    planner: str
    seed: int
    rules_id: str | None
    metrics: Metrics | None
    steps: int | None
    wall_time_s: float | None
    error: str | None
    note: str | None = Field(None, description="what a queued or running run waits for, e.g. the compiler "
                                               "on the first run after an install")
    created_at: str
    started_at: str | None
    finished_at: str | None
    stopped: bool | None = Field(None, description="a live run stopped before its end (its record ends "
                                                   "there)")
    live: LiveRunState | None = Field(None, description="a live run that flies now (or has just ended)")


class RunPage(BaseModel):
    items: list[RunRecord]
    next_cursor: str | None


MAX_EPISODES_PER_JOB = 300_000


class OptimizeJobRequest(MissionChoice):
    """Optimise the fuzzy rules of a mission: ``population x iterations`` candidates, each flown on
    ``episodes`` seeds drawn from ``seed`` (common random numbers)."""

    kind: Literal["optimize"]
    method: Literal["aco_pso", "pso", "aco"] = "aco_pso"
    population: Annotated[int, Field(ge=4, le=200)] = 60
    iterations: Annotated[int, Field(ge=1, le=1000)] = 150
    seed: Seed = 0
    episodes: Annotated[int, Field(ge=1, le=10)] = 2
    train_time_s: Annotated[float, Field(ge=1.0, le=86_400.0, allow_inf_nan=False)] | None = Field(
        None, description="fly candidates for at most this much mission time (default: the whole mission)"
    )
    tune: Literal["all", "open_water", "cautious"] = Field(
        "all", description="what the optimiser moves: all 78 rule parameters; only the consequents of "
                           "the open-water rules (18); or every consequent, none less cautious than written "
                           "(48); memberships as written in both")
    trust: Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False)] | None = Field(
        None, description="search only within this fraction of each parameter's range around the "
                          "hand-written rules (default: the whole box)"
    )
    evaporation: Annotated[float, Field(ge=0.0, lt=1.0, allow_inf_nan=False)] | None = Field(
        None, description="aco_pso: eq 17's pheromone persistence rho (default 0.9)"
    )
    pso_constants: Literal["standard", "paper"] | None = Field(
        None, description="pso, aco_pso: the particles' eq 15 constants: standard (Clerc-Kennedy, the "
                          "default) or paper (constriction 0.7 as printed)"
    )
    clearance_margin_m: Margin | None = Field(
        None, description="add the fitness's clearance term: an episode pays 10 per metre its hull came "
                          "nearer than this beyond the safety radius to a wall or an obstacle, m (default: "
                          "none, the paper's fitness)")
    also_mission_ids: Annotated[list[Id], Field(max_length=MAX_TRAINING_MISSIONS - 1)] = Field(
        default_factory=list,
        description="stored missions of the same task kind to train the same rules on as well (the "
                    "fitness is the mean over all missions, each relative to the hand-written rules' "
                    "fitness on it)",
    )

    @model_validator(mode="after")
    def _checks(self) -> OptimizeJobRequest:
        missions = 1 + len(self.also_mission_ids)
        if self.population * self.iterations * self.episodes * missions > MAX_EPISODES_PER_JOB:
            raise ValueError("population x iterations x episodes x missions must be <= "
                             f"{MAX_EPISODES_PER_JOB}")
        if self.evaporation is not None and self.method != "aco_pso":
            raise ValueError("evaporation (eq 17's rho) is for method aco_pso only")
        if self.pso_constants is not None and self.method == "aco":
            raise ValueError("pso_constants are for methods with particles: pso, aco_pso")
        return self


class SweepJobRequest(StrictBody):
    """Fly every planner on every mission over the same paired seeds; summarise per mission."""

    kind: Literal["sweep"]
    missions: Annotated[
        list[Id | Mission],
        Field(min_length=1, max_length=16, description="stored mission ids or inline missions"),
    ]
    planners: Annotated[list[PlannerKind], Field(min_length=1, max_length=len(PLANNER_KINDS))]
    seeds: (
        Annotated[int, Field(ge=1, le=100)] | Annotated[list[Seed], Field(min_length=1, max_length=100)]
    ) = Field(description="N (seeds 0 .. N-1) or the list of seeds")
    rules: Annotated[dict[PlannerKind, Id], Field(max_length=5)] = Field(
        default_factory=dict, description="stored rule set per optimised planner kind"
    )

    @model_validator(mode="after")
    def _checks(self) -> SweepJobRequest:
        if len(set(self.planners)) != len(self.planners):
            raise ValueError("planners must not repeat")
        if isinstance(self.seeds, list) and len(set(self.seeds)) != len(self.seeds):
            raise ValueError("seeds must not repeat")
        return self

    def seed_list(self) -> list[int]:
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)


MAX_EXPERIMENT_EPISODES = 20_000_000  # about a day of this 2-core machine at paper scale


class ExperimentPlanBody(ExperimentPlan):
    """An ``auv-experiment/1`` plan whose missions are stored mission ids or inline missions."""

    train: Annotated[list[Id | Mission], Field(min_length=1, max_length=MAX_PLAN_MISSIONS)]
    evaluate: Annotated[list[Id | Mission], Field(min_length=1, max_length=MAX_PLAN_MISSIONS)]


class ExperimentJobRequest(StrictBody):
    """Run an experiment (``auv-studio experiment``'s plan): train, evaluate, report. The result is
    ``results.json``'s content with ``report_md``, the report."""

    kind: Literal["experiment"]
    plan: ExperimentPlanBody
    reuse: Id | None = Field(None, description="an earlier experiment job's id: the pieces it finished that "
                                               "this plan flies the same way (same missions, planner, "
                                               "setting, seeds, budget, and the same code) are taken, not "
                                               "flown again (the CLI's --reuse)")


JobRequest = Annotated[OptimizeJobRequest | SweepJobRequest | ExperimentJobRequest,
                       Field(discriminator="kind")]


class JobProgress(BaseModel):
    """Evaluations are candidate fitness evaluations (optimize) or episodes flown (sweep)."""

    evaluations_done: int
    evaluations_total: int
    iteration: int | None
    iterations: int | None
    best_fitness: float | None
    history: list[float] = Field(description="best fitness so far after each iteration")


class JobRecord(BaseModel):
    id: str
    kind: Literal["optimize", "sweep", "experiment"]
    title: str = Field("", description="what the job does, in a line (method or planners, missions, size)")
    status: Status
    progress: JobProgress
    result: dict[str, Any] | None
    error: str | None
    note: str | None = Field(None, description="what a queued or running job waits for, e.g. the compiler "
                                               "on the first run after an install")
    created_at: str
    started_at: str | None
    finished_at: str | None
    updated_at: str


class SweepRunRequest(StrictBody):
    """One seed of a finished sweep, to fly again as a stored run (the same mission, planner, rule set
    and seed: the same metrics as the sweep's)."""

    mission: Annotated[int, Field(ge=0, le=15, description="the mission's index in the sweep")] = 0
    planner: PlannerKind
    seed: Seed


class BuiltMission(BaseModel):
    mission: Mission = Field(description="the mission made (auv-mission/1, only what the builder set)")


class RuleSetRename(StrictBody):
    name: Name


class JobPage(BaseModel):
    items: list[JobRecord]
    next_cursor: str | None


class RuleSetSummary(BaseModel):
    id: str
    name: str
    planner_kind: str
    job_id: str | None
    created_at: str


class RuleSetPage(BaseModel):
    items: list[RuleSetSummary]
    next_cursor: str | None

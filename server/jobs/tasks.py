"""The work the service hands to its executor: plain functions of plain data, run in worker processes.

Each function takes JSON text, numbers and bytes and returns a dict of the same, so it can cross a
process boundary (local pool) or a network (Dask) unchanged. Nothing here touches the store: the
runner records what comes back.

- ``fly_run``: one mission, planner and seed; metrics and the trajectory (an ``.npz`` blob).
- ``optimise_chunk``: about ``budget_s`` seconds of a rule optimisation, from a checkpoint to the next
  (bit-exact resume: the optimiser's whole state and random stream are in the checkpoint).
- ``fly_sweep_batch``: one planner on one mission over a batch of paired seeds.
- ``fly_experiment_batch``: the same with, for some seeds, the time series an experiment's figures
  show.
"""

from __future__ import annotations

import io
import json
import os
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from datetime import UTC, datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray

from missions.rules_file import load_rules, mission_sha256, rules_document
from missions.schema import Mission, load_mission
from missions.trajectory_export import trajectory_table
from planner.angles import heading_deg_from_yaw_rad
from planner.fuzzy import FuzzyRules
from planner.optimise import OptimiseResult, OptimiseState
from planner.rule_encoding import RuleEncoding
from planner.rule_optimisation import PLANNER_OF_METHOD, optimise_rules, training_seeds
from planner.run_metrics import compute_metrics
from planner.scenario import Scenario
from planner.sim_result import SimProgress, SimResult
from planner.state import HISTORY_COLUMNS
from server.analysis.comparison import fly_seeds
from server.analysis.plots import distance_series
from server.flight import compile_flight, fly
from server.live.replay import GRID_EVERY_STEPS, GridRecorder, encode_replay

__all__ = [
    "prepare_worker",
    "with_threads",
    "fly_run",
    "fly_scenario",
    "run_scenario",
    "optimise_chunk",
    "fly_sweep_batch",
    "fly_experiment_batch",
    "optimisation_provenance",
    "encode_table",
    "decode_table",
    "encode_state",
    "decode_state",
    "optimisation_scenario",
]


def prepare_worker(nice_increment: int, service_pid: int) -> None:
    """Initialiser of a local worker: lower its priority, and exit when the service is gone.

    The API process shares the machine's cores with its workers; niced (19 by default) they still
    take every idle cycle, but a request's p99 under job load stays where it is idle (bench/service.py:
    POST validate p99 75 ms at nice 10, 35 ms at nice 19, with two optimisation jobs running).
    A worker whose service dies (``kill -9``) notices within a second and exits rather than linger
    (the forkserver between them then exits too: it waits for its last child).
    """
    if nice_increment:
        os.nice(nice_increment)

    def watch() -> None:
        while _alive(service_pid):
            time.sleep(1.0)
        os._exit(0)

    threading.Thread(target=watch, name="auv-studio-service-watch", daemon=True).start()


def with_threads(threads: int, fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` with numba's parallel kernels on at most ``threads`` threads of this worker
    (``server.jobs.executors.CoreShare``: two workers each flying a batch on both cores of a 2-core
    machine flew 192k vehicle-steps/s between them, on one core each 201-218k). The vehicles of a
    batch are independent: the outcome is the same on any number of threads."""
    import numba

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    return fn(*args)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a killed process nobody has reaped yet is a zombie: as good as gone
        with open(f"/proc/{pid}/stat", "rb") as stat:
            return stat.read().rsplit(b")", 1)[-1].split()[0] != b"Z"
    except OSError:
        return True


def _rules(rules_json: str | None) -> FuzzyRules | None:
    return None if rules_json is None else load_rules(json.loads(rules_json))[0]


def _mission(mission_json: str) -> Mission:
    return load_mission(json.loads(mission_json))


def encode_table(table: NDArray[np.float64]) -> bytes:
    """A 2-D float table as compressed ``.npz`` bytes."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, table=table)
    return buffer.getvalue()


def decode_table(blob: bytes) -> NDArray[np.float64]:
    with np.load(io.BytesIO(blob), allow_pickle=False) as data:
        return np.asarray(data["table"], dtype=np.float64)


CANCEL_CHECK_S = 0.2  # how often a worker looks for its run's cancel mark (a stat call)


class RunCancelled(Exception):
    """The run's cancel mark appeared: the worker stops flying it at once."""


def watch_for_cancel(cancel_mark: str) -> Callable[[SimProgress, GridRecorder], bool]:
    """A frame watch that ends the flight (``RunCancelled``) once the file ``cancel_mark`` exists."""
    next_check = time.monotonic() + CANCEL_CHECK_S

    def watch(_progress: SimProgress, _recorder: GridRecorder) -> bool:
        nonlocal next_check
        if time.monotonic() >= next_check:
            next_check = time.monotonic() + CANCEL_CHECK_S
            if os.path.exists(cancel_mark):
                raise RunCancelled
        return True

    return watch


def fly_run(mission_json: str, planner: str, seed: int, rules_json: str | None,
            cancel_mark: str | None = None) -> dict[str, Any]:
    """Fly one run; ``{"metrics", "summary": {"steps", "wall_time_s"}, "trajectory": npz bytes,
    "replay": npz bytes}`` (the replay: raw pings and the grid as it grew, see ``server.live.replay``).
    When the file ``cancel_mark`` appears (the service cancelled the run) the flight ends within
    ``CANCEL_CHECK_S`` and one frame, and nothing is encoded: ``{"cancelled": True}``."""
    scenario = run_scenario(mission_json, planner, seed, rules_json)
    try:
        return fly_scenario(scenario, None if cancel_mark is None else watch_for_cancel(cancel_mark))
    except RunCancelled:
        return {"cancelled": True}


def run_scenario(mission_json: str, planner: str, seed: int, rules_json: str | None) -> Scenario:
    """The scenario a stored run flies: its mission compiled with its planner, seed and rule set."""
    return compile_flight(_mission(mission_json), planner_kind=planner, seed=seed, rules=_rules(rules_json))


def fly_scenario(scenario: Scenario,
                 watch: Callable[[SimProgress, GridRecorder], bool] | None = None) -> dict[str, Any]:
    """What ``fly_run`` returns, for a compiled scenario: the one way a run is flown (a worker's run
    and a live run, ``server.live.runs``). ``watch`` sees every frame (``GRID_EVERY_STEPS`` steps)
    with the grid recorder that has just taken it, and stops the run by returning False; it never
    changes the run."""
    recorder = GridRecorder(scenario.sim.dt_s)

    def frame(progress: SimProgress) -> bool:
        recorder(progress)
        return True if watch is None else watch(progress, recorder)

    started = time.perf_counter()
    result = fly(scenario, record_pings=True, on_frame=frame, chunk_steps=GRID_EVERY_STEPS)
    wall_s = time.perf_counter() - started
    return {
        "metrics": compute_metrics(result, 0),
        "summary": {"steps": int(result.n_rows[0] - 1), "wall_time_s": round(wall_s, 3),
                    "stopped": bool(result.stopped)},
        "trajectory": encode_table(trajectory_table(result, 0)),
        "replay": encode_replay(result, recorder),
    }


# ---- optimisation --------------------------------------------------------------------------------
def encode_state(state: OptimiseState, training_time_s: float) -> bytes:
    """An optimiser state as ``.npz`` bytes (no pickle: arrays plus a JSON header)."""
    meta = {
        "method": state.method,
        "iteration": state.iteration,
        "iterations": state.iterations,
        "evaluations": state.evaluations,
        "rng_state": state.rng_state,
        "training_time_s": training_time_s,
        "arrays": sorted(state.arrays),
    }
    arrays: dict[str, Any] = {f"a_{k}": v for k, v in state.arrays.items()}
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    arrays["history"] = np.asarray(state.history, dtype=np.float64)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def decode_state(blob: bytes) -> tuple[OptimiseState, float]:
    """The state and the training time so far from :func:`encode_state` bytes."""
    with np.load(io.BytesIO(blob), allow_pickle=False) as data:
        meta = json.loads(bytes(data["meta"]).decode())
        arrays = {k: np.array(data[f"a_{k}"]) for k in meta["arrays"]}
        history = data["history"].tolist()
    state = OptimiseState(
        meta["method"],
        meta["iteration"],
        meta["iterations"],
        meta["evaluations"],
        meta["rng_state"],
        arrays,
        history,
    )
    return state, float(meta["training_time_s"])


def optimisation_scenario(mission: Mission, train_time_s: float | None) -> Scenario:
    """The scenario candidates fly: the mission with a fuzzy planner, cut to ``train_time_s``."""
    scenario = compile_flight(mission, planner_kind="fixed_fuzzy")
    if train_time_s is not None:
        scenario = replace(
            scenario, sim=replace(scenario.sim, max_time_s=min(train_time_s, scenario.sim.max_time_s))
        )
    return scenario


def rule_set_name(method: str, mission_name: str) -> str:
    """What an optimised rule set is called: its method, the mission it was trained on, and when
    (``aco_pso on canal-wall-following, 2026-12-23 23:30 UTC``), so that a list of them reads."""
    return f"{method} on {mission_name[:120]}, {datetime.now(UTC):%Y-%m-%d %H:%M} UTC"


def optimisation_provenance(
    mission: Mission,
    *,
    method: str,
    seed: int,
    seeds: list[int],
    population: int,
    iterations: int,
    result: OptimiseResult,
    training_time_s: float,
    trust: float | None = None,
    tune: str = "all",
    also: Sequence[Mission] = (),
    evaporation: float | None = None,
    pso_constants: str | None = None,
    clearance_margin_m: float | None = None,
) -> dict[str, Any]:
    """The ``provenance`` of an ``auv-rules/1`` document made by an optimisation (on ``mission``
    and the missions ``also``)."""
    return {
        "mission_name": mission.name,
        "mission_sha256": mission_sha256(mission),
        "method": method,
        "planner_kind": PLANNER_OF_METHOD[method],
        "seed": seed,
        "seeds": seeds,
        "population": population,
        "iterations": iterations,
        "evaluations": result.evaluations,
        "best_fitness": result.cost,
        "fitness_history": per_iteration_best(result.state, population),
        "training_time_s": round(training_time_s, 3),
        "trust": trust,
        **({} if evaporation is None else {"evaporation": evaporation}),
        **({} if clearance_margin_m is None else {"clearance_margin_m": clearance_margin_m}),
        # the particles' eq 15 constants (standard unless asked, as in rule sets made before the choice)
        **({} if method == "aco" else {"pso_constants": pso_constants or "standard"}),
        "tune": tune,
        "also_trained_on": [{"mission_name": m.name, "mission_sha256": mission_sha256(m)} for m in also],
    }


def per_iteration_best(state: OptimiseState, population: int) -> list[float]:
    """Best-so-far fitness after each iteration (the state keeps it per evaluation)."""
    return [float(v) for v in state.history[population - 1 :: population]]


def optimise_chunk(
    mission_json: str, request: dict[str, Any], checkpoint: bytes | None, budget_s: float
) -> dict[str, Any]:
    """Go on with an optimisation for about ``budget_s`` seconds (at least one iteration).

    ``request`` holds ``method, population, iterations, seed, episodes, train_time_s, trust, tune``,
    optionally ``evaporation, pso_constants, clearance_margin_m``, and ``also_missions`` (the JSON of
    further missions trained on at once). Returns
    ``{"checkpoint", "progress", "done"}`` and, when done, ``"rules_document"`` (``auv-rules/1``)
    and ``"result"``.
    """
    mission = _mission(mission_json)
    also = [_mission(text) for text in request.get("also_missions", [])]
    method, population, iterations = request["method"], request["population"], request["iterations"]
    seeds = training_seeds(request["seed"], request["episodes"])
    scenarios = [optimisation_scenario(m, request.get("train_time_s")) for m in [mission, *also]]
    state, spent_s = (None, 0.0) if checkpoint is None else decode_state(checkpoint)
    started = time.perf_counter()

    def within_budget(_: object) -> bool:
        return time.perf_counter() - started < budget_s

    rules, result = optimise_rules(
        scenarios,
        method=method,
        population=population,
        iterations=iterations,
        seeds=seeds,
        rng=np.random.default_rng(request["seed"]) if state is None else None,
        callback=within_budget,
        state=state,
        trust=request.get("trust"),
        encoding=RuleEncoding.for_scope(request.get("tune", "all")),
        evaporation=request.get("evaporation"),
        pso_constants=request.get("pso_constants"),
        clearance_margin_m=request.get("clearance_margin_m"),
    )
    spent_s += time.perf_counter() - started
    done = result.iterations >= iterations
    progress = {
        "evaluations_done": result.evaluations,
        "evaluations_total": population * iterations,
        "iteration": result.iterations,
        "iterations": iterations,
        "best_fitness": result.cost,
        "history": per_iteration_best(result.state, population),
    }
    out: dict[str, Any] = {
        "checkpoint": encode_state(result.state, spent_s),
        "progress": progress,
        "done": done,
    }
    if done:
        provenance = optimisation_provenance(
            mission,
            method=method,
            seed=request["seed"],
            seeds=seeds,
            population=population,
            iterations=iterations,
            result=result,
            training_time_s=spent_s,
            trust=request.get("trust"),
            tune=request.get("tune", "all"),
            also=also,
            evaporation=request.get("evaporation"),
            pso_constants=request.get("pso_constants"),
            clearance_margin_m=request.get("clearance_margin_m"),
        )
        named = replace(rules, name=rule_set_name(method, mission.name))
        out["rules_document"] = rules_document(named, provenance)
        out["result"] = {
            "best_fitness": result.cost,
            "evaluations": result.evaluations,
            "planner_kind": PLANNER_OF_METHOD[method],
            "training_time_s": round(spent_s, 3),
        }
    return out


# ---- sweeps -------------------------------------------------------------------------------------
def fly_sweep_batch(
    mission_json: str, planner: str, seeds: list[int], rules_json: str | None
) -> list[dict[str, Any]]:
    """Metrics of ``planner`` on the mission for each of ``seeds`` (one batch, paired seeds)."""
    return fly_seeds(_mission(mission_json), planner, seeds, _rules(rules_json))


SERIES_EVERY_S = 1.0  # the time step of an experiment episode's series


def fly_experiment_batch(mission_json: str, planner: str, seeds: list[int],
                         series_seeds: list[int]) -> list[dict[str, Any]]:
    """``[{"seed", "metrics", "series"}]`` of ``planner`` on the mission (its rules inline) for each
    of ``seeds``; ``series`` (every ``SERIES_EVERY_S``: ``t_s``, ``distance_m`` to the wall or
    target, ``heading_deg`` unwrapped) for the seeds in ``series_seeds``, else None."""
    result = fly(compile_flight(_mission(mission_json), planner_kind=planner), seeds, record_pings=False)
    out = []
    for b, seed in enumerate(seeds):
        out.append({"seed": seed, "metrics": compute_metrics(result, b),
                    "series": _episode_series(result, b) if seed in series_seeds else None})
    return out


def _episode_series(result: SimResult, b: int) -> dict[str, list[float | None]]:
    rows = result.trajectory(b)
    t_col, yaw_col = HISTORY_COLUMNS.index("t_s"), HISTORY_COLUMNS.index("yaw_rad")
    every = max(int(round(SERIES_EVERY_S / result.scenario.sim.dt_s)), 1)
    picked = slice(None, None, every)
    heading = np.degrees(np.unwrap(np.radians(heading_deg_from_yaw_rad(rows[:, yaw_col]))))
    distance = distance_series(result, b)
    values = (np.full(rows.shape[0], np.nan) if distance is None else distance[0])
    return {"t_s": [round(float(v), 3) for v in rows[picked, t_col]],
            "distance_m": [None if not np.isfinite(v) else round(float(v), 3) for v in values[picked]],
            "heading_deg": [round(float(v), 2) for v in heading[picked]]}

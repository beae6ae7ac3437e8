"""Fly an experiment's work on an executor, a checkpoint after every piece, as many at once as it has
workers: optimisations first (their rules unlock the batches that fly them), in chunks of about
``chunk_s`` seconds each; then, and meanwhile on free workers, the evaluation batches.

The checkpoint (JSON) holds every finished piece's outcome and each running optimisation's state,
so a resumed experiment goes on where it stopped and ends with the result an uninterrupted one has.
The CLI (``auv-studio experiment``) and the job runner (``{"kind": "experiment"}``) both drive this.
"""

from __future__ import annotations

import asyncio
import base64
import json
import time
from collections.abc import Awaitable, Callable
from typing import Any

from server.experiment.work import evaluation_units, optimisation_units, random_rules, unit_mission, variants
from server.jobs.tasks import fly_experiment_batch, optimise_chunk

__all__ = ["drive_experiment", "experiment_progress", "new_state", "Submit", "SaveCheckpoint"]

SAVE_EVERY_S = 10.0  # at most this much work is lost to a crash
Submit = Callable[..., Awaitable[Any]]  # submit(fn, *args): fn(*args) on the executor
SaveCheckpoint = Callable[[dict[str, Any], bytes], bool]  # False: the experiment was cancelled


def experiment_progress(request: dict[str, Any], state: dict[str, Any]) -> dict[str, Any]:
    """Progress in episodes flown: the optimisations' candidates times their episodes and missions,
    and the evaluation episodes."""
    opts = optimisation_units(request)
    evals = evaluation_units(request)
    total = sum(u["evaluations_total"] for u in opts) + sum(len(u["seeds"]) for u in evals)
    # a finished optimisation counts whole (one taken from another experiment has flown nothing here)
    done = sum(u["evaluations_total"] if u["key"] in state["done"] else state["opt_flown"].get(u["key"], 0)
               for u in opts)
    done += sum(len(u["seeds"]) for u in evals if u["key"] in state["done"])
    return {
        "evaluations_done": done,
        "evaluations_total": total,
        "iteration": None,
        "iterations": None,
        "best_fitness": None,
        "history": [],
    }


def new_state(checkpoint: bytes | None) -> dict[str, Any]:
    if checkpoint is None:
        return {"done": {}, "opt_states": {}, "opt_flown": {}}
    return json.loads(checkpoint)  # type: ignore[no-any-return]


async def _optimise(submit: Submit, unit: dict[str, Any], state: dict[str, Any], chunk_s: float) -> bool:
    """One chunk of an optimisation; True when it is finished."""
    blob = state["opt_states"].get(unit["key"])
    out = await submit(
        optimise_chunk,
        unit["mission"],
        unit["request"],
        None if blob is None else base64.b64decode(blob),
        chunk_s,
    )
    missions = 1 + len(unit["request"]["also_missions"])
    state["opt_flown"][unit["key"]] = (
        out["progress"]["evaluations_done"] * unit["request"]["episodes"] * missions
    )
    if not out["done"]:
        state["opt_states"][unit["key"]] = base64.b64encode(out["checkpoint"]).decode()
        return False
    state["opt_states"].pop(unit["key"], None)
    document = out["rules_document"]
    state["done"][unit["key"]] = {
        "rules": document["rules"],
        "final_fitness": out["result"]["best_fitness"],
        "fitness_history": document["provenance"]["fitness_history"],
        "training_time_s": out["result"]["training_time_s"],
    }
    return True


async def _evaluate(
    submit: Submit, request: dict[str, Any], unit: dict[str, Any], state: dict[str, Any]
) -> None:
    variant = next(v for v in variants(request["plan"]) if v.label == unit["variant"])
    rules = None
    if unit["needs"] is not None:
        rules = state["done"][unit["needs"]]["rules"]
    elif variant.rules == "random":
        rules = random_rules(request["plan"]["seed"], unit["rule_set"])
    mission_json = unit_mission(request, unit, variant, rules)
    episodes = await submit(
        fly_experiment_batch, mission_json, variant.kind, unit["seeds"], unit["series_seeds"]
    )
    state["done"][unit["key"]] = {
        "mission_index": unit["mission_index"],
        "variant": unit["variant"],
        "setting": unit["setting"],
        "rule_set": unit["rule_set"],
        "episodes": episodes,
    }


async def drive_experiment(
    request: dict[str, Any],
    submit: Submit,
    save: SaveCheckpoint,
    *,
    workers: int,
    checkpoint: bytes | None = None,
    chunk_s: float = 30.0,
    save_every_s: float = SAVE_EVERY_S,
    code: str | None = None,
) -> dict[str, Any] | None:
    """Fly what ``checkpoint`` has not; the finished state (``state["done"]``: every piece's outcome)
    or None when ``save`` says the experiment was cancelled. The checkpoint is saved at most every
    ``save_every_s`` (it grows with the episodes: tens of MB at paper scale) and at the end. ``code``,
    the fingerprint of the code flying it (``server.experiment.reuse.code_fingerprint``), goes into
    the state as ``state["code"]``: another experiment can then take its pieces."""
    state = new_state(checkpoint)
    if code is not None:
        state["code"] = code
    last_save = time.monotonic()
    opts = [u for u in optimisation_units(request) if u["key"] not in state["done"]]
    evals = [u for u in evaluation_units(request) if u["key"] not in state["done"]]
    in_flight: dict[asyncio.Task[Any], tuple[str, dict[str, Any]]] = {}
    try:
        while opts or evals or in_flight:
            while len(in_flight) < workers:
                if opts:
                    unit = opts.pop(0)
                    task = asyncio.ensure_future(_optimise(submit, unit, state, chunk_s))
                    in_flight[task] = ("opt", unit)
                    continue
                ready = next((u for u in evals if u["needs"] is None or u["needs"] in state["done"]), None)
                if ready is None:
                    break
                evals.remove(ready)
                in_flight[asyncio.ensure_future(_evaluate(submit, request, ready, state))] = ("eval", ready)
            if not in_flight:
                raise RuntimeError("an evaluation waits for an optimisation that is not planned")
            finished, _ = await asyncio.wait(in_flight, return_when=asyncio.FIRST_COMPLETED)
            for task in finished:
                kind, unit = in_flight.pop(task)
                if kind == "opt" and not task.result():
                    opts.insert(0, unit)  # go on with it next
                else:
                    task.result()
            over = not (opts or evals or in_flight)
            if over or time.monotonic() - last_save >= save_every_s:
                last_save = time.monotonic()
                blob = json.dumps(state, allow_nan=False).encode()
                if not save(experiment_progress(request, state), blob):
                    return None
    finally:
        for task in in_flight:
            task.cancel()
    return state

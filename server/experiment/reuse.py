"""Take the finished pieces of another experiment that a plan would fly the same way.

A plan extended (a sweep, a planner, an evaluation mission added) shares most of its pieces with
the plan it grew from. A piece is the same when what decides its outcome is: for an optimisation
its method, task kind, seed, budget and training missions' texts; for an evaluation batch its
mission's SHA-256, planner variant, setting, rule set, seeds and, when it flies optimised rules,
the optimisation that made them; the experiment's seed for both (random rule sets); and the code
that flies them (``code_fingerprint``: a hash of the sources that decide an outcome). Its key may
differ (keys number the evaluation missions in plan order): the outcome is filed under the new one.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from server.experiment.work import evaluation_units, optimisation_units

__all__ = ["code_fingerprint", "piece_signatures", "reuse_finished", "take_pieces"]

ROOT = Path(__file__).resolve().parents[2]
# the sources an outcome depends on: the planner, the missions' compile step, the metrics and the
# experiment's own work (what a piece flies and how it is scored)
FINGERPRINTED = ("planner", "missions", "server/experiment", "server/analysis", "server/jobs/tasks.py")


def code_fingerprint() -> str:
    """SHA-256 over the Python sources that decide a piece's outcome (``FINGERPRINTED``)."""
    digest = hashlib.sha256()
    for part in FINGERPRINTED:
        path = ROOT / part
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path] if path.exists() else []
        for file in files:
            digest.update(str(file.relative_to(ROOT)).encode())
            digest.update(file.read_bytes())
    return digest.hexdigest()


def _digest(content: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(content, sort_keys=True, allow_nan=False).encode()).hexdigest()


def piece_signatures(request: dict[str, Any]) -> dict[str, str]:
    """Every piece's key of the plan ``request`` -> the signature of what decides its outcome."""
    seed = request["plan"]["seed"]
    signatures = {}
    for unit in optimisation_units(request):
        content = {k: unit[k] for k in ("method", "task_kind", "seed", "mission", "request")}
        signatures[unit["key"]] = _digest({**content, "experiment_seed": seed})
    for unit in evaluation_units(request):
        fields = ("variant", "setting", "path", "value", "rule_set", "seeds", "series_seeds")
        content = {k: unit[k] for k in fields}
        content["mission"] = request["evaluate"][unit["mission_index"]]["sha256"]
        content["rules_from"] = None if unit["needs"] is None else signatures[unit["needs"]]
        signatures[unit["key"]] = _digest({**content, "experiment_seed": seed})
    return signatures


def reuse_finished(request: dict[str, Any], state: dict[str, Any], old_request: dict[str, Any],
                   old_state: dict[str, Any]) -> int:
    """Copy into ``state`` (in place) every piece of ``request`` that ``old_state``, an experiment of
    ``old_request`` flown by the same code, finished the same way; returns how many."""
    old_keys = {signature: key for key, signature in piece_signatures(old_request).items()
                if key in old_state["done"]}
    units = {u["key"]: u for u in evaluation_units(request)}
    copied = 0
    for key, signature in piece_signatures(request).items():
        if key in state["done"] or signature not in old_keys:
            continue
        outcome = dict(old_state["done"][old_keys[signature]])
        if key in units:  # an evaluation batch: its mission's place in this plan
            outcome["mission_index"] = units[key]["mission_index"]
        state["done"][key] = outcome
        copied += 1
    return copied


def take_pieces(request: dict[str, Any], state: dict[str, Any], old_request: Any, old_state: Any,
                old_code: Any) -> int:
    """``reuse_finished`` after checking that the other experiment says which plan made it and was
    flown by this code (``old_code``, its ``code_fingerprint``); ValueError (a sentence about the other
    experiment's pieces) if it does not or was not."""
    if not isinstance(old_request, dict) or not isinstance(old_state, dict) or not isinstance(old_code, str):
        raise ValueError("does not say which plan and code made it (written by an older version): its pieces "
                         "cannot be checked, fly them again")
    if old_code != code_fingerprint():
        raise ValueError("was flown by other code than this: its pieces may differ, fly them again")
    return reuse_finished(request, state, old_request, old_state)

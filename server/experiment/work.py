"""An experiment's work: the optimisations, the planner variants and the evaluation batches.

Every piece is plain data with a key (the checkpoint records finished keys), so the driver can run
them in any order its executor likes and a resumed experiment skips what is done:

- ``opt/METHOD/TASK_KIND/SEED``: one rule optimisation (``server.jobs.tasks.optimise_chunk``) on the
  training missions of that task kind, at the plan's budget;
- ``eval/MISSION/VARIANT/SETTING/RULE_SET/FIRST_SEED``: one variant flown on one evaluation mission
  under one setting (``base`` or a sweep's ``path=value``) over a batch of evaluation seeds, with
  one rule set (an optimised or random variant has one per optimiser seed).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from missions.limits import MAX_TRAINING_MISSIONS
from missions.rules_file import inline_rules
from planner.fuzzy import CONSEQUENT_NAMES, fixed_rules
from planner.rule_encoding import RuleEncoding
from server.experiment.plan import METHOD_OF_PLANNER, PlanError, apply_setting, planner_kind

__all__ = [
    "planned_episodes",
    "Variant",
    "variants",
    "settings",
    "optimisation_units",
    "evaluation_units",
    "unit_mission",
    "random_rules",
    "EVAL_BATCH_SEEDS",
    "SERIES_EPISODES",
    "BASE",
]

EVAL_BATCH_SEEDS = 10
SERIES_EPISODES = 20  # episodes per planner and mission whose time series the figures show
BASE = "base"
_K_REP = CONSEQUENT_NAMES.index("k_rep")


@dataclass(frozen=True)
class Variant:
    """A planner as flown: ``label`` (what tables show), its mission planner ``kind``, fuzzy
    Q-learning on, its rules (``fixed``, ``optimised``, ``random`` or none) and the ablation."""

    label: str
    kind: str
    fql: bool
    rules: str | None
    ablation: str | None = None

    @property
    def method(self) -> str | None:
        return METHOD_OF_PLANNER.get(self.kind) if self.rules == "optimised" else None


def _variant(name: str, ablation: str | None = None) -> Variant:
    kind = planner_kind(name)
    rules = "optimised" if kind in METHOD_OF_PLANNER else ("fixed" if kind == "fixed_fuzzy" else None)
    label = name if ablation is None else f"{name}/{ablation}"
    return Variant(label, kind, name.endswith("+fql"), rules, ablation)


def variants(plan: dict[str, Any]) -> list[Variant]:
    """The plan's planners, then each ablation's variants (a planner without the layer an ablation
    removes has no variant of it: LOS has neither field nor guard, the carrot no field)."""
    out = [_variant(name) for name in plan["planners"]]
    for ablation in plan["ablations"]:
        if ablation == "random_rules":
            out.append(Variant("random_rules", "fixed_fuzzy", False, "random", ablation))
            continue
        for name in plan["planners"]:
            kind = planner_kind(name)
            if kind == "los" or (ablation == "no_repulsion" and kind == "carrot"):  # LOS: its own integral
                continue
            out.append(_variant(name, ablation))
    return out


def settings(plan: dict[str, Any]) -> list[tuple[str, str | None, Any]]:
    """``(label, dotted path, value)`` of the base setting and of every sweep value (an object's
    fields in sorted order: one label for a setting however a plan orders them)."""
    out: list[tuple[str, str | None, Any]] = [(BASE, None, None)]
    for path, values in plan["sweeps"].items():
        out.extend((f"{path}={json.dumps(value, sort_keys=True)}", path, value) for value in values)
    return out


def _task_kinds(request: dict[str, Any]) -> list[str]:
    evaluated = {m["task_kind"] for m in request["evaluate"]}
    kinds: list[str] = []
    for m in request["train"]:
        if m["task_kind"] in evaluated and m["task_kind"] not in kinds:
            kinds.append(m["task_kind"])
    return kinds


def _tuning_scope(opt: dict[str, Any], task_kind: str) -> str:
    """What the optimisers move for ``task_kind``'s rule sets: its ``tune_by_task`` entry, else ``tune``."""
    return str(opt.get("tune_by_task", {}).get(task_kind, opt.get("tune", "all")))


def _clearance(opt: dict[str, Any]) -> dict[str, Any]:
    margin = opt.get("clearance_margin_m")
    return {} if margin is None else {"clearance_margin_m": margin}


def optimisation_units(request: dict[str, Any]) -> list[dict[str, Any]]:
    """One optimisation per method, task kind (trained on and evaluated) and optimiser seed."""
    plan = request["plan"]
    opt = plan["optimiser"]
    units = []
    for kind in _task_kinds(request):
        missions = [m for m in request["train"] if m["task_kind"] == kind]
        if len(missions) > MAX_TRAINING_MISSIONS:
            raise PlanError.at("train", f"at most {MAX_TRAINING_MISSIONS} {kind} missions train one rule set")
        for method in opt["methods"]:
            for seed in range(opt["seeds"]):
                units.append(
                    {
                        "key": f"opt/{method}/{kind}/{seed}",
                        "method": method,
                        "task_kind": kind,
                        "seed": seed,
                        "mission": missions[0]["text"],
                        "request": {
                            "method": method,
                            "population": opt["population"],
                            "iterations": opt["iterations"],
                            "seed": seed,
                            "episodes": opt["episodes"],
                            "train_time_s": None,
                            "trust": None,
                            "tune": _tuning_scope(opt, kind),
                            "evaporation": None,
                            "pso_constants": opt.get("pso_constants"),
                            # only when set: a piece of a plan without it keeps its signature
                            **_clearance(opt),
                            "also_missions": [m["text"] for m in missions[1:]],
                        },
                        "evaluations_total": opt["population"]
                        * opt["iterations"]
                        * opt["episodes"]
                        * len(missions),
                    }
                )
    return units


def _rule_sets(plan: dict[str, Any], variant: Variant) -> list[int | None]:
    return list(range(plan["optimiser"]["seeds"])) if variant.rules in ("optimised", "random") else [None]


def evaluation_units(request: dict[str, Any]) -> list[dict[str, Any]]:
    """Every variant on every evaluation mission, under every setting (sweeps: the plan's planners
    only), over the evaluation seeds in batches; an optimised variant's batch names the
    optimisation whose rules it flies (``needs``)."""
    plan = request["plan"]
    seeds = list(range(plan["eval_seeds"]))
    units = []
    for index, mission in enumerate(request["evaluate"]):
        for variant in variants(plan):
            for label, path, value in settings(plan):
                if label != BASE and variant.ablation is not None:
                    continue
                rule_sets = _rule_sets(plan, variant)
                for rule_set in rule_sets:
                    series = [
                        k
                        for k in seeds[:SERIES_EPISODES]
                        if rule_set is None or k % len(rule_sets) == rule_set
                    ]
                    for start in range(0, len(seeds), EVAL_BATCH_SEEDS):
                        batch = seeds[start : start + EVAL_BATCH_SEEDS]
                        needs = (
                            f"opt/{variant.method}/{mission['task_kind']}/{rule_set}"
                            if variant.method is not None
                            else None
                        )
                        units.append(
                            {
                                "key": f"eval/{index}/{variant.label}/{label}/{rule_set}/{start}",
                                "mission_index": index,
                                "variant": variant.label,
                                "setting": label,
                                "path": path,
                                "value": value,
                                "rule_set": rule_set,
                                "seeds": batch,
                                "series_seeds": [k for k in batch if k in series]
                                if label == BASE and variant.ablation is None
                                else [],
                                "needs": needs,
                            }
                        )
    return units


def planned_episodes(request: dict[str, Any]) -> int:
    """The episodes the plan flies, counted without listing its pieces (a size check before any
    work is laid out): the optimisations' candidates x episodes x missions, and the evaluations."""
    plan = request["plan"]
    total = sum(u["evaluations_total"] for u in optimisation_units(request))
    n_settings = len(settings(plan))
    for variant in variants(plan):
        per_mission = len(_rule_sets(plan, variant)) * plan["eval_seeds"]
        total += len(request["evaluate"]) * per_mission * (1 if variant.ablation is not None else n_settings)
    return total


def random_rules(plan_seed: int, rule_set: int) -> dict[str, Any]:
    """Rule set ``rule_set`` of the ``random_rules`` ablation: uniform in the optimiser's box, drawn
    from the plan's seed (the same plan draws the same sets)."""
    encoding = RuleEncoding.default()
    box = encoding.bounds()
    rng = np.random.default_rng([plan_seed, rule_set])
    return inline_rules(encoding.decode(rng.uniform(box[:, 0], box[:, 1]), name=f"random {rule_set}"))


def unit_mission(
    request: dict[str, Any], unit: dict[str, Any], variant: Variant, rules: dict[str, Any] | None
) -> str:
    """The mission JSON a batch flies: the evaluation mission under the batch's setting, with the
    variant's planner, rules (inline), Q-learning and ablation."""
    data = json.loads(request["evaluate"][unit["mission_index"]]["text"])
    if unit["path"] is not None:
        data = apply_setting(data, unit["path"], unit["value"])
    planner = data.setdefault("planner", {})
    planner["kind"] = variant.kind
    if variant.rules == "fixed":
        rules = inline_rules(fixed_rules())
    if rules is not None:
        rules = {**rules, "consequents": [list(row) for row in rules["consequents"]]}
        if variant.ablation == "no_repulsion":
            for row in rules["consequents"]:
                row[_K_REP] = 0.0
        planner["rules"] = rules
    if variant.fql:
        planner["q_learning"] = {**planner.get("q_learning", {}), "enabled": True}
    if variant.ablation == "no_repulsion" and variant.kind == "apf":
        planner["apf"] = {**planner.get("apf", {}), "k_rep": 0.0}
    if variant.ablation == "no_guard":
        planner["guard"] = {**planner.get("guard", {}), "enabled": False}
    if variant.ablation == "no_wall_integral":
        planner["los"] = {**planner.get("los", {}), "every_planner_on_wall": False}
    return json.dumps(data)

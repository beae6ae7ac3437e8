"""``results.json`` of an experiment: per planner, mission and metric the mean, its 95 % interval and
n; paired comparisons with Wilcoxon and Holm-adjusted p; each optimiser run's final fitness; the
bands the figures draw.

Units of analysis. A baseline's episodes are its evaluation seeds (``n`` = eval seeds). An optimised
(or random-rules) planner flies each evaluation seed with every optimiser seed's rule set; the
spread that matters is the training's, so its interval is over its rule sets, each the mean of its
episodes (``n`` = optimiser seeds), and ``episodes`` counts them all. Comparisons pair evaluation
seeds: an optimised planner's value for seed ``k`` is the mean over its rule sets. Every pair of the
plan's planners is compared on each evaluation mission (base setting) on the task kind's compared
metrics, and each ablation variant with the planner it ablates; all p values of a file are one Holm
family. A comparison flags mean speeds more than 5 % apart: accuracy may have been bought with speed.
"""

from __future__ import annotations

import hashlib
import itertools
from collections import defaultdict
from typing import Any

import numpy as np

from server.analysis.comparison import SPEED_MISMATCH, headline_metrics
from server.experiment.statistics import holm, mean_interval, paired_p_value
from server.experiment.work import BASE, optimisation_units, settings, variants

__all__ = ["experiment_results", "row_rng", "COMPARED_METRICS", "RESULTS_FORMAT"]

RESULTS_FORMAT = "auv-experiment-results/1"
COMPARED_METRICS = {
    "wall_following": ("wall_distance_rmse_m", "collisions"),
    "target_following": ("target_band_frac", "target_distance_rmse_m"),
    "waypoints": ("duration_s", "min_clearance_m"),
    "coverage": ("duration_s", "min_clearance_m"),
}


def _episodes(state: dict[str, Any]) -> dict[tuple[int, str, str], dict]:
    """``(mission, variant, setting) -> {rule_set: {seed: episode}}``."""
    out: dict[tuple[int, str, str], dict] = defaultdict(lambda: defaultdict(dict))
    for key, batch in state["done"].items():
        if key.startswith("eval/"):
            by_rule_set = out[(batch["mission_index"], batch["variant"], batch["setting"])]
            for episode in batch["episodes"]:
                by_rule_set[batch["rule_set"]][episode["seed"]] = episode
    return out


def _values(by_rule_set: dict, metric: str) -> tuple[list[float], dict[int, float]]:
    """Interval units (per rule set means, or per episode with one rule set) and per-seed values."""
    per_seed: dict[int, list[float]] = defaultdict(list)
    units: list[float] = []
    # in the order of rule sets and seeds, not of the batches' finishing: the same sums every time
    for rule_set in sorted(by_rule_set, key=lambda r: -1 if r is None else r):
        episodes = dict(sorted(by_rule_set[rule_set].items()))
        values = [
            float(e["metrics"][metric]) for e in episodes.values() if e["metrics"].get(metric) is not None
        ]
        for seed, e in episodes.items():
            if e["metrics"].get(metric) is not None:
                per_seed[seed].append(float(e["metrics"][metric]))
        if len(by_rule_set) > 1:
            if values:
                units.append(float(np.mean(values)))
        else:
            units.extend(values)
    return units, {seed: float(np.mean(v)) for seed, v in per_seed.items()}


def _in_plan_order(request: dict[str, Any], episodes: dict) -> list[tuple[tuple[int, str, str], dict]]:
    plan = request["plan"]
    order = {v.label: k for k, v in enumerate(variants(plan))}
    setting_order = {label: k for k, (label, _, _) in enumerate(settings(plan))}
    return sorted(
        episodes.items(), key=lambda item: (item[0][0], setting_order[item[0][2]], order[item[0][1]])
    )


def row_rng(seed: int, *key: str) -> np.random.Generator:
    """The bootstrap's generator for one results row: seeded by the experiment's ``seed`` and the
    row's ``key`` (planner, mission, setting, metric) alone, so that a row's interval does not
    depend on which other rows the plan has (a sweep added leaves the others where they were)."""
    digest = hashlib.sha256("\x1f".join(key).encode()).digest()
    return np.random.default_rng([seed, 1, int.from_bytes(digest[:8], "little")])


def _metric_rows(request: dict[str, Any], episodes: dict) -> list[dict[str, Any]]:
    seed = request["plan"]["seed"]
    rows = []
    for (index, variant, setting), by_rule_set in _in_plan_order(request, episodes):
        mission = request["evaluate"][index]
        for metric in headline_metrics(mission["task_kind"]):
            units, _ = _values(by_rule_set, metric)
            if not units:
                continue
            mean, (low, high) = mean_interval(units, row_rng(seed, variant, mission["name"], setting, metric))
            rows.append(
                {
                    "planner": variant,
                    "mission": mission["name"],
                    "setting": setting,
                    "metric": metric,
                    "mean": mean,
                    "ci95": [low, high],
                    "n": len(units),
                    "episodes": sum(len(e) for e in by_rule_set.values()),
                }
            )
    return rows


def _pairs(request: dict[str, Any]) -> list[tuple[str, str]]:
    plan = request["plan"]
    pairs = list(itertools.combinations(plan["planners"], 2))
    pairs += [
        (v.label, v.label.rsplit("/", 1)[0])
        for v in variants(plan)
        if v.ablation is not None and v.ablation != "random_rules"
    ]
    if "random_rules" in plan["ablations"] and "fixed_fuzzy" in plan["planners"]:
        pairs.append(("random_rules", "fixed_fuzzy"))
    return pairs


def _comparisons(request: dict[str, Any], episodes: dict) -> list[dict[str, Any]]:
    rows = []
    for index, mission in enumerate(request["evaluate"]):
        for a, b in _pairs(request):
            ea, eb = episodes.get((index, a, BASE)), episodes.get((index, b, BASE))
            if ea is None or eb is None:
                continue
            _, speed_a = _values(ea, "mean_speed_mps")
            _, speed_b = _values(eb, "mean_speed_mps")
            mean_a = np.mean(list(speed_a.values())) if speed_a else np.nan
            mean_b = np.mean(list(speed_b.values())) if speed_b else np.nan
            ratio = float(mean_a / mean_b) if mean_b > 0 else None
            for metric in COMPARED_METRICS.get(mission["task_kind"], COMPARED_METRICS["waypoints"]):
                _, va = _values(ea, metric)
                _, vb = _values(eb, metric)
                seeds = sorted(set(va) & set(vb))
                diff = [va[s] - vb[s] for s in seeds]
                rows.append(
                    {
                        "a": a,
                        "b": b,
                        "mission": mission["name"],
                        "metric": metric,
                        "p": paired_p_value([va[s] for s in seeds], [vb[s] for s in seeds]),
                        "n": len(seeds),
                        "mean_difference": float(np.mean(diff)) if diff else None,
                        "speed_ratio": ratio,
                        "speed_mismatch": ratio is not None and abs(ratio - 1.0) > SPEED_MISMATCH,
                    }
                )
    for row, adjusted in zip(rows, holm([r["p"] for r in rows]), strict=True):
        row["p_holm"] = adjusted
    return rows


def _optimiser_runs(request: dict[str, Any], state: dict[str, Any]) -> list[dict[str, Any]]:
    return [
        {
            "method": u["method"],
            "seed": u["seed"],
            "task_kind": u["task_kind"],
            "final_fitness": state["done"][u["key"]]["final_fitness"],
            "fitness_history": state["done"][u["key"]]["fitness_history"],
            "training_time_s": state["done"][u["key"]]["training_time_s"],
            "rules": state["done"][u["key"]]["rules"],
        }
        for u in optimisation_units(request)
        if u["key"] in state["done"]
    ]


def _bands(request: dict[str, Any], episodes: dict) -> list[dict[str, Any]]:
    """Per evaluation mission and planner: the median and 10-90 % band over the recorded episodes
    of the distance to the wall or target and of the heading, on a common time grid."""
    out = []
    for (index, variant, setting), by_rule_set in _in_plan_order(request, episodes):
        if setting != BASE:
            continue
        series = [
            by_rule_set[r][k]["series"]
            for r in sorted(by_rule_set, key=lambda r: -1 if r is None else r)
            for k in sorted(by_rule_set[r])
            if by_rule_set[r][k]["series"]
        ]
        if not series:
            continue
        length = min(len(s["t_s"]) for s in series)
        entry: dict[str, Any] = {
            "mission": request["evaluate"][index]["name"],
            "planner": variant,
            "episodes": len(series),
            "t_s": series[0]["t_s"][:length],
        }
        for name in ("distance_m", "heading_deg"):
            table = np.array(
                [[np.nan if v is None else v for v in s[name][:length]] for s in series], dtype=float
            )
            if np.all(np.isnan(table)):
                continue
            with np.errstate(all="ignore"):
                p10, p50, p90 = np.nanpercentile(table, [10.0, 50.0, 90.0], axis=0)
            entry[name] = {"p10": _rounded(p10), "p50": _rounded(p50), "p90": _rounded(p90)}
        out.append(entry)
    return out


def _rounded(values: np.ndarray) -> list[float | None]:
    return [None if not np.isfinite(v) else round(float(v), 3) for v in values]


def _mission_row(m: dict[str, Any]) -> dict[str, Any]:
    """A plan mission as the results name it; with the stored mission's id where the plan named one
    (the studio's "Extend" picks the same saved missions by it: names need not be unique)."""
    row = {"name": m["name"], "sha256": m["sha256"], "task_kind": m["task_kind"]}
    if m.get("mission_id"):
        row["mission_id"] = m["mission_id"]
    return row


def experiment_results(request: dict[str, Any], state: dict[str, Any]) -> dict[str, Any]:
    """The whole ``results.json`` of a finished experiment."""
    episodes = _episodes(state)
    return {
        "format": RESULTS_FORMAT,
        "plan": request["plan"],
        "train": [_mission_row(m) for m in request["train"]],
        "evaluate": [_mission_row(m) for m in request["evaluate"]],
        "settings": [label for label, _, _ in settings(request["plan"])],
        "results": _metric_rows(request, episodes),
        "comparisons": _comparisons(request, episodes),
        "optimiser_runs": _optimiser_runs(request, state),
        "bands": _bands(request, episodes),
    }

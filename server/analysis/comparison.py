"""Compare planners on one mission over paired seeds (the paper's Figures 5 and 7, with statistics).

Every planner flies the same seeds (paired: seed ``k`` means the same sonar noise, dropouts and
gust for each planner), in one batch per planner. Each metric is summarised by its median and
inter-quartile range; a planner's headline metric is compared with ``fixed_fuzzy``'s by the
Wilcoxon signed-rank test over the seeds (two-sided; None when it cannot be computed). Every table
shows ``mean_speed_mps``, and a planner whose median mean speed differs from ``fixed_fuzzy``'s by
more than 5 % is flagged: a gain in accuracy may then be one of slowness.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from missions.schema import Mission
from planner.fuzzy import FuzzyRules
from planner.run_metrics import compute_metrics
from server.flight import compile_flight, fly

__all__ = ["PlannerSummary", "compare_planners", "fly_seeds", "summarise_planners", "headline_metrics",
           "SPEED_MISMATCH"]

HEADLINES = {
    "wall_following": ("wall_distance_rmse_m", "wall_distance_max_err_m", "heading_rate_rms_dps",
                       "duration_s", "collisions", "reached_goal", "mean_speed_mps"),
    "target_following": ("target_band_frac", "target_distance_rmse_m", "target_distance_min_m",
                         "target_distance_max_m", "track_losses", "target_track_switches",
                         "heading_rate_rms_dps", "mean_speed_mps"),
    "waypoints": ("path_length_m", "duration_s", "min_clearance_m", "collisions", "reached_goal",
                  "heading_rate_rms_dps", "mean_speed_mps"),
}
# mean speeds further apart than this (relative): accuracy may have been bought with speed
SPEED_MISMATCH = 0.05


def headline_metrics(task_kind: str) -> tuple[str, ...]:
    """The metrics a comparison table shows for a task kind (coverage as waypoints)."""
    return HEADLINES.get(task_kind, HEADLINES["waypoints"])


@dataclass(frozen=True)
class PlannerSummary:
    """One planner's runs: per-seed metrics and, per metric, median and IQR (None if no values)."""

    planner: str
    per_seed: list[dict[str, Any]]
    median: dict[str, float | None]
    iqr: dict[str, float | None]
    p_value_vs_fixed: float | None
    speed_ratio_vs_fixed: float | None = None  # median mean speed over fixed_fuzzy's

    @property
    def speed_mismatch(self) -> bool:
        """Its mean speed differs from fixed_fuzzy's by more than ``SPEED_MISMATCH``: compare with care."""
        return self.speed_ratio_vs_fixed is not None and abs(self.speed_ratio_vs_fixed - 1.0) > SPEED_MISMATCH


def _numbers(runs: Sequence[Mapping[str, Any]], key: str) -> np.ndarray:
    values = [float(r[key]) for r in runs if r.get(key) is not None]
    return np.array(values, dtype=np.float64)


def fly_seeds(mission: Mission, planner: str, seeds: Sequence[int],
              rules: FuzzyRules | None = None) -> list[dict[str, Any]]:
    """Metrics of ``planner`` on ``mission`` for each of ``seeds``, flown as one batch."""
    result = fly(compile_flight(mission, planner_kind=planner, rules=rules), seeds, record_pings=False)
    return [compute_metrics(result, b) for b in range(len(seeds))]


def compare_planners(mission: Mission, planners: Sequence[str], seeds: Sequence[int],
                     rules: Mapping[str, FuzzyRules] | None = None) -> list[PlannerSummary]:
    """Fly ``planners`` on ``mission`` with each of ``seeds``; ``rules`` gives rule sets per kind."""
    rules = rules or {}
    runs = {kind: fly_seeds(mission, kind, seeds, rules.get(kind)) for kind in planners}
    return summarise_planners(runs, mission.task.kind)


def summarise_planners(runs: Mapping[str, Sequence[dict[str, Any]]], task_kind: str) -> list[PlannerSummary]:
    """Median, IQR and the paired test against ``fixed_fuzzy`` of per-seed metrics, per planner.

    ``runs[planner][k]`` are the metrics of seed ``k`` (the same seeds for every planner).
    """
    headline = headline_metrics(task_kind)[0]
    summaries = []
    for kind, per_seed in runs.items():
        median: dict[str, float | None] = {}
        iqr: dict[str, float | None] = {}
        for key in per_seed[0]:
            values = _numbers(per_seed, key)
            if values.size:
                q1, q2, q3 = np.percentile(values, [25.0, 50.0, 75.0])
                median[key], iqr[key] = float(q2), float(q3 - q1)
            else:
                median[key], iqr[key] = None, None
        p_value = None
        if kind != "fixed_fuzzy" and "fixed_fuzzy" in runs:
            ours = [r.get(headline) for r in per_seed]
            base = [r.get(headline) for r in runs["fixed_fuzzy"]]
            pairs = [(a, b) for a, b in zip(ours, base, strict=True) if a is not None and b is not None]
            diffs = [a - b for a, b in pairs]
            if len(pairs) >= 5 and any(d != 0.0 for d in diffs):
                from scipy.stats import wilcoxon  # here: scipy.stats takes a second to import

                p_value = float(wilcoxon([a for a, _ in pairs], [b for _, b in pairs]).pvalue)
        summaries.append(PlannerSummary(kind, list(per_seed), median, iqr, p_value))
    fixed = next((s for s in summaries if s.planner == "fixed_fuzzy"), None)
    base_speed = fixed.median.get("mean_speed_mps") if fixed is not None else None
    if base_speed:
        summaries = [replace(s, speed_ratio_vs_fixed=(s.median["mean_speed_mps"] or 0.0) / base_speed)
                     for s in summaries]
    return summaries

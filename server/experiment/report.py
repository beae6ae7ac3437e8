"""``report.md`` and the figures of an experiment's results: tables, one paragraph per finding, and
no claim the numbers do not make (a difference is called one only where its Holm-adjusted p is
below 0.05, and a speed mismatch is said beside it).

Figures (matplotlib, the ``plots`` extra) follow the paper's Figures 5 and 7: per evaluation mission
the distance to the wall or target and the heading against time, median and 10-90 % band over the
recorded episodes, one colour per planner.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from server.experiment.results import COMPARED_METRICS

__all__ = ["report_markdown", "write_figures", "mission_verdict", "ALPHA"]

ALPHA = 0.05


def _fmt(value: float | None) -> str:
    if value is None:
        return "-"
    return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"


def _setup(results: dict[str, Any]) -> list[str]:
    plan = results["plan"]
    opt = plan["optimiser"]
    lines = [
        "# Experiment report",
        "",
        "## Set-up",
        "",
        f"- Trained on: {', '.join(m['name'] for m in results['train'])}",
        f"- Evaluated on (never trained on): {', '.join(m['name'] for m in results['evaluate'])}",
        f"- Planners: {', '.join(plan['planners'])}; ablations: {', '.join(plan['ablations']) or 'none'}",
        f"- Optimiser: {', '.join(opt['methods'])}, {opt['seeds']} seeds, population {opt['population']} x "
        f"{opt['iterations']} iterations, {opt['episodes']} episode(s) per candidate"
        f"{_optimiser_options(opt)}",
        f"- Evaluation seeds: {plan['eval_seeds']}; settings: {', '.join(results['settings'])}",
        "- Means with 95 % BCa bootstrap intervals; an optimised planner's interval is over its "
        "optimiser seeds. Paired Wilcoxon tests over evaluation seeds, Holm-adjusted over the whole "
        "report.",
        "",
    ]
    return lines


def _optimiser_table(results: dict[str, Any]) -> list[str]:
    runs = results["optimiser_runs"]
    if not runs:
        return []
    lines = [
        "## Optimiser runs",
        "",
        "| method | task | seed | final fitness (lower is better) | training s |",
        "|---|---|---|---|---|",
    ]
    lines += [
        f"| {r['method']} | {r['task_kind']} | {r['seed']} | {_fmt(r['final_fitness'])} | "
        f"{_fmt(r['training_time_s'])} |"
        for r in runs
    ]
    return [*lines, ""]


def _mission_tables(results: dict[str, Any]) -> list[str]:
    lines: list[str] = []
    for mission in results["evaluate"]:
        for setting in results["settings"]:
            rows = [
                r for r in results["results"] if r["mission"] == mission["name"] and r["setting"] == setting
            ]
            if not rows:
                continue
            metrics = list(dict.fromkeys(r["metric"] for r in rows))
            planners = list(dict.fromkeys(r["planner"] for r in rows))
            title = mission["name"] if setting == "base" else f"{mission['name']}, {setting}"
            lines += [
                f"## {title}",
                "",
                "| planner | n | " + " | ".join(metrics) + " |",
                "|---|---|" + "---|" * len(metrics),
            ]
            for planner in planners:
                cells = {r["metric"]: r for r in rows if r["planner"] == planner}
                n = next(iter(cells.values()))["n"]
                lines.append(
                    f"| {planner} | {n} | "
                    + " | ".join(
                        f"{_fmt(c['mean'])} [{_fmt(c['ci95'][0])}, {_fmt(c['ci95'][1])}]"
                        if (c := cells.get(m))
                        else "-"
                        for m in metrics
                    )
                    + " |"
                )
            lines.append("")
    return lines


def _findings(results: dict[str, Any]) -> list[str]:
    """One paragraph per evaluation mission and compared metric: the pairs that differ after Holm's
    correction, or that none does."""
    lines = ["## Findings", ""]
    for mission in results["evaluate"]:
        for metric in COMPARED_METRICS.get(mission["task_kind"], COMPARED_METRICS["waypoints"]):
            lines += _finding(results, mission, metric)
    return lines


def _finding(results: dict[str, Any], mission: dict[str, Any], metric: str) -> list[str]:
    rows = [c for c in results["comparisons"] if c["mission"] == mission["name"] and c["metric"] == metric]
    significant = [c for c in rows if c["p_holm"] is not None and c["p_holm"] < ALPHA]
    if not rows:
        return []
    if not significant:
        return [
            f"On {mission['name']}, no pair of planners differs in {metric} after Holm's correction "
            f"({len(rows)} comparisons).",
            "",
        ]
    parts = []
    for c in significant:
        direction = "higher" if c["mean_difference"] > 0 else "lower"
        speed = (
            f"; mean speeds differ {abs(c['speed_ratio'] - 1.0):.0%}, compare with care"
            if c["speed_mismatch"]
            else ""
        )
        parts.append(
            f"{c['a']} is {direction} than {c['b']} by {_fmt(abs(c['mean_difference']))} "
            f"(Holm p {c['p_holm']:.2g}{speed})"
        )
    return [
        f"On {mission['name']}, {metric}: " + "; ".join(parts) + ". Other pairs do not differ "
        f"after correction ({len(rows) - len(significant)} of {len(rows)}).",
        "",
    ]


PAPER_PLANNERS = ("aco_pso_fuzzy", "aco_pso_fuzzy+fql")
BASELINES = ("fixed_fuzzy", "pso_fuzzy", "apf", "los", "carrot")
HIGHER_IS_BETTER = frozenset({"target_band_frac", "min_clearance_m", "reached_goal"})


def _verdict(comparison: dict[str, Any], paper: str) -> str:
    """``better``, ``worse`` or ``no difference`` for ``paper`` in ``comparison`` (Holm p < ALPHA)."""
    if comparison["p_holm"] is None or comparison["p_holm"] >= ALPHA or not comparison["mean_difference"]:
        return "no difference"
    paper_minus_other = comparison["mean_difference"] * (1.0 if comparison["a"] == paper else -1.0)
    higher = paper_minus_other > 0.0
    return "better" if higher == (comparison["metric"] in HIGHER_IS_BETTER) else "worse"


def mission_verdict(verdicts: list[str]) -> str:
    """A mission's verdict from its compared metrics' verdicts: ``better`` (better on one at least,
    worse on none), ``worse`` (the other way round), ``mixed`` (both) or ``no difference``."""
    better, worse = "better" in verdicts, "worse" in verdicts
    if better and worse:
        return "mixed"
    return "better" if better else "worse" if worse else "no difference"


def _paper_rows(results: dict[str, Any], paper: str, mission: dict[str, Any]) -> list[tuple[str, str, dict]]:
    """``(baseline, verdict, comparison)`` for ``paper`` on ``mission``, every compared metric."""
    rows = []
    for metric in COMPARED_METRICS.get(mission["task_kind"], COMPARED_METRICS["waypoints"]):
        for c in results["comparisons"]:
            if c["mission"] != mission["name"] or c["metric"] != metric or paper not in (c["a"], c["b"]):
                continue
            other = c["b"] if c["a"] == paper else c["a"]
            if other in BASELINES:
                rows.append((other, _verdict(c, paper), c))
    return rows


def _paper_against_baselines(results: dict[str, Any]) -> list[str]:
    """Two tables: the paper's planner against each baseline on each mission's compared metrics,
    and per mission and baseline the verdict over those metrics; plain counts of both."""
    papers = [p for p in PAPER_PLANNERS if p in results["plan"]["planners"]]
    if not papers:
        return []
    lines = [
        "## The paper's planner against the baselines",
        "",
        "Each row: the paper's planner against one baseline on one of the mission's compared metrics "
        "(paired over evaluation seeds, Holm-adjusted over the report).",
        "",
        "| planner | mission | metric | baseline | difference (planner - baseline) | Holm p | verdict "
        "| speeds |",
        "|---|---|---|---|---|---|---|---|",
    ]
    tally: dict[str, dict[str, int]] = {p: {"better": 0, "worse": 0, "no difference": 0} for p in papers}
    by_mission: dict[str, dict[str, dict[str, list[str]]]] = {p: {} for p in papers}
    for mission in results["evaluate"]:
        for paper in papers:
            for other, verdict, c in _paper_rows(results, paper, mission):
                tally[paper][verdict] += 1
                by_mission[paper].setdefault(other, {}).setdefault(mission["name"], []).append(verdict)
                sign = 1.0 if c["a"] == paper else -1.0
                difference = None if c["mean_difference"] is None else sign * c["mean_difference"]
                speed = (
                    ("differ by " + f"{abs(c['speed_ratio'] - 1.0):.0%}")
                    if c["speed_mismatch"]
                    else "matched"
                )
                lines.append(
                    f"| {paper} | {mission['name']} | {c['metric']} | {other} | {_fmt(difference)} | "
                    f"{_fmt(c['p_holm'])} | {verdict} | {speed} |"
                )
    lines.append("")
    for paper, counts in tally.items():
        total = sum(counts.values())
        lines.append(
            f"{paper} is better than a baseline in {counts['better']} of {total} comparisons, worse in "
            f"{counts['worse']}, and not distinguishable in {counts['no difference']}."
        )
    return [*lines, "", *_mission_verdicts(by_mission)]


def _mission_verdicts(by_mission: dict[str, dict[str, dict[str, list[str]]]]) -> list[str]:
    """Per paper planner and baseline: how many missions it is better, worse, mixed or level on."""
    lines = [
        "Per mission, over its compared metrics: better (better on one at least, worse on none), "
        "worse, mixed (better on one, worse on another) or no difference.",
        "",
        "| planner | baseline | better | worse | mixed | no difference |",
        "|---|---|---|---|---|---|",
    ]
    for paper, baselines in by_mission.items():
        for other, missions in baselines.items():
            counts: dict[str, list[str]] = {"better": [], "worse": [], "mixed": [], "no difference": []}
            for name, verdicts in missions.items():
                counts[mission_verdict(verdicts)].append(name)
            named = ("better", "worse", "mixed")
            cells = [
                f"{len(counts[k])}" + (f" ({', '.join(counts[k])})" if k in named and counts[k] else "")
                for k in (*named, "no difference")
            ]
            lines.append(f"| {paper} | {other} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def _optimiser_options(opt: dict[str, Any]) -> str:
    """The options a plan set beyond the paper's optimisation (none: nothing, as reports read before)."""
    said = []
    scopes = [f"{scope} on {kind}" for kind, scope in opt.get("tune_by_task", {}).items()]
    if opt.get("tune", "all") != "all":
        scopes.append(f"{opt['tune']} otherwise" if scopes else opt["tune"])
    if scopes:
        said.append(f"tuning scope {', '.join(scopes)}")
    if opt.get("clearance_margin_m") is not None:
        said.append(f"the fitness's clearance term with a {opt['clearance_margin_m']:g} m margin")
    return "; " + ", ".join(said) if said else ""


def report_markdown(results: dict[str, Any], figures: list[str] | None = None) -> str:
    """The report of ``results`` (``figures``: file names to link, relative to the report)."""
    lines = (
        _setup(results)
        + _paper_against_baselines(results)
        + _findings(results)
        + _mission_tables(results)
        + _optimiser_table(results)
    )
    if figures:
        lines += ["## Figures", ""] + [f"![{name}]({name})" for name in figures] + [""]
    return "\n".join(lines)


def write_figures(results: dict[str, Any], out_dir: Path) -> list[str]:
    """One PNG per evaluation mission (distance and heading against time, median and 10-90 % band);
    the file names written, relative to ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    for k, mission in enumerate(results["evaluate"]):
        bands = [b for b in results["bands"] if b["mission"] == mission["name"]]
        if not bands:
            continue
        fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
        for band in bands:
            for ax, name in ((top, "distance_m"), (bottom, "heading_deg")):
                if name not in band:
                    continue
                (line,) = ax.plot(band["t_s"], band[name]["p50"], label=band["planner"])
                lows = [float("nan") if v is None else v for v in band[name]["p10"]]
                highs = [float("nan") if v is None else v for v in band[name]["p90"]]
                ax.fill_between(band["t_s"], lows, highs, color=line.get_color(), alpha=0.2)
        target = "wall" if mission["task_kind"] == "wall_following" else "target"
        top.set_ylabel(f"distance to the {target} (m)")
        bottom.set_ylabel("heading (deg, unwrapped)")
        bottom.set_xlabel("time (s)")
        top.set_title(f"{mission['name']}: median and 10-90 % over episodes")
        top.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
        fig.tight_layout()
        name = f"figures/mission_{k}.png"
        (out_dir / "figures").mkdir(parents=True, exist_ok=True)
        fig.savefig(out_dir / name, dpi=90)
        plt.close(fig)
        names.append(name)
    return names

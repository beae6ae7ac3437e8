"""The tables and the convergence figure of docs/RESULTS.md (the paper's Figures 5 and 7, measured).

Flies fixed_fuzzy, the PSO, ACO-PSO and ACO_R rule sets (optionally each also with online fuzzy
Q-learning, ``--q-learning``), APF and LOS on one shipped example over
paired seeds (default 100-109, never used in training) and prints a markdown table of median [IQR]
per headline metric with the Wilcoxon p-value of the first metric against fixed_fuzzy. With
``--convergence PNG`` it also plots the best fitness so far against evaluations from the rule
files' provenance (equal budgets: same population, iterations and episodes).

    .venv/bin/python bench/paper_results.py missions/examples/canal_wall_following.json \
        --rules pso=missions/rules/wall_following.pso.json \
        --rules aco_pso=missions/rules/wall_following.aco_pso.json --rules aco=/tmp/wall_following.aco.json \
        --convergence docs/figures/convergence_canal.png
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from missions import load_mission
from missions.rules_file import load_rules
from server.analysis.comparison import fly_seeds, headline_metrics, summarise_planners

LABEL = {"pso": "pso_fuzzy", "aco_pso": "aco_pso_fuzzy", "aco": "aco_r_fuzzy"}


def _cell(summary: Any, key: str) -> str:
    med, iqr = summary.median.get(key), summary.iqr.get(key)
    if med is None:
        return "-"
    return f"{med:.3f} [{iqr:.3f}]" if iqr is not None else f"{med:.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mission", type=Path)
    parser.add_argument("--rules", action="append", default=[], help="METHOD=auv-rules file")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=100)
    parser.add_argument("--convergence", type=Path, default=None, help="write the convergence PNG here")
    parser.add_argument("--q-learning", action="store_true",
                        help="also fly fixed rules and each rule set with online fuzzy Q-learning on")
    args = parser.parse_args()
    mission = load_mission(args.mission)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    runs = {"fixed_fuzzy": fly_seeds(mission, "fixed_fuzzy", seeds)}
    switched_on = mission.model_dump(mode="json")
    switched_on["planner"]["q_learning"]["enabled"] = True
    learning = load_mission(switched_on)  # the same mission with fuzzy Q-learning switched on
    if args.q_learning:
        runs["fixed_fuzzy + fql"] = fly_seeds(learning, "fixed_fuzzy", seeds)
    histories = {}
    for item in args.rules:
        method, _, path = item.partition("=")
        rules, document = load_rules(path)
        runs[LABEL[method]] = fly_seeds(mission, "aco_pso_fuzzy", seeds, rules)
        histories[method] = document.provenance
        if args.q_learning:
            runs[LABEL[method] + " + fql"] = fly_seeds(learning, "aco_pso_fuzzy", seeds, rules)
    runs["apf"] = fly_seeds(mission, "apf", seeds)
    runs["los"] = fly_seeds(mission, "los", seeds)
    keys = headline_metrics(mission.task.kind)
    print(f"{mission.name}, seeds {seeds[0]}-{seeds[-1]} (median [IQR]; p: Wilcoxon on {keys[0]} vs fixed)")
    print("| planner | " + " | ".join(keys) + " | p |")
    print("|---" * (len(keys) + 2) + "|")
    for summary in summarise_planners(runs, mission.task.kind):
        p = "" if summary.p_value_vs_fixed is None else f"{summary.p_value_vs_fixed:.3g}"
        print(f"| {summary.planner} | " + " | ".join(_cell(summary, k) for k in keys) + f" | {p} |")
    if args.convergence is not None and histories:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4))
        for method, prov in histories.items():
            evaluations = [(k + 1) * prov.population for k in range(len(prov.fitness_history))]
            ax.plot(evaluations, prov.fitness_history, label=f"{method} (seed {prov.seed})")
            print(f"{method}: best {prov.best_fitness:.4f} after {prov.evaluations} evaluations, "
                  f"{prov.training_time_s:.0f} s")
        ax.set_xlabel("candidate evaluations")
        ax.set_ylabel(f"best fitness so far ({len(prov.seeds)} episodes each)")
        ax.set_title(f"rule optimisation on {mission.name}")
        ax.legend()
        ax.grid(alpha=0.3)
        args.convergence.parent.mkdir(parents=True, exist_ok=True)
        fig.tight_layout()
        fig.savefig(args.convergence, dpi=110)


if __name__ == "__main__":
    main()

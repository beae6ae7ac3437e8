"""``auv-studio``: validate, fly and optimise missions headless.

Results go to stdout (JSON with ``--json``), progress and errors to stderr. Exit codes: 0 success,
1 the run itself failed, 2 bad input (the message names the field).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from missions import MissionError, load_mission
from missions.bundled_rules import bundled_rules
from missions.compile import compile_mission
from missions.rules_file import MAX_TRAINING_MISSIONS, load_rules, rules_document
from missions.trajectory_export import trajectory_csv
from planner.errors import PlannerError
from planner.fuzzy import FuzzyRules
from planner.optimise import OptimiseProgress
from planner.rule_encoding import TUNING_SCOPES, RuleEncoding
from planner.rule_optimisation import optimise_rules, training_seeds
from planner.scenario import PLANNER_KINDS
from planner.simulator import SimProgress, simulate
from server.comparison import compare_planners, headline_metrics
from server.worker_tasks import optimisation_provenance, optimisation_scenario

__all__ = ["main", "build_parser"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="auv-studio", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    validate = sub.add_parser("validate", help="check a mission against auv-mission/1")
    validate.add_argument("mission", help="mission JSON file")
    run = sub.add_parser("run", help="fly a mission headless and print its metrics")
    run.add_argument("mission", help="mission JSON file")
    run.add_argument("--planner", choices=PLANNER_KINDS, help="override planner.kind")
    run.add_argument("--seed", type=_seed, help="override sim.seed (0 .. 2**32-1)")
    run.add_argument("--json", action="store_true", help="print the result as JSON")
    run.add_argument("--out", type=Path, help="write the trajectory as CSV to this file")
    run.add_argument("--rules", type=Path, help="fly this auv-rules/1 rule set (from optimize)")
    run.add_argument("--quiet", action="store_true", help="no progress on stderr")
    opt = sub.add_parser("optimize", help="optimise the fuzzy rules for a mission (ACO-PSO, PSO or ACO_R)")
    opt.add_argument("mission", nargs="+",
                     help=f"mission JSON file; up to {MAX_TRAINING_MISSIONS} of one task kind train one "
                          "rule set on all of them (the mean fitness, each relative to the hand-written "
                          "rules')")
    opt.add_argument("--method", choices=("aco_pso", "pso", "aco"), default="aco_pso")
    opt.add_argument("--population", type=_bounded(4, 1000, "population"), default=60)
    opt.add_argument("--iterations", type=_bounded(1, 10_000, "iterations"), default=150)
    opt.add_argument("--seed", type=_seed, default=0, help="the optimiser's seed")
    opt.add_argument("--episodes", type=_bounded(1, 20, "episodes"), default=2,
                     help="seeds every candidate flies (common random numbers), default 2")
    opt.add_argument("--train-time", type=float, default=None,
                     help="fly candidates for at most this many seconds of mission time")
    opt.add_argument("--tune", choices=TUNING_SCOPES, default="all",
                     help="what the optimiser moves: all 78 rule parameters; only the consequents of the "
                          "open-water rules (18); or every consequent, none less cautious than written (48); "
                          "memberships as written in both")
    opt.add_argument("--trust", type=float, default=None,
                     help="search only within this fraction (0-1] of each range around the hand-written "
                          "rules (default: the whole box)")
    opt.add_argument("--out", type=Path, help="write the rule set here (default: stdout)")
    opt.add_argument("--quiet", action="store_true", help="no progress on stderr")
    cmp_ = sub.add_parser("compare", help="fly several planners on the same seeds: median and IQR")
    cmp_.add_argument("mission", help="mission JSON file")
    cmp_.add_argument("--seeds", type=_bounded(1, 200, "seeds"), default=10, help="paired seeds 0..N-1")
    cmp_.add_argument("--planners", default=None,
                      help="comma-separated planner kinds (default: all five; an optimised kind flies the "
                           "mission's rules, --rules, or the set bundled for the mission's task, and is left "
                           "out of the default where there is none)")
    cmp_.add_argument("--rules", type=Path, action="append", default=[],
                      help="an auv-rules/1 file; flies as its planner kind (repeatable)")
    cmp_.add_argument("--json", action="store_true", help="print the comparison as JSON")
    bench = sub.add_parser("bench", help="closed-loop vehicle-steps/s of the full pipeline on a mission")
    bench.add_argument("mission", nargs="?", help="mission JSON file (default: the canal example)")
    bench.add_argument("--batch", type=_bounded(1, 1000, "batch"), action="append",
                       help="vehicles per batch (repeatable; default 1 and 60)")
    bench.add_argument("--repeats", type=_bounded(1, 20, "repeats"), default=3)
    serve = sub.add_parser("serve", help="run the studio service (REST API under /api, docs at /docs)")
    serve.add_argument("--host", default="127.0.0.1", help="address to listen on (default: loopback only)")
    serve.add_argument("--port", type=_bounded(0, 65535, "port"), default=8000)
    serve.add_argument("--data", type=Path, default=None,
                       help="SQLite store folder (default: $AUV_STUDIO_DATA or ~/.local/share/auv-studio)")
    serve.add_argument("--executor", choices=("local", "dask"), default="local",
                       help="where runs and jobs execute: a local process pool, or a Dask cluster")
    serve.add_argument("--dask-scheduler", metavar="ADDRESS", help="the Dask scheduler (tcp://host:8786)")
    serve.add_argument("--workers", type=_bounded(1, 64, "workers"), default=2,
                       help="local worker processes / work items in flight (default 2)")
    serve.add_argument("--cors-origin", action="append", default=[],
                       help="allow this browser origin (repeatable; default: no CORS)")
    cmp_.add_argument("--plot", type=Path, metavar="DIR",
                      help="also write PNG plots of seed 0 (trajectories, heading, distance, speed)")
    return parser


def _bounded(low: int, high: int, name: str) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{name} must be in {low} .. {high}")
        return value

    return parse


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"seed must be an integer, got {text!r}") from None
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError("seed must be in 0 .. 2**32-1")
    return value


class _Progress:
    """A one-line progress bar on stderr (redrawn in place on a terminal)."""

    def __init__(self, stream: TextIO, enabled: bool) -> None:
        self.stream = stream
        self.enabled = enabled
        self.tty = stream.isatty()

    def __call__(self, progress: SimProgress) -> bool:
        if self.enabled:
            frac = progress.step / max(progress.n_steps, 1)
            bar = "#" * int(30 * frac)
            line = f"[{bar:<30}] {100 * frac:5.1f}% step {progress.step}/{progress.n_steps}"
            self.stream.write(("\r" + line) if self.tty else (line + "\n"))
            self.stream.flush()
        return True

    def finish(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")


def _error(message: str) -> int:
    sys.stderr.write(f"auv-studio: {message}\n")
    return EXIT_USAGE


def _validate(args: argparse.Namespace) -> int:
    mission = load_mission(Path(args.mission))
    compile_mission(mission)
    sys.stdout.write(f"{args.mission}: valid auv-mission/1 ({mission.task.kind}, planner "
                     f"{mission.planner.kind})\n")
    return EXIT_OK


def _run(args: argparse.Namespace) -> int:
    mission = load_mission(Path(args.mission))
    rules = None
    planner_kind = args.planner
    if args.rules is not None:
        rules, document = load_rules(args.rules)
        planner_kind = planner_kind or document.provenance.planner_kind
        if not planner_kind.endswith("_fuzzy"):
            return _error(f"--rules needs a fuzzy planner, not {planner_kind}")
    scenario = compile_mission(mission, planner_kind=planner_kind, seed=args.seed, rules=rules)
    progress = _Progress(sys.stderr, enabled=not args.quiet)
    started = time.perf_counter()
    result = simulate(scenario, rngs=[np.random.default_rng(scenario.sim.seed)], on_frame=progress)
    progress.finish()
    wall_s = time.perf_counter() - started
    metrics = result.metrics(0)
    payload: dict[str, Any] = {
        "status": "succeeded",
        "mission": mission.name,
        "planner": scenario.planner.kind,
        "seed": scenario.sim.seed,
        "steps": int(result.n_rows[0] - 1),
        "wall_time_s": round(wall_s, 3),
        "metrics": metrics,
    }
    if args.out is not None:
        try:
            args.out.write_text(trajectory_csv(result, 0))
        except OSError as exc:
            return _error(f"--out: cannot write {args.out}: {exc.strerror}")
        payload["trajectory_csv"] = str(args.out)
    if args.json:
        sys.stdout.write(json.dumps(payload, indent=2, allow_nan=False) + "\n")
    else:
        sys.stdout.write(f"{mission.name}: planner {scenario.planner.kind}, seed {scenario.sim.seed}, "
                         f"{payload['steps']} steps in {wall_s:.2f} s\n")
        for key, value in metrics.items():
            shown = "-" if value is None else (f"{value:.3f}" if isinstance(value, float) else str(value))
            sys.stdout.write(f"  {key:<26} {shown}\n")
    return EXIT_OK


def _optimize(args: argparse.Namespace) -> int:
    if len(args.mission) > MAX_TRAINING_MISSIONS:
        return _error(f"optimize takes at most {MAX_TRAINING_MISSIONS} missions")
    missions = []
    for path in args.mission:
        try:
            missions.append(load_mission(Path(path)))
        except MissionError as exc:  # several files: say which one
            return _error(f"{path}: {exc}")
    mission, also = missions[0], missions[1:]
    if len({m.task.kind for m in missions}) > 1:
        kinds = ", ".join(f"{path} ({m.task.kind})" for path, m in zip(args.mission, missions, strict=True))
        return _error(f"the missions of one optimisation must share a task kind: {kinds}")
    max_time_s = min(compile_mission(m).sim.max_time_s for m in missions)
    if args.train_time is not None and not 1.0 <= args.train_time <= max_time_s:
        return _error(f"--train-time must be in 1 .. {max_time_s:g} s")
    if args.trust is not None and not 0.0 < args.trust <= 1.0:
        return _error("--trust must be in (0, 1]")
    scenarios = [optimisation_scenario(m, args.train_time) for m in missions]
    seeds = training_seeds(args.seed, args.episodes)
    started = time.perf_counter()
    budget = args.population * args.iterations

    def progress(p: OptimiseProgress) -> bool:
        if not args.quiet:
            frac = p.evaluations / budget
            line = (f"[{'#' * int(30 * frac):<30}] it {p.iteration}/{p.iterations} evals {p.evaluations}/"
                    f"{budget} best {p.best_cost:.4f} ({time.perf_counter() - started:.0f} s)")
            sys.stderr.write(("\r" + line) if sys.stderr.isatty() else (line + "\n"))
            sys.stderr.flush()
        return True

    rules, result = optimise_rules(scenarios, method=args.method, population=args.population,
                                   iterations=args.iterations, seeds=seeds,
                                   rng=np.random.default_rng(args.seed), callback=progress, trust=args.trust,
                                   encoding=RuleEncoding.for_scope(args.tune))
    if not args.quiet and sys.stderr.isatty():
        sys.stderr.write("\n")
    provenance = optimisation_provenance(mission, method=args.method, seed=args.seed, seeds=seeds,
                                         population=args.population, iterations=args.iterations,
                                         result=result, training_time_s=time.perf_counter() - started,
                                         trust=args.trust, tune=args.tune, also=also)
    text = json.dumps(rules_document(rules, provenance), indent=2, allow_nan=False) + "\n"
    if args.out is None:
        sys.stdout.write(text)
        return EXIT_OK
    try:
        args.out.write_text(text)
    except OSError as exc:
        return _error(f"--out: cannot write {args.out}: {exc.strerror}")
    names = ", ".join(m.name for m in missions)
    sys.stdout.write(f"{args.out}: {args.method} rules for {names}, best fitness {result.cost:.4f} "
                     f"after {result.evaluations} evaluations\n")
    return EXIT_OK


def _compare(args: argparse.Namespace) -> int:
    mission = load_mission(Path(args.mission))
    named = args.planners is not None
    planners = [p.strip() for p in args.planners.split(",") if p.strip()] if named else list(PLANNER_KINDS)
    unknown = [p for p in planners if p not in PLANNER_KINDS]
    if unknown or not planners:
        return _error(f"--planners: unknown planner {', '.join(unknown) or '(none)'}; "
                      f"choose from {', '.join(PLANNER_KINDS)}")
    rules: dict[str, FuzzyRules] = {}
    for path in args.rules:
        rule_set, document = load_rules(path)
        rules[document.provenance.planner_kind] = rule_set
        if document.provenance.planner_kind not in planners:
            planners.append(document.provenance.planner_kind)
    missing = [p for p in planners if p in ("pso_fuzzy", "aco_pso_fuzzy") and p not in rules
               and mission.planner.rules is None and bundled_rules(p, mission.task.kind) is None]
    if missing and named:
        return _error(f"{', '.join(missing)} needs an optimised rule set (none ships for {mission.task.kind} "
                      "missions): give --rules RULES.json")
    if missing:
        planners = [p for p in planners if p not in missing]
        sys.stderr.write(f"left out {', '.join(missing)}: no rule set ships for {mission.task.kind} missions "
                         "(give --rules RULES.json)\n")
    seeds = list(range(args.seeds))
    summaries = compare_planners(mission, planners, seeds, rules)
    if args.plot is not None:
        try:
            from server.plots import plot_comparison
        except ImportError:
            return _error("--plot needs matplotlib: pip install 'auv-mission-studio[plots]'")
        try:
            written = plot_comparison(mission, planners, args.plot, seed=seeds[0], rules=rules)
        except OSError as exc:
            return _error(f"--plot: cannot write to {args.plot}: {exc.strerror}")
        sys.stderr.write("plots: " + ", ".join(str(p) for p in written) + "\n")
    columns = headline_metrics(mission.task.kind)
    if args.json:
        payload = {"mission": mission.name, "seeds": seeds, "planners": [
            {"planner": s.planner, "median": s.median, "iqr": s.iqr, "p_value_vs_fixed": s.p_value_vs_fixed,
             "per_seed": s.per_seed} for s in summaries]}
        sys.stdout.write(json.dumps(payload, indent=2, allow_nan=False) + "\n")
        return EXIT_OK
    sys.stdout.write(f"{mission.name}: {len(seeds)} paired seeds, median [IQR]\n")
    sys.stdout.write(f"{'planner':<15}" + "".join(f"{c:>28}" for c in columns) + f"{'p vs fixed':>12}\n")
    for s in summaries:
        cells = []
        for c in columns:
            m, q = s.median.get(c), s.iqr.get(c)
            cells.append(f"{'-' if m is None else f'{m:.3f} [{q:.3f}]':>28}")
        p = "-" if s.p_value_vs_fixed is None else f"{s.p_value_vs_fixed:.3g}"
        sys.stdout.write(f"{s.planner:<15}" + "".join(cells) + f"{p:>12}\n")
    return EXIT_OK


def _bench(args: argparse.Namespace) -> int:
    path = Path(args.mission) if args.mission else Path(__file__).resolve().parents[1] / "missions" / \
        "examples" / "canal_wall_following.json"
    mission = load_mission(path)
    scenario = compile_mission(mission)
    simulate(scenario, rngs=[np.random.default_rng(0)], record_pings=False)  # load or compile kernels
    sys.stdout.write(f"{mission.name}: closed loop (sonar + grid + tracker + planner + vehicle), "
                     f"best of {args.repeats}\n")
    for batch in args.batch or [1, 60]:
        best = float("inf")
        steps = 0
        for _ in range(args.repeats):
            started = time.perf_counter()
            result = simulate(scenario, rngs=[np.random.default_rng(s) for s in range(batch)],
                              record_pings=False)
            best = min(best, time.perf_counter() - started)
            steps = int((result.n_rows - 1).sum())
        sys.stdout.write(f"  batch {batch:>4}: {steps} vehicle-steps in {best:.3f} s = "
                         f"{steps / best / 1e3:.1f}k vehicle-steps/s\n")
    return EXIT_OK


def _serve(args: argparse.Namespace) -> int:
    import logging

    import uvicorn

    from server.app import create_app
    from server.settings import Settings

    try:
        settings = Settings.from_env(host=args.host, port=args.port, data_dir=args.data,
                                     executor=args.executor, dask_scheduler=args.dask_scheduler,
                                     workers=args.workers,
                                     cors_origins=tuple(args.cors_origin))
        settings.data_dir.mkdir(parents=True, exist_ok=True)
    except ValueError as exc:
        return _error(str(exc))
    except OSError as exc:
        return _error(f"--data: cannot use {args.data}: {exc.strerror}")
    if settings.host not in ("127.0.0.1", "localhost", "::1") and settings.token is None:
        sys.stderr.write("auv-studio: warning: listening beyond loopback without AUV_STUDIO_TOKEN; anyone "
                         "who can reach the port can write\n")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    logging.getLogger("websockets").setLevel(logging.WARNING)
    sys.stderr.write(f"auv-studio: serving http://{settings.host}:{settings.port}/ (API docs at /docs), "
                     f"data in {settings.data_dir}, executor {settings.executor}\n")
    # one worker (two would be two scenes); viser's frames are binary and large: no deflate (3-8x CPU)
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, workers=1, log_level="warning",
                access_log=False, ws_per_message_deflate=False, ws_max_size=64 * 1024 * 1024)
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "serve":
            return _serve(args)
        if args.command == "validate":
            return _validate(args)
        if args.command == "optimize":
            return _optimize(args)
        if args.command == "compare":
            return _compare(args)
        if args.command == "bench":
            return _bench(args)
        return _run(args)
    except MissionError as exc:
        return _error(str(exc))
    except PlannerError as exc:
        return _error(f"invalid mission: {exc}")

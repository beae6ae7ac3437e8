"""The ``auv-studio`` subcommands: each takes the parsed arguments and returns the exit code.

``server.cli`` parses the command line and imports this module only once a command is chosen.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from missions import MissionError, load_mission
from missions.bundled_rules import bundled_rules
from missions.limits import MAX_CLEARANCE_MARGIN_M, MAX_TRAINING_MISSIONS
from missions.rules_file import load_rules, rules_document
from missions.trajectory_export import trajectory_file
from planner.errors import PlannerError
from planner.fuzzy import FuzzyRules
from planner.jit import COMPILE_NOTE, kernels_compiled
from planner.kinds import PLANNER_KINDS
from planner.optimise import OptimiseProgress
from planner.rule_encoding import RuleEncoding
from planner.rule_optimisation import optimise_rules, training_seeds
from planner.run_metrics import compute_metrics
from planner.simulator import SimProgress
from server.analysis.comparison import compare_planners, headline_metrics
from server.flight import compile_flight, fly
from server.jobs.tasks import optimisation_provenance, optimisation_scenario, rule_set_name
from server.kernel_warm_up import warm_up_kernels

__all__ = ["dispatch", "EXIT_OK", "EXIT_FAILED", "EXIT_USAGE"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
CANAL_EXAMPLE = Path(__file__).resolve().parents[2] / "missions" / "examples" / "canal_wall_following.json"


def dispatch(args: argparse.Namespace) -> int:
    """Run the chosen subcommand; bad missions become a message and exit code 2."""
    commands = {"serve": _serve, "validate": _validate, "optimize": _optimize, "compare": _compare,
                "bench": _bench, "compile": _compile, "run": _run, "experiment": _experiment}
    try:
        if args.command in ("run", "optimize", "compare", "bench", "experiment") and not kernels_compiled():
            sys.stderr.write(f"auv-studio: {COMPILE_NOTE}\n")
        return commands[args.command](args)
    except MissionError as exc:
        return _error(str(exc))
    except PlannerError as exc:
        return _error(f"invalid mission: {exc}")


class _Progress:
    """A one-line progress bar on stderr (redrawn in place on a terminal)."""

    def __init__(self, stream: TextIO, enabled: bool) -> None:
        self.stream = stream
        self.enabled = enabled
        self.tty = stream.isatty()

    def __call__(self, progress: SimProgress) -> bool:
        if self.enabled:
            frac = progress.step / max(progress.n_steps, 1)
            self._line(frac, f"step {progress.step}/{progress.n_steps}")
        return True

    def _line(self, frac: float, what: str) -> None:
        bar = "#" * int(30 * frac)
        line = f"[{bar:<30}] {100 * frac:5.1f}% {what}"
        self.stream.write(("\r" + line) if self.tty else (line + "\n"))
        self.stream.flush()

    def finish(self, reason: str) -> None:
        """The bar full, with why the run stopped (a run that reaches its goal early is done too)."""
        if self.enabled:
            self._line(1.0, reason + (" " * 20 if self.tty else ""))
            if self.tty:
                self.stream.write("\n")


def _stop_reason(result: Any) -> str:
    """Why the run stopped: its goal, the end of its task, or the mission's time."""
    steps = int(result.n_rows[0] - 1)
    if result.reached_goal[0]:
        return f"goal reached after {steps} steps"
    if steps < result.scenario.sim.n_steps:
        return f"stopped after {steps} steps, goal not reached (the vehicle believed it was there)"
    return f"time up after {steps} steps (sim.max_time_s), goal not reached"


def _error(message: str) -> int:
    sys.stderr.write(f"auv-studio: {message}\n")
    return EXIT_USAGE


def _experiment(args: argparse.Namespace) -> int:
    from server.cli.experiment_command import run_experiment_command

    return run_experiment_command(args)


def _validate(args: argparse.Namespace) -> int:
    mission = load_mission(Path(args.mission))
    compile_flight(mission)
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
    scenario = compile_flight(mission, planner_kind=planner_kind, seed=args.seed, rules=rules)
    progress = _Progress(sys.stderr, enabled=not args.quiet)
    started = time.perf_counter()
    result = fly(scenario, on_frame=progress)
    progress.finish(_stop_reason(result))
    wall_s = time.perf_counter() - started
    metrics = compute_metrics(result, 0)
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
            args.out.write_text(trajectory_file(mission, result, args.out.suffix.lower() == ".geojson"))
        except OSError as exc:
            return _error(f"--out: cannot write {args.out}: {exc.strerror}")
        key = "trajectory_geojson" if args.out.suffix.lower() == ".geojson" else "trajectory_csv"
        payload[key] = str(args.out)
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
    max_time_s = min(compile_flight(m).sim.max_time_s for m in missions)
    if args.train_time is not None and not 1.0 <= args.train_time <= max_time_s:
        return _error(f"--train-time must be in 1 .. {max_time_s:g} s")
    if args.trust is not None and not 0.0 < args.trust <= 1.0:
        return _error("--trust must be in (0, 1]")
    if args.evaporation is not None and (args.method != "aco_pso" or not 0.0 <= args.evaporation < 1.0):
        return _error("--evaporation is eq 17's rho of --method aco_pso, in [0, 1)")
    if args.clearance_margin is not None and not 0.0 <= args.clearance_margin <= MAX_CLEARANCE_MARGIN_M:
        return _error(f"--clearance-margin must be in 0 .. {MAX_CLEARANCE_MARGIN_M:g} m")
    if args.pso_constants is not None and args.method == "aco":
        return _error("--pso-constants is for the methods with particles: pso, aco_pso")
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
                                   encoding=RuleEncoding.for_scope(args.tune), evaporation=args.evaporation,
                                   pso_constants=args.pso_constants, clearance_margin_m=args.clearance_margin)
    if not args.quiet and sys.stderr.isatty():
        sys.stderr.write("\n")
    provenance = optimisation_provenance(mission, method=args.method, seed=args.seed, seeds=seeds,
                                         population=args.population, iterations=args.iterations,
                                         result=result, training_time_s=time.perf_counter() - started,
                                         trust=args.trust, tune=args.tune, also=also,
                                         evaporation=args.evaporation, pso_constants=args.pso_constants,
                                         clearance_margin_m=args.clearance_margin)
    named = replace(rules, name=rule_set_name(args.method, mission.name))
    text = json.dumps(rules_document(named, provenance), indent=2, allow_nan=False) + "\n"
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
            from server.analysis.plots import plot_comparison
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
             "speed_ratio_vs_fixed": s.speed_ratio_vs_fixed, "speed_mismatch": s.speed_mismatch,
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
        flag = "  speed differs > 5 %" if s.speed_mismatch else ""
        sys.stdout.write(f"{s.planner:<15}" + "".join(cells) + f"{p:>12}{flag}\n")
    if any(s.speed_mismatch for s in summaries):
        sys.stdout.write("(a planner flagged flies at a mean speed more than 5 % from fixed_fuzzy's: "
                         "compare its accuracy with care)\n")
    return EXIT_OK


def _bench(args: argparse.Namespace) -> int:
    mission = load_mission(Path(args.mission) if args.mission else CANAL_EXAMPLE)
    scenario = compile_flight(mission)
    fly(scenario, [0], record_pings=False)  # load or compile kernels
    batches = args.batch or [1, 60]
    if not args.json:
        sys.stdout.write(f"{mission.name}: closed loop (sonar + grid + tracker + planner + vehicle), "
                         f"best of {args.repeats}\n")
    rates: dict[str, float] = {}
    walls: dict[str, float] = {}
    for batch in batches:
        best = float("inf")
        steps = 0
        for _ in range(args.repeats):
            started = time.perf_counter()
            result = fly(scenario, range(batch), record_pings=False)
            best = min(best, time.perf_counter() - started)
            steps = int((result.n_rows - 1).sum())
        rates[str(batch)], walls[str(batch)] = steps / best, best
        if not args.json:
            sys.stdout.write(f"  batch {batch:>4}: {steps} vehicle-steps in {best:.3f} s = "
                             f"{steps / best / 1e3:.1f}k vehicle-steps/s\n")
    if args.json:
        payload = {"mission": mission.name, "repeats": args.repeats, "steps_per_s": rates, "wall_s": walls}
        sys.stdout.write(json.dumps(payload, indent=2) + "\n")
    return EXIT_OK


def _compile(_args: argparse.Namespace) -> int:
    if kernels_compiled():
        sys.stdout.write("auv-studio: the simulator's kernels are compiled (cached)\n")
        return EXIT_OK
    sys.stderr.write(f"auv-studio: {COMPILE_NOTE}\n")
    wall_s = warm_up_kernels()
    sys.stdout.write(f"auv-studio: compiled the simulator's kernels in {wall_s:.0f} s\n")
    return EXIT_OK


def _serve(args: argparse.Namespace) -> int:
    import logging

    import uvicorn

    from server.api.app import create_app
    from server.api.http_protocol import header_deadline_protocol
    from server.settings import Settings

    try:
        settings = Settings.from_env(host=args.host, port=args.port, data_dir=args.data,
                                     executor=args.executor, dask_scheduler=args.dask_scheduler,
                                     workers=args.workers, tiles_dir=args.tiles,
                                     allowed_hosts=tuple(args.allowed_host),
                                     cors_origins=tuple(args.cors_origin), retention_days=args.retention_days,
                                     max_runs=args.max_runs, max_jobs=args.max_jobs)
        settings.data_dir.mkdir(parents=True, exist_ok=True)
    except ValueError as exc:
        return _error(str(exc))
    except OSError as exc:
        return _error(f"--data: cannot use {args.data}: {exc.strerror}")
    if settings.host in ("0.0.0.0", "::") and not settings.allowed_hosts:
        sys.stderr.write("auv-studio: warning: listening on every address, but answering only to loopback "
                         "names: give --allowed-host NAME for the names clients use\n")
    if settings.host not in ("127.0.0.1", "localhost", "::1") and settings.token is None:
        sys.stderr.write("auv-studio: warning: listening beyond loopback without AUV_STUDIO_TOKEN; anyone "
                         "who can reach the port can write\n")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    logging.getLogger("websockets").setLevel(logging.WARNING)
    sys.stderr.write(f"auv-studio: serving http://{settings.host}:{settings.port}/ (API docs at /docs), "
                     f"data in {settings.data_dir}, executor {settings.executor}\n")
    # one worker (two would be two scenes); viser's frames are binary and large: no deflate (3-8x CPU)
    # the HTTP protocol: uvicorn's, with a deadline for each request's headers (slowloris)
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, workers=1, log_level="warning",
                access_log=False, ws_per_message_deflate=False, ws_max_size=64 * 1024 * 1024,
                http=header_deadline_protocol(args.header_timeout))
    return EXIT_OK



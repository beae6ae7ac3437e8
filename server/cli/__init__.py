"""``auv-studio``: validate, fly and optimise missions headless.

Results go to stdout (JSON with ``--json``), progress and errors to stderr. Exit codes: 0 success,
1 the run itself failed, 2 bad input (the message names the field).

This module only parses the command line: it imports nothing heavy, so ``--help`` and a bad option
answer at once; ``server.cli.commands`` (numpy, numba, pydantic, the planner) loads for a command.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from missions import builder_defaults as D
from missions.limits import EXPORT_FORMATS, IMPORT_FORMATS, MAX_TRAINING_MISSIONS
from planner.kinds import PLANNER_KINDS, TUNING_SCOPES

__all__ = ["main", "build_parser"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` shows each option's default, where it has one worth saying."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default  # 0.0 is a default worth saying; None, False and [] are not
        if default is None or default is False or default == [] or default == argparse.SUPPRESS:
            return text
        if "default" in text:
            return text
        return super()._get_help_string(action) or text


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="auv-studio", description=__doc__.splitlines()[0],
                                     formatter_class=_Help)
    sub = parser.add_subparsers(dest="command", required=True)
    add_parser = sub.add_parser
    sub.add_parser = lambda *a, **k: add_parser(*a, formatter_class=_Help, **k)  # type: ignore[method-assign]
    validate = sub.add_parser("validate", help="check a mission against auv-mission/1")
    validate.add_argument("mission", help="mission JSON file")
    run = sub.add_parser("run", help="fly a mission headless and print its metrics")
    run.add_argument("mission", help="mission JSON file")
    run.add_argument("--planner", choices=PLANNER_KINDS, help="override planner.kind")
    run.add_argument("--seed", type=_seed, help="override sim.seed (0 .. 2**32-1)")
    run.add_argument("--json", action="store_true", help="print the result as JSON")
    run.add_argument("--out", type=Path,
                     help="write the trajectory to this file: CSV (with lat_deg, lon_deg when the mission "
                          "has an origin), or a GeoJSON LineString if it ends in .geojson")
    run.add_argument("--rules", type=Path, help="fly this auv-rules/1 rule set (from optimize)")
    run.add_argument("--quiet", action="store_true", help="no progress on stderr")
    opt = sub.add_parser("optimize", help="optimise the fuzzy rules for a mission (ACO-PSO, PSO or ACO_R)")
    opt.add_argument("mission", nargs="+",
                     help=f"mission JSON file; up to {MAX_TRAINING_MISSIONS} of one task kind train one "
                          "rule set on all of them (the mean fitness, each relative to the hand-written "
                          "rules')")
    opt.add_argument("--method", choices=("aco_pso", "pso", "aco"), default="aco_pso",
                     help="the adaptive ACO-PSO hybrid (the paper's), PSO, or ACO_R")
    opt.add_argument("--population", type=_bounded(4, 1000, "population"), default=60,
                     help="candidates per iteration")
    opt.add_argument("--iterations", type=_bounded(1, 10_000, "iterations"), default=150,
                     help="iterations of the optimiser")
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
    opt.add_argument("--evaporation", type=float, default=None, metavar="RHO",
                     help="aco_pso: eq 17's pheromone persistence rho in [0, 1) (default 0.9); lower forgets "
                          "the solutions that stayed among the best sooner")
    opt.add_argument("--pso-constants", choices=("standard", "paper"), default=None,
                     help="pso, aco_pso: the particles' eq 15 constants: standard (the default: "
                          "Clerc-Kennedy, chi 0.7298) or paper (constriction 0.7 on the velocity and "
                          "cognitive term, k1 = k2 = 1)")
    opt.add_argument("--clearance-margin", type=float, default=None, metavar="M",
                     help="add the fitness's clearance term: an episode pays 10 per metre its hull came "
                          "nearer than M beyond the safety radius to a wall or an obstacle (default: none, "
                          "the paper's fitness)")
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
    expt = sub.add_parser("experiment", help="run an auv-experiment/1 plan: train, evaluate every planner, "
                                             "write results.json, report.md and figures")
    expt.add_argument("plan", help="the plan (JSON); its missions are paths relative to it")
    expt.add_argument("--out", type=Path, required=True,
                      help="folder for results.json, report.md, figures/ and the checkpoint (run the "
                           "command again to go on after an interruption)")
    expt.add_argument("--workers", type=_bounded(1, 256, "workers"), default=max(os.cpu_count() or 1, 1),
                      help="pieces of work at once (local worker processes)")
    expt.add_argument("--dask-scheduler", default=None, metavar="ADDRESS",
                      help="run the work on this dask.distributed scheduler (e.g. tcp://10.0.0.5:8786)")
    expt.add_argument("--chunk-s", type=float, default=30.0,
                      help="seconds of an optimisation between checkpoints")
    expt.add_argument("--reuse", type=Path, default=None, metavar="DIR",
                      help="take the pieces another experiment's folder finished the same way (a plan "
                           "extended by a sweep, a planner or a mission flies only what is new)")
    expt.add_argument("--quiet", action="store_true", help="no progress on stderr")
    bench = sub.add_parser("bench", help="closed-loop vehicle-steps/s of the full pipeline on a mission")
    bench.add_argument("mission", nargs="?", help="mission JSON file (default: the canal example)")
    bench.add_argument("--batch", type=_bounded(1, 1000, "batch"), action="append",
                       help="vehicles per batch (repeatable; default 1 and 60)")
    bench.add_argument("--repeats", type=_bounded(1, 20, "repeats"), default=3,
                       help="runs per batch size; the best is reported")
    bench.add_argument("--json", action="store_true",
                       help='print the figures as JSON: {"steps_per_s": {"1": ..., "60": ...}, ...}')
    imp = sub.add_parser("import", help="read a GeoJSON, QGroundControl .plan or QGC WPL 110 file into a "
                                        "mission")
    imp.add_argument("file", type=Path, help="the file to read")
    imp.add_argument("--format", choices=IMPORT_FORMATS, default=None,
                     help="its format (default: from the suffix: .geojson, .plan, .waypoints)")
    imp.add_argument("--origin", metavar="LAT,LON[,ALT]",
                     help="tie the mission's local frame here (default: the base mission's origin, else the "
                          "file's: properties.mission.origin, plannedHomePosition, WPL home item)")
    imp.add_argument("--into", type=Path, metavar="MISSION",
                     help="lay the file over this mission (its vehicle, sonar, task, planner are kept; the "
                          "start, route and what the file holds are replaced)")
    imp.add_argument("--name", help="the mission's name (default: the file's stem)")
    imp.add_argument("--out", type=Path, required=True, help="write the auv-mission/1 JSON here")
    exp = sub.add_parser("export", help="write a mission as GeoJSON, a QGroundControl plan or MOOS-IvP files")
    exp.add_argument("mission", help="mission JSON file")
    exp.add_argument("--format", choices=EXPORT_FORMATS, required=True,
                     help="moos: the pHelmIvP behaviour file (.bhv); moos-config: the .moos origin block")
    exp.add_argument("--out", type=Path, help="write here (default: stdout)")
    cur = sub.add_parser("import-current",
                         help="set a mission's current from a CF-NetCDF forecast (CMEMS, HYCOM)")
    cur.add_argument("netcdf", type=Path,
                     help="NetCDF-3 or NetCDF-4 file with eastward/northward_sea_water_velocity")
    cur.add_argument("--mission", type=Path, required=True, help="the mission (it needs an origin)")
    cur.add_argument("--start-time", metavar="ISO8601",
                     help="UTC time of the mission's t = 0 (default: the file's first time)")
    cur.add_argument("--out", type=Path, required=True, help="write the mission with the new current here")
    _add_new(sub.add_parser("new", help="make a valid canal or target mission from a few numbers, to edit"))
    sub.add_parser("compile", help="compile the simulator's kernels now (scripts/setup does; about 1-2 min, "
                                   "once per install)")
    serve = sub.add_parser("serve", help="run the studio service (REST API under /api, docs at /docs)")
    serve.add_argument("--host", default="127.0.0.1", help="address to listen on (default: loopback only)")
    serve.add_argument("--port", type=_bounded(0, 65535, "port"), default=8000, help="port to listen on")
    serve.add_argument("--data", type=Path, default=None,
                       help="SQLite store folder (default: $AUV_STUDIO_DATA or ~/.local/share/auv-studio)")
    serve.add_argument("--executor", choices=("local", "dask"), default="local",
                       help="where runs and jobs execute: a local process pool, or a Dask cluster")
    serve.add_argument("--dask-scheduler", metavar="ADDRESS", help="the Dask scheduler (tcp://host:8786)")
    serve.add_argument("--workers", type=_bounded(1, 64, "workers"), default=2,
                       help="local worker processes / work items in flight (default 2)")
    serve.add_argument("--retention-days", type=float, default=None, metavar="DAYS",
                       help="delete finished runs and jobs older than this (at start and hourly); "
                            "default: keep them")
    serve.add_argument("--max-runs", type=_bounded(1, 10_000_000, "max-runs"), default=10_000,
                       help="stored runs at most: a new run beyond it is refused (409)")
    serve.add_argument("--max-jobs", type=_bounded(1, 1_000_000, "max-jobs"), default=2_000,
                       help="stored jobs at most: a new job beyond it is refused (409)")
    serve.add_argument("--allowed-host", action="append", default=[], metavar="NAME",
                       help="also answer to this Host name (repeatable; default: loopback names and --host)")
    serve.add_argument("--header-timeout", type=float, default=10.0, metavar="S",
                       help="close a connection that has not sent a request's headers within S seconds")
    serve.add_argument("--tiles", type=Path, metavar="DIR",
                       help="an offline basemap for the chart: XYZ tiles laid out DIR/{z}/{x}/{y}.png")
    serve.add_argument("--cors-origin", action="append", default=[],
                       help="allow this browser origin (repeatable; default: no CORS)")
    cmp_.add_argument("--plot", type=Path, metavar="DIR",
                      help="also write PNG plots of seed 0 (trajectories, heading, distance, speed)")
    return parser


def _add_new(new: argparse.ArgumentParser) -> None:
    builders = new.add_subparsers(dest="builder", required=True)
    canal = builders.add_parser("canal", formatter_class=_Help,
                                help="follow one bank of a canal given by its centreline and width")
    canal.add_argument("--centreline", required=True, type=_points, nargs="+", metavar="N,E",
                       help="the canal's centreline in metres (north,east pairs, as separate words or "
                            "one quoted string), in the order of travel")
    canal.add_argument("--width", type=float, default=D.CANAL_WIDTH_M, help="bank to bank, m")
    canal.add_argument("--side", choices=("port", "starboard"), default=D.CANAL_WALL_SIDE,
                       help="the bank to follow")
    canal.add_argument("--distance", type=float, default=D.CANAL_WALL_DISTANCE_M,
                       help="standoff from that bank, m")
    canal.add_argument("--speed", type=float, default=D.CANAL_CRUISE_SPEED_MPS, help="cruise speed, m/s")
    target = builders.add_parser("target", formatter_class=_Help,
                                 help="follow a target moving at a speed and turn rate in open water")
    target.add_argument("--speed", type=float, default=D.TARGET_SPEED_MPS, help="the target's speed, m/s")
    target.add_argument("--turn-rate", type=float, default=D.TARGET_TURN_RATE_DPS,
                        help="its turn rate, deg/s (positive: to starboard)")
    target.add_argument("--weave-period", type=float, metavar="S",
                        help="reverse the turn every S/2 seconds: an S-curve (default: keep turning)")
    target.add_argument("--duration", type=float, default=D.TARGET_DURATION_S, help="how long it moves, s")
    target.add_argument("--heading", type=float, default=D.TARGET_HEADING_DEG,
                        help="its first heading and the vehicle's, deg from north")
    target.add_argument("--start-distance", type=float, default=D.TARGET_START_DISTANCE_M,
                        help="how far ahead of the vehicle it starts, m")
    target.add_argument("--follow-distance", type=float, default=D.TARGET_FOLLOW_DISTANCE_M,
                        help="the range to hold, m")
    for builder in (canal, target):
        builder.add_argument("--current", type=_points, metavar="N,E",
                             help="a uniform current, m/s (default: still water)")
        builder.add_argument("--name", help="the mission's name (default: canal or target)")
        builder.add_argument("--out", type=Path, help="write the auv-mission/1 JSON here (default: stdout)")


def _points(text: str) -> list[tuple[float, float]]:
    """``"0,0 100,0 150,40"`` -> [(0, 0), (100, 0), (150, 40)]."""
    points = []
    for pair in text.replace(";", " ").split():
        try:
            north, east = (float(v) for v in pair.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{pair!r} is not a north,east pair of numbers") from None
        points.append((north, east))
    if not points:
        raise argparse.ArgumentTypeError("give north,east pairs separated by spaces")
    return points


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


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command in ("import", "export", "import-current", "new"):  # no simulator to load
            from server.cli.format_commands import dispatch_format_command

            return dispatch_format_command(args)
        from server.cli.commands import dispatch

        return dispatch(args)
    except BrokenPipeError:
        # the reader went away (``| head``): nothing more to say, and no traceback at exit either
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_FAILED

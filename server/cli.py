"""``auv-studio``: validate and fly missions headless.

Results go to stdout (JSON with ``--json``), progress and errors to stderr. Exit codes: 0 success,
1 the run itself failed, 2 bad input (the message names the field).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from missions import MissionError, load_mission
from missions.compile import compile_mission
from missions.trajectory_export import trajectory_csv
from planner.errors import PlannerError
from planner.scenario import PLANNER_KINDS
from planner.simulator import SimProgress, simulate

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
    run.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return parser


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
    scenario = compile_mission(mission, planner_kind=args.planner, seed=args.seed)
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


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "validate":
            return _validate(args)
        return _run(args)
    except MissionError as exc:
        return _error(str(exc))
    except PlannerError as exc:
        return _error(f"invalid mission: {exc}")

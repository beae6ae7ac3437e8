"""``auv-studio experiment PLAN.json --out DIR``: run an ``auv-experiment/1`` plan on this machine's
cores (or a Dask cluster) and write ``results.json``, ``report.md`` and the figures.

The work is checkpointed in ``DIR/checkpoint.json`` after every piece: run the same command again
after an interruption and it goes on where it stopped (a different plan in the same folder is
refused). ``--reuse DIR`` takes the pieces another experiment's folder finished the same way, flown
by the same code (``server.experiment.reuse``): a plan extended flies only what is new.
"""

from __future__ import annotations

import argparse
import asyncio
import hashlib
import json
import os
import sys
import tempfile
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

from server.experiment.driver import drive_experiment, new_state
from server.experiment.plan import load_plan
from server.experiment.report import report_markdown, write_figures
from server.experiment.results import experiment_results
from server.experiment.reuse import code_fingerprint, take_pieces
from server.jobs.executors import CoreShare, ExecutorError, close_executor, make_executor
from server.settings import Settings

__all__ = ["run_experiment_command"]

CHECKPOINT = "checkpoint.json"


def _write_atomic(path: Path, text: str | bytes) -> None:
    """Write via a temporary file in the same folder and rename: never a half-written file."""
    data = text.encode() if isinstance(text, str) else text
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "wb") as handle:
        handle.write(data)
    os.replace(tmp, path)


def _checkpoint(out: Path, digest: str) -> bytes | None:
    path = out / CHECKPOINT
    if not path.exists():
        return None
    saved = json.loads(path.read_text())
    if saved.get("plan_sha256") != digest:
        raise ValueError(f"{path} belongs to another plan: give another --out folder, or delete it")
    return json.dumps(saved["state"]).encode()


def _reused(request: dict[str, Any], checkpoint: bytes | None, folder: Path) -> tuple[bytes, int]:
    """``checkpoint`` with the pieces the experiment in ``folder`` finished the same way (see
    ``server.experiment.reuse``), and how many were taken; ValueError if they cannot be."""
    path = folder / CHECKPOINT
    try:
        saved = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"--reuse: cannot read {path}: {exc}") from None
    if not isinstance(saved, dict):
        raise ValueError(f"--reuse: {path} is not an experiment's checkpoint")
    state = new_state(checkpoint)
    try:
        taken = take_pieces(request, state, saved.get("request"), saved.get("state"), saved.get("code"))
    except ValueError as exc:
        raise ValueError(f"--reuse: {path} {exc}") from None
    return json.dumps(state, allow_nan=False).encode(), taken


def run_experiment_command(args: argparse.Namespace) -> int:
    """The command (exit 0, or 2 with a message for a bad plan or folder)."""
    request = load_plan(Path(args.plan))
    digest = hashlib.sha256(json.dumps(request, sort_keys=True).encode()).hexdigest()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    try:
        checkpoint = _checkpoint(out, digest)
        if args.reuse is not None:
            checkpoint, taken = _reused(request, checkpoint, args.reuse)
            if not args.quiet:
                sys.stderr.write(f"auv-studio: {taken} finished piece(s) taken from {args.reuse}\n")
    except ValueError as exc:
        sys.stderr.write(f"auv-studio: {exc}\n")
        return 2
    settings = Settings(
        executor="dask" if args.dask_scheduler else "local",
        dask_scheduler=args.dask_scheduler,
        workers=args.workers,
    )
    try:
        executor = make_executor(settings)
    except ExecutorError as exc:
        sys.stderr.write(f"auv-studio: {exc}\n")
        return 2
    if checkpoint is not None and not args.quiet:
        sys.stderr.write(f"auv-studio: going on from {out / CHECKPOINT}\n")
    try:
        state = asyncio.run(_drive(request, executor, CoreShare(settings), out, digest, args, checkpoint))
    finally:
        close_executor(executor)
    assert state is not None
    results = experiment_results(request, state)
    _write_atomic(out / "results.json", json.dumps(results, indent=1, allow_nan=False))
    try:
        figures = write_figures(results, out)
    except ImportError:
        figures = []
        sys.stderr.write(
            "auv-studio: figures need matplotlib: pip install 'auv-mission-studio[plots]' "
            "(results.json and report.md are written)\n"
        )
    _write_atomic(out / "report.md", report_markdown(results, figures))
    if not args.quiet:
        sys.stderr.write(
            f"auv-studio: wrote {out / 'results.json'}, {out / 'report.md'} and {len(figures)} figure(s)\n"
        )
    return 0


async def _drive(
    request: dict[str, Any],
    executor: Executor,
    cores: CoreShare,
    out: Path,
    digest: str,
    args: argparse.Namespace,
    checkpoint: bytes | None,
) -> dict[str, Any] | None:
    loop = asyncio.get_running_loop()

    async def submit(fn: Any, *fn_args: Any) -> Any:
        return await asyncio.wrap_future(cores.submit(executor, fn, *fn_args), loop=loop)

    shown = [-1]

    code = code_fingerprint()

    def save(progress: dict[str, Any], blob: bytes) -> bool:
        # the plan and the code with the state: another plan can take its pieces (--reuse)
        saved = {"plan_sha256": digest, "code": code, "request": request, "state": json.loads(blob)}
        text = json.dumps(saved)
        _write_atomic(out / CHECKPOINT, text)
        done, total = progress["evaluations_done"], max(progress["evaluations_total"], 1)
        tenth = 10 * done // total
        if not args.quiet and (sys.stderr.isatty() or tenth > shown[0]):
            shown[0] = tenth  # a log gets a line per tenth, a terminal the line redrawn
            end = "" if sys.stderr.isatty() else "\n"
            sys.stderr.write(f"\r{100 * done / total:5.1f}% {done}/{total} episodes{end}")
            sys.stderr.flush()
        return True

    state = await drive_experiment(
        request, submit, save, workers=args.workers, checkpoint=checkpoint, chunk_s=args.chunk_s
    )
    if not args.quiet and sys.stderr.isatty():
        sys.stderr.write("\n")
    return state

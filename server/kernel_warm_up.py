"""Compile (or load) every closed-loop kernel before anyone waits for it: ``auv-studio compile``.

numba compiles a kernel the first time it is called with a given set of argument types and caches
the machine code on disk (``planner.jit``). Flying every example mission for a few seconds of mission
time, alone (the serial kernel) and as a batch of two (the parallel one), and scoring each, calls every
kernel a run, a comparison or an optimisation calls, with the types they call it with.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

from missions import load_mission
from planner.run_metrics import compute_batch_metrics, compute_metrics
from server.flight import compile_flight, fly

__all__ = ["warm_up_kernels"]

EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "missions" / "examples"
WARM_UP_TIME_S = 5.0


def warm_up_kernels() -> float:
    """Fly every example briefly at batch 1 and 2 (with and without pings); return the wall seconds."""
    started = time.perf_counter()
    for path in sorted(EXAMPLES_DIR.glob("*.json")):
        scenario = compile_flight(load_mission(path))
        sim = dataclasses.replace(scenario.sim, max_time_s=WARM_UP_TIME_S)
        short = dataclasses.replace(scenario, sim=sim)
        for batch, record_pings in ((1, True), (2, False)):
            result = fly(short, range(batch), record_pings=record_pings)
            compute_metrics(result, 0)
            compute_batch_metrics(result, with_grid=False)  # as the optimiser scores a batch
    return time.perf_counter() - started

"""How fast the closed loop could be if all it did was map: the evidential grid update alone,
replayed from a real run, and the ceiling on vehicle-steps/s that it sets.

The canal example is flown once (seed 0, pings recorded). Its pings (pose, beam, range, flags) are
then fused again, in order, into a fresh grid of the run's layout by ``planner.occupancy_grid.fuse_ping``
from one compiled loop with nothing else in it: no ray cast, no perception, no planner, no vehicle.
That rate divided by the pings per step is the most vehicle-steps a core could fly if every other
phase cost nothing; times the cores, the machine's. The replay runs twice, with the grid in float64
(what the loop keeps) and in float32 (what the issue suggests where the evidence allows), and the
full loop is timed beside it in the same process (batch 1, serial: one core).

    .venv/bin/python bench/kernel_floor.py [--repeats 20] [--doc]

It prints figures; it asserts nothing. ``--doc`` writes the table into docs/closed_loop.md.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
CANAL = ROOT / "missions" / "examples" / "canal_wall_following.json"
DOC = ROOT / "docs" / "closed_loop.md"
DOC_BEGIN, DOC_END = "<!-- floor: bench/kernel_floor.py --doc -->", "<!-- end of floor -->"


def _replay_kernel():  # type: ignore[no-untyped-def]
    """The compiled replay loop (built on first use: numba compiles it for each grid dtype)."""
    from planner.jit import jit
    from planner.occupancy_grid import fuse_ping

    @jit
    def replay(grid, models, sensor_n, sensor_e, axis_rad, measured_m, has_return, occupied_evidence,
               starts, cells, masses):
        echo_model, free_model = models
        updated = 0
        for k in range(sensor_n.shape[0]):
            model = echo_model if has_return[k] else free_model
            updated += fuse_ping(grid, model, k + 1, sensor_n[k], sensor_e[k], axis_rad[k],
                                 math.cos(axis_rad[k]), math.sin(axis_rad[k]), measured_m[k], has_return[k],
                                 occupied_evidence[k], starts, cells, masses)
        return updated

    return replay


def _pings_of_canal_run():  # type: ignore[no-untyped-def]
    """The canal example's scenario, its recorded pings (one run, seed 0), and its step count."""
    from missions import load_mission
    from missions.compile import compile_mission
    from planner.simulator import simulate

    scenario = compile_mission(load_mission(CANAL))
    result = simulate(scenario, rngs=[np.random.default_rng(0)], record_pings=True)
    assert result.pings is not None
    return scenario, result.pings[0], int(result.n_rows[0] - 1), result.grid_layout


def _replay_inputs(scenario, pings, layout, dtype):  # type: ignore[no-untyped-def]
    """The replay's grid (interleaved and as ``GridRows``), beam models and ping arrays, and the
    step's scratch. A lost ping (dropout) is not fused, as in the loop; one without an echo is fused
    free to the reach the loop gives it (the sonar's range, or the unlabelled model's free reach)."""
    from planner import config_layout as L
    from planner.echo_model import ECHO_UNLABELLED
    from planner.occupancy_grid import (
        MAX_RAYS_PER_PING,
        PING_BLOCK_CELLS,
        PING_MASS_ROWS,
        BeamModel,
        dirty_map_shape,
        ray_starts,
    )
    from planner.simulator import pack_config
    from planner.state import (
        P_BEAM,
        P_E,
        P_FLAGS,
        P_N,
        P_RANGE,
        P_YAW,
        PING_DROPOUT,
        PING_NO_RETURN,
        PING_TARGET,
        PING_TRACKED,
        GridRows,
    )

    flags = pings[:, P_FLAGS].astype(np.int64)
    pings = pings[(flags & int(PING_DROPOUT)) == 0]
    flags = flags[(flags & int(PING_DROPOUT)) == 0]
    has_return = ((flags & int(PING_NO_RETURN)) == 0) & np.isfinite(pings[:, P_RANGE])
    occupied_evidence = (flags & (int(PING_TRACKED) | int(PING_TARGET))) == 0
    measured = np.where(has_return, pings[:, P_RANGE], 0.0)
    axis = pings[:, P_YAW] + pings[:, P_BEAM]
    cfg = pack_config(scenario, layout)
    free_reach = cfg[L.C_ECHO_FREE_REACH] if cfg[L.C_ECHO_MODEL] == ECHO_UNLABELLED else cfg[L.C_SONAR_RANGE]
    models = tuple(BeamModel(cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL], reach, cfg[L.C_HALF_BEAM],
                             cfg[L.C_TOLERANCE], cfg[L.C_MAX_OCC], cfg[L.C_DISCOUNT])
                   for reach in (cfg[L.C_SONAR_RANGE], free_reach))
    starts = np.empty((MAX_RAYS_PER_PING, MAX_RAYS_PER_PING))
    ray_starts(cfg[L.C_HALF_BEAM], cfg[L.C_CELL], starts)
    interleaved = np.zeros((*layout.shape, 3), dtype=dtype)
    grid = GridRows(interleaved[..., 0], interleaved[..., 1], interleaved[..., 2],
                    np.zeros(dirty_map_shape(layout.shape), dtype=np.uint8))
    cells = np.empty((2, PING_BLOCK_CELLS), dtype=np.int64)
    masses = np.empty((PING_MASS_ROWS, PING_BLOCK_CELLS))
    arrays = (np.ascontiguousarray(pings[:, P_N]), np.ascontiguousarray(pings[:, P_E]),
              np.ascontiguousarray(axis), measured, has_return, occupied_evidence)
    return interleaved, grid, models, arrays, starts, cells, masses, int(pings.shape[0])


def _replay_once(replay, inputs) -> tuple[float, int]:  # type: ignore[no-untyped-def]
    """Seconds of one replay of every ping into a cleared grid, and the cells it updated."""
    interleaved, grid, models, arrays, starts, cells, masses, _ = inputs
    interleaved[...] = 0.0
    started = time.perf_counter()
    updated = replay(grid, models, *arrays, starts, cells, masses)
    return time.perf_counter() - started, int(updated)


def _time_loop(scenario, repeats: int) -> float:  # type: ignore[no-untyped-def]
    """Median vehicle-steps/s of the whole closed loop, batch 1 (serial, one core)."""
    from planner.simulator import SimWorkspace, simulate

    workspace = SimWorkspace()
    rates = []
    for k in range(repeats + 1):
        started = time.perf_counter()
        result = simulate(scenario, rngs=[np.random.default_rng(k)], record_pings=False, workspace=workspace)
        rates.append(float(result.n_rows[0] - 1) / (time.perf_counter() - started))
    return float(np.median(rates[1:]))


def measure(repeats: int) -> list[str]:
    scenario, pings, n_steps, layout = _pings_of_canal_run()
    replay = _replay_kernel()
    n_pings = pings.shape[0]
    pings_per_step = n_pings / n_steps
    cores = len(os.sched_getaffinity(0))
    loop_rate = _time_loop(scenario, max(3, repeats // 4))
    dtypes = {"float64": np.float64, "float32": np.float32}
    inputs = {name: _replay_inputs(scenario, pings, layout, dtype) for name, dtype in dtypes.items()}
    for name in dtypes:
        _replay_once(replay, inputs[name])  # compiles for the dtype, warms
    times: dict[str, list[float]] = {name: [] for name in dtypes}
    updated = {}
    for _ in range(repeats):  # interleaved: the host's drift falls on both alike
        for name in dtypes:
            seconds, updated[name] = _replay_once(replay, inputs[name])
            times[name].append(seconds)
    rows = []
    for name in dtypes:
        seconds = float(np.median(times[name]))
        n_fused = inputs[name][-1]
        pings_per_s = n_fused / seconds
        ceiling = pings_per_s / pings_per_step
        rows.append((name, pings_per_s, updated[name] / n_fused, 1e9 * seconds / updated[name], ceiling,
                     ceiling * cores))
    load = os.getloadavg()[0]
    lines = [f"Measured by `bench/kernel_floor.py --doc` ({platform.machine()}, {cores} cores, "
             f"load {load:.2f}, median of {repeats}, interleaved): the canal example, {n_pings} pings "
             f"over {n_steps} steps ({pings_per_step:.2f} pings a step).", "",
             "| grid | pings/s, one core | cells updated a ping | ns a cell | steps/s if mapping were "
             "all, one core | the same, all cores |", "|---|---|---|---|---|---|"]
    for name, pings_per_s, cells_per_ping, ns_cell, ceiling, ceiling_all in rows:
        lines.append(f"| {name} | {pings_per_s / 1e3:.0f}k | {cells_per_ping:.0f} | {ns_cell:.1f} | "
                     f"{ceiling / 1e3:.0f}k | {ceiling_all / 1e3:.0f}k |")
    lines += ["", "The whole loop in the same process, batch 1 (one core): "
              f"{loop_rate / 1e3:.0f}k vehicle-steps/s; the grid update is "
              f"{loop_rate / rows[0][4]:.0%} of its step."]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=60)
    parser.add_argument("--doc", action="store_true", help="write the table into docs/closed_loop.md")
    args = parser.parse_args()
    lines = measure(args.repeats)
    sys.stdout.write("\n".join(lines) + "\n")
    if args.doc:
        from bench.doc_table import replace_between

        replace_between(DOC, DOC_BEGIN, DOC_END, lines)


if __name__ == "__main__":
    main()

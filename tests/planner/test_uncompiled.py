"""The kernels run as plain Python (``NUMBA_DISABLE_JIT=1``, bench/closed_loop.py's baseline) and
fly the same run as compiled, serially and as a batch (the parallel kernel's work counter)."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from missions import load_mission
from missions.compile import compile_mission
from planner.simulator import simulate

CANAL = Path(__file__).resolve().parents[2] / "missions" / "examples" / "canal_wall_following.json"
HORIZON_S = 6.0
SEEDS = (0, 1)

FLY = f"""
import dataclasses, sys
import numpy as np
from missions import load_mission
from missions.compile import compile_mission
from planner.simulator import simulate
sc = compile_mission(load_mission({str(CANAL)!r}))
sc = dataclasses.replace(sc, sim=dataclasses.replace(sc.sim, max_time_s={HORIZON_S}))
alone = simulate(sc, rngs=[np.random.default_rng({SEEDS[0]})])
batch = simulate(sc, rngs=[np.random.default_rng(s) for s in {SEEDS!r}])
np.savez(sys.argv[1], alone=alone.trajectory(0), batch0=batch.trajectory(0), batch1=batch.trajectory(1))
"""


def test_the_uncompiled_kernels_fly_the_compiled_run(tmp_path: Path) -> None:
    out = tmp_path / "uncompiled.npz"
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    subprocess.run([sys.executable, "-c", FLY, str(out)], env=env, check=True, timeout=600,
                   capture_output=True)
    uncompiled = np.load(out)

    sc = compile_mission(load_mission(CANAL))
    sc = dataclasses.replace(sc, sim=dataclasses.replace(sc.sim, max_time_s=HORIZON_S))
    batch = simulate(sc, rngs=[np.random.default_rng(s) for s in SEEDS])
    assert batch.trajectory(0).shape[0] == int(HORIZON_S / sc.sim.dt_s) + 1
    # the same IEEE arithmetic in the same order: equal but for libm's last bits in a few functions
    for name, compiled in (("alone", batch.trajectory(0)), ("batch0", batch.trajectory(0)),
                           ("batch1", batch.trajectory(1))):
        np.testing.assert_allclose(uncompiled[name], compiled, rtol=0, atol=1e-9, err_msg=name)


PING_OFF_THE_GRID = """
import math, sys
import numpy as np
from planner.occupancy_grid import BeamModel, dirty_map_shape, update_ping
from planner.state import GridRows
grids = GridRows(np.zeros((40, 40)), np.zeros((40, 40)), np.full((40, 40), -1, dtype=np.int32),
                 np.zeros(dirty_map_shape((40, 40)), dtype=np.uint8))
model = BeamModel(0.0, 0.0, 1.0, 60.0, math.radians(3.0), 0.5, 0.98, 0.0)
# from near the grid's south-west corner: rays leave it through both negative edges, and one
# axis-parallel ray along each
for ping_id, axis_deg in enumerate((-135.0, -170.0, -100.0, 180.0, -90.0, 30.0), start=1):
    update_ping(grids, model, ping_id, 6.5, 5.5, math.radians(axis_deg), 20.0, True, True)
np.savez(sys.argv[1], *grids)
"""


def test_uncompiled_beam_walk_takes_rays_off_the_grid(tmp_path: Path) -> None:
    """A ray that leaves the grid through its south or west edge is cut there, uncompiled as compiled
    (plain Python's ``np.uint64`` refuses the negative index that compiled code wraps round)."""
    out = tmp_path / "ping.npz"
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    subprocess.run([sys.executable, "-c", PING_OFF_THE_GRID, str(out)], env=env, check=True, timeout=300,
                   capture_output=True)
    uncompiled = np.load(out)
    compiled = tmp_path / "compiled.npz"
    subprocess.run([sys.executable, "-c", PING_OFF_THE_GRID, str(compiled)], check=True, timeout=300,
                   capture_output=True)
    want = np.load(compiled)
    assert np.count_nonzero(want["arr_1"]) > 30  # the rays did walk the grid
    for name in want.files:
        np.testing.assert_array_equal(uncompiled[name], want[name], err_msg=name)

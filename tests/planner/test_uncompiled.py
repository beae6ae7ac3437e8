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

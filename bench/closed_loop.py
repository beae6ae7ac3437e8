"""Closed-loop benchmark: start-up, throughput, and a naive-loop baseline measured in the same run.

Run from anywhere: ``.venv/bin/python bench/closed_loop.py [--quick]``. It prints figures beside the
baseline it measured on this machine in this run; it never asserts anything.

1. Start-up + one canal run: ``auv-studio run missions/examples/canal_wall_following.json --json
   --quiet`` as a subprocess (wall time incl. interpreter start and cached-kernel load), median of 3
   after a warm-up run, and once with a fresh empty ``AUV_STUDIO_NUMBA_CACHE_DIR`` (cold: numba
   compiles every kernel). The subprocesses use a private temp cache folder, not the user's.
2. Closed-loop throughput of the full pipeline (sonar + grid + tracker + planner + vehicle),
   in-process, ``simulate(sc, rngs=[default_rng(seed) for seed in range(B)], record_pings=False)``
   after a warm-up call: vehicle-steps/s = sum(n_rows - 1) / wall seconds, median of 3 (1 in --quick).
   The 20 s runs of section 3 (compiled and baseline) take the median of 5 (1 in --quick).
3. Baseline: the same ``simulate()`` in a subprocess with ``NUMBA_DISABLE_JIT=1`` (every kernel runs
   as plain per-vehicle Python), canal example truncated to ``sim.max_time_s = 20 s``, batch 1 and 4.
   The compiled loop is also timed on that same truncated scenario for a like-for-like ratio.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
CANAL = ROOT / "missions" / "examples" / "canal_wall_following.json"
TARGET = ROOT / "missions" / "examples" / "target_following.json"
BASELINE_HORIZON_S = 20.0
DOC = ROOT / "docs" / "closed_loop.md"
DOC_BEGIN, DOC_END = "<!-- table: bench/closed_loop.py --doc -->", "<!-- end of table -->"


# --------------------------------------------------------------------------------------------- helpers
def _scenario(path: Path, max_time_s: float | None = None) -> Any:
    from missions import load_mission
    from missions.compile import compile_mission

    sc = compile_mission(load_mission(path))
    if max_time_s is not None:
        sc = dataclasses.replace(sc, sim=dataclasses.replace(sc.sim, max_time_s=max_time_s))
    return sc


def _time_simulate(sc: Any, batch: int, repeats: int, warmup: bool) -> dict[str, Any]:
    """Median wall time of ``simulate`` over ``repeats`` calls; vehicle-steps from the last call."""
    import numpy as np

    from planner.simulator import simulate
    from planner.state import H_E, H_N

    def once() -> tuple[float, Any]:
        rngs = [np.random.default_rng(seed) for seed in range(batch)]
        t0 = time.perf_counter()
        res = simulate(sc, rngs=rngs, record_pings=False)
        return time.perf_counter() - t0, res

    if warmup:
        once()
    times, res = [], None
    for _ in range(repeats):
        dt, res = once()
        times.append(dt)
    if res is None:
        raise ValueError("repeats must be >= 1")
    steps = int((res.n_rows - 1).sum())
    wall = statistics.median(times)
    final = [res.history[b, res.n_rows[b] - 1, [H_N, H_E]].tolist() for b in range(batch)]
    return {"batch": batch, "steps": steps, "wall_s": wall, "times_s": times, "rate": steps / wall,
            "n_rows": res.n_rows.tolist(), "final_ne": final}


def _cli() -> list[str]:
    exe = Path(sys.executable).parent / "auv-studio"
    if exe.exists():
        return [str(exe)]
    found = shutil.which("auv-studio")
    return [found] if found else [sys.executable, "-m", "server.cli"]


def _run_timed(cmd: list[str], env: dict[str, str]) -> tuple[float, str]:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}:\n{proc.stderr[-2000:]}")
    return wall, proc.stdout


# ------------------------------------------------------------------------------------------- sections
def bench_cli(cache_root: Path, repeats: int) -> dict[str, Any]:
    cmd = [*_cli(), "run", str(CANAL.relative_to(ROOT)), "--json", "--quiet"]
    env = dict(os.environ)

    cold_dir = cache_root / "cold"
    cold_dir.mkdir()
    env["AUV_STUDIO_NUMBA_CACHE_DIR"] = str(cold_dir)
    cold_s, out = _run_timed(cmd, env)  # empty cache: numba compiles every kernel (and caches them)
    cold = json.loads(out)

    _run_timed(cmd, env)  # warm-up (also absorbs a recompile if someone edited planner/ meanwhile)
    warm = []
    for _ in range(repeats):
        wall, out = _run_timed(cmd, env)
        warm.append((wall, json.loads(out)))
    walls = [w for w, _ in warm]
    report = warm[-1][1]

    imp_cmd = [sys.executable, "-c", "import missions.compile, planner.simulator, server.cli"]
    imports = statistics.median(_run_timed(imp_cmd, env)[0] for _ in range(repeats))
    return {"cold_s": cold_s, "cold_report": cold, "warm_s": statistics.median(walls), "warm_all_s": walls,
            "report": report, "imports_s": imports}


def bench_baseline(cache_root: Path, batch: int, repeats: int) -> dict[str, Any]:
    env = dict(os.environ)
    env["NUMBA_DISABLE_JIT"] = "1"
    env["AUV_STUDIO_NUMBA_CACHE_DIR"] = str(cache_root / "nojit")
    cmd = [sys.executable, str(Path(__file__).resolve()), "--_nojit-worker", str(batch), str(repeats)]
    _, out = _run_timed(cmd, env)
    return json.loads(out.strip().splitlines()[-1])


def _nojit_worker(batch: int, repeats: int) -> None:
    import numba

    sc = _scenario(CANAL, BASELINE_HORIZON_S)
    res = _time_simulate(sc, batch, repeats, warmup=False)
    res["jit_disabled"] = bool(numba.config.DISABLE_JIT)
    print(json.dumps(res))


# --------------------------------------------------------------------------------------------- output
def _fmt_rate(x: float) -> str:
    return f"{x / 1e6:.2f}M" if x >= 1e6 else f"{x / 1e3:.1f}k" if x >= 1e3 else f"{x:.0f}"


def _table(rows: list[tuple[str, str, str, str]]) -> str:
    head = ("figure", "value", "baseline", "ratio")
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(4)]
    line = "  ".join("-" * w for w in widths)

    def fmt(r: tuple[str, ...]) -> str:
        cells = zip(r, widths, strict=True)
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(cells))

    return "\n".join([fmt(head), line, *(fmt(r) for r in rows)])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 repeat instead of 3")
    parser.add_argument("--doc", action="store_true",
                        help=f"also rewrite the table in {DOC.relative_to(ROOT)}")
    parser.add_argument("--_nojit-worker", nargs=2, type=int, metavar=("BATCH", "REPEATS"),
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args._nojit_worker:
        _nojit_worker(*args._nojit_worker)
        return
    repeats = 1 if args.quick else 3
    short_repeats = 1 if args.quick else 5  # the 20 s runs are short (ms compiled, < 1 s naive): noisier
    cli_repeats = 3

    load0 = os.getloadavg()
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="auv-bench-") as tmp:
        cache_root = Path(tmp)
        print(f"[1/3] CLI start-up (cold compile, then warm-up + {cli_repeats} runs) ...", flush=True)
        cli = bench_cli(cache_root, cli_repeats)

        # In-process runs reuse the kernels the cold CLI run just compiled (env read at planner import).
        os.environ["AUV_STUDIO_NUMBA_CACHE_DIR"] = str(cache_root / "cold")
        import numba
        import numpy as np

        print(f"[2/3] in-process throughput ({repeats} repeat(s) after a warm-up) ...", flush=True)
        canal = _scenario(CANAL)
        target = _scenario(TARGET)
        c1 = _time_simulate(canal, 1, repeats, warmup=True)
        c60 = _time_simulate(canal, 60, repeats, warmup=True)
        t60 = _time_simulate(target, 60, repeats, warmup=True)
        short = _scenario(CANAL, BASELINE_HORIZON_S)
        s1 = _time_simulate(short, 1, short_repeats, warmup=True)
        s4 = _time_simulate(short, 4, short_repeats, warmup=True)

        print(f"[3/3] baseline: NUMBA_DISABLE_JIT=1 subprocess, {BASELINE_HORIZON_S:g} s horizon ...",
              flush=True)
        b1 = bench_baseline(cache_root, 1, short_repeats)
        b4 = bench_baseline(cache_root, 4, short_repeats)
    total = time.perf_counter() - t_start
    load1 = os.getloadavg()

    rep = cli["report"]
    dur = float(rep["metrics"]["duration_s"])
    same = (b1["n_rows"] == s1["n_rows"] and b4["n_rows"] == s4["n_rows"])
    diff = float(np.max(np.abs(np.array(b4["final_ne"]) - np.array(s4["final_ne"]))))

    x = lambda a, b: f"{a / b:.1f}x"  # noqa: E731
    rows: list[tuple[str, str, str, str]] = [
        ("1. CLI canal run, warm cache (median)", f"{cli['warm_s']:.2f} s", f"{cli['cold_s']:.2f} s cold",
         x(cli["cold_s"], cli["warm_s"]) + " faster"),
        ("   of which interpreter + imports only", f"{cli['imports_s']:.2f} s", "", ""),
        ("   of which CLI-reported wall_time_s", f"{rep['wall_time_s']:.2f} s",
         f"{cli['cold_report']['wall_time_s']:.2f} s cold", ""),
        ("   mission time simulated / steps", f"{dur:.1f} s / {rep['steps']}", "", ""),
        ("   faster than real time (warm CLI)", f"{dur / cli['warm_s']:.0f}x",
         f"{dur / cli['cold_s']:.1f}x cold", ""),
        (f"2. canal B=1   ({c1['steps']} veh-steps)", f"{_fmt_rate(c1['rate'])}/s",
         f"{_fmt_rate(b1['rate'])}/s", x(c1["rate"], b1["rate"])),
        (f"   canal B=60  ({c60['steps']} veh-steps)", f"{_fmt_rate(c60['rate'])}/s",
         f"{_fmt_rate(b4['rate'])}/s", x(c60["rate"], b4["rate"])),
        (f"   target B=60 ({t60['steps']} veh-steps)", f"{_fmt_rate(t60['rate'])}/s",
         f"{_fmt_rate(b4['rate'])}/s", x(t60["rate"], b4["rate"])),
        (f"3. canal {BASELINE_HORIZON_S:g} s B=1 ({s1['steps']} veh-steps)", f"{_fmt_rate(s1['rate'])}/s",
         f"{_fmt_rate(b1['rate'])}/s", x(s1["rate"], b1["rate"])),
        (f"   canal {BASELINE_HORIZON_S:g} s B=4 ({s4['steps']} veh-steps)", f"{_fmt_rate(s4['rate'])}/s",
         f"{_fmt_rate(b4['rate'])}/s", x(s4["rate"], b4["rate"])),
    ]

    print()
    print("Closed-loop benchmark (full pipeline: sonar + grid + tracker + planner + vehicle)")
    print(f"machine: {platform.platform()}, python {platform.python_version()}, "
          f"os.cpu_count()={os.cpu_count()}, affinity={len(os.sched_getaffinity(0))}")
    print(f"numba {numba.__version__} (threads: NUMBA_NUM_THREADS={numba.config.NUMBA_NUM_THREADS}, "
          f"get_num_threads()={numba.get_num_threads()}, layer={numba.threading_layer()}), "
          f"numpy {np.__version__}")
    print(f"load average 1 min: {load0[0]:.2f} at start, {load1[0]:.2f} at end (others share this machine)")
    print(f"repeats (medians): {repeats} full-length in-process, {short_repeats} for the "
          f"{BASELINE_HORIZON_S:g} s runs (compiled and baseline), {cli_repeats} CLI; "
          f"total bench time {total:.0f} s")
    print()
    print(_table(rows))
    print()
    print("value = compiled (numba, cached kernels); baseline = the same simulate() with "
          "NUMBA_DISABLE_JIT=1,")
    print(f"a naive per-vehicle Python loop, measured on the canal example cut to {BASELINE_HORIZON_S:g} s "
          f"(B=1: {b1['steps']}, B=4: {b4['steps']} veh-steps;")
    print("its cost is linear in B, so B=4 stands in for B=60). Rows 2 compare full-length runs with that")
    print("short-horizon baseline; rows 3 are like-for-like (same truncated scenario, same seeds).")
    print("row 1 baseline = first run with an empty AUV_STUDIO_NUMBA_CACHE_DIR (numba compiles everything).")
    print(f"baseline JIT really disabled: {b1['jit_disabled'] and b4['jit_disabled']}; same n_rows as "
          f"compiled: {same}; max |final position diff| B=4: {diff:.3g} m")
    print("in-process wall times (s): "
          + ", ".join(f"{name} {[round(t, 3) for t in r['times_s']]}"
                      for name, r in [("canal B=1", c1), ("canal B=60", c60), ("target B=60", t60),
                                      ("short B=1", s1), ("short B=4", s4),
                                      ("nojit B=1", b1), ("nojit B=4", b4)]))
    print(f"CLI warm wall times (s): {[round(t, 3) for t in cli['warm_all_s']]}")
    if args.doc:
        machine = (f"{platform.machine()}, {len(os.sched_getaffinity(0))} cores, numba {numba.__version__}, "
                   f"load {load0[0]:.2f}-{load1[0]:.2f}, {repeats} repeat(s)")
        _write_doc(rows, machine)


def _write_doc(rows: list[tuple[str, str, str, str]], machine: str) -> None:
    """Replace the table between the markers of docs/closed_loop.md with this run's."""
    text = DOC.read_text()
    head, rest = text.split(DOC_BEGIN, 1)
    _, tail = rest.split(DOC_END, 1)
    lines = ["", f"Measured by `bench/closed_loop.py --doc` ({machine}):", "",
             "| figure | value | baseline (row 1: cold compile; rows 2-3: plain Python) | ratio |",
             "|---|---|---|---|"]
    lines += [f"| {r[0].strip()} | {r[1]} | {r[2]} | {r[3]} |" for r in rows]
    DOC.write_text(head + DOC_BEGIN + "\n".join(lines) + "\n\n" + DOC_END + tail)
    print(f"wrote {DOC.relative_to(ROOT)}")


if __name__ == "__main__":
    main()

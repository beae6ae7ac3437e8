"""Where the closed loop's time goes: a sampling profile of the compiled kernels, by function.

perf samples instruction addresses; numba's JIT code has no symbols perf can read, so a worker
process compiles the kernels afresh (a private, empty cache folder: a kernel loaded from the cache
keeps no list of its functions), flies the canal example, and writes the address of every compiled
function; the samples are then attributed to the function whose code they fall in. Functions LLVM
inlined count in their caller. Needs Linux ``perf`` (Debian: ``apt-get install linux-perf``).

    .venv/bin/python bench/kernel_profile.py [--batch 1] [--repeats 40]
"""

from __future__ import annotations

import argparse
import bisect
import collections
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CANAL = ROOT / "missions" / "examples" / "canal_wall_following.json"
DOC = ROOT / "docs" / "closed_loop.md"
DOC_BEGIN, DOC_END = "<!-- profile: bench/kernel_profile.py --doc -->", "<!-- end of profile -->"


def _worker(batch: int, repeats: int, out: Path) -> None:
    import gc

    import numpy as np
    from numba.core.dispatcher import Dispatcher

    from missions import load_mission
    from missions.compile import compile_mission
    from planner.simulator import SimWorkspace, simulate

    scenario = compile_mission(load_mission(CANAL))
    workspace = SimWorkspace()

    def fly() -> int:
        result = simulate(scenario, rngs=[np.random.default_rng(s) for s in range(batch)], record_pings=False,
                          workspace=workspace)
        return int((result.n_rows - 1).sum())

    fly()  # compiles
    started = time.perf_counter()
    steps = sum(fly() for _ in range(repeats))
    rate = steps / (time.perf_counter() - started)
    addresses: dict[str, int] = {}
    # every compiled function of the process (the metrics' kernels too), so that no sample is put
    # down to the function that happens to lie below another library's code
    dispatchers = [obj for obj in gc.get_objects() if isinstance(obj, Dispatcher)]
    for dispatcher in dispatchers:
        for overload in dispatcher.overloads.values():
            library = overload.library
            for function in library.get_defined_functions():
                address = library.get_pointer_to_function(function.name)
                if address:
                    addresses[function.name] = address
    out.write_text(json.dumps({"rate": rate, "addresses": addresses}))


def _short(name: str) -> str:
    """``planner.occupancy_grid.fuse_ping`` from a mangled numba name (``_ZN7planner14occupancy_grid...``)."""
    if not name.startswith("_ZN"):
        return name[:60]
    words, k = [], 3
    while k < len(name) and name[k].isdigit():
        digits = re.match(r"\d+", name[k:])
        assert digits is not None
        k += len(digits.group(0))
        n = int(digits.group(0))
        words.append(name[k:k + n])
        k += n
    return ".".join(words) or name[:60]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=40)
    parser.add_argument("--top", type=int, default=25)
    parser.add_argument("--doc", action="store_true",
                        help=f"also rewrite the profile in {DOC.relative_to(ROOT)}")
    parser.add_argument("--_worker", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args._worker:
        _worker(int(args._worker[0]), int(args._worker[1]), Path(args._worker[2]))
        return
    if shutil.which("perf") is None:
        sys.exit("kernel_profile: needs Linux perf (apt-get install linux-perf)")
    with tempfile.TemporaryDirectory(prefix="auv-profile-") as folder:
        tmp = Path(folder)
        env = {**os.environ, "AUV_STUDIO_NUMBA_CACHE_DIR": str(tmp / "cache")}
        data, found = tmp / "perf.data", tmp / "addresses.json"
        print(f"compiling afresh and flying the canal example, batch {args.batch} x {args.repeats} ...",
              flush=True)
        subprocess.run(["perf", "record", "-q", "-F", "999", "-o", str(data), sys.executable, __file__,
                        "--_worker", str(args.batch), str(args.repeats), str(found)], env=env, check=True)
        samples = subprocess.run(["perf", "script", "-i", str(data), "-F", "ip,dso"], capture_output=True,
                                 text=True, check=True).stdout.splitlines()
        report = json.loads(found.read_text())
    functions = sorted((address, name) for name, address in report["addresses"].items())
    starts = [address for address, _ in functions]
    counts: collections.Counter[str] = collections.Counter()
    for line in samples:
        fields = line.split()
        if len(fields) < 2:
            continue
        ip, dso = int(fields[0], 16), fields[1]
        if "libm.so" in dso:
            counts["libm (sin, cos, atan2, exp ... called by the kernels)"] += 1
        elif "perf-" in dso or "JIT" in dso:  # numba's code: perf knows it only as anonymous memory
            k = bisect.bisect_right(starts, ip) - 1
            counts[_short(functions[k][1]) if k >= 0 else "(unknown JIT code)"] += 1
    total = sum(counts.values())
    print(f"{report['rate'] / 1e3:.1f}k vehicle-steps/s under the profiler; {total} samples in the kernels "
          "and the maths library (the rest is compilation and Python)")
    print(f"{'share':>6}  function")
    top = counts.most_common(args.top)
    for name, count in top:
        print(f"{100.0 * count / max(total, 1):5.1f}%  {name}")
    if args.doc:
        lines = ["", f"`bench/kernel_profile.py --doc` (canal example, batch {args.batch}, {total} samples, "
                     f"{report['rate'] / 1e3:.0f}k vehicle-steps/s under the profiler):", "",
                 "| share | function |", "|---|---|"]
        lines += [f"| {100.0 * count / max(total, 1):.1f} % | `{name}` |" for name, count in top]
        text = DOC.read_text()
        head, rest = text.split(DOC_BEGIN, 1)
        DOC.write_text(head + DOC_BEGIN + "\n".join(lines) + "\n\n" + DOC_END + rest.split(DOC_END, 1)[1])
        print(f"wrote {DOC.relative_to(ROOT)}")


if __name__ == "__main__":
    main()

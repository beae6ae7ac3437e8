"""The working tree's planner against an earlier revision's, interleaved in one process.

This VM's speed moves by up to a factor of two within minutes (other tenants of the host), so two
benchmark runs minutes apart do not compare two versions of the loop. Here both versions live in
one process: the revision's ``planner`` and ``missions`` packages are extracted from git under
other names (``planner_base``, ``missions_base``), and the optimiser's batch (60 canal candidates,
one episode each, on two threads) is flown by each in turn, ``--rounds`` times. Each pair of
batches runs a second apart under the same host conditions; the figure is the median of the pairs'
time ratios, with the fastest batch of each side beside it. It also says whether both versions
give the same fitness to every candidate (a change meant to be bit-identical must).

    .venv/bin/python bench/planner_ab.py --base 53508fc [--rounds 16]
"""

from __future__ import annotations

import argparse
import importlib
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CANAL = ROOT / "missions" / "examples" / "canal_wall_following.json"
PACKAGES = ("planner", "missions")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="git revision to compare the working tree with")
    parser.add_argument("--rounds", type=int, default=16)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="auv-studio-ab-") as folder:
        _extract(args.base, Path(folder))
        sys.path.insert(0, folder)
        sys.path.insert(0, str(ROOT))
        base = _batch("planner_base", "missions_base")
        new = _batch("planner", "missions")
        same = bool(np.array_equal(base(), new()))  # also compiles / loads both
        times: dict[str, list[float]] = {"base": [], "new": []}
        for r in range(args.rounds):
            order = (("base", base), ("new", new)) if r % 2 == 0 else (("new", new), ("base", base))
            for name, fly in order:
                started = time.perf_counter()
                fly()
                times[name].append(time.perf_counter() - started)
    old_s, new_s = np.array(times["base"]), np.array(times["new"])
    print(f"60 canal candidates x 1 episode, {args.rounds} interleaved batches each; base = {args.base}")
    print(f"same fitness for every candidate: {same}")
    print(f"{'':<14}{'fastest':>9}{'median':>9}")
    print(f"{'base':<14}{old_s.min():>8.3f}s{np.median(old_s):>8.3f}s")
    print(f"{'working tree':<14}{new_s.min():>8.3f}s{np.median(new_s):>8.3f}s")
    print(f"median ratio working tree / base over the pairs: {np.median(new_s / old_s):.3f}")


def _extract(revision: str, folder: Path) -> None:
    """``planner`` and ``missions`` of ``revision`` as ``planner_base`` and ``missions_base``."""
    listing = subprocess.run(["git", "-C", str(ROOT), "ls-tree", "-r", "--name-only", revision, *PACKAGES],
                             check=True, capture_output=True, text=True).stdout.split()
    for path in listing:
        content = subprocess.run(["git", "-C", str(ROOT), "show", f"{revision}:{path}"], check=True,
                                 capture_output=True).stdout
        package, rest = path.split("/", 1)
        target = folder / f"{package}_base" / rest
        target.parent.mkdir(parents=True, exist_ok=True)
        if path.endswith(".py"):
            content = _rename(content.decode()).encode()
        target.write_bytes(content)


def _rename(source: str) -> str:
    """Imports and dotted module names of the two packages, pointed at their ``_base`` copies."""
    for package in PACKAGES:
        source = re.sub(rf"\b(from|import) {package}(?=[ .\n])", rf"\1 {package}_base", source)
        source = re.sub(rf"([\"']){package}\.", rf"\1{package}_base.", source)
    return source


def _batch(planner: str, missions: str) -> Any:
    """A function flying the fixed 60-candidate batch with the given packages; returns the costs."""
    load_mission = importlib.import_module(missions).load_mission
    compile_mission = importlib.import_module(f"{missions}.compile").compile_mission
    encoding = importlib.import_module(f"{planner}.rule_encoding").RuleEncoding.default()
    rule_cost = importlib.import_module(f"{planner}.rule_optimisation").rule_cost
    scenario = compile_mission(load_mission(CANAL), planner_kind="fixed_fuzzy")
    cost = rule_cost(scenario, encoding, seeds=(0,))
    box = encoding.bounds()
    population = np.repeat(encoding.encode(encoding.template)[None, :], 60, axis=0)
    spread = np.random.default_rng(0).normal(0.0, 0.05, (30, box.shape[0])) * (box[:, 1] - box[:, 0])
    population[30:] = np.clip(population[30:] + spread, box[:, 0], box[:, 1])
    return lambda: cost(population)


if __name__ == "__main__":
    main()

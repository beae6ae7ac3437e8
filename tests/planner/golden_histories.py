"""Digests of every example mission's recorded run, the reference the golden-history test holds to.

A refactor of the closed loop must leave every recorded history bit-identical; these digests are how
the test knows. For each example mission and each seed in ``SEEDS`` it flies one vehicle and hashes,
separately, so a failure says what moved: the history rows (``SimResult.trajectory``), the raw pings,
the final evidential grid, and the SPEC section 3 metrics (canonical JSON). It also flies all seeds
as one batch, which must give the same digests (the parallel kernel is the serial one).

Regenerate only in a commit that changes results on purpose, and say why in that commit:

    .venv/bin/python -m tests.planner.golden_histories --write
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from planner.run_metrics import compute_metrics

EXAMPLES_DIR = Path(__file__).resolve().parents[2] / "missions" / "examples"
GOLDEN_FILE = Path(__file__).with_name("golden_histories.json")
SEEDS = (0, 1)


def _sha256(*arrays: Any) -> str:
    digest = hashlib.sha256()
    for array in arrays:
        contiguous = np.ascontiguousarray(array)
        digest.update(str(contiguous.dtype).encode())
        digest.update(str(contiguous.shape).encode())
        digest.update(contiguous.tobytes())
    return digest.hexdigest()


def _metrics_json(metrics: dict[str, Any]) -> str:
    """Canonical JSON: sorted keys, floats as ``repr`` (round-trips every bit), NaN spelt out."""
    return json.dumps(metrics, sort_keys=True, allow_nan=True, default=lambda v: v.item())


# what was recorded when the digests were taken: columns and metrics added since are not in them
# (a new column or metric changes no old one; the digests still hold every bit of these)
LEGACY_METRICS = ("collisions", "duration_s", "grid_iou", "heading_rate_rms_dps", "min_clearance_m",
                  "path_length_m", "reached_goal", "target_band_frac", "target_distance_max_m",
                  "target_distance_min_m", "target_distance_rmse_m", "track_losses", "wall_band_frac",
                  "wall_distance_mae_m", "wall_distance_max_err_m", "wall_distance_rmse_m")


def run_digests(result: Any, b: int) -> dict[str, str]:
    """The digests of vehicle ``b`` of a ``SimResult`` flown with ``record_pings=True``."""
    from planner.state import HISTORY_COLUMNS, LEGACY_HISTORY_COLUMNS, LEGACY_PING_COLUMNS

    pings = (result.pings[b][:, : len(LEGACY_PING_COLUMNS)] if result.pings is not None else np.zeros(0))
    legacy = [HISTORY_COLUMNS.index(name) for name in LEGACY_HISTORY_COLUMNS]
    metrics = compute_metrics(result, b)
    return {
        "history": _sha256(result.trajectory(b)[:, legacy]),
        "pings": _sha256(pings),
        "grid": _sha256(result.grid_occupied[b], result.grid_empty[b]),
        "metrics": hashlib.sha256(_metrics_json({k: metrics[k] for k in LEGACY_METRICS}).encode())
        .hexdigest(),
        "rows": str(int(result.n_rows[b])),
    }


def example_scenarios() -> dict[str, Any]:
    from missions import load_mission
    from missions.compile import compile_mission
    from planner.echo_model import EchoParams
    from planner.navigation import NavigationParams

    # the digests were taken with ideal navigation (the truth as the estimate) and labelled echoes
    # (the simulator says which is the target's): they hold for them still
    scenarios = {}
    for path in sorted(EXAMPLES_DIR.glob("*.json")):
        scenario = compile_mission(load_mission(path))
        sonar = dataclasses.replace(scenario.sonar, echo=EchoParams(model="labelled"))
        navigation = NavigationParams(model="ideal")
        scenarios[path.stem] = dataclasses.replace(scenario, navigation=navigation, sonar=sonar)
    return scenarios


def fly(scenario: Any, seeds: tuple[int, ...]) -> Any:
    from planner.simulator import simulate

    return simulate(scenario, rngs=[np.random.default_rng(seed) for seed in seeds], record_pings=True)


def compute_all() -> dict[str, dict[str, dict[str, str]]]:
    """``{mission: {seed: digests}}`` for every example, each seed flown alone."""
    table: dict[str, dict[str, dict[str, str]]] = {}
    for name, scenario in example_scenarios().items():
        table[name] = {str(seed): run_digests(fly(scenario, (seed,)), 0) for seed in SEEDS}
    return table


def load_golden() -> dict[str, dict[str, dict[str, str]]]:
    return json.loads(GOLDEN_FILE.read_text())["digests"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--write", action="store_true", help=f"rewrite {GOLDEN_FILE.name}")
    args = parser.parse_args()
    table = compute_all()
    text = json.dumps({"seeds": list(SEEDS), "digests": table}, indent=1, sort_keys=True) + "\n"
    if args.write:
        GOLDEN_FILE.write_text(text)
    else:
        print(text, end="")  # noqa: T201


if __name__ == "__main__":
    main()

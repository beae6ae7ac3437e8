"""PNG plots of planners flown on one mission (the paper's Figures 5 and 7): trajectories on the
map, heading, distance to the wall or the target, and speed, against time.

matplotlib is an optional dependency (``pip install 'auv-mission-studio[plots]'``), imported only
when plots are asked for.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from missions.schema import Mission
from planner.angles import heading_deg_from_yaw_rad
from planner.fuzzy import FuzzyRules
from planner.metrics import polyline_distance_series
from planner.simulator import SimResult, followed_wall_index
from planner.state import HISTORY_COLUMNS
from planner.tasks import TargetFollowingTask, WallFollowingTask
from server.flight import compile_flight, fly

__all__ = ["plot_comparison", "PLOT_FILES", "distance_series", "break_at_wrap"]

PLOT_FILES = ("trajectories.png", "heading.png", "distance.png", "speed.png")
_T, _N, _E, _YAW, _SPEED = (HISTORY_COLUMNS.index(c) for c in
                            ("t_s", "north_m", "east_m", "yaw_rad", "speed_mps"))


def distance_series(result: SimResult, b: int = 0) -> tuple[np.ndarray, str] | None:
    """Vehicle ``b``'s true distance to the followed wall or to the target at each recorded row, and
    its axis label (None for a task with neither)."""
    scenario = result.scenario
    rows = result.trajectory(b)
    task = scenario.task
    north, east = np.ascontiguousarray(rows[:, _N]), np.ascontiguousarray(rows[:, _E])
    if isinstance(task, WallFollowingTask):
        wall = followed_wall_index(scenario.world, task, np.asarray(scenario.start.position_m),
                                   scenario.start.yaw_rad)
        segs = np.ascontiguousarray(scenario.world.wall_segments(wall))
        return polyline_distance_series(north, east, segs), "distance to the followed wall (m)"
    if isinstance(task, TargetFollowingTask):
        truth = task.target.position_at(rows[:, _T])
        return np.hypot(truth[:, 0] - north, truth[:, 1] - east), "distance to the target (m)"
    return None


def break_at_wrap(heading_deg: np.ndarray) -> np.ndarray:
    """Headings with a gap (NaN) where they cross north: 359 -> 1 deg is a small turn, not a line
    drawn across the plot."""
    out = np.asarray(heading_deg, dtype=float).copy()
    jumps = np.flatnonzero(np.abs(np.diff(out)) > 180.0) + 1
    out[jumps] = np.nan
    return out


def plot_comparison(mission: Mission, planners: Sequence[str], out_dir: Path, *, seed: int = 0,
                    rules: Mapping[str, FuzzyRules] | None = None) -> list[Path]:
    """Fly each planner once (``seed``) and write :data:`PLOT_FILES` into ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rules = rules or {}
    runs = {}
    for kind in planners:
        runs[kind] = fly(compile_flight(mission, planner_kind=kind, rules=rules.get(kind)), [seed],
                         record_pings=False)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    fig, ax = plt.subplots(figsize=(8, 8))
    world = next(iter(runs.values())).scenario.world
    for s in world.segments:
        ax.plot([s[1], s[3]], [s[0], s[2]], color="black", linewidth=1.5)
    for c in world.circles:
        ax.add_patch(plt.Circle((c[1], c[0]), c[2], fill=False, color="black"))
    for kind, result in runs.items():
        rows = result.trajectory(0)
        ax.plot(rows[:, _E], rows[:, _N], label=kind)
    task = next(iter(runs.values())).scenario.task
    if isinstance(task, TargetFollowingTask):
        ax.plot(task.target.positions_m[:, 1], task.target.positions_m[:, 0], "k--", label="target")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend()
    ax.set_title(f"{mission.name}: trajectories (seed {seed})")
    written.append(_save(fig, out_dir / PLOT_FILES[0]))

    series = {
        PLOT_FILES[1]: ("heading (deg)",
                        lambda r: break_at_wrap(heading_deg_from_yaw_rad(r.trajectory(0)[:, _YAW]))),
        PLOT_FILES[3]: ("speed through the water (m/s)", lambda r: r.trajectory(0)[:, _SPEED]),
    }
    for name, (axis_label, column) in series.items():
        fig, ax = plt.subplots(figsize=(9, 4))
        for kind, result in runs.items():
            ax.plot(result.trajectory(0)[:, _T], column(result), label=kind)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(axis_label)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside the curves, not over them
        written.append(_save(fig, out_dir / name))

    fig, ax = plt.subplots(figsize=(9, 4))
    label = "distance (m)"
    for kind, result in runs.items():
        distance = distance_series(result)
        if distance is not None:
            values, label = distance
            ax.plot(result.trajectory(0)[:, _T], values, label=kind)
    if isinstance(task, WallFollowingTask):
        ax.axhline(task.wall_distance_m, color="black", linestyle=":", label="standoff")
    elif isinstance(task, TargetFollowingTask):
        ax.axhspan(task.follow_distance_m - 1.0, task.follow_distance_m + 1.5, color="grey", alpha=0.2,
                   label="band")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(label)
    ax.legend()
    written.append(_save(fig, out_dir / PLOT_FILES[2]))
    return written


def _save(fig: object, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()  # type: ignore[attr-defined]
    fig.savefig(path, dpi=100)  # type: ignore[attr-defined]
    plt.close(fig)  # type: ignore[arg-type]
    return path

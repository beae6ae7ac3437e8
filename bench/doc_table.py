"""Rewrite the generated part of a docs page: the lines between a script's begin and end markers."""

from __future__ import annotations

import os
import platform
from pathlib import Path

import numpy as np

__all__ = ["replace_between", "mean_interval", "write_seeded_table"]


def replace_between(doc: Path, begin: str, end: str, lines: list[str]) -> None:
    """Put ``lines`` between the markers ``begin`` and ``end`` of ``doc`` (the rest stays as it is)."""
    text = doc.read_text()
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    doc.write_text(head + begin + "\n".join(["", *lines, ""]) + "\n" + end + tail)


def write_seeded_table(doc: Path, begin: str, end: str, script: str, seeds: range, lines: list[str]) -> None:
    """``replace_between`` with a line saying which script measured the table, on what machine and
    with which seeds."""
    cores = len(os.sched_getaffinity(0))
    machine = f"{platform.machine()}, {cores} cores, seeds {seeds.start}-{seeds.stop - 1}"
    replace_between(doc, begin, end, [f"Measured by `{script} --doc` ({machine}):", "", *lines])


def mean_interval(values: np.ndarray) -> str:
    """``mean [low, high]``: the mean and its 95 % bootstrap interval (``-`` for no values, the mean
    alone when they are all alike)."""
    from scipy import stats

    if values.size == 0:
        return "-"
    if values.size < 2 or np.ptp(values) == 0.0:
        return f"{values.mean():.3f}"
    low, high = stats.bootstrap((values,), np.mean, confidence_level=0.95, n_resamples=2000,
                                random_state=np.random.default_rng(0)).confidence_interval
    return f"{values.mean():.3f} [{low:.3f}, {high:.3f}]"

"""What a run leaves for the live view to replay: raw pings and the evidential grid as it grew.

The worker records the grid's masses every ``GRID_EVERY_STEPS`` steps as the cells that changed
since the last snapshot (quantised to 1/255), so a whole canal run (1121 x 230 cells, 650 s) is a
few hundred kilobytes. ``GridPlayer`` rebuilds the grid at any snapshot from those deltas.

Arrays (``.npz``, no pickle): ``pings (P, 7)`` float32 as ``SimResult.pings``; ``grid_t_s (K,)``;
``grid_offsets (K+1,)`` into ``grid_index`` / ``grid_occupied`` / ``grid_empty`` (uint8 masses x 255);
``grid_layout`` = ``[origin_north_m, origin_east_m, cell_m, rows, cols]``.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.simulator import SimProgress, SimResult

__all__ = ["GridRecorder", "Replay", "GridPlayer", "GRID_EVERY_STEPS", "encode_replay", "decode_replay"]

GRID_EVERY_STEPS = 5


def _quantise(masses: NDArray[np.float64]) -> NDArray[np.uint8]:
    return np.clip(np.rint(masses * 255.0), 0, 255).astype(np.uint8)


class GridRecorder:
    """``on_frame`` for ``simulate``: keeps the changed cells of vehicle 0 at every frame."""

    def __init__(self, dt_s: float) -> None:
        self.dt_s = dt_s
        self._occupied: NDArray[np.float64] | None = None
        self._empty: NDArray[np.float64] | None = None
        self.times: list[float] = []
        self.index: list[NDArray[np.int32]] = []
        self.occupied: list[NDArray[np.uint8]] = []
        self.empty: list[NDArray[np.uint8]] = []

    def __call__(self, progress: SimProgress) -> bool:
        occupied = progress.grid_occupied[0].reshape(-1)
        empty = progress.grid_empty[0].reshape(-1)
        if self._occupied is None or self._empty is None:
            changed = np.flatnonzero((occupied != 0.0) | (empty != 0.0))
        else:
            changed = np.flatnonzero((occupied != self._occupied) | (empty != self._empty))
        self._occupied, self._empty = occupied.copy(), empty.copy()
        self.times.append(progress.step * self.dt_s)
        self.index.append(changed.astype(np.int32))
        self.occupied.append(_quantise(occupied[changed]))
        self.empty.append(_quantise(empty[changed]))
        return True


@dataclass(frozen=True)
class Replay:
    pings: NDArray[np.float32]
    grid_t_s: NDArray[np.float64]
    grid_offsets: NDArray[np.int64]
    grid_index: NDArray[np.int32]
    grid_occupied: NDArray[np.uint8]
    grid_empty: NDArray[np.uint8]
    grid_layout: NDArray[np.float64]

    @property
    def grid_shape(self) -> tuple[int, int]:
        return int(self.grid_layout[3]), int(self.grid_layout[4])


def encode_replay(result: SimResult, recorder: GridRecorder) -> bytes:
    """The replay of vehicle 0 of ``result`` (flown with ``on_frame=recorder``) as ``.npz`` bytes."""
    layout = result.grid_layout
    pings = result.pings[0] if result.pings else np.zeros((0, 7))
    sizes = [len(i) for i in recorder.index]
    arrays = {
        "pings": np.asarray(pings, dtype=np.float32),
        "grid_t_s": np.asarray(recorder.times, dtype=np.float64),
        "grid_offsets": np.concatenate([[0], np.cumsum(sizes, dtype=np.int64)]).astype(np.int64),
        "grid_index": np.concatenate(recorder.index) if sizes else np.zeros(0, np.int32),
        "grid_occupied": np.concatenate(recorder.occupied) if sizes else np.zeros(0, np.uint8),
        "grid_empty": np.concatenate(recorder.empty) if sizes else np.zeros(0, np.uint8),
        "grid_layout": np.array([layout.origin_m[0], layout.origin_m[1], layout.cell_m, *layout.shape]),
    }
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)  # type: ignore[arg-type]
    return buffer.getvalue()


def decode_replay(blob: bytes) -> Replay:
    with np.load(io.BytesIO(blob), allow_pickle=False) as data:
        return Replay(**{name: np.array(data[name]) for name in Replay.__dataclass_fields__})


class GridPlayer:
    """The grid of a replay at a chosen snapshot, with the cells changed since the previous call.

    ``occupied``/``empty`` ``(rows, cols)`` float32 masses; ``advance_to(t_s)`` applies snapshots up to
    ``t_s`` (going back in time replays from the start) and returns the flat indices that changed.
    """

    def __init__(self, replay: Replay) -> None:
        self.replay = replay
        rows, cols = replay.grid_shape
        self.occupied = np.zeros(rows * cols, dtype=np.float32)
        self.empty = np.zeros(rows * cols, dtype=np.float32)
        self.applied = 0

    def advance_to(self, t_s: float) -> NDArray[np.int64]:
        target = int(np.searchsorted(self.replay.grid_t_s, t_s, side="right"))
        changed: list[NDArray[np.int32]] = []
        if target < self.applied:
            changed.append(np.flatnonzero((self.occupied != 0) | (self.empty != 0)).astype(np.int32))
            self.occupied[:] = 0.0
            self.empty[:] = 0.0
            self.applied = 0
        r, offsets = self.replay, self.replay.grid_offsets
        for k in range(self.applied, target):
            index = r.grid_index[offsets[k] : offsets[k + 1]]
            self.occupied[index] = r.grid_occupied[offsets[k] : offsets[k + 1]] / 255.0
            self.empty[index] = r.grid_empty[offsets[k] : offsets[k + 1]] / 255.0
            changed.append(index)
        self.applied = target
        if not changed:
            return np.zeros(0, dtype=np.int64)
        return np.unique(np.concatenate(changed)).astype(np.int64)

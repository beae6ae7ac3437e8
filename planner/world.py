"""Ground-truth world: walls, obstacles and the moving target (for the simulator and metrics only).

The planner never reads this; it perceives the world through the sonar. Everything solid is
stored as one of two primitive kinds so ray casting and clearance need no dispatch:

- segments ``(S, 4)`` ``[n0, e0, n1, e1]`` with ``segment_body (S,)`` (walls, then polygon edges);
- circles ``(C, 7)`` ``[n, e, radius, v_north, v_east, t_on_s, t_off_s]``: at ``n + v_north t,
  e + v_east t`` (moving if v != 0) while ``t_on_s <= t < t_off_s`` (``-inf, inf``: always; a
  mission's timed changes add and move obstacles), with ``circle_body (C,)`` (an obstacle moved by a
  change is two rows of one body, one ending where the other begins).

Bodies are numbered walls first (``0..n_walls-1``), then obstacles in mission order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.errors import PlannerError

__all__ = ["World", "TargetTrack", "build_world"]


@dataclass(frozen=True, eq=False)
class TargetTrack:
    """A target moving along ``positions_m (T, 2)`` at ``times_s (T,)``, linear between samples,
    holding its last position after the last sample; a disc of ``radius_m`` and target strength
    ``strength_db`` (what its echoes say of it: ``planner.echo_model``)."""

    times_s: NDArray[np.float64]
    positions_m: NDArray[np.float64]
    radius_m: float = 1.0
    strength_db: float = -15.0

    def __post_init__(self) -> None:
        times = np.ascontiguousarray(self.times_s, dtype=np.float64).reshape(-1)
        pos = np.ascontiguousarray(self.positions_m, dtype=np.float64).reshape(-1, 2)
        if times.shape[0] != pos.shape[0] or times.shape[0] < 1:
            raise PlannerError("target track needs as many times as positions (>= 1)")
        if np.any(np.diff(times) <= 0.0):
            raise PlannerError("target track times must be strictly increasing")
        if not self.radius_m > 0.0:
            raise PlannerError("target radius_m must be > 0")
        object.__setattr__(self, "times_s", times)
        object.__setattr__(self, "positions_m", pos)

    def position_at(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """Target position at times ``t_s (...)``; returns ``(..., 2)``."""
        t = np.asarray(t_s, dtype=np.float64)
        north = np.interp(t, self.times_s, self.positions_m[:, 0])
        east = np.interp(t, self.times_s, self.positions_m[:, 1])
        return np.stack([north, east], axis=-1)

    @property
    def end_time_s(self) -> float:
        return float(self.times_s[-1])


@dataclass(frozen=True, eq=False)
class World:
    """Solid geometry; see the module docstring for the array layout."""

    segments: NDArray[np.float64]
    segment_body: NDArray[np.int64]
    circles: NDArray[np.float64]
    circle_body: NDArray[np.int64]
    n_walls: int
    wall_names: tuple[str, ...]
    target: TargetTrack | None = None

    @property
    def n_bodies(self) -> int:
        return int(max(self.segment_body.max(initial=-1), self.circle_body.max(initial=-1)) + 1)

    def wall_segments(self, wall_index: int) -> NDArray[np.float64]:
        """Segments ``(k, 4)`` of one wall polyline."""
        return self.segments[self.segment_body == wall_index]

    def static_points_m(self) -> NDArray[np.float64]:
        """All segment end points and circle centres ``(P, 2)`` (for bounds)."""
        parts = [self.segments[:, 0:2], self.segments[:, 2:4], self.circles[:, 0:2]]
        return np.concatenate([p.reshape(-1, 2) for p in parts], axis=0)


def _circle_row(circle: tuple[Any, ...], index: int) -> list[float]:
    """``[n, e, radius, v_n, v_e, t_on_s, t_off_s]`` of ``(center_m, radius_m, velocity_mps[, t_on_s,
    t_off_s])``, the position held as where it would be at t = 0."""
    center, radius, velocity, *window = circle
    t_on, t_off = (float(window[0]), float(window[1])) if window else (-math.inf, math.inf)
    c = np.asarray(center, dtype=np.float64).reshape(2)
    v = np.asarray(velocity, dtype=np.float64).reshape(2)
    if not t_on < t_off:
        raise PlannerError(f"circle obstacle {index} must appear before it goes (t_on_s < t_off_s)")
    at_zero = c - v * t_on if math.isfinite(t_on) else c
    return [float(at_zero[0]), float(at_zero[1]), float(radius), float(v[0]), float(v[1]), t_on, t_off]


def build_world(walls: list[ArrayLike], wall_names: list[str] | None = None,
                circles: list[tuple[Any, ...]] | None = None,
                polygons: list[ArrayLike] | None = None, target: TargetTrack | None = None,
                body_order: list[tuple[str, Any]] | None = None) -> World:
    """Assemble a :class:`World`.

    Args:
        walls: polylines ``(k, 2)`` (open).
        circles: ``(center_m (2,), radius_m, velocity_mps (2,))`` (there from start to end), or with
            ``t_on_s, t_off_s`` after them: there from ``t_on_s`` (``center_m`` is where it is then) to
            ``t_off_s``.
        body_order: obstacle numbering as ``("circle"|"polygon", index)`` in mission order, or
            ``("circles", [index, ...])`` for one obstacle that is several circle rows in turn (moved
            by a timed change); default circles then polygons.
        polygons: closed polygons ``(k, 2)`` (the last edge joins back to the first point).
    """
    circles = circles or []
    polygons = polygons or []
    if body_order is None:
        body_order = [("circle", i) for i in range(len(circles))] + \
                     [("polygon", i) for i in range(len(polygons))]
    segs: list[NDArray[np.float64]] = []
    seg_body: list[NDArray[np.int64]] = []
    for w, pts in enumerate(walls):
        p = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        if p.shape[0] < 2:
            raise PlannerError(f"wall {w} needs at least 2 points")
        segs.append(np.concatenate([p[:-1], p[1:]], axis=1))
        seg_body.append(np.full(p.shape[0] - 1, w, dtype=np.int64))
    circle_rows: list[list[float]] = []
    circle_body: list[int] = []
    for k, (kind, i) in enumerate(body_order):
        body = len(walls) + k
        if kind in ("circle", "circles"):
            rows: list[int] = [int(i)] if kind == "circle" else [int(r) for r in i]  # type: ignore[union-attr]
            for row in rows:
                circle_rows.append(_circle_row(circles[row], row))
                circle_body.append(body)
        else:
            p = np.asarray(polygons[i], dtype=np.float64).reshape(-1, 2)
            if p.shape[0] < 3:
                raise PlannerError(f"polygon obstacle {i} needs at least 3 points")
            q = np.roll(p, -1, axis=0)
            segs.append(np.concatenate([p, q], axis=1))
            seg_body.append(np.full(p.shape[0], body, dtype=np.int64))
    names = tuple(wall_names) if wall_names is not None else tuple(f"wall {i}" for i in range(len(walls)))
    return World(
        segments=np.ascontiguousarray(np.concatenate(segs) if segs else np.zeros((0, 4))),
        segment_body=np.ascontiguousarray(np.concatenate(seg_body) if seg_body else np.zeros(0, np.int64)),
        circles=np.ascontiguousarray(np.array(circle_rows, dtype=np.float64).reshape(-1, 7)),
        circle_body=np.asarray(circle_body, dtype=np.int64),
        n_walls=len(walls),
        wall_names=names,
        target=target,
    )

"""Geometry and colours for the 3-D view, in the view's frame (pure numpy, no viser).

The mission is NED (north, east, down); the view is Z-up ENU: ``x = east, y = north, z = -depth``.
``enu`` is the one conversion; headings (clockwise from north) become rotations about +z by
``pi/2 - yaw``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.state import (
    P_BEAM,
    P_E,
    P_FLAGS,
    P_N,
    P_RANGE,
    P_YAW,
    PING_BEHIND,
    PING_FALSE,
    PING_TARGET,
    PING_TRACKED,
)

__all__ = [
    "enu",
    "yaw_quaternion",
    "torpedo_mesh",
    "circle_points",
    "fan_mesh",
    "polyline_segments",
    "grid_tile_rgba",
    "TILE_CELLS",
    "ping_returns",
    "ping_colours",
    "PING_COLOURS",
    "nice_length_m",
    "ViewAids",
    "view_aids",
]

TILE_CELLS = 64


def enu(north_east_m: ArrayLike, depth_m: float = 0.0) -> NDArray[np.float32]:
    """``(..., 2)`` north/east positions as ``(..., 3)`` view points ``[east, north, -depth]``."""
    ne = np.asarray(north_east_m, dtype=np.float64)
    out = np.empty((*ne.shape[:-1], 3), dtype=np.float32)
    out[..., 0] = ne[..., 1]
    out[..., 1] = ne[..., 0]
    out[..., 2] = -depth_m
    return out


def yaw_quaternion(yaw_rad: float) -> tuple[float, float, float, float]:
    """``wxyz`` of a heading ``yaw_rad`` (NED, clockwise from north) in the Z-up view."""
    angle = math.pi / 2.0 - yaw_rad
    return (math.cos(angle / 2.0), 0.0, 0.0, math.sin(angle / 2.0))


def torpedo_mesh(length_m: float, segments: int = 16) -> tuple[NDArray[np.float32], NDArray[np.int32]]:
    """A torpedo along +x (its bow), centred on the origin: an ogive nose, a cylindrical body, a
    tapered tail and four fins. Returns ``vertices (V, 3)`` and ``faces (F, 3)``."""
    radius = 0.09 * length_m
    xs = np.linspace(-0.5, 0.5, 25) * length_m
    u = (xs + 0.5 * length_m) / length_m  # 0 at the stern, 1 at the bow
    profile = radius * np.where(
        u > 0.8,
        np.sqrt(np.clip(1.0 - ((u - 0.8) / 0.2) ** 2, 0.0, 1.0)),
        np.where(u < 0.25, 0.35 + 0.65 * np.sqrt(u / 0.25), 1.0),
    )
    profile[-1] = 0.0
    theta = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    ring = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    vertices = [
        np.column_stack([np.full(segments, x), r * ring[:, 0], r * ring[:, 1]])
        for x, r in zip(xs, profile, strict=True)
    ]
    verts = np.concatenate(vertices)
    faces = []
    for k in range(len(xs) - 1):
        a, b = k * segments, (k + 1) * segments
        for s in range(segments):
            t = (s + 1) % segments
            faces += [(a + s, b + s, b + t), (a + s, b + t, a + t)]
    stern_centre = len(verts)
    verts = np.vstack([verts, [[xs[0], 0.0, 0.0]]])
    faces += [(stern_centre, (s + 1) % segments, s) for s in range(segments)]
    fin_root, fin_span = xs[2], 2.2 * radius
    for dy, dz in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        base = len(verts)
        verts = np.vstack(
            [
                verts,
                [
                    [fin_root, dy * radius, dz * radius],
                    [fin_root + 0.12 * length_m, dy * radius, dz * radius],
                    [fin_root, dy * fin_span, dz * fin_span],
                ],
            ]
        )
        faces += [(base, base + 1, base + 2), (base, base + 2, base + 1)]
    return verts.astype(np.float32), np.asarray(faces, dtype=np.int32)


def circle_points(centre_ne_m: ArrayLike, radius_m: float, n: int = 48) -> NDArray[np.float64]:
    """``(n + 1, 2)`` north/east points of a closed circle."""
    c = np.asarray(centre_ne_m, dtype=np.float64)
    a = np.linspace(0.0, 2.0 * math.pi, n + 1)
    return np.column_stack([c[0] + radius_m * np.cos(a), c[1] + radius_m * np.sin(a)])


def polyline_segments(points_ne_m: ArrayLike, depth_m: float = 0.0) -> NDArray[np.float32]:
    """Consecutive ``(P, 2)`` points as ``(P - 1, 2, 3)`` view segments."""
    p = enu(points_ne_m, depth_m)
    return np.stack([p[:-1], p[1:]], axis=1)


def fan_mesh(range_m: float, sector_rad: float, n: int = 24) -> tuple[NDArray[np.float32], NDArray[np.int32]]:
    """A flat sonar fan in the vehicle's frame (bow +x), ``sector_rad`` wide, centred on the bow."""
    angles = np.linspace(-sector_rad / 2.0, sector_rad / 2.0, n + 1)
    rim = np.column_stack([range_m * np.cos(angles), range_m * np.sin(angles), np.zeros(n + 1)])
    verts = np.vstack([[[0.0, 0.0, 0.0]], rim]).astype(np.float32)
    faces = np.array([(0, k + 1, k + 2) for k in range(n)], dtype=np.int32)
    return verts, faces


def ping_returns(pings: NDArray[np.float32]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """North/east ``(P, 2)`` of the pings' echoes (rows without a return dropped) and which came
    from the target. ``pings`` columns as ``SimResult.pings``."""
    hit = np.isfinite(pings[:, P_RANGE])
    p = pings[hit].astype(np.float64)
    bearing = p[:, P_YAW] + p[:, P_BEAM]
    points = np.column_stack(
        [p[:, P_N] + p[:, P_RANGE] * np.cos(bearing), p[:, P_E] + p[:, P_RANGE] * np.sin(bearing)]
    )
    return points, (p[:, P_FLAGS].astype(np.int64) & int(PING_TARGET)) != 0


# echo colours, first match wins: taken by the vehicle for the followed target's (its belief),
# ignored by it as from behind a mapped wall, false (clutter, multipath: the truth), from the target
# (the truth), any other (walls, obstacles)
PING_COLOURS = (
    (PING_TRACKED, (230, 0, 230)),
    (PING_BEHIND, (90, 90, 90)),
    (PING_FALSE, (150, 150, 150)),
    (PING_TARGET, (150, 0, 200)),
)
OTHER_ECHO_COLOUR = (255, 200, 0)


def ping_colours(pings: NDArray[np.float32]) -> NDArray[np.uint8]:
    """RGB ``(P, 3)`` of the pings' echoes that ``ping_returns`` keeps (``PING_COLOURS``)."""
    flags = pings[np.isfinite(pings[:, P_RANGE]), P_FLAGS].astype(np.int64)
    colours = np.tile(np.array(OTHER_ECHO_COLOUR, np.uint8), (flags.shape[0], 1))
    done = np.zeros(flags.shape[0], dtype=bool)
    for flag, colour in PING_COLOURS:
        hit = ((flags & int(flag)) != 0) & ~done
        colours[hit] = colour
        done |= hit
    return colours


def grid_tile_rgba(occupied: NDArray[np.float32], empty: NDArray[np.float32]) -> NDArray[np.uint8]:
    """An RGBA image of one tile of masses ``(rows, cols)`` (row 0 = southmost) for a top view.

    Belief in *occupied* is red, belief in *empty* pale blue, the unknown mass grey and nearly
    transparent, so cells the sonar has not settled stand apart from water and walls.
    """
    unknown = np.clip(1.0 - occupied - empty, 0.0, 1.0)
    rgb = (
        occupied[..., None] * np.array([220.0, 40.0, 40.0])
        + empty[..., None] * np.array([120.0, 190.0, 255.0])
        + unknown[..., None] * np.array([150.0, 150.0, 150.0])
    )
    alpha = 30.0 + 200.0 * (1.0 - unknown)
    image = np.concatenate([rgb, alpha[..., None]], axis=-1)
    return np.ascontiguousarray(np.clip(image, 0.0, 255.0).astype(np.uint8)[::-1])


def nice_length_m(length_m: float) -> float:
    """The largest 1, 2 or 5 x 10^k metres not above ``length_m`` (at least 1 m): a scale bar's or a
    grid's step."""
    if not length_m > 1.0:
        return 1.0
    power = 10.0 ** math.floor(math.log10(length_m))
    return max(step * power for step in (1.0, 2.0, 5.0) if step * power <= length_m)


@dataclass(frozen=True)
class ViewAids:
    """What makes a mission's scene readable: a metre grid (``grid_centre_ne_m``, ``grid_size_m``
    square, lines every ``grid_cell_m``, darker every ``grid_section_m``), a scale bar of
    ``scale_m`` metres (``scale_segments``, label at ``scale_label_ne_m``) below the south-west
    corner, a north arrow (``north_segments``, its "N" at ``north_label_ne_m``) west of the
    north-west corner; all in view segments ``(k, 2, 3)`` except the label points (north, east)."""

    grid_centre_ne_m: tuple[float, float]
    grid_size_m: float
    grid_cell_m: float
    grid_section_m: float
    scale_m: float
    scale_segments: NDArray[np.float32]
    scale_label_ne_m: tuple[float, float]
    north_segments: NDArray[np.float32]
    north_label_ne_m: tuple[float, float]


def view_aids(lo_ne_m: ArrayLike, hi_ne_m: ArrayLike) -> ViewAids:
    """The grid, scale bar and north arrow for what lies between ``lo_ne_m`` and ``hi_ne_m``."""
    lo = np.asarray(lo_ne_m, dtype=np.float64)
    hi = np.asarray(hi_ne_m, dtype=np.float64)
    extent = float(max(hi[0] - lo[0], hi[1] - lo[1], 20.0))
    section = nice_length_m(extent / 4.0)
    cell = section / 5.0 if section >= 5.0 else section / 2.0
    size = section * math.ceil(1.3 * extent / section)
    centre = (round(float(0.5 * (lo[0] + hi[0])) / section) * section,
              round(float(0.5 * (lo[1] + hi[1])) / section) * section)
    margin = 0.06 * extent
    scale = nice_length_m(extent / 5.0)
    bar_n, bar_e = float(lo[0]) - margin, float(lo[1])
    tick = 0.1 * scale
    scale_points = [((bar_n, bar_e), (bar_n, bar_e + scale)), ((bar_n - tick, bar_e), (bar_n + tick, bar_e)),
                    ((bar_n - tick, bar_e + scale), (bar_n + tick, bar_e + scale))]
    arrow = 0.08 * extent
    tip_n, tip_e = float(hi[0]), float(lo[1]) - margin
    north_points = [((tip_n - arrow, tip_e), (tip_n, tip_e)),
                    ((tip_n, tip_e), (tip_n - 0.35 * arrow, tip_e - 0.2 * arrow)),
                    ((tip_n, tip_e), (tip_n - 0.35 * arrow, tip_e + 0.2 * arrow))]

    def segments(pairs: list[tuple[tuple[float, float], tuple[float, float]]]) -> NDArray[np.float32]:
        return np.stack([np.stack([enu(a, -0.05), enu(b, -0.05)]) for a, b in pairs]).astype(np.float32)

    return ViewAids(centre, size, cell, section, scale, segments(scale_points),
                    (bar_n - 2.0 * tick, bar_e + 0.5 * scale), segments(north_points),
                    (tip_n + 0.3 * arrow, tip_e))

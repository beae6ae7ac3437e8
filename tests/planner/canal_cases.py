"""Canals of several shapes built from a centre line, for generality tests of wall following.

Each bank is the centre line offset by +/- width/2 (mitred joins), so a "sharp corner" centre line
gives banks with real corners. Helpers return planner Scenarios directly (no JSON).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.current import CurrentField, GustParams
from planner.scenario import PlannerConfig, Route, Scenario, SimParams
from planner.tasks import WallFollowingTask
from planner.vehicle import StartState
from planner.world import build_world


def offset_polyline(points: NDArray[np.float64],
                    offset_m: float | NDArray[np.float64]) -> NDArray[np.float64]:
    """Offset a polyline ``(k, 2)`` [north, east] to its right (+) or left (-) with mitred joins."""
    p = np.asarray(points, dtype=np.float64)
    off = np.broadcast_to(np.asarray(offset_m, dtype=np.float64), (p.shape[0],))
    seg = np.diff(p, axis=0)
    seg /= np.linalg.norm(seg, axis=1, keepdims=True)
    right = np.stack([-seg[:, 1], seg[:, 0]], axis=1)  # right of travel in NED
    normals = np.zeros_like(p)
    normals[0] = right[0]
    normals[-1] = right[-1]
    for k in range(1, p.shape[0] - 1):
        bisector = right[k - 1] + right[k]
        bisector /= np.linalg.norm(bisector)
        normals[k] = bisector / max(np.dot(bisector, right[k]), 0.3)
    return p + off[:, None] * normals


def smooth_centre(length_m: float, bends: list[tuple[float, float, float]],
                  step_m: float = 10.0) -> NDArray[np.float64]:
    """Centre line heading north, turning by ``(at_m, turn_deg, over_m)`` bends (+ = to starboard)."""
    n = int(length_m / step_m) + 1
    heading = np.zeros(n)
    s = np.arange(n) * step_m
    for at, turn, over in bends:
        heading += np.radians(turn) * np.clip((s - at) / over, 0.0, 1.0)
    pts = np.zeros((n, 2))
    for k in range(1, n):
        pts[k] = pts[k - 1] + step_m * np.array([math.cos(heading[k - 1]), math.sin(heading[k - 1])])
    return pts


def canal_scenario(centre: NDArray[np.float64], width_m: float | NDArray[np.float64], side: str,
                   standoff_m: float = 4.0, current_mps: tuple[float, float] = (0.0, 0.0),
                   gust_sigma_mps: float = 0.0, kind: str = "fixed_fuzzy", seed: int = 0,
                   obstacles: list[tuple[tuple[float, float], float]] | None = None,
                   max_time_s: float | None = None) -> Scenario:
    """A wall-following scenario along ``centre``; the vehicle starts ``standoff`` off the followed bank."""
    width = np.broadcast_to(np.asarray(width_m, dtype=np.float64), (centre.shape[0],))
    sign = 1.0 if side == "starboard" else -1.0
    # extend the centre line 40 m at both ends so banks run past start and goal
    d0 = centre[1] - centre[0]
    d1 = centre[-1] - centre[-2]
    ext = np.vstack([centre[0] - 40.0 * d0 / np.linalg.norm(d0), centre,
                     centre[-1] + 40.0 * d1 / np.linalg.norm(d1)])
    w_ext = np.concatenate([[width[0]], width, [width[-1]]])
    right_bank = offset_polyline(ext, 0.5 * w_ext)
    left_bank = offset_polyline(ext, -0.5 * w_ext)
    track = offset_polyline(centre, sign * (0.5 * width - standoff_m))
    heading = math.atan2(d0[1], d0[0])
    circles = [(c, r, (0.0, 0.0)) for c, r in (obstacles or [])]
    world = build_world([right_bank, left_bank], ["right bank", "left bank"], circles=circles)
    length = float(np.sum(np.linalg.norm(np.diff(centre, axis=0), axis=1)))
    return Scenario(
        world=world,
        route=Route(track[-1:].copy(), 8.0),
        task=WallFollowingTask(side, standoff_m, wall_index=0 if side == "starboard" else 1),
        start=StartState(tuple(track[0]), 5.0, heading, 1.0),
        current=CurrentField.uniform(current_mps, GustParams(gust_sigma_mps, 30.0)),
        planner=PlannerConfig(kind=kind),
        sim=SimParams(0.2, max_time_s or 2.0 * length / 1.5 + 200.0, seed),
        name="canal",
    )


# canals of other shapes than the shipped example: (centre line, width), for generalisation checks
UNSEEN_CANALS = {
    "s_bends": (smooth_centre(800.0, [(100.0, 40.0, 80.0), (300.0, -80.0, 120.0), (550.0, 50.0, 80.0)]),
                20.0),
    "corner_right": (np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 300.0]]), 24.0),
    "corner_left": (np.array([[0.0, 0.0], [300.0, 0.0], [300.0, -300.0]]), 24.0),
    "narrowing": (smooth_centre(600.0, [(200.0, 20.0, 100.0)]), np.linspace(30.0, 12.0, 61)),
    "wide_gentle": (smooth_centre(900.0, [(200.0, 30.0, 300.0), (600.0, -45.0, 250.0)]), 40.0),
    "zigzag": (np.array([[0.0, 0.0], [150.0, 60.0], [300.0, 0.0], [450.0, 60.0], [600.0, 0.0]]), 26.0),
}


def unseen_canal_scenarios(with_moored_boat: bool = True) -> dict[str, Scenario]:
    """Each unseen canal with either wall followed (a cross current each way), and optionally a
    boat moored 4 m out from the followed bank, which hides the bank behind it."""
    cases = {}
    for name, (centre, width) in UNSEEN_CANALS.items():
        for side in ("starboard", "port"):
            current = (0.0, 0.3) if side == "port" else (0.2, -0.2)
            cases[f"{name} {side}"] = canal_scenario(centre, width, side, current_mps=current,
                                                     gust_sigma_mps=0.05)
    if with_moored_boat:
        for side in ("starboard", "port"):
            sign = 1.0 if side == "starboard" else -1.0
            cases[f"moored boat {side}"] = canal_scenario(
                smooth_centre(500.0, [(200.0, 25.0, 100.0)]), 20.0, side, current_mps=(0.0, 0.3 * sign),
                gust_sigma_mps=0.05, obstacles=[((150.0, sign * 8.5), 2.5)])
    return cases


def point_along(centre: NDArray[np.float64], along_m: float, right_m: float) -> tuple[float, float]:
    """The point ``along_m`` along a centre line ``(k, 2)`` and ``right_m`` to the right of it."""
    seg = np.diff(centre, axis=0)
    length = np.linalg.norm(seg, axis=1)
    k = min(int(np.searchsorted(np.cumsum(length), along_m)), len(length) - 1)
    direction = seg[k] / length[k]
    base = centre[k] + (along_m - float(np.sum(length[:k]))) * direction
    return float(base[0] - right_m * direction[1]), float(base[1] + right_m * direction[0])


# (centre-line bends, then boats: (metres along, metres out from the centre towards the followed
# bank, radius)); the last boat lies on the far bank
MOORED_BOAT_LAYOUTS = {
    "bend away first": ([(220.0, -35.0, 120.0), (430.0, 20.0, 80.0)], 600.0,
                        [(130.0, 9.0, 2.0), (380.0, 8.0, 3.0), (300.0, -8.5, 2.5)]),
    "bend towards first": ([(150.0, 30.0, 100.0), (330.0, -25.0, 90.0)], 500.0,
                           [(110.0, 8.8, 2.2), (300.0, 8.2, 2.8), (240.0, -8.5, 2.5)]),
}


def moored_boats_scenario(side: str = "starboard", layout: str = "bend away first") -> Scenario:
    """A 22 m canal with two bends, a launch and a barge moored along the followed bank, their outer
    edges on or past the offset path, a boat on the far bank, and 0.2 m/s of current setting onto the
    followed bank: boats smaller than the reach of a line fit hide the bank behind them, and the line
    fitted through a boat's aft arc runs across the canal into that bank. ``layout`` is a key of
    ``MOORED_BOAT_LAYOUTS`` (bends are to the followed side for "towards")."""
    sign = 1.0 if side == "starboard" else -1.0
    bends, length_m, boats_at = MOORED_BOAT_LAYOUTS[layout]
    centre = smooth_centre(length_m, [(at, sign * turn, over) for at, turn, over in bends])
    boats = [(point_along(centre, along, sign * out), radius) for along, out, radius in boats_at]
    return canal_scenario(centre, 22.0, side, current_mps=(0.05, 0.2 * sign), gust_sigma_mps=0.05,
                          obstacles=boats)

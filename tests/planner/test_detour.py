"""Detours round obstacles seen across a leg (planner.detour): A* on hand-built evidential grids."""

from __future__ import annotations

import math

import numpy as np

from planner.detour import (
    DETOUR_CLEAR,
    DETOUR_FOUND,
    DETOUR_NONE,
    HEAP_PER_CELL,
    MAX_SIDE,
    plan_cell_m,
    plan_detour,
    run_is_clear,
)
from planner.occupancy_grid import GridView
from planner.state import DetourScratch

CELL_M = 1.0
SIZE = 200  # grid cells a side; the grid's corner at (-100, -100)
ORIGIN = -100.0
THRESHOLD = 0.4


def _grid(occupied: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    occ = np.zeros((SIZE, SIZE))
    emp = np.zeros((SIZE, SIZE))
    for n, e in occupied:
        occ[int(math.floor((n - ORIGIN) / CELL_M)), int(math.floor((e - ORIGIN) / CELL_M))] = 0.9
    return occ, emp


def _plan(occupied: list[tuple[float, float]], goal: tuple[float, float], clearance_m: float = 3.0,
          reach_m: float = 24.0, half_m: float = 60.0,
          prefer_side: float = 0.0) -> tuple[int, float, float, float]:
    occ, emp = _grid(occupied)
    cells = MAX_SIDE * MAX_SIDE
    scratch = DetourScratch(np.zeros(cells, dtype=np.uint8), np.zeros(cells), np.zeros(cells, dtype=np.int64),
                            np.zeros(HEAP_PER_CELL * cells), np.zeros(HEAP_PER_CELL * cells, dtype=np.int64))
    return plan_detour(GridView(occ, emp, ORIGIN, ORIGIN, CELL_M), THRESHOLD, 0.0, 0.0, goal[0], goal[1],
                       clearance_m, half_m, reach_m, prefer_side, scratch)


def _clearance_of_line(a: tuple[float, float], b: tuple[float, float],
                       occupied: list[tuple[float, float]]) -> float:
    """Smallest distance from the segment a-b to the centres of the occupied cells."""
    a_, b_ = np.asarray(a), np.asarray(b)
    centres = np.floor(np.asarray(occupied) / CELL_M) * CELL_M + 0.5 * CELL_M
    d = b_ - a_
    f = np.clip(((centres - a_) @ d) / max(float(d @ d), 1e-12), 0.0, 1.0)
    return float(np.min(np.linalg.norm(centres - (a_ + f[:, None] * d), axis=1)))


def test_a_leg_clear_of_everything_seen_needs_no_detour() -> None:
    assert _plan([], (50.0, 0.0))[0] == DETOUR_CLEAR
    # a rock 10 m off the line: the run passes it more than 3 m off
    assert _plan([(25.0, 10.0)], (50.0, 0.0))[0] == DETOUR_CLEAR


def test_a_face_across_the_leg_is_gone_round_with_the_carrot_in_plain_sight() -> None:
    # a face 20 m ahead, from 12 m to port to 8 m to starboard: the shorter way is to starboard
    face = [(20.0, float(e)) for e in range(-12, 9)]
    status, carrot_n, carrot_e, side = _plan(face, (50.0, 0.0))
    assert status == DETOUR_FOUND
    assert carrot_e > 8.0 and side == 1.0  # past the starboard end: the right of the run
    assert math.hypot(carrot_n, carrot_e) <= 24.0 + 1.5  # within reach (plus a cell's rounding)
    # the straight run to the carrot keeps the clearance (to the occupied cells' centres, less half
    # a cell's diagonal for the rasterisation)
    assert _clearance_of_line((0.0, 0.0), (carrot_n, carrot_e), face) >= 3.0 - 0.75


def test_a_pocket_across_the_leg_is_left_by_its_open_side() -> None:
    # a U open towards the vehicle, 30 m deep: straight on leads into it; the path goes round outside
    pocket = ([(40.0, float(e)) for e in range(-15, 16)] + [(float(n), -15.0) for n in range(15, 40)]
              + [(float(n), 15.0) for n in range(15, 40)])
    status, carrot_n, carrot_e, _ = _plan(pocket, (80.0, 0.0))
    assert status == DETOUR_FOUND
    assert abs(carrot_e) > 15.0 or carrot_n < 15.0  # not into the pocket


def test_a_goal_walled_off_has_no_detour() -> None:
    ring = [(30.0 + 8.0 * math.cos(a), 8.0 * math.sin(a)) for a in np.linspace(0.0, 2.0 * math.pi, 200)]
    assert _plan(ring, (30.0, 0.0))[0] == DETOUR_NONE


def test_a_goal_beyond_the_window_is_aimed_at_where_the_run_leaves_it() -> None:
    # the goal 400 m away; a face across the line 20 m ahead is still gone round
    face = [(20.0, float(e)) for e in range(-8, 13)]
    status, _, carrot_e, side = _plan(face, (400.0, 0.0))
    assert status == DETOUR_FOUND and carrot_e < -8.0 and side == -1.0  # the shorter way, to port


def test_a_path_keeps_to_the_side_the_last_one_took_unless_the_other_is_much_shorter() -> None:
    # a face across the line, 2 m longer to starboard than to port: port unless starboard was
    # taken before; 16 m longer to starboard (the side penalty's 0.5 outweighed): port regardless
    nearly = [(20.0, float(e)) for e in range(-9, 12)]
    assert _plan(nearly, (50.0, 0.0))[3] == -1.0
    assert _plan(nearly, (50.0, 0.0), prefer_side=1.0)[3] == 1.0
    lopsided = [(20.0, float(e)) for e in range(-4, 21)]
    assert _plan(lopsided, (50.0, 0.0), prefer_side=1.0)[3] == -1.0


def test_the_cheap_test_of_a_run_measures_to_the_segment_within_reach() -> None:
    pn = np.array([20.0, 50.0, -2.0])
    pe = np.array([3.5, 0.0, 0.0])
    # 3.5 m off the run at 20 m: clear at 3 m, not at 4 m
    assert run_is_clear(pn[:1], pe[:1], 1, 0.0, 0.0, 100.0, 0.0, 40.0, 3.0)
    assert not run_is_clear(pn[:1], pe[:1], 1, 0.0, 0.0, 100.0, 0.0, 40.0, 4.0)
    # on the line but 50 m ahead: beyond a 40 m reach (10 m past its end), not beyond 60 m
    assert run_is_clear(pn[1:2], pe[1:2], 1, 0.0, 0.0, 100.0, 0.0, 40.0, 3.0)
    assert not run_is_clear(pn[1:2], pe[1:2], 1, 0.0, 0.0, 100.0, 0.0, 60.0, 3.0)
    # 2 m behind the vehicle: within 3 m of the run's start
    assert not run_is_clear(pn[2:], pe[2:], 1, 0.0, 0.0, 100.0, 0.0, 40.0, 3.0)


def test_search_cells_are_whole_grid_cells_and_keep_the_window_within_its_side() -> None:
    assert plan_cell_m(40.0, 1.0) == 1.0  # 80 cells a side
    assert plan_cell_m(40.0, 0.25) == 0.5  # 320 grid cells a side: two to a search cell, 160
    assert plan_cell_m(100.0, 1.0) == 2.0  # 200 m: 100 search cells of two grid cells
    assert 2.0 * 100.0 / plan_cell_m(100.0, 0.3) <= MAX_SIDE

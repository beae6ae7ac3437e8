"""The end of the followed wall ahead, and the anchor of the wall line when heading across a canal.

A vehicle heading north follows a starboard wall whose face runs north along east = 12 m, 4 m to
its east (the line's normal points west, to the vehicle). ``wall_ends_within`` must say the wall
ends within the braking distance when neither a usable point nor an occupied cell shows it going on
there, or when the grid has seen open water along it sooner (a gap), and not while it goes on.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import perception as P
from planner.occupancy_grid import GridView
from planner.state import UsablePoints, WallScratch

CELL_M = 1.0
SHAPE = (120, 40)  # north 0-120 m, east 0-40 m
FACE_E_M = 12.0
VEHICLE_E_M = 8.0
WITHIN_M = 9.0
OCC_BELIEF = 0.5
NO_POINTS = np.zeros(0)


def _line(vehicle_n: float) -> np.ndarray:
    wall = np.zeros(P.N_WALL)
    wall[P.W_FOUND] = 1.0
    wall[P.W_N], wall[P.W_E] = vehicle_n, FACE_E_M
    wall[P.W_NN], wall[P.W_NE] = 0.0, -1.0
    wall[P.W_TN], wall[P.W_TE] = 1.0, 0.0
    wall[P.W_DIST] = FACE_E_M - VEHICLE_E_M
    return wall


def _grid(wall_rows: range | list[int],
          seen_empty_rows: range | list[int] = ()) -> tuple[np.ndarray, np.ndarray]:
    """The face's cells (column 12) believed occupied on ``wall_rows``; every cell of
    ``seen_empty_rows`` seen empty; the rest unknown."""
    occ = np.zeros(SHAPE)
    emp = np.zeros(SHAPE)
    for i in seen_empty_rows:
        emp[i, :] = 0.9
    for i in wall_rows:
        occ[i, int(FACE_E_M / CELL_M)] = 0.9
        emp[i, int(FACE_E_M / CELL_M)] = 0.0
    return occ, emp


def _ends(vehicle_n: float, occ: np.ndarray, emp: np.ndarray, points_n: np.ndarray = NO_POINTS) -> bool:
    points_e = np.full(points_n.shape, FACE_E_M - 0.3)  # returns land just in front of the face
    return bool(P.wall_ends_within(points_n, points_e, points_n.shape[0], _line(vehicle_n), vehicle_n,
                                   VEHICLE_E_M, WITHIN_M, occ, emp, 0.0, 0.0, CELL_M, OCC_BELIEF))



def _estimate_wall(pts_n, pts_e, pts_d, count, pos_n, pos_e, yaw, course_n, course_e, side_sign,
                   wall_distance_m, anticipation_m, reach_m, fit_window_m, has_prev, prev_n, prev_e, prev_nn,
                   prev_ne, switch_penalty, grid_occ, grid_emp, origin_n, origin_e, cell_m, out, member,
                   ahead_line, front_dist, score):
    """``estimate_wall`` with its bundles spelt out, in the order the cases below were written in."""
    P.estimate_wall(UsablePoints(pts_n, pts_e, pts_d), count, (pos_n, pos_e, yaw), course_n, course_e,
                    P.WallQuery(side_sign, wall_distance_m, anticipation_m, reach_m, fit_window_m,
                                switch_penalty),
                    P.PreviousLine(has_prev, prev_n, prev_e, prev_nn, prev_ne),
                    GridView(grid_occ, grid_emp, origin_n, origin_e, cell_m),
                    WallScratch(out, member, ahead_line, front_dist, score))

def test_a_wall_that_goes_on_does_not_end() -> None:
    occ, emp = _grid(range(SHAPE[0]))
    assert not _ends(50.0, occ, emp)


def test_an_end_counts_once_the_stretch_past_the_braking_distance_shows_no_wall() -> None:
    """The wall's cells end at north 70 m. The stretch searched runs from WITHIN - 1 to WITHIN + 5 m
    ahead, and a cell counts with its neighbours: from 50 m (stretch 58-64 m) the wall shows; from
    64 m (stretch 72-78 m, the nearest neighbour row 71) it does not."""
    assert (P.END_SEEN_BEFORE_M, P.END_SEEN_AFTER_M) == (1.0, 5.0)
    occ, emp = _grid(range(70))
    assert not _ends(50.0, occ, emp)
    assert _ends(64.0, occ, emp)


def test_usable_points_on_the_line_show_the_wall_going_on_where_the_grid_does_not() -> None:
    occ, emp = _grid([])
    assert _ends(50.0, occ, emp)
    assert not _ends(50.0, occ, emp, np.arange(0.0, 120.0, 1.0))
    assert _ends(64.0, occ, emp, np.arange(0.0, 70.0, 1.0))  # the points end at 70 m too
    # points 3 m off the line (a boat moored along the wall, say) do not count
    along = np.arange(0.0, 120.0, 1.0)
    assert P.wall_ends_within(along, np.full(along.shape, FACE_E_M - 3.0), along.shape[0], _line(50.0), 50.0,
                              VEHICLE_E_M, WITHIN_M, occ, emp, 0.0, 0.0, CELL_M, OCC_BELIEF)


def test_open_water_seen_along_the_line_is_an_end_even_where_the_wall_resumes() -> None:
    """A 6 m gap (north 56-62 m) 6 m ahead; the wall resumes inside the stretch searched (58-64 m),
    so only the grid's evidence of open water in the gap, behind the face, tells."""
    gap = range(56, 62)
    wall_rows = [i for i in range(SHAPE[0]) if i not in gap]
    occ, emp = _grid(wall_rows, seen_empty_rows=gap)
    assert _ends(50.0, occ, emp)
    occ, emp = _grid(wall_rows)  # the same gap, never seen: nothing says the wall is open there
    assert not _ends(50.0, occ, emp)


def test_a_far_bank_point_behind_the_vehicle_does_not_anchor_the_followed_wall() -> None:
    """Swung out 12 m from the followed (starboard, east) bank and heading 30 degrees across the
    canal towards it, the vehicle has far-bank points (east = -6 m) 12-22 m behind it on the
    starboard side of its course, and no followed-bank point beside it (the bank near it hidden).
    With the last line (the followed bank, normal pointing west) those points lie away from it: they
    must not anchor the wall. Without a last line they would."""
    pos_n, pos_e = 50.0, 0.0
    course = math.radians(30.0)
    far_n = np.arange(28.0, 39.0, 1.0)
    near_n = np.arange(70.0, 81.0, 1.0)  # the followed bank ahead, off to the side of the course
    pts_n = np.concatenate([far_n, near_n])
    pts_e = np.concatenate([np.full(far_n.shape, -6.0), np.full(near_n.shape, 12.0)])
    pts_d = np.hypot(pts_n - pos_n, pts_e - pos_e)
    wall_distance_m, anticipation_m = 4.0, 41.2
    reach_m = wall_distance_m + anticipation_m + 2.0
    occ, emp = np.zeros(SHAPE), np.zeros(SHAPE)

    def estimate(has_prev: bool) -> np.ndarray:
        k = pts_n.shape[0]
        out = np.zeros(P.N_WALL)
        _estimate_wall(pts_n, pts_e, pts_d, k, pos_n, pos_e, course, math.cos(course), math.sin(course),
                        1.0, wall_distance_m, anticipation_m, reach_m, 6.0, has_prev, 50.0, 12.0, 0.0, -1.0,
                        0.5, occ, emp, 0.0, 0.0, CELL_M, out, np.zeros(k, dtype=np.int64),
                        np.zeros(P.N_WALL), np.zeros(k), np.zeros(k))
        return out

    without_prev = estimate(False)
    assert without_prev[P.W_FOUND] == 1.0 and without_prev[P.W_E] == -6.0  # the far bank, taken
    assert estimate(True)[P.W_FOUND] == 0.0


def test_a_far_bank_across_the_way_of_a_narrow_corner_does_not_continue_the_followed_wall() -> None:
    """The followed (starboard, east) bank ends at north 70 m: a narrow canal turns to starboard
    there, between that corner and a far bank 10 m further north (face at north 79.7 m, running
    east-west). The vehicle, 3 m past the end, must round it: the far bank's returns lie on the
    followed line's extension 9.7 m past the end, and they are points across the line's way, not
    its continuation, when the grid has seen the open water between (north 71-78 m). Unseen, that
    water could be the wall going on behind sparse returns, so they still say it does."""
    pos_n, pos_e = 73.0, VEHICLE_E_M
    wall_n = np.arange(40.0, 71.0, 1.0)
    far_e = np.arange(0.0, 31.0, 1.0)
    pts_n = np.concatenate([wall_n, np.full(far_e.shape, 79.7)])
    pts_e = np.concatenate([np.full(wall_n.shape, FACE_E_M - 0.3), far_e])
    pts_d = np.hypot(pts_n - pos_n, pts_e - pos_e)
    k = pts_n.shape[0]

    def rounding(emp: np.ndarray) -> np.ndarray:
        out = np.zeros(P.N_WALL)
        _estimate_wall(pts_n, pts_e, pts_d, k, pos_n, pos_e, 0.0, 1.0, 0.0, 1.0, 4.0, 20.0, 26.0, 6.0,
                        True, 70.0, FACE_E_M - 0.3, 0.0, -1.0, 0.5, np.zeros(SHAPE), emp, 0.0, 0.0, CELL_M,
                        out, np.zeros(k, dtype=np.int64), np.zeros(P.N_WALL), np.zeros(k), np.zeros(k))
        return out

    _, seen = _grid([], seen_empty_rows=range(71, 79))
    out = rounding(seen)
    assert out[P.W_FOUND] == 1.0 and out[P.W_ROUNDING] == 1.0
    assert (out[P.W_N], out[P.W_E]) == (70.0, FACE_E_M - 0.3)  # the end point is the wall
    to_vehicle = np.array([pos_n - 70.0, pos_e - (FACE_E_M - 0.3)])
    # its normal points from it to the vehicle (39 degrees off the wall seen so far: not limited)
    np.testing.assert_allclose([out[P.W_NN], out[P.W_NE]], to_vehicle / np.linalg.norm(to_vehicle))
    assert rounding(np.zeros(SHAPE))[P.W_ROUNDING] == 0.0


def test_a_corner_ahead_reports_the_room_inside_it() -> None:
    """A 12 m canal turning 90 degrees to port: the followed (starboard) bank's face runs north at
    east 11.7 m into the wall ahead, whose face runs west at north 83.7 m; the inner bank's face runs
    north at east 0.3 m up to north 72 m, then west. The offset path's corner is (79.7, 7.7), and the
    room inside the corner is its distance to the inner bank's corner (72, 0.3), the nearest point
    inside both offset lines: 10.68 m (``local_planner.corner_radius`` sizes the arc by it)."""
    pos_n, pos_e = 60.0, VEHICLE_E_M
    outer_n = np.arange(40.0, 84.0, 1.0)
    ahead_e = np.arange(-20.0, 12.0, 1.0)
    inner_n = np.arange(40.0, 73.0, 1.0)
    inner_e = np.arange(-20.0, 0.5, 1.0)
    pts_n = np.concatenate([outer_n, np.full(ahead_e.shape, 83.7), inner_n, np.full(inner_e.shape, 71.7)])
    pts_e = np.concatenate([np.full(outer_n.shape, FACE_E_M - 0.3), ahead_e, np.full(inner_n.shape, 0.3),
                            inner_e])
    pts_d = np.hypot(pts_n - pos_n, pts_e - pos_e)
    k = pts_n.shape[0]
    out = np.zeros(P.N_WALL)
    _estimate_wall(pts_n, pts_e, pts_d, k, pos_n, pos_e, 0.0, 1.0, 0.0, 1.0, 4.0, 41.2, 47.2, 6.0, True,
                    pos_n, FACE_E_M - 0.3, 0.0, -1.0, 0.5, np.zeros(SHAPE), np.zeros(SHAPE), 0.0, 0.0, CELL_M,
                    out, np.zeros(k, dtype=np.int64), np.zeros(P.N_WALL), np.zeros(k), np.zeros(k))
    assert out[P.W_FOUND] == 1.0 and out[P.W_NEXT] == 1.0
    np.testing.assert_allclose([out[P.W_CORNER_N], out[P.W_CORNER_E]], [79.7, 7.7], atol=1e-9)
    assert math.isclose(out[P.W_ROOM], math.hypot(79.7 - 72.0, 7.7 - 0.3), rel_tol=1e-9)
    assert math.isclose(out[P.W_ROOM], 10.68, abs_tol=0.01)


def test_without_a_followed_line_a_wall_needs_three_points() -> None:
    """At the start the sonar has swept a few degrees: one or two returns on the followed side make
    a wall line through them with its normal towards the vehicle, which can lie across the canal (in
    a 12 m canal the vehicle then steered for the far bank and touched it on 7 of 8 runs). Without a
    previous line a wall needs three points in its fit; with one, a sparse fit stands (rounding a
    post)."""
    pos_n, pos_e = 50.0, VEHICLE_E_M

    def found(pts_n: np.ndarray, has_prev: bool) -> float:
        pts_e = np.full(pts_n.shape, FACE_E_M - 0.3)
        pts_d = np.hypot(pts_n - pos_n, pts_e - pos_e)
        k = pts_n.shape[0]
        out = np.zeros(P.N_WALL)
        grid = np.zeros(SHAPE)
        _estimate_wall(pts_n, pts_e, pts_d, k, pos_n, pos_e, 0.0, 1.0, 0.0, 1.0, 4.0, 20.0, 26.0, 6.0,
                        has_prev, pos_n, FACE_E_M - 0.3, 0.0, -1.0, 0.5, grid, grid, 0.0, 0.0, CELL_M, out,
                        np.zeros(k, dtype=np.int64), np.zeros(P.N_WALL), np.zeros(k), np.zeros(k))
        return float(out[P.W_FOUND])

    two = np.array([57.0, 58.0])  # 7-8 m ahead, 3.7 m to starboard: more than 20 degrees off the bow
    three = np.array([56.0, 57.0, 58.0])
    assert found(two, has_prev=False) == 0.0
    assert found(three, has_prev=False) == 1.0
    assert found(two, has_prev=True) == 1.0


def test_the_opposite_bank_a_crabbed_course_converges_on_is_not_the_wall_ahead() -> None:
    """Following the port bank 10 m off, on the centre line of a 20 m canal (banks at east -10 and
    +10 m), the vehicle heads north and is set 13 degrees east by the current; the sonar has swept
    only the starboard half so far, so every return is of the starboard bank, which the course
    converges on. Its nearest point within a wall ahead's half width (half the standoff, 5 m, either
    side of the course) lies 4.7 m to the starboard side, 22.4 m away (nearer than the 22.7 m a wall
    ahead is taken within at cruise speed): it is not a wall ahead to take as the
    followed wall before one is found (taken, and followed with the wall to port, it read as an end
    behind the vehicle, which turned round into the bank). A wall across the course 18 m ahead is."""
    pos_n, pos_e, yaw = 1.7, 0.45, math.radians(-1.7)
    course = math.radians(13.0)
    bank_n = np.arange(8.5, 55.0, 1.5)

    def estimate(pts_n: np.ndarray, pts_e: np.ndarray) -> np.ndarray:
        pts_d = np.hypot(pts_n - pos_n, pts_e - pos_e)
        k = pts_n.shape[0]
        wall_distance_m, anticipation_m = 10.0, 8.0 + 4.0 * 1.5 / math.radians(8.0)  # at cruise speed
        out = np.zeros(P.N_WALL)
        _estimate_wall(pts_n, pts_e, pts_d, k, pos_n, pos_e, yaw, math.cos(course), math.sin(course), -1.0,
                        wall_distance_m, anticipation_m, wall_distance_m + anticipation_m + 2.0, 6.0, False,
                        0.0, 0.0, 0.0, 0.0, 0.0, np.zeros(SHAPE), np.zeros(SHAPE), -60.0, -20.0, CELL_M, out,
                        np.zeros(k, dtype=np.int64), np.zeros(P.N_WALL), np.zeros(k), np.zeros(k))
        return out

    rel_n, rel_e = bank_n - pos_n, 10.0 - pos_e
    lateral = -(-math.sin(course) * rel_n + math.cos(course) * rel_e)  # > 0: to port of the course
    within = (np.abs(lateral) <= 5.0) & (math.cos(course) * rel_n + math.sin(course) * rel_e > 0.0)
    assert math.isclose(lateral[within][np.argmin(np.hypot(rel_n, rel_e)[within])], -4.7, abs_tol=0.05)
    assert estimate(bank_n, np.full(bank_n.shape, 10.0))[P.W_FOUND] == 0.0
    across_e = np.arange(-9.0, 9.5, 1.0)
    across = estimate(np.full(across_e.shape, 18.0), across_e)
    assert across[P.W_FOUND] == 1.0 and abs(across[P.W_NN]) > 0.99  # the face across the way, to the south


def test_a_line_through_too_few_returns_runs_as_the_line_followed_before() -> None:
    """Following the starboard face at east 12 m (normal west, to the vehicle, which is at east 8 m
    heading north), the grid has taken back all but two returns near the anchor: north 104 and 104.5
    m. Two points say nothing of the line's direction; the line through them runs as the face did,
    4 m off, rather than pointing at the vehicle (45 degrees off here: at a 2.5 m standoff that
    tilted line ran into the open water of the corner ahead, which dropped the corner's arc for
    1.6 s, and the vehicle touched the bank)."""
    pos_n, pos_e = 100.0, 8.0
    pts_n = np.array([104.0, 104.5])
    pts_e = np.array([12.0, 12.0])
    pts_d = np.hypot(pts_n - pos_n, pts_e - pos_e)
    out = np.zeros(P.N_WALL)
    k = pts_n.shape[0]
    _estimate_wall(pts_n, pts_e, pts_d, k, pos_n, pos_e, 0.0, 1.0, 0.0, 1.0, 4.0, 20.0, 26.0, 6.0, True,
                    95.0, FACE_E_M, 0.0, -1.0, 1.0, np.zeros(SHAPE), np.zeros(SHAPE), 0.0, 0.0, CELL_M, out,
                    np.zeros(k, dtype=np.int64), np.zeros(P.N_WALL), np.zeros(k), np.zeros(k))
    assert out[P.W_FOUND] == 1.0 and out[P.W_ROUNDING] == 0.0
    assert (out[P.W_NN], out[P.W_NE]) == (0.0, -1.0)
    assert out[P.W_DIST] == pytest.approx(FACE_E_M - pos_e)


def test_the_wall_after_a_corner_ahead_takes_over_as_a_line_through_the_offset_corner() -> None:
    """Following the starboard face (east 12 m, normal west) north towards a wall ahead whose face
    runs west at north 100 m: with a 4 m standoff the offset path's corner is (96, 8). Handed over,
    the followed line is that face: through (100, 8), its normal south towards the vehicle at
    (90, 7), 10 m off, running west (``perception.take_next_line``)."""
    wall = _line(90.0)
    wall[P.W_NEXT] = 1.0
    wall[P.W_CORNER_N], wall[P.W_CORNER_E] = 96.0, 8.0
    wall[P.W_NEXT_TN], wall[P.W_NEXT_TE] = 0.0, -1.0
    P.take_next_line(90.0, 7.0, 1.0, 4.0, wall)
    assert wall[P.W_FOUND] == 1.0 and wall[P.W_NEXT] == 0.0 and wall[P.W_ROUNDING] == 0.0
    np.testing.assert_allclose(wall[[P.W_N, P.W_E, P.W_NN, P.W_NE, P.W_TN, P.W_TE, P.W_DIST]],
                               [100.0, 8.0, -1.0, 0.0, 0.0, -1.0, 10.0], atol=1e-12)
    # a vehicle beyond that face (not on its water side) keeps the wall it had
    kept = _line(90.0)
    kept[P.W_NEXT] = 1.0
    kept[P.W_CORNER_N], kept[P.W_CORNER_E] = 96.0, 8.0
    kept[P.W_NEXT_TN], kept[P.W_NEXT_TE] = 0.0, -1.0
    before = kept.copy()
    P.take_next_line(101.0, 7.0, 1.0, 4.0, kept)
    np.testing.assert_array_equal(kept, before)

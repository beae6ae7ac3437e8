"""The wall reference turns towards the followed side only into water the grid has seen.

A vehicle at (10, 20) m follows a starboard wall to the east; the last reference ran north (normal
pointing west). The new fit turns it 10 degrees towards the wall. ``hold_unseen_turn`` keeps that
turn when the grid has seen the water the turned reference leads into, and otherwise puts the last
normal back (the line's point stays), with the distance recomputed on it. And the reference that
rounds the end of a wall (``keep_rounding``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.perception import (
    N_WALL,
    SEEN_GAP_M,
    W_DIST,
    W_E,
    W_FOUND,
    W_N,
    W_NE,
    W_NN,
    W_ROUNDING,
    W_TE,
    W_TN,
    hold_unseen_turn,
    keep_rounding,
)

CELL_M = 0.5
SHAPE = (120, 120)  # 60 m square from the origin
POS = np.array([10.0, 20.0])
PREV_NORMAL = np.array([0.0, -1.0])  # from the wall to the vehicle: the wall lies east
STANDOFF_M = 4.0
LOOKAHEAD_M = 8.0
SIDE = 1.0  # starboard


def _wall(turn_deg: float) -> np.ndarray:
    """A wall row with the reference's tangent turned ``turn_deg`` clockwise from north (towards
    the starboard wall for a positive turn), its line ``STANDOFF_M`` from the vehicle."""
    yaw = math.radians(turn_deg)
    tangent = np.array([math.cos(yaw), math.sin(yaw)])
    normal = np.array([tangent[1] * SIDE, -tangent[0] * SIDE])
    point = POS - STANDOFF_M * normal
    wall = np.zeros(N_WALL)
    wall[W_FOUND] = 1.0
    wall[W_N], wall[W_E] = point
    wall[W_NN], wall[W_NE] = normal
    wall[W_TN], wall[W_TE] = tangent
    wall[W_DIST] = STANDOFF_M
    return wall


def _grid(seen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Masses ``m(O), m(E)`` with the cells ``seen (H, W)`` bool seen empty, the rest unknown."""
    occ = np.zeros(SHAPE)
    emp = np.where(seen, 0.9, 0.0)
    return occ, emp


def _cell_centres() -> tuple[np.ndarray, np.ndarray]:
    i, j = np.meshgrid(np.arange(SHAPE[0]), np.arange(SHAPE[1]), indexing="ij")
    return (i + 0.5) * CELL_M, (j + 0.5) * CELL_M


def _hold(wall: np.ndarray, seen: np.ndarray) -> bool:
    occ, emp = _grid(seen)
    return bool(hold_unseen_turn(wall, PREV_NORMAL[0], PREV_NORMAL[1], SIDE, POS[0], POS[1], STANDOFF_M,
                                 LOOKAHEAD_M, occ, emp, 0.0, 0.0, CELL_M))


def test_a_turn_into_seen_water_stands() -> None:
    wall = _wall(10.0)
    before = wall.copy()
    assert not _hold(wall, np.ones(SHAPE, dtype=bool))
    np.testing.assert_array_equal(wall, before)


def test_a_turn_into_unseen_water_is_held_on_the_last_normal() -> None:
    wall = _wall(10.0)
    point = wall[[W_N, W_E]].copy()
    assert _hold(wall, np.zeros(SHAPE, dtype=bool))
    np.testing.assert_array_equal(wall[[W_NN, W_NE]], PREV_NORMAL)
    np.testing.assert_array_equal(wall[[W_TN, W_TE]], [1.0, 0.0])  # north again
    np.testing.assert_array_equal(wall[[W_N, W_E]], point)
    # the vehicle's distance from the line through the new point with the last normal
    assert wall[W_DIST] == abs((POS - point) @ PREV_NORMAL)
    assert math.isclose(wall[W_DIST], STANDOFF_M * math.cos(math.radians(10.0)))


def test_a_turn_away_from_the_wall_needs_no_confirmation() -> None:
    wall = _wall(-10.0)
    before = wall.copy()
    assert not _hold(wall, np.zeros(SHAPE, dtype=bool))
    np.testing.assert_array_equal(wall, before)


def test_a_short_unseen_run_on_the_way_is_tolerated_a_long_one_is_not() -> None:
    north, _ = _cell_centres()
    for rows_m, held in ((CELL_M, False), (4 * CELL_M, True)):
        assert rows_m / SEEN_GAP_M != 1.0  # clear of the threshold either way
        band = (north > 14.0) & (north < 14.0 + rows_m)  # across the way to the carrot
        wall = _wall(10.0)
        assert _hold(wall, ~band) is held


def test_the_water_short_of_the_claimed_wall_must_be_seen() -> None:
    """From the carrot towards the turned reference's wall: seen up to 2.8 m from that line, the
    unseen 1.8 m in front of it are a hidden bank; seen up to 1.4 m, the 0.4 m left is tolerated
    (the last metre, where the wall's own cells are, is not asked for)."""
    north, east = _cell_centres()
    wall = _wall(10.0)
    from_line = (north - wall[W_N]) * wall[W_NN] + (east - wall[W_E]) * wall[W_NE]
    assert _hold(_wall(10.0), from_line > 2.8)
    assert not _hold(_wall(10.0), from_line > 1.4)


@pytest.mark.parametrize(("side_sign", "tangent"), [(1.0, (-0.8, 0.6)), (-1.0, (0.8, -0.6))])
def test_keep_rounding_puts_the_wall_through_the_end_square_to_the_vehicle(
        side_sign: float, tangent: tuple[float, float]) -> None:
    """End point (10, 20), vehicle at (13, 24): the wall runs through the end with its normal from
    the end to the vehicle (0.6, 0.8), 5 m off, travelled along with the wall on the followed side
    (starboard: tangent (-0.8, 0.6), heading west-north-west round the end), flagged as a rounding."""
    wall = np.full(N_WALL, 7.0)  # stale values are cleared
    keep_rounding(10.0, 20.0, 13.0, 24.0, side_sign, wall)
    assert (wall[W_FOUND], wall[W_N], wall[W_E], wall[W_ROUNDING]) == (1.0, 10.0, 20.0, 1.0)
    np.testing.assert_allclose([wall[W_NN], wall[W_NE], wall[W_DIST]], [0.6, 0.8, 5.0], atol=1e-12)
    np.testing.assert_allclose([wall[W_TN], wall[W_TE]], tangent, atol=1e-12)
    others = [i for i in range(N_WALL) if i not in (W_FOUND, W_N, W_E, W_NN, W_NE, W_TN, W_TE, W_DIST,
                                                     W_ROUNDING)]
    assert np.all(wall[others] == 0.0)

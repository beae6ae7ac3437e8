"""Evidential occupancy grid (planner.occupancy_grid): one ping's footprint against Murphy's model,
Dempster's rule on repeated pings, the per-ping stamp, and the cost bound per ping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.errors import PlannerError
from planner.evidence import combine
from planner.occupancy_grid import (
    MAX_RAYS_PER_PING,
    PING_BLOCK_CELLS,
    PING_MASS_ROWS,
    TILE_CELLS,
    BeamModel,
    cell_of,
    dirty_map_shape,
    fuse_ping,
    layout_for_bounds,
    occupied_near,
    ray_starts,
    update_ping,
)
from planner.state import GridRows

SONAR_RANGE_M = 60.0
HALF_BEAM = math.radians(1.5)
TOLERANCE_M = 0.5
MAX_OCC = 0.98
SENSOR = (50.5, 50.5)  # centre of cell (50, 50) of a 100 x 100 grid of 1 m cells at the origin


def _grid(n: int = 100) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros((n, n)), np.zeros((n, n)), np.full((n, n), -1, dtype=np.int32)


def _ping(grid: tuple[np.ndarray, np.ndarray, np.ndarray], ping_id: int, *,
          sensor: tuple[float, float] = SENSOR, axis_rad: float = 0.0, measured_m: float = 20.0,
          has_return: bool = True, occupied: bool = True, sonar_range_m: float = SONAR_RANGE_M,
          half_beam_rad: float = HALF_BEAM, discount: float = 0.0, cell_m: float = 1.0) -> int:
    occ, emp, stamp = grid
    dirty = np.zeros(dirty_map_shape(occ.shape), dtype=np.uint8)
    stamped_before = stamp == ping_id
    model = BeamModel(0.0, 0.0, cell_m, sonar_range_m, half_beam_rad, TOLERANCE_M, MAX_OCC, discount)
    updated = int(update_ping(GridRows(occ, emp, stamp, dirty), model, ping_id, sensor[0], sensor[1],
                              axis_rad, measured_m, has_return, occupied))
    written = np.nonzero((stamp == ping_id) & ~stamped_before)
    assert np.all(dirty[written[0] // TILE_CELLS, written[1] // TILE_CELLS] == 1)  # every write marked
    return updated


def _murphy(r_m: float, alpha_rad: float = 0.0) -> float:
    return ((SONAR_RANGE_M - r_m) / SONAR_RANGE_M + (HALF_BEAM - alpha_rad) / HALF_BEAM) / 2.0


def test_single_ping_footprint_along_north() -> None:
    grid = _grid()
    occ, emp, stamp = grid
    updated = _ping(grid, 1)
    assert updated > 0
    axis = 50  # column of the beam axis; rows are north
    for row in range(51, 70):  # cell centres at 1 .. 19 m: r <= 20 - tol -> region II
        assert occ[row, axis] == 0.0
        assert emp[row, axis] == pytest.approx(_murphy(row - 50.0), abs=1e-12)
    assert emp[60, axis] == pytest.approx((50.0 / 60.0 + 1.0) / 2.0, abs=1e-12)  # r = 10 m: 0.91667
    assert occ[70, axis] == pytest.approx(MAX_OCC * (40.0 / 60.0 + 1.0) / 2.0, abs=1e-12)  # 0.81667
    assert emp[70, axis] == 0.0
    # beyond the return + tolerance and behind the sensor: untouched (vacuous)
    assert np.all(occ[71:] == 0.0) and np.all(emp[71:] == 0.0)
    assert np.all(occ[:50] == 0.0) and np.all(emp[:50] == 0.0)
    assert np.all(stamp[:50] == -1) and np.all(stamp[71:] == -1)
    # the footprint is a narrow beam: nothing far off the axis
    assert np.all(emp[:, :47] == 0.0) and np.all(emp[:, 54:] == 0.0)
    assert int(np.count_nonzero(stamp == 1)) == updated
    assert np.all(occ + emp <= 1.0 + 1e-12)


def test_same_ping_id_is_fused_once() -> None:
    grid = _grid()
    _ping(grid, 1)
    before = [a.copy() for a in grid]
    assert _ping(grid, 1) == 0
    for a, b in zip(grid, before, strict=True):
        np.testing.assert_array_equal(a, b)


def test_new_ping_id_fuses_by_dempsters_rule() -> None:
    grid = _grid()
    occ, emp, _ = grid
    _ping(grid, 1)
    first_e, first_o = emp[60, 50], occ[70, 50]
    _ping(grid, 2)
    # region II twice: m(E) = 1 - (1 - w)^2 ; region I twice: m(O) = 1 - (1 - m)^2
    expected_e = combine(0.0, first_e, 0.0, first_e)[1]
    assert emp[60, 50] == pytest.approx(expected_e, abs=1e-12)
    assert emp[60, 50] == pytest.approx(1.0 - (1.0 - first_e) ** 2, abs=1e-12)
    assert occ[70, 50] == pytest.approx(combine(first_o, 0.0, first_o, 0.0)[0], abs=1e-12)
    assert occ[60, 50] == 0.0


def test_conflicting_ping_against_hand_combined_value() -> None:
    """A return at 20 m, then a free beam through it: the cell's masses follow combine()."""
    grid = _grid()
    occ, emp, _ = grid
    _ping(grid, 1)
    o1 = occ[70, 50]
    _ping(grid, 2, measured_m=30.0)  # now cell (70, 50) at 20 m is region II
    w = _murphy(20.0)
    o2, e2, _ = combine(o1, 0.0, 0.0, w)
    assert (occ[70, 50], emp[70, 50]) == pytest.approx((o2, e2), abs=1e-12)
    assert o2 < o1 and e2 > 0.0


def test_discount_fades_old_evidence() -> None:
    grid = _grid()
    occ, emp, _ = grid
    _ping(grid, 1)
    first = emp[60, 50]
    _ping(grid, 2, discount=0.3)
    assert emp[60, 50] == pytest.approx(combine(0.0, 0.7 * first, 0.0, first)[1], abs=1e-12)


def test_no_return_marks_empty_to_full_range() -> None:
    grid = _grid()
    occ, emp, stamp = grid
    _ping(grid, 1, has_return=False, measured_m=5.0, sonar_range_m=30.0)
    assert np.all(occ == 0.0)
    for row in range(51, 81):  # 1 .. 30 m along the axis
        assert emp[row, 50] > 0.0
    assert np.all(emp[82:] == 0.0) and np.all(stamp[82:] == -1)


def test_occupied_evidence_off_gives_region_two_only() -> None:
    grid = _grid()
    occ, emp, _ = grid
    _ping(grid, 1, occupied=False)
    assert np.all(occ == 0.0)
    assert emp[69, 50] > 0.0
    assert emp[70, 50] == 0.0


@pytest.mark.parametrize("axis_deg", [0.0, 37.0, 90.0, 135.0, 180.0, -60.0])
def test_cost_independent_of_map_size(axis_deg: float) -> None:
    small, large = _grid(100), _grid(2000)
    offset = 950.0  # the same ping, moved into the middle of the large map
    n_small = _ping(small, 1, axis_rad=math.radians(axis_deg), measured_m=40.0)
    n_large = _ping(large, 1, axis_rad=math.radians(axis_deg), measured_m=40.0,
                    sensor=(SENSOR[0] + offset, SENSOR[1] + offset))
    assert n_small == n_large
    window = slice(950, 1050)
    np.testing.assert_array_equal(large[1][window, window], small[1])
    np.testing.assert_array_equal(large[0][window, window], small[0])
    reach = 40.0 + TOLERANCE_M
    rays = min(16, 1 + math.ceil(2.0 * reach * math.tan(HALF_BEAM)))
    assert n_small <= rays * (SONAR_RANGE_M / 1.0 + 2)


def _geometric_bound(reach_m: float, half_beam_rad: float, cell_m: float) -> float:
    """Each ray of length reach crosses at most |di| + |dj| + 1 <= sqrt(2) reach / cell + 2 cells."""
    rays = min(16, 1 + math.ceil(2.0 * reach_m * math.tan(half_beam_rad) / cell_m))
    return rays * (math.sqrt(2.0) * reach_m / cell_m + 2.0)


@settings(max_examples=200, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(1.0, 70.0), st.booleans(), st.floats(0.5, 30.0),
       st.floats(0.25, 3.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_cells_per_ping_bounded(axis: float, measured: float, has_return: bool, half_beam_deg: float,
                                cell_m: float, frac_n: float, frac_e: float) -> None:
    grid = _grid(400)
    sensor = ((200.0 + frac_n) * cell_m, (200.0 + frac_e) * cell_m)
    updated = _ping(grid, 1, sensor=sensor, axis_rad=axis, measured_m=measured, has_return=has_return,
                    half_beam_rad=math.radians(half_beam_deg), cell_m=cell_m)
    reach = min(measured + TOLERANCE_M if has_return else SONAR_RANGE_M, SONAR_RANGE_M)
    assert updated <= _geometric_bound(reach, math.radians(half_beam_deg), cell_m)
    assert updated == int(np.count_nonzero(grid[2] == 1))


@settings(max_examples=200, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(1.0, 70.0), st.booleans(), st.floats(0.5, 5.0),
       st.floats(0.5, 3.0))
def test_documented_bound_for_narrow_beams(axis: float, measured: float, has_return: bool,
                                           half_beam_deg: float, cell_m: float) -> None:
    """``n_rays * (range / cell + 2)`` (module docstring) holds while the rays are < a cell apart."""
    grid = _grid(400)
    updated = _ping(grid, 1, sensor=(200.3 * cell_m, 200.6 * cell_m), axis_rad=axis, measured_m=measured,
                    has_return=has_return, half_beam_rad=math.radians(half_beam_deg), cell_m=cell_m)
    reach = min(measured + TOLERANCE_M if has_return else SONAR_RANGE_M, SONAR_RANGE_M)
    rays = min(16, 1 + math.ceil(2.0 * reach * math.tan(math.radians(half_beam_deg)) / cell_m))
    assert updated <= rays * (SONAR_RANGE_M / cell_m + 2)


def test_documented_bound_for_a_wide_beam() -> None:
    grid = _grid(300)
    updated = _ping(grid, 1, sensor=(150.3, 150.7), axis_rad=math.radians(45.0), has_return=False,
                    half_beam_rad=math.radians(30.0))
    assert updated <= 16 * (math.sqrt(2.0) * SONAR_RANGE_M + 2)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(5.0, 25.0), st.floats(5.0, 25.0), st.floats(-math.pi, math.pi),
                          st.floats(0.5, 40.0), st.booleans(), st.floats(0.0, 0.5)),
                min_size=1, max_size=15))
def test_masses_stay_a_bpa(pings: list[tuple[float, float, float, float, bool, float]]) -> None:
    grid = _grid(30)
    occ, emp, _ = grid
    for ping_id, (n, e, axis, measured, has_return, discount) in enumerate(pings):
        _ping(grid, ping_id, sensor=(n, e), axis_rad=axis, measured_m=measured, has_return=has_return,
              sonar_range_m=20.0, half_beam_rad=math.radians(5.0), discount=discount)
        assert np.all(occ >= 0.0) and np.all(emp >= 0.0)
        assert np.all(occ + emp <= 1.0 + 1e-12)


def test_layout_for_bounds_shape_and_limit() -> None:
    layout = layout_for_bounds(np.array([-10.0, 0.0]), np.array([90.0, 50.0]), 2.0, max_cells=10_000)
    assert layout.shape == (51, 26)
    assert layout.n_cells == 51 * 26
    north, east = layout.cell_centres_m()
    assert north[0] == pytest.approx(-9.0) and east[-1] == pytest.approx(51.0)
    with pytest.raises(PlannerError, match=r"grid\.cell_m"):
        layout_for_bounds(np.array([0.0, 0.0]), np.array([1000.0, 1000.0]), 1.0, max_cells=1_000_000)


@pytest.mark.parametrize(("point", "cell"), [((0.5, 0.5), (0, 0)), ((9.99, 19.99), (4, 9)),
                                             ((-0.01, 3.0), (-1, -1)), ((10.0, 3.0), (-1, -1)),
                                             ((3.0, 20.0), (-1, -1))])
def test_cell_of(point: tuple[float, float], cell: tuple[int, int]) -> None:
    assert cell_of(0.0, 0.0, 2.0, 5, 10, *point) == cell


@pytest.mark.parametrize(
    ("point", "occ", "emp", "threshold", "expected"),
    [
        ((5.5, 5.5), 0.9, 0.0, 0.5, True),  # the cell itself
        ((6.5, 6.5), 0.9, 0.0, 0.5, True),  # diagonal neighbour
        ((4.2, 5.9), 0.9, 0.0, 0.5, True),
        ((7.5, 5.5), 0.9, 0.0, 0.5, False),  # two cells away
        ((5.5, 3.5), 0.9, 0.0, 0.5, False),
        ((5.5, 5.5), 0.9, 0.0, 0.95, False),  # below the threshold
        ((5.5, 5.5), 0.5, 0.5, 0.5, False),  # m(O) must exceed m(E)
        ((-1.0, 5.5), 0.9, 0.0, 0.5, False),  # outside the grid
    ],
)
def test_occupied_near_is_a_3x3_check(point: tuple[float, float], occ: float, emp: float, threshold: float,
                                      expected: bool) -> None:
    grid_occ = np.zeros((10, 10))
    grid_emp = np.zeros((10, 10))
    grid_occ[5, 5] = occ
    grid_emp[5, 5] = emp
    assert occupied_near(grid_occ, grid_emp, 0.0, 0.0, 1.0, point[0], point[1], threshold) is expected


def _reference_update_ping(occ: np.ndarray, emp: np.ndarray, stamp: np.ndarray, dirty: np.ndarray,
                           ping_id: int, cell_m: float, sensor_n: float, sensor_e: float, axis_rad: float,
                           measured_m: float, has_return: bool, occupied_evidence: bool, half_beam_rad: float,
                           discount: float) -> int:
    """The grid update cell by cell as each ray's walk meets the cell (plain Python, grid at the
    origin): the order ``fuse_ping`` changes (all rays first, then every new cell's evidence)."""
    n_i, n_j = occ.shape
    reach = min((measured_m + TOLERANCE_M) if has_return else SONAR_RANGE_M, SONAR_RANGE_M)
    n_rays = min(MAX_RAYS_PER_PING - 1,
                 1 + 2 * int(math.ceil(0.5 * 2.0 * reach * math.tan(half_beam_rad) / cell_m)))
    updated = 0
    for k in range(n_rays):
        offset = 0.0 if n_rays == 1 else half_beam_rad * (2.0 * k / (n_rays - 1) - 1.0)
        d_n, d_e = math.cos(axis_rad + offset), math.sin(axis_rad + offset)
        start = 0.0 if offset == 0.0 else 0.5 * cell_m / math.tan(abs(offset))
        if start > reach:
            continue
        gx, gy = (sensor_n + start * d_n) / cell_m, (sensor_e + start * d_e) / cell_m
        i, j = math.floor(gx), math.floor(gy)
        step_i, step_j = (1 if d_n > 0.0 else -1), (1 if d_e > 0.0 else -1)
        t_delta_i = abs(cell_m / d_n) if abs(d_n) > 1e-12 else math.inf
        t_delta_j = abs(cell_m / d_e) if abs(d_e) > 1e-12 else math.inf
        t_max_i, t_max_j = math.inf, math.inf
        if abs(d_n) > 1e-12:
            t_max_i = start + ((1.0 - (gx - i)) if d_n > 0.0 else gx - i) * t_delta_i
        if abs(d_e) > 1e-12:
            t_max_j = start + ((1.0 - (gy - j)) if d_e > 0.0 else gy - j) * t_delta_j
        t_cell = start
        while t_cell <= reach:
            if 0 <= i < n_i and 0 <= j < n_j and stamp[i, j] != ping_id:
                c_n = (i + 0.5) * cell_m - sensor_n
                c_e = (j + 0.5) * cell_m - sensor_e
                r = math.sqrt(c_n * c_n + c_e * c_e)
                off_axis = abs(c_e * math.cos(axis_rad) - c_n * math.sin(axis_rad)) - 0.5 * cell_m
                alpha = min(max(off_axis, 0.0) / max(r, 1e-9), half_beam_rad)
                weight = 0.5 * (min(max((SONAR_RANGE_M - r) / SONAR_RANGE_M, 0.0), 1.0)
                                + min(max((half_beam_rad - alpha) / half_beam_rad, 0.0), 1.0))
                evidence = None
                if has_return and abs(r - measured_m) < TOLERANCE_M:
                    if occupied_evidence:
                        evidence = (weight * MAX_OCC, 0.0)
                elif (not has_return) or r <= measured_m - TOLERANCE_M:
                    evidence = (0.0, weight)
                if evidence is not None:
                    o, e, _ = combine(occ[i, j] * (1.0 - discount), emp[i, j] * (1.0 - discount), *evidence)
                    if o + e > 1.0:
                        o, e = o / (o + e), e / (o + e)
                    occ[i, j], emp[i, j], stamp[i, j] = o, e, ping_id
                    dirty[i // TILE_CELLS, j // TILE_CELLS] = 1
                    updated += 1
            if t_max_i < t_max_j:
                t_cell, t_max_i, i = t_max_i, t_max_i + t_delta_i, i + step_i
            else:
                t_cell, t_max_j, j = t_max_j, t_max_j + t_delta_j, j + step_j
    return updated


@pytest.mark.parametrize("rows, cell_rows, cell_cols", [(PING_MASS_ROWS - 2, 2, 16), (PING_MASS_ROWS, 2, 15),
                                                     (PING_MASS_ROWS, 1, 16)])
def test_fuse_ping_refuses_scratch_space_of_another_shape(rows: int, cell_rows: int, cell_cols: int) -> None:
    """The compiled walk writes its scratch without index checks: a buffer of too few rows (the
    layout before the cell centres joined it) or mismatched columns is an error, not memory overrun."""
    starts = np.empty((MAX_RAYS_PER_PING, MAX_RAYS_PER_PING))
    ray_starts(math.radians(1.5), 1.0, starts)
    grids = [np.zeros((40, 40)), np.zeros((40, 40)), np.zeros((40, 40)), np.zeros((3, 3), dtype=np.uint8)]
    with pytest.raises(ValueError, match="scratch space of the wrong shape"):
        model = BeamModel(0.0, 0.0, 1.0, SONAR_RANGE_M, math.radians(1.5), TOLERANCE_M, MAX_OCC, 0.0)
        fuse_ping(GridRows(*grids), model, 1, 20.0, 20.0, 0.0, 1.0, 0.0, 10.0, True, True, starts,
                  np.empty((cell_rows, cell_cols), dtype=np.int64), np.empty((rows, 16)))
    assert not grids[2].any()  # nothing walked


@pytest.mark.parametrize("block_cells", [PING_BLOCK_CELLS, 7])
def test_fuse_ping_matches_the_cell_by_cell_update(block_cells: int) -> None:
    """Walking the rays first and computing the evidence of all new cells together gives the very
    numbers (bit for bit) of fusing each cell as a ray meets it, also when the cells do not fit the
    scratch space at once (7 cells: a ping is fused in blocks); stamps and dirty tiles too."""
    rng = np.random.default_rng(3)
    n, cell_m, half_beam = 80, 0.7, math.radians(2.5)
    starts = np.empty((MAX_RAYS_PER_PING, MAX_RAYS_PER_PING))
    ray_starts(half_beam, cell_m, starts)
    cells = np.empty((2, block_cells), dtype=np.int64)
    masses = np.empty((PING_MASS_ROWS, block_cells))
    ours = [np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n)), np.zeros((5, 5), dtype=np.uint8)]
    theirs = [a.copy() for a in ours]
    for ping_id in range(1, 121):
        sensor = rng.uniform(10.0, n * cell_m - 10.0, 2)
        axis = float(rng.uniform(-math.pi, math.pi))
        measured = float(rng.uniform(0.5, 50.0))
        has_return, occupied = bool(rng.random() < 0.8), bool(rng.random() < 0.8)
        discount = 0.05 if ping_id % 2 else 0.0
        occ, emp, stamp, dirty = ours
        model = BeamModel(0.0, 0.0, cell_m, SONAR_RANGE_M, half_beam, TOLERANCE_M, MAX_OCC, discount)
        got = fuse_ping(GridRows(occ, emp, stamp, dirty), model, ping_id, sensor[0], sensor[1], axis,
                        math.cos(axis), math.sin(axis), measured, has_return, occupied, starts, cells, masses)
        want = _reference_update_ping(*theirs, ping_id, cell_m, sensor[0], sensor[1], axis, measured,
                                      has_return, occupied, half_beam, discount)
        assert got == want
        for a, b in zip(ours, theirs, strict=True):
            np.testing.assert_array_equal(a, b)
    assert np.count_nonzero(ours[1]) > 500  # the pings did fuse evidence

"""Evidential occupancy grid fed by sonar pings (paper eqs 1-4, SPEC 4.2).

A grid per vehicle stores ``m(O)`` and ``m(E)`` (``m(Theta)`` is the rest) over the mission's
bounding box. One ping updates only the cells of its beam: ``n_rays`` rays spread over the beam
width (enough that neighbouring rays are less than a cell apart at the return) are walked cell by
cell (Amanatides & Woo 1987) up to the return plus the region-I tolerance; a per-cell stamp keeps a
cell from being fused twice in one ping. Cost per ping is therefore at most
``n_rays * (sqrt(2) range / cell + 2)`` cells (``n_rays <= 16``), independent of the map size.

Per cell: evidence from Murphy's model (``planner.evidence``) with ``alpha`` the angle off the beam
axis of the cell's nearest part (a cell is wider than the beam; small-angle form, clipped to the
half beam), the old
evidence discounted by ``discount``, then
Dempster's rule. A return classified as the tracked target contributes region II only.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.evidence import combine, murphy_evidence
from planner.jit import jit

__all__ = ["GridLayout", "GridView", "BeamModel", "layout_for_bounds", "update_ping", "fuse_ping",
           "ray_starts", "MAX_RAYS_PER_PING", "PING_BLOCK_CELLS", "PING_MASS_ROWS", "cell_of",
           "believed_occupied", "seen_empty", "SEEN_EMPTY_MASS", "occupied_near", "TILE_CELLS",
           "dirty_map_shape", "clear_dirty_tiles"]

MAX_RAYS_PER_PING = 16
PING_BLOCK_CELLS = 1024  # fuse_ping's scratch: cells collected before their evidence is computed
PING_MASS_ROWS = 8  # the rows of fuse_ping's float scratch (see _fuse_cells)
TILE_CELLS = 16  # a grid's dirty map has a flag per TILE_CELLS x TILE_CELLS cells
SEEN_EMPTY_MASS = 0.3  # m(E) from which a cell counts as water the sonar has seen (``seen_empty``)
# what a ping is fused with: the grid's origin (north, east) and cell side, and the inverse sensor
# model's sonar range, half beam width, region-I tolerance, cap on m(O) and discount of old evidence
# a grid to read, with where it lies: m(O), m(E) (H, W), the origin (north, east) and cell side
GridView = namedtuple("GridView", ["occupied", "empty", "origin_n", "origin_e", "cell_m"])
BeamModel = namedtuple("BeamModel", ["origin_n", "origin_e", "cell_m", "sonar_range_m", "half_beam_rad",
                                     "tolerance_m", "max_occupied", "discount"])


def dirty_map_shape(grid_shape: tuple[int, int]) -> tuple[int, int]:
    """Shape of the dirty-tile map ``(TI, TJ)`` of a ``(H, W)`` grid (see ``update_ping``)."""
    return (-(-grid_shape[0] // TILE_CELLS), -(-grid_shape[1] // TILE_CELLS))


@dataclass(frozen=True)
class GridLayout:
    """Cell ``(i, j)`` covers north ``[n0 + i c, n0 + (i+1) c)``, east ``[e0 + j c, e0 + (j+1) c)``."""

    origin_m: tuple[float, float]
    cell_m: float
    shape: tuple[int, int]

    @property
    def n_cells(self) -> int:
        return self.shape[0] * self.shape[1]

    def cell_centres_m(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """North ``(H,)`` and east ``(W,)`` coordinates of the cell centres."""
        north = self.origin_m[0] + (np.arange(self.shape[0], dtype=np.float64) + 0.5) * self.cell_m
        east = self.origin_m[1] + (np.arange(self.shape[1], dtype=np.float64) + 0.5) * self.cell_m
        return north, east


def layout_for_bounds(lo_m: NDArray[np.float64], hi_m: NDArray[np.float64], cell_m: float,
                      max_cells: int) -> GridLayout:
    """A layout covering ``[lo_m, hi_m]`` (both ``(2,)``); raises if it exceeds ``max_cells``."""
    n_i = int(math.ceil((hi_m[0] - lo_m[0]) / cell_m)) + 1
    n_j = int(math.ceil((hi_m[1] - lo_m[1]) / cell_m)) + 1
    if n_i * n_j > max_cells:
        raise PlannerError(f"grid.cell_m: {n_i} x {n_j} cells exceed the limit of {max_cells}; "
                           "use larger cells")
    return GridLayout((float(lo_m[0]), float(lo_m[1])), float(cell_m), (n_i, n_j))


@jit
def cell_of(origin_n, origin_e, cell_m, n_i, n_j, north_m, east_m):
    """Cell indices of a point, or ``(-1, -1)`` outside the grid."""
    i = int(math.floor((north_m - origin_n) / cell_m))
    j = int(math.floor((east_m - origin_e) / cell_m))
    if i < 0 or j < 0 or i >= n_i or j >= n_j:
        return -1, -1
    return i, j


@jit
def believed_occupied(occ, emp, threshold):
    """A cell is believed occupied when ``m(O) >= threshold`` and ``m(O) > m(E)``."""
    return occ >= threshold and occ > emp


@jit
def seen_empty(occ, emp):
    """A cell is seen empty when ``m(E) >= SEEN_EMPTY_MASS`` and ``m(E) > m(O)`` (water the sonar has
    looked through; a cell no ping reached has ``m(E) = 0``)."""
    return emp >= SEEN_EMPTY_MASS and emp > occ


@jit
def occupied_near(grid_occ, grid_emp, origin_n, origin_e, cell_m, north_m, east_m, threshold):
    """True if the cell of a point or one of its 8 neighbours is believed occupied.

    A return is registered along the beam axis at the nearest echo of a beam wider than zero, so at
    grazing incidence it lands up to a cell in front of the surface that produced it.
    """
    n_i, n_j = grid_occ.shape
    i, j = cell_of(origin_n, origin_e, cell_m, n_i, n_j, north_m, east_m)
    if i < 0:
        return False
    # inside the grid: unsigned indices spare numba's negative-index fix-ups
    ui = np.uint64(i)
    uj = np.uint64(j)
    if believed_occupied(grid_occ[ui, uj], grid_emp[ui, uj], threshold):
        return True  # the point's own cell usually answers: one read instead of nine
    for a in range(max(i - 1, 0), min(i + 2, n_i)):
        ua = np.uint64(a)
        for b in range(max(j - 1, 0), min(j + 2, n_j)):
            ub = np.uint64(b)
            if believed_occupied(grid_occ[ua, ub], grid_emp[ua, ub], threshold):
                return True
    return False


@jit
def ray_starts(half_beam_rad, cell_m, out):
    """Where each ray of a beam starts adding cells: ``out[n, k]`` for ray ``k`` of ``n`` (``out
    (MAX_RAYS_PER_PING, MAX_RAYS_PER_PING)``). An off-axis ray only adds cells once it is half a cell
    away from the axis; the table depends on the sonar and the grid only, so a run fills it once."""
    for n_rays in range(1, out.shape[0]):
        for k in range(n_rays):
            offset = 0.0 if n_rays == 1 else half_beam_rad * (2.0 * k / (n_rays - 1) - 1.0)
            out[n_rays, k] = 0.0 if offset == 0.0 else 0.5 * cell_m / math.tan(abs(offset))


@jit
def update_ping(grid, model, ping_id, sensor_n, sensor_e, axis_rad, measured_m, has_return,
                occupied_evidence):
    """Fuse one ping into the grid (``planner.state.GridRows``: ``(H, W)`` masses and stamps, the
    dirty tiles) in place, with the geometry and sensor model ``model`` (``BeamModel``); returns the
    number of cells updated.

    ``measured_m`` is the reported range (used when ``has_return``); without a return the beam is
    free to the sonar's range (region II only). ``occupied_evidence`` False suppresses region I.
    ``grid.dirty (TI, TJ)`` (``dirty_map_shape``) gets a 1 for the tile of every cell written, so a grid
    reused for the next episode is reset tile by tile, not whole (``clear_dirty_tiles``).
    ``fuse_ping`` is the same with its tables and scratch space given (the simulator's step loop).
    """
    starts = np.empty((MAX_RAYS_PER_PING, MAX_RAYS_PER_PING))
    ray_starts(model.half_beam_rad, model.cell_m, starts)
    cells = np.empty((2, PING_BLOCK_CELLS), dtype=np.int64)
    masses = np.empty((PING_MASS_ROWS, PING_BLOCK_CELLS))
    return fuse_ping(grid, model, ping_id, sensor_n, sensor_e, axis_rad, math.cos(axis_rad),
                     math.sin(axis_rad), measured_m, has_return, occupied_evidence, starts, cells, masses)


@jit
def fuse_ping(grid, model, ping_id, sensor_n, sensor_e, axis_rad, axis_n, axis_e, measured_m, has_return,
              occupied_evidence, starts, cells, masses):
    """``update_ping`` given ``axis_n, axis_e`` (cos and sin of the axis), the ``ray_starts`` table
    ``starts`` and scratch space ``cells (2, C)`` int, ``masses (PING_MASS_ROWS, C)`` (other shapes are
    refused: compiled code does not check its indices).

    The rays are walked first, collecting the cells new to this ping (the stamp); their evidence is
    then computed in one branch-free pass (vectorised: the square root and divisions of every cell
    dominate) and written back. A cell's evidence depends on the cell alone, not on the ray that
    found it, so this is the cell-by-cell fusion in another order: the same numbers. More than ``C``
    cells are fused ``C`` at a time.
    """
    if masses.shape[0] != PING_MASS_ROWS or cells.shape[0] != 2 or cells.shape[1] != masses.shape[1]:
        raise ValueError("fuse_ping: scratch space of the wrong shape")
    grid_occ, grid_emp, stamp = grid.occupied, grid.empty, grid.stamp
    origin_n, origin_e, cell_m = model.origin_n, model.origin_e, model.cell_m
    sonar_range_m, half_beam_rad, tolerance_m = model.sonar_range_m, model.half_beam_rad, model.tolerance_m
    n_i, n_j = grid_occ.shape
    u_n_i = np.uint64(n_i)
    u_n_j = np.uint64(n_j)
    reach = (measured_m + tolerance_m) if has_return else sonar_range_m
    reach = min(reach, sonar_range_m)
    width_at_reach = 2.0 * reach * math.tan(half_beam_rad)
    # an odd count keeps a ray on the axis; neighbours at most a cell apart at the far end
    n_rays = min(MAX_RAYS_PER_PING - 1, 1 + 2 * int(math.ceil(0.5 * width_at_reach / cell_m)))
    capacity = cells.shape[1]
    n_new = 0
    updated = 0
    for k in range(n_rays):
        start = starts[n_rays, k]
        if start > reach:  # an off-axis ray that would start past the reach: skip its cos and sin
            continue
        offset = 0.0 if n_rays == 1 else half_beam_rad * (2.0 * k / (n_rays - 1) - 1.0)
        if offset == 0.0:
            d_n = axis_n
            d_e = axis_e
        else:
            angle = axis_rad + offset
            d_n = math.cos(angle)
            d_e = math.sin(angle)
        # walk the cells from there (distances along the ray still count from the sensor)
        gx = (sensor_n + start * d_n - origin_n) / cell_m
        gy = (sensor_e + start * d_e - origin_e) / cell_m
        i = int(math.floor(gx))
        j = int(math.floor(gy))
        step_i = 1 if d_n > 0.0 else -1
        step_j = 1 if d_e > 0.0 else -1
        t_delta_i = abs(cell_m / d_n) if abs(d_n) > 1e-12 else math.inf
        t_delta_j = abs(cell_m / d_e) if abs(d_e) > 1e-12 else math.inf
        if abs(d_n) > 1e-12:
            frac = gx - i
            t_max_i = start + ((1.0 - frac) if d_n > 0.0 else frac) * t_delta_i
        else:
            t_max_i = math.inf
        if abs(d_e) > 1e-12:
            frac = gy - j
            t_max_j = start + ((1.0 - frac) if d_e > 0.0 else frac) * t_delta_j
        else:
            t_max_j = math.inf
        t_cell = start
        while t_cell <= reach:
            # one unsigned comparison per axis is the test 0 <= i < n_i (a negative i is taken as
            # n_i: outside), and unsigned indices spare numba's negative-index fix-up; compiled, a
            # negative i would wrap round to a huge one, but plain Python's np.uint64 refuses it
            ui = np.uint64(i) if i >= 0 else u_n_i
            uj = np.uint64(j) if j >= 0 else u_n_j
            if ui < u_n_i and uj < u_n_j and stamp[ui, uj] != ping_id:
                slot = np.uint64(n_new)
                cells[0, slot] = i
                cells[1, slot] = j
                masses[0, slot] = grid_occ[ui, uj]
                masses[1, slot] = grid_emp[ui, uj]
                masses[5, slot] = stamp[ui, uj]
                # the cell's centre from the sensor, here in the scalar walk: the evidence pass below
                # is vectorised, and AVX2 has no packed conversion of 64-bit integers to floats
                masses[6, slot] = origin_n + (i + 0.5) * cell_m - sensor_n
                masses[7, slot] = origin_e + (j + 0.5) * cell_m - sensor_e
                stamp[ui, uj] = ping_id  # collected (_fuse_cells restores the old stamp if it writes nothing)
                n_new += 1
                if n_new == capacity:
                    updated += _fuse_cells(grid, model, n_new, cells, masses, axis_n, axis_e, measured_m,
                                           has_return, occupied_evidence)
                    n_new = 0
            if t_max_i < t_max_j:
                t_cell = t_max_i
                t_max_i += t_delta_i
                i += step_i
            else:
                t_cell = t_max_j
                t_max_j += t_delta_j
                j += step_j
    updated += _fuse_cells(grid, model, n_new, cells, masses, axis_n, axis_e, measured_m, has_return,
                           occupied_evidence)
    return updated


@jit
def _fuse_cells(grid, model, n, cells, masses, axis_n, axis_e, measured_m, has_return, occupied_evidence):
    """Fuse the ping's evidence into the ``n`` cells ``cells[:, :n]`` whose masses ``m(O), m(E)``
    are ``masses[0:2, :n]``, stamps before this ping ``masses[5, :n]`` and centres from the sensor
    (north, east) ``masses[6:8, :n]`` (rows 2-4 are scratch); returns how many were written. Cells
    past the return get nothing, nor do region-I cells without ``occupied_evidence``: their stamps
    are put back, as if the ping had not seen them."""
    grid_occ, grid_emp, stamp, dirty = grid.occupied, grid.empty, grid.stamp, grid.dirty
    cell_m, sonar_range_m, half_beam_rad = model.cell_m, model.sonar_range_m, model.half_beam_rad
    tolerance_m, max_occupied = model.tolerance_m, model.max_occupied
    keep = 1.0 - model.discount
    ci = cells[0]
    cj = cells[1]
    occ_old = masses[0]
    emp_old = masses[1]
    occ_new = masses[2]
    emp_new = masses[3]
    write = masses[4]
    rel_n = masses[6]
    rel_e = masses[7]
    for m in range(n):
        c_n = rel_n[m]
        c_e = rel_e[m]
        r = math.sqrt(c_n * c_n + c_e * c_e)
        # angle off the axis of the cell's nearest part (cells are wider than the beam):
        # (distance of the centre from the axis - half a cell) / range, small-angle form
        off_axis = abs(c_e * axis_n - c_n * axis_e) - 0.5 * cell_m
        alpha = min(max(off_axis, 0.0) / max(r, 1e-9), half_beam_rad)
        weight = murphy_evidence(r, alpha, sonar_range_m, half_beam_rad)
        region_one = has_return and abs(r - measured_m) < tolerance_m
        ev_occ = weight * max_occupied if region_one else 0.0
        ev_emp = 0.0 if region_one else weight
        occ, emp, _ = combine(occ_old[m] * keep, emp_old[m] * keep, ev_occ, ev_emp)
        occ_new[m] = occ
        emp_new[m] = emp
        # region I (when it is to count), else region II; beyond the return nothing
        region_two = (not has_return) or r <= measured_m - tolerance_m
        write[m] = 1.0 if (occupied_evidence if region_one else region_two) else 0.0
    written = 0
    tile = np.uint64(TILE_CELLS)
    for m in range(n):
        # the cells are inside the grid: unsigned indices spare the negative-index fix-ups
        i = np.uint64(ci[m])
        j = np.uint64(cj[m])
        if write[m] == 0.0:
            stamp[i, j] = masses[5, m]
            continue
        occ = occ_new[m]
        emp = emp_new[m]
        total = occ + emp
        if total > 1.0:
            occ /= total
            emp /= total
        grid_occ[i, j] = occ
        grid_emp[i, j] = emp
        dirty[i // tile, j // tile] = 1
        written += 1
    return written


@jit
def clear_dirty_tiles(grid, dirty):
    """Zero the cells ``grid (H, W, C)`` of every tile ``dirty (TI, TJ)`` marks, and the marks: the
    cells ``update_ping`` never wrote are zero already."""
    n_i, n_j = grid.shape[0], grid.shape[1]
    for ti in range(dirty.shape[0]):
        for tj in range(dirty.shape[1]):
            if dirty[ti, tj] == 0:
                continue
            dirty[ti, tj] = 0
            for i in range(ti * TILE_CELLS, min((ti + 1) * TILE_CELLS, n_i)):
                for j in range(tj * TILE_CELLS, min((tj + 1) * TILE_CELLS, n_j)):
                    for c in range(grid.shape[2]):
                        grid[i, j, c] = 0.0

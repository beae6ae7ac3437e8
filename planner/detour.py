"""Detours round what the sonar has seen across a route's leg: A* on the evidential grid (SPEC 4.8,
on the map built so far rather than a chart).

A reactive decider steers from the nearest obstacle points; an obstacle wider than its field, lying
across the leg (the cluttered transit's reef), leaves it circling in front: the side of the
nearest point that the tangential field turns to flips from one point of the face to the next,
the classic local minimum of potential fields. So every 2 s, while the straight run from the
vehicle to its next waypoint passes within ``clearance_m`` of a cell believed occupied, the route
carrot is replaced by one on a path round the obstacles seen: weighted A* (Hart, Nilsson & Raphael
1968; Pohl 1970: ``HEURISTIC_WEIGHT`` times the octile heuristic, so the path is at most that many
times the shortest; 8-connected, no corner cutting) on a window of the grid round the vehicle
(``WINDOW_LOOKAHEADS`` route lookaheads either side, or the sonar's reach if less; at most
``MAX_SIDE`` cells a side, each one or more grid cells), where a cell is blocked within
``clearance_m`` of an occupied one and water not yet seen counts as free. The carrot is the
furthest point of that path, up to ``reach_m`` along it, that the vehicle sees in a straight line
through free cells. A waypoint outside the window is aimed at where the straight run to it leaves
the window.

An obstacle on the leg's line is as short to pass either side, and a path re-planned from a moving
vehicle would flip sides (a vehicle circled a rock that way). So a path keeps to the side of the
line that the previous one took (``prefer_side``: +1 the right of the run to the goal, -1 the
left, 0 none yet): a step into a cell on the other side costs ``1 + SIDE_PENALTY`` times as much,
so the other side is taken only where it is much the shorter.
"""

from __future__ import annotations

import math

import numpy as np

from planner import config_layout as L
from planner.jit import jit, jit_phase
from planner.occupancy_grid import GridView, believed_occupied
from planner.state import A_DETOUR_E, A_DETOUR_N, A_DETOUR_ON, A_DETOUR_SIDE, A_WAYPOINT, V_E, V_N

__all__ = ["MAX_SIDE", "WINDOW_LOOKAHEADS", "REACH_LOOKAHEADS", "HEAP_PER_CELL", "SIDE_PENALTY",
           "HEURISTIC_WEIGHT", "plan_detour", "plan_cell_m", "run_is_clear", "DETOUR_NONE", "DETOUR_CLEAR",
           "DETOUR_FOUND", "update_detour"]

MAX_SIDE = 160  # plan cells a side of the window
# the window reaches this many (route) lookaheads either side of the vehicle, or the sonar's range
# if that is less; the carrot lies up to REACH_LOOKAHEADS along the path
WINDOW_LOOKAHEADS = 5.0
REACH_LOOKAHEADS = 3.0
SIDE_PENALTY = 0.5  # extra cost share of a step on the side of the line the previous path did not take
# the heuristic counts this many times: the search expands a fraction of the window's cells
HEURISTIC_WEIGHT = 1.5
HEAP_PER_CELL = 4  # the search's heap holds this many entries per window cell (lazy deletion)
DETOUR_NONE, DETOUR_CLEAR, DETOUR_FOUND = 0, 1, 2  # no path found / the straight run is clear / a carrot
_SQRT2 = math.sqrt(2.0)


@jit
def plan_cell_m(half_m, cell_m):
    """The side (m) of the search's cells for a window ``half_m`` either side on a grid of
    ``cell_m``: whole grid cells, as few as keep the window within ``MAX_SIDE`` cells a side."""
    return max(1, int(math.ceil(2.0 * half_m / (MAX_SIDE * cell_m)))) * cell_m


@jit
def run_is_clear(pts_n, pts_e, n_pts, a_n, a_e, b_n, b_e, reach_m, clearance_m):
    """True if no point of ``pts_n, pts_e (n_pts,)`` lies within ``clearance_m`` of the first
    ``reach_m`` of the straight run from ``a`` to ``b``: the cheap test before a search (the grid
    confirms the points)."""
    d_n = b_n - a_n
    d_e = b_e - a_e
    length = math.hypot(d_n, d_e)
    if length < 1e-9:
        return True
    u_n = d_n / length
    u_e = d_e / length
    run = min(length, reach_m)
    for p in range(n_pts):
        r_n = pts_n[p] - a_n
        r_e = pts_e[p] - a_e
        along = min(max(r_n * u_n + r_e * u_e, 0.0), run)
        off_n = r_n - along * u_n
        off_e = r_e - along * u_e
        if off_n * off_n + off_e * off_e < clearance_m * clearance_m:
            return False
    return True


@jit
def _blocked_on_line(blocked, side, a_i, a_j, b_i, b_j):
    """True if the straight line between plan cells ``a`` and ``b`` crosses a blocked cell (sampled
    every half cell)."""
    n = int(math.ceil(2.0 * max(abs(b_i - a_i), abs(b_j - a_j)))) + 1
    for k in range(n + 1):
        f = k / n
        i = int(math.floor(a_i + f * (b_i - a_i) + 0.5))
        j = int(math.floor(a_j + f * (b_j - a_j) + 0.5))
        if blocked[i * side + j]:
            return True
    return False


@jit
def _push(heap_key, heap_item, size, key, item):
    """Push onto the binary min-heap of ``size`` entries; returns the new size."""
    k = size
    heap_key[k] = key
    heap_item[k] = item
    while k > 0:
        parent = (k - 1) >> 1
        if heap_key[parent] <= heap_key[k]:
            break
        heap_key[parent], heap_key[k] = heap_key[k], heap_key[parent]
        heap_item[parent], heap_item[k] = heap_item[k], heap_item[parent]
        k = parent
    return size + 1


@jit
def _pop(heap_key, heap_item, size):
    """Pop the smallest entry; returns ``(item, new size)``."""
    top = heap_item[0]
    size -= 1
    heap_key[0] = heap_key[size]
    heap_item[0] = heap_item[size]
    k = 0
    while True:
        left = 2 * k + 1
        if left >= size:
            break
        child = left
        if left + 1 < size and heap_key[left + 1] < heap_key[left]:
            child = left + 1
        if heap_key[k] <= heap_key[child]:
            break
        heap_key[child], heap_key[k] = heap_key[k], heap_key[child]
        heap_item[child], heap_item[k] = heap_item[k], heap_item[child]
        k = child
    return top, size


@jit
def _block_window(grid, threshold, i0, j0, factor, side, grow, blocked):
    """Mark ``blocked (side * side,)`` the plan cells of the window (corner at grid cell ``(i0, j0)``,
    ``factor`` grid cells a side each) that hold a believed-occupied grid cell, grown by ``grow``
    plan cells; returns whether any was occupied."""
    occ, emp = grid.occupied, grid.empty
    n_i, n_j = occ.shape
    for c in range(side * side):
        blocked[c] = 0
    r = int(math.ceil(grow))
    any_occupied = False
    for a in range(side):
        gi_lo = max(i0 + a * factor, 0)
        gi_hi = min(i0 + (a + 1) * factor, n_i)
        for b in range(side):
            gj_lo = max(j0 + b * factor, 0)
            gj_hi = min(j0 + (b + 1) * factor, n_j)
            occupied = False
            for gi in range(gi_lo, gi_hi):
                ui = np.uint64(gi)  # inside the grid: unsigned, no negative-index fix-ups
                for gj in range(gj_lo, gj_hi):
                    uj = np.uint64(gj)
                    if believed_occupied(occ[ui, uj], emp[ui, uj], threshold):
                        occupied = True
                        break
                if occupied:
                    break
            if not occupied:
                continue
            any_occupied = True
            for da in range(-r, r + 1):
                aa = a + da
                if aa < 0 or aa >= side:
                    continue
                for db in range(-r, r + 1):
                    bb = b + db
                    if bb >= 0 and bb < side and da * da + db * db <= grow * grow:
                        blocked[aa * side + bb] = 1
    return any_occupied


@jit
def _window_cells(s_i, s_j, g_i, g_j, side):
    """Start and goal plan cells of the search from fractional cells ``(s_i, s_j)`` to ``(g_i, g_j)``;
    a goal outside the window: where the straight run leaves it."""
    lo = 0.0
    hi = side - 1.0
    if g_i < lo or g_i > hi or g_j < lo or g_j > hi:
        f = 1.0
        d_i = g_i - s_i
        d_j = g_j - s_j
        if d_i > 0.0:
            f = min(f, (hi - s_i) / d_i)
        elif d_i < 0.0:
            f = min(f, (lo - s_i) / d_i)
        if d_j > 0.0:
            f = min(f, (hi - s_j) / d_j)
        elif d_j < 0.0:
            f = min(f, (lo - s_j) / d_j)
        g_i = s_i + f * d_i
        g_j = s_j + f * d_j
    start = int(min(max(math.floor(s_i + 0.5), 0), side - 1)) * side + int(min(max(math.floor(s_j + 0.5), 0),
                                                                           side - 1))
    goal = int(min(max(math.floor(g_i + 0.5), 0), side - 1)) * side + int(min(max(math.floor(g_j + 0.5), 0),
                                                                          side - 1))
    return start, goal


@jit
def _search(blocked, side, start, goal, prefer_side, ds):
    """A* over the window's 8-connected plan cells from ``start`` to ``goal`` (cells cost their step,
    diagonals sqrt 2, a step to the side ``prefer_side`` avoids ``1 + SIDE_PENALTY`` times; no cutting
    past a blocked corner). Leaves each reached cell's cost (closed ones negated and shifted:
    ``-1 - cost``) in ``ds.cost`` and its parent in ``ds.parent``; returns ``DETOUR_FOUND``, or
    ``DETOUR_NONE`` when the goal is unreachable or the heap is full."""
    cost, parent, heap_key, heap_item = ds.cost, ds.parent, ds.heap_key, ds.heap_item
    for c in range(side * side):
        cost[c] = math.inf
        parent[c] = -1
    goal_i = goal // side
    goal_j = goal % side
    start_i = start // side
    start_j = start % side
    # the straight run: a cell (i, j) lies to its right (+1) where (i - start_i) run_j - (j - start_j) run_i
    # is < 0 (north, east axes: the right of a run north is east)
    run_i = goal_i - start_i
    run_j = goal_j - start_j
    cost[start] = 0.0
    size = _push(heap_key, heap_item, 0, 0.0, start)
    capacity = heap_key.shape[0]
    while size > 0:
        cur, size = _pop(heap_key, heap_item, size)
        if cur == goal:
            return DETOUR_FOUND
        if cost[cur] < 0.0:
            continue  # closed already (a stale heap entry)
        c_i = cur // side
        c_j = cur % side
        base = cost[cur]
        cost[cur] = -1.0 - base  # closed; the cost is kept, negated and shifted
        for di in range(-1, 2):
            ni = c_i + di
            if ni < 0 or ni >= side:
                continue
            for dj in range(-1, 2):
                nj = c_j + dj
                if (di == 0 and dj == 0) or nj < 0 or nj >= side:
                    continue
                nxt = ni * side + nj
                if blocked[nxt] or cost[nxt] < 0.0:
                    continue
                if di != 0 and dj != 0 and (blocked[c_i * side + nj] or blocked[ni * side + c_j]):
                    continue  # no cutting past a blocked corner
                step = _SQRT2 if (di != 0 and dj != 0) else 1.0
                if prefer_side != 0.0 and ((ni - start_i) * run_j - (nj - start_j) * run_i) * prefer_side > 0:
                    step *= 1.0 + SIDE_PENALTY
                g = base + step
                if g < cost[nxt]:
                    cost[nxt] = g
                    parent[nxt] = cur
                    if size >= capacity:
                        return DETOUR_NONE
                    h_i = abs(goal_i - ni)
                    h_j = abs(goal_j - nj)
                    h = max(h_i, h_j) + (_SQRT2 - 1.0) * min(h_i, h_j)
                    size = _push(heap_key, heap_item, size, g + HEURISTIC_WEIGHT * h, nxt)
    return DETOUR_NONE


@jit
def _carrot_cell(blocked, side, start, goal, cost, parent, reach_cells):
    """Walking the path back from the goal: the furthest path cell within ``reach_cells`` that the
    start sees, else the path's first step; -1 if the path breaks off."""
    cur = goal
    first_step = goal
    while cur != start:
        along = -1.0 - cost[cur] if cost[cur] < 0.0 else cost[cur]
        if along <= reach_cells and not _blocked_on_line(blocked, side, start // side, start % side,
                                                          cur // side, cur % side):
            break
        first_step = cur
        cur = parent[cur]
        if cur < 0:
            return -1
    return first_step if cur == start else cur


@jit
def plan_detour(grid, threshold, pos_n, pos_e, goal_n, goal_e, clearance_m, half_m, reach_m, prefer_side, ds):
    """``(status, carrot_n, carrot_e, side)`` of a detour from ``(pos_n, pos_e)`` to ``(goal_n, goal_e)``
    on the grid ``grid`` (``planner.occupancy_grid.GridView``; cells believed occupied from
    ``threshold``), see the module docstring; status ``DETOUR_CLEAR`` (the straight run keeps clear:
    no carrot), ``DETOUR_FOUND`` or ``DETOUR_NONE`` (no path in the window); ``side`` the side of the
    straight run the carrot lies on (+1 right, -1 left, 0 none). Scratch ``ds``
    (``planner.state.DetourScratch``): ``blocked (MAX_SIDE**2,) uint8``, ``cost (MAX_SIDE**2,)``,
    ``parent (MAX_SIDE**2,) int64``, ``heap_key, heap_item (HEAP_PER_CELL * MAX_SIDE**2,)``."""
    cell_m = grid.cell_m
    blocked = ds.blocked
    plan_m = plan_cell_m(half_m, cell_m)
    factor = int(round(plan_m / cell_m))
    side = min(int(math.ceil(2.0 * half_m / plan_m)), MAX_SIDE)
    # the window's corner on the grid's cells, so that each plan cell holds whole grid cells
    i0 = int(math.floor((pos_n - grid.origin_n) / cell_m)) - (side * factor) // 2
    j0 = int(math.floor((pos_e - grid.origin_e) / cell_m)) - (side * factor) // 2
    win_n = grid.origin_n + i0 * cell_m
    win_e = grid.origin_e + j0 * cell_m
    # occupied plan cells, grown by the clearance (to the cell centres, plus half a cell)
    if not _block_window(grid, threshold, i0, j0, factor, side, clearance_m / plan_m + 0.5, blocked):
        return DETOUR_CLEAR, 0.0, 0.0, 0.0
    # start and goal in plan cells (fractional)
    start, goal = _window_cells((pos_n - win_n) / plan_m - 0.5, (pos_e - win_e) / plan_m - 0.5,
                                (goal_n - win_n) / plan_m - 0.5, (goal_e - win_e) / plan_m - 0.5, side)
    blocked[start] = 0  # the vehicle's own cell is where the search starts, blocked or not
    if not _blocked_on_line(blocked, side, start // side, start % side, goal // side, goal % side):
        return DETOUR_CLEAR, 0.0, 0.0, 0.0
    blocked[goal] = 0
    if _search(blocked, side, start, goal, prefer_side, ds) != DETOUR_FOUND:
        return DETOUR_NONE, 0.0, 0.0, 0.0
    best = _carrot_cell(blocked, side, start, goal, ds.cost, ds.parent, reach_m / plan_m)
    if best < 0:
        return DETOUR_NONE, 0.0, 0.0, 0.0
    start_i = start // side
    start_j = start % side
    run_i = goal // side - start_i
    run_j = goal % side - start_j
    cross = (best // side - start_i) * run_j - (best % side - start_j) * run_i
    carrot_side = 1.0 if cross < 0.0 else (-1.0 if cross > 0.0 else 0.0)
    return (DETOUR_FOUND, win_n + (best // side + 0.5) * plan_m, win_e + (best % side + 0.5) * plan_m,
            carrot_side)


@jit_phase
def update_detour(cfg, consts, vs, ax, grid, pts, n_use, ds, waypoints, step):
    """Re-plan the detour to the waypoint aimed at every ``consts.detour_every_steps`` steps, where
    the usable points come near the straight run to it (``run_is_clear``); the carrot, its side and
    whether it is in use are kept in the loop state ``ax`` (``A_DETOUR_*``); ``pts`` the usable
    points, ``ds`` the search's scratch (``DetourScratch``)."""
    if step % consts.detour_every_steps != 0:
        return
    pos_n = vs[V_N]
    pos_e = vs[V_E]
    wp = int(ax[A_WAYPOINT])
    status, d_n, d_e, d_side = DETOUR_CLEAR, 0.0, 0.0, 0.0
    if not run_is_clear(pts.north_m, pts.east_m, n_use, pos_n, pos_e, waypoints[wp, 0], waypoints[wp, 1],
                        cfg[L.C_DETOUR_HALF], consts.detour_near_m):
        status, d_n, d_e, d_side = plan_detour(
            GridView(grid.occupied, grid.empty, cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL]),
            cfg[L.C_OCC_BELIEF], pos_n, pos_e, waypoints[wp, 0], waypoints[wp, 1], cfg[L.C_GUARD_CLEARANCE],
            cfg[L.C_DETOUR_HALF], consts.detour_reach_m, ax[A_DETOUR_SIDE], ds)
    ax[A_DETOUR_ON] = 1.0 if status == DETOUR_FOUND else 0.0
    if status == DETOUR_FOUND:
        ax[A_DETOUR_SIDE] = d_side
    elif status == DETOUR_CLEAR:
        ax[A_DETOUR_SIDE] = 0.0
    ax[A_DETOUR_N] = d_n
    ax[A_DETOUR_E] = d_e

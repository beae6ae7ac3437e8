"""Headless closed-loop simulator: the front door of the planner package.

``simulate(scenario, rngs=...)`` flies a batch of vehicles (one per Generator) on one scenario, each
with its own random stream and, optionally, its own fuzzy rule base (the optimiser's candidates).
A vehicle's result does not depend on what else is in the batch: a single run is a batch of one.

Observation each step (per vehicle): sonar pings registered with the pose at ping time -> evidential
grid (``planner.occupancy_grid``) -> obstacle points confirmed by the grid and the wall model
(``planner.perception``), target contacts -> Kalman tracker (``planner.target_tracker``) -> local
planner (``planner.local_planner``) -> course/speed -> heading autopilot with the DVL current ->
vehicle (``planner.vehicle``) pushed by the current field and its gust. The planner never reads the
ground-truth ``World``; the metrics (``planner.metrics``) only read it.

Episode end: the goal (last route waypoint) within ``goal_tolerance_m`` for route and wall tasks,
the end of the target's track for target tasks, or ``sim.max_time_s``.

History and ping columns: ``planner.state`` (``HISTORY_COLUMNS``, ``PING_COLUMNS``).
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np
from numpy.typing import NDArray

from planner import config_layout as L
from planner import target_tracker as T
from planner.closed_loop import VALIDITY_EVERY_STEPS, advance
from planner.current import gust_decay
from planner.detour import WINDOW_LOOKAHEADS
from planner.echo_model import ECHO_DRAWS, ECHO_LABELLED, ECHO_UNLABELLED, free_reach_m
from planner.errors import PlannerError
from planner.fuzzy import CONSEQUENT_FORMS, SPEED_INPUTS, FuzzyRules, fixed_rules
from planner.geometry import build_segment_index
from planner.jit import jit_parallel, mark_kernels_compiled, prange
from planner.navigation import NAV_DEAD_RECKONING, NAV_IDEAL, NavigationParams
from planner.occupancy_grid import GridLayout, clear_dirty_tiles, dirty_map_shape, layout_for_bounds
from planner.q_learning import CANDIDATE_SCALES, q_state_size
from planner.scenario import MAX_GRID_CELLS, Scenario
from planner.sim_result import SimProgress, SimResult
from planner.state import (
    A_DONE,
    A_DONE_STEP,
    A_GUST_E,
    A_GUST_N,
    A_HEAD_DIR,
    A_LAST_ECHO_T,
    A_N_PINGS,
    A_NEXT_PING,
    A_VG_E,
    A_VG_N,
    A_WALL_T,
    H_E,
    H_N,
    H_NAV_N,
    H_NAV_YAW,
    H_T,
    H_TRACK,
    H_TRACK_SOURCE,
    H_WALL_MODE,
    N_HISTORY,
    N_LOOP,
    N_NAV,
    N_PING,
    N_VEHICLE,
    NAV_DRAWS,
    NV_BIAS,
    NV_DVL_X,
    NV_NEXT_FIX,
    NV_PREV,
    NV_SCALE,
    V_E,
    V_N,
    V_SPEED,
    V_YAW,
    BatchGrid,
    BatchState,
    CurrentArrays,
    Draws,
    Environment,
    Records,
    RouteArrays,
    RuleArrays,
)
from planner.tasks import CoverageTask, TargetFollowingTask, WallFollowingTask, WaypointsTask
from planner.vehicle import heading_gain_per_s
from planner.world import World

__all__ = ["simulate", "SimResult", "SimProgress", "FrameCallback", "followed_wall_index", "grid_layout_for",
           "rules_for", "pack_config", "CHUNK_STEPS", "SimWorkspace"]

CHUNK_STEPS = 250
FrameCallback = Callable[["SimProgress"], bool | None]


class SimWorkspace:
    """The batch's big buffers (grids, history), kept for the next ``simulate`` call that is given it.

    Fresh memory is expensive here: numpy backs large arrays with huge pages, so the first write
    into every 2 MB of a sparsely touched grid makes the kernel zero the whole page (on this 2-core
    VM that was a third of an optimisation's time). A caller that flies batch after batch (the rule
    optimiser) keeps one workspace: the arrays of a result are views into it and stay valid only
    until the next call with the same workspace. Each buffer is reset only where the last run wrote
    (the grids' dirty tiles, the history's leading rows).
    """

    def __init__(self) -> None:
        self._buffers: dict[str, NDArray[np.float64]] = {}
        self._grid: tuple[NDArray[np.float64], NDArray[np.uint8]] | None = None
        # the last history handed out and how many of its leading rows (per vehicle) may be written
        self._history: NDArray[np.float64] | None = None
        self._history_rows = 0

    def take_history(self, shape: tuple[int, int, int]) -> NDArray[np.float64]:
        """A history ``shape (B, T, N)`` all NaN. After a call of the same shape that reported its
        rows (``note_history_rows``) only those leading rows are refilled: an episode that ends
        early leaves the rest as they were, NaN (an optimiser's canal episodes fill under half)."""
        history = self._history
        if history is not None and history.shape == shape:
            _fill_rows(history.reshape(shape[0], -1)[:, : self._history_rows * shape[2]], np.nan)
        else:
            history = self.take("history", shape, np.nan)
            self._history = history
        self._history_rows = shape[1]  # until the caller says how far its run wrote
        return history

    def note_history_rows(self, rows: int) -> None:
        """The run given the last ``take_history`` wrote only its first ``rows`` rows."""
        if self._history is not None:
            self._history_rows = min(max(rows, 0), self._history.shape[1])

    def take_grid(self, shape: tuple[int, int, int, int]) -> tuple[NDArray[np.float64], NDArray[np.uint8]]:
        """Zeroed grids ``shape (B, H, W, 3)`` and their dirty-tile maps ``(B, TI, TJ)``, all zero. The
        last call's grids of the same shape are reset only where its episodes wrote (the tiles their
        maps mark: 15 % of the canal example's tiles), which saves most of the memory traffic of a refill."""
        if self._grid is not None and self._grid[0].shape == shape:
            grid, dirty = self._grid
            _clear_batch_tiles(grid, dirty)
            return grid, dirty
        grid = self.take("grid", shape, 0.0)  # another shape: refill the whole buffer
        dirty = np.zeros((shape[0], *dirty_map_shape((shape[1], shape[2]))), dtype=np.uint8)
        self._grid = (grid, dirty)
        return grid, dirty

    def take(self, name: str, shape: tuple[int, ...], fill: float) -> NDArray[np.float64]:
        """A C-contiguous ``shape`` array set to ``fill``, reusing the last one of that name and size."""
        size = math.prod(shape)
        buffer = self._buffers.get(name)
        if buffer is None or buffer.size < size:
            buffer = np.empty(size)
            self._buffers[name] = buffer
        view = buffer[:size].reshape(shape)
        _fill_rows(buffer[:size].reshape(shape[0], -1), fill)
        return view


@jit_parallel
def _clear_batch_tiles(grid, dirty):
    """``clear_dirty_tiles`` of every vehicle's grid ``(B, H, W, 3)``, over numba's threads."""
    for b in prange(grid.shape[0]):
        clear_dirty_tiles(grid[b], dirty[b])


@jit_parallel
def _fill_rows(rows, value):
    """Set ``rows (B, M)`` to ``value``, a row per vehicle over numba's threads (a serial fill of 60
    grids was 7 % of an optimisation iteration, with the second core idle)."""
    for b in prange(rows.shape[0]):
        row = rows[b]
        for k in range(row.shape[0]):
            row[k] = value


def _stream_sources(rngs: Sequence[np.random.Generator]) -> NDArray[np.int64]:
    """For each Generator, the first one in ``rngs`` in the same state (itself if none): those
    would draw the same numbers, so only the first draws them (``_draw_block``). A rule optimiser
    flies every candidate on the same seeds (common random numbers): 60 vehicles, one stream.
    A Generator given twice draws for both of its vehicles in turn, so then no stream is shared."""
    n = len(rngs)
    sources = np.arange(n, dtype=np.int64)
    if len({id(rng) for rng in rngs}) < n:
        return sources
    first: dict[tuple[type, bytes], int] = {}
    for b, rng in enumerate(rngs):
        key = (type(rng.bit_generator), pickle.dumps(rng.bit_generator.state))
        sources[b] = first.setdefault(key, b)
    return sources


def _share_final_states(rngs: Sequence[np.random.Generator], sources: NDArray[np.int64]) -> None:
    """Leave every Generator where it would be had it drawn its own numbers: where its source is."""
    for b, source in enumerate(sources):
        if source != b:
            rngs[b].bit_generator.state = rngs[source].bit_generator.state


def _stream_rows(sources: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The Generators that draw (``sources[b] == b``, in order) and each vehicle's row among them
    ``streams (B,)``: the kernel reads vehicle ``b``'s random numbers from row ``streams[b]`` of the
    drawn blocks."""
    drawing = np.flatnonzero(sources == np.arange(sources.shape[0]))
    rank = np.full(sources.shape[0], -1, dtype=np.int64)
    rank[drawing] = np.arange(drawing.shape[0])
    return drawing, rank[sources]


def _draw_block(rngs: Sequence[np.random.Generator], drawing: NDArray[np.int64], steps: int, slots: int,
                n_explore: int, learning: bool, navigating: bool, unlabelled: bool,
                printed: bool) -> tuple[NDArray[np.float64], ...]:
    """One block of random numbers per drawing Generator (``_stream_rows``): sonar range noise and
    dropout draws ``(S, steps, slots)``, gust noise ``(S, steps, 2)``, when learning exploration
    draws ``(S, steps, n_explore)``, when dead reckoning the navigation sensors' draws
    ``(S, steps, NAV_DRAWS)`` and, with unlabelled echoes, the echo model's uniform draws
    ``(S, steps, slots, ECHO_DRAWS)`` and, with eqs 7-8 as printed, their ``X`` ``(S, steps, 1)``,
    each row drawn from its own stream in that order.
    The vehicles whose Generators were in the same state read that row: no copy per vehicle (for an
    optimiser's 60 candidates on common random numbers one row is drawn, not 60 copied)."""
    n = drawing.shape[0]
    noise = np.empty((n, steps, slots))
    uniform = np.empty((n, steps, slots))
    gust_noise = np.empty((n, steps, 2))
    explore = np.zeros((n, steps if learning else 1, n_explore))
    nav_noise = np.zeros((n, steps if navigating else 1, NAV_DRAWS))
    echo = np.zeros((n, steps, slots, ECHO_DRAWS) if unlabelled else (n, 1, 1, ECHO_DRAWS))
    uncertainty = np.zeros((n, steps if printed else 1, 1))
    for row, b in enumerate(drawing):
        rng = rngs[b]
        noise[row] = rng.standard_normal((steps, slots))
        uniform[row] = rng.random((steps, slots))
        gust_noise[row] = rng.standard_normal((steps, 2))
        if learning:  # drawn only when learning: runs without it keep their random streams
            explore[row] = rng.random((steps, n_explore))
        if navigating:  # likewise: ideal navigation draws nothing
            nav_noise[row] = rng.standard_normal((steps, NAV_DRAWS))
        if unlabelled:  # likewise: labelled echoes draw nothing more
            echo[row] = rng.random((steps, slots, ECHO_DRAWS))
        if printed:  # likewise: the filter's uncertainty draws nothing
            uncertainty[row] = rng.standard_normal((steps, 1))
    return noise, uniform, gust_noise, explore, nav_noise, echo, uncertainty


def rules_for(scenario: Scenario) -> FuzzyRules | None:
    """The rule base a fuzzy planner flies with (None for apf/los)."""
    cfg = scenario.planner
    if not cfg.is_fuzzy:
        return None
    if cfg.rules is not None:
        return cfg.rules
    if cfg.kind == "fixed_fuzzy":
        return fixed_rules()
    raise PlannerError(f"planner.rules: planner '{cfg.kind}' needs an optimised rule set and none ships "
                       "for this task (bundled sets cover wall and target following): give planner.rules, "
                       "or make one with 'auv-studio optimize' and fly it with 'run --rules', or use "
                       "fixed_fuzzy")


def grid_layout_for(scenario: Scenario) -> GridLayout:
    """Grid covering walls, obstacles, route, start and target track, padded by ``grid.margin_m``."""
    parts = [scenario.world.static_points_m(), scenario.route.waypoints_m,
             np.asarray(scenario.start.position_m, dtype=np.float64).reshape(1, 2)]
    task = scenario.task
    if isinstance(task, TargetFollowingTask):
        parts.append(task.target.positions_m)
    pts = np.concatenate([p.reshape(-1, 2) for p in parts], axis=0)
    margin = scenario.grid.margin_m
    return layout_for_bounds(pts.min(axis=0) - margin, pts.max(axis=0) + margin, scenario.grid.cell_m,
                             MAX_GRID_CELLS)


def followed_wall_index(world: World, task: WallFollowingTask, start_m: NDArray[np.float64],
                        yaw_rad: float) -> int:
    """Ground-truth wall the metrics score: the task's, else the nearest wall on the side."""
    if task.wall_index is not None:
        return task.wall_index
    from planner.geometry import point_segment_distances

    best, best_d = -1, math.inf
    fallback, fallback_d = -1, math.inf
    heading = np.array([math.cos(yaw_rad), math.sin(yaw_rad)])
    for w in range(world.n_walls):
        segs = world.wall_segments(w)
        d = point_segment_distances(start_m.reshape(1, 2), segs)[0]
        s = int(np.argmin(d))
        a, b = segs[s, 0:2], segs[s, 2:4]
        ab = b - a
        u = float(np.clip(np.dot(start_m - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0))
        rel = a + u * ab - start_m
        lateral = -heading[1] * rel[0] + heading[0] * rel[1]  # + starboard
        if d[s] < fallback_d:
            fallback, fallback_d = w, float(d[s])
        if task.side_sign * lateral > 0.0 and d[s] < best_d:
            best, best_d = w, float(d[s])
    if best < 0:
        best = fallback
    if best < 0:
        raise PlannerError("task: wall following needs at least one wall in environment.walls")
    return best


def pack_config(scenario: Scenario, layout: GridLayout) -> NDArray[np.float64]:
    """The kernel's flat parameter vector (``planner.config_layout``)."""
    v, s, g, p, sim = scenario.vehicle, scenario.sonar, scenario.grid, scenario.planner, scenario.sim
    task = scenario.task
    cfg = np.zeros(L.N_CONFIG)
    cfg[L.C_MAX_SPEED] = v.max_speed_mps
    cfg[L.C_MAX_YAW_RATE] = v.max_yaw_rate_rad_s
    cfg[L.C_SPEED_TAU] = v.speed_time_constant_s
    cfg[L.C_YAW_TAU] = v.yaw_time_constant_s
    cfg[L.C_HEADING_GAIN] = heading_gain_per_s(v.yaw_time_constant_s)
    cfg[L.C_CRUISE] = v.cruise_speed_mps
    cfg[L.C_SAFETY] = v.safety_radius_m
    cfg[L.C_SONAR_RANGE] = s.range_m
    cfg[L.C_HALF_BEAM] = 0.5 * s.horizontal_beam_rad
    cfg[L.C_BEAM_WIDTH] = s.horizontal_beam_rad
    cfg[L.C_HEAD_STEP] = s.step_rad
    cfg[L.C_HALF_SECTOR] = 0.5 * s.sector_rad
    cfg[L.C_FULL_CIRCLE] = 1.0 if s.full_circle else 0.0
    cfg[L.C_RANGE_NOISE] = s.range_noise_m
    cfg[L.C_DROPOUT] = s.dropout_prob
    cfg[L.C_RAYS] = s.rays_per_beam
    cfg[L.C_PING_PERIOD] = s.ping_period_s
    cfg[L.C_TOLERANCE] = max(0.75 * g.cell_m, 2.0 * s.range_noise_m)
    cfg[L.C_GRID_N0], cfg[L.C_GRID_E0] = layout.origin_m
    cfg[L.C_CELL] = layout.cell_m
    cfg[L.C_MAX_OCC] = g.max_occupied
    cfg[L.C_DISCOUNT] = g.discount
    cfg[L.C_OCC_BELIEF] = g.occupied_belief
    cfg[L.C_MAX_AGE] = max(2.5 * s.sweep_s, 5.0)
    cfg[L.C_EXPLAINED] = 1.5
    cfg[L.C_GOAL_TOL] = scenario.route.goal_tolerance_m
    cfg[L.C_LOOKAHEAD] = p.los.lookahead_m
    cfg[L.C_GOAL_CAPTURE] = max(2.0 * p.los.lookahead_m, 3.0 * scenario.route.goal_tolerance_m)
    cfg[L.C_WAYPOINT_ACCEPT] = max(scenario.route.goal_tolerance_m, 0.5 * p.los.lookahead_m)
    if isinstance(task, WallFollowingTask):
        cfg[L.C_TASK] = L.TASK_WALL
        cfg[L.C_SIDE] = task.side_sign
        cfg[L.C_WALL_DISTANCE] = task.wall_distance_m
        cfg[L.C_FIT_WINDOW] = max(6.0, task.wall_distance_m + 2.0)
        cfg[L.C_WALL_MEMORY] = 10.0
        cfg[L.C_WALL_SWITCH_PENALTY] = 1.0
        cfg[L.C_WALL_SEARCH_S] = 2.0 * s.sweep_s
    elif isinstance(task, TargetFollowingTask):
        cfg[L.C_TASK] = L.TASK_TARGET
        cfg[L.C_FOLLOW_DISTANCE] = task.follow_distance_m
        cfg[L.C_TARGET_END] = task.target.end_time_s
        cfg[L.C_TARGET_RADIUS] = task.target.radius_m
        cfg[L.C_TARGET_SEARCH_S] = s.revisit_s
    else:
        cfg[L.C_TASK] = L.TASK_WAYPOINTS
    # the course held until the sonar has found what the task follows
    cfg[L.C_START_YAW] = scenario.start.yaw_rad
    cfg[L.C_KIND] = {"apf": L.KIND_APF, "los": L.KIND_LOS, "carrot": L.KIND_CARROT}.get(p.kind, L.KIND_FUZZY)
    cfg[L.C_FIRING] = p.fuzzy.firing_code
    cfg[L.C_CONSEQUENT_FORM] = CONSEQUENT_FORMS[p.fuzzy.consequent_form]
    cfg[L.C_SPEED_INPUT] = SPEED_INPUTS[p.fuzzy.speed_input]
    cfg[L.C_TYPE2_SPREAD] = p.fuzzy.type2_spread
    cfg[L.C_SENSE_RANGE] = p.fuzzy.sense_range_m
    cfg[L.C_GOAL_SCALE] = p.fuzzy.goal_scale_m
    cfg[L.C_K_REP] = p.apf.k_rep
    cfg[L.C_K_ATT] = p.apf.k_att
    cfg[L.C_D_MAX] = p.apf.d_max_m
    cfg[L.C_LAMBDA] = p.apf.lambda_goal
    cfg[L.C_GAMMA_GOAL] = p.apf.gamma_goal_m
    # (no target task: C_FOLLOW_DISTANCE is 0, and no target pulls)
    cfg[L.C_GAMMA_TARGET] = p.apf.target_layer_m(cfg[L.C_FOLLOW_DISTANCE])
    cfg[L.C_XI] = p.apf.xi
    cfg[L.C_K_TANGENT] = p.apf.k_tangent
    cfg[L.C_ATT_FORM] = p.apf.attraction_code
    cfg[L.C_LOS_SIGMA] = p.los.integral_gain
    cfg[L.C_LOS_LIMIT] = p.los.integral_limit_m
    cfg[L.C_WALL_INTEGRAL] = 1.0 if p.los.every_planner_on_wall else 0.0
    cfg[L.C_ECHO_BEARING] = 1.0 if p.echo_bearing == "range_slope" else 0.0
    cfg[L.C_WALL_AHEAD_REPELS] = 1.0 if p.wall_ahead_repels else 0.0
    cfg[L.C_ASTERN_REPELS] = 1.0 if p.astern_repels else 0.0
    cfg[L.C_RANGE_GAIN] = 0.25
    cfg[L.C_TRK_Q] = p.tracker.accel_noise_mps2
    cfg[L.C_TRK_R] = p.tracker.measurement_noise_m
    cfg[L.C_TRK_TIMEOUT] = p.tracker.timeout_for(s)
    cfg[L.C_TRK_REF_RADIUS] = p.tracker.reference_radius_m
    printed = p.tracker.uncertainty_form == "as_printed" and cfg[L.C_TASK] == L.TASK_TARGET
    cfg[L.C_UNCERTAINTY_FORM] = 1.0 if printed else 0.0
    cfg[L.C_UNCERTAINTY_SIGMA] = p.tracker.uncertainty_sigma_m
    cfg[L.C_TRK_GATE] = p.tracker.gate_m
    cfg[L.C_QL_ENABLED] = 1.0 if (p.q_learning.enabled and p.is_fuzzy) else 0.0
    cfg[L.C_QL_GAMMA] = p.q_learning.gamma
    cfg[L.C_QL_STEP] = p.q_learning.alpha * p.q_learning.learning_rate
    cfg[L.C_QL_EPSILON] = p.q_learning.epsilon
    # the collision guard: not for wall following (its reference is the standoff from the wall) nor
    # for LOS (the baseline without obstacle avoidance)
    guarded = p.guard.enabled and p.kind != "los" and not isinstance(task, WallFollowingTask)
    cfg[L.C_GUARD_CLEARANCE] = p.guard.clearance_for(v.safety_radius_m) if guarded else 0.0
    routed = guarded and p.guard.detour and isinstance(task, WaypointsTask | CoverageTask)
    cfg[L.C_DETOUR_HALF] = min(s.range_m, WINDOW_LOOKAHEADS * p.los.lookahead_m) if routed else 0.0
    cfg[L.C_SCAN_TARGET] = 1.0 if s.scans_target and isinstance(task, TargetFollowingTask) else 0.0
    cfg[L.C_DT] = sim.dt_s
    cfg[L.C_GUST_A], cfg[L.C_GUST_B] = gust_decay(scenario.current.gust, sim.dt_s)
    _pack_navigation(cfg, scenario.navigation)
    _pack_echo(cfg, scenario)
    return cfg


def _pack_echo(cfg: NDArray[np.float64], scenario: Scenario) -> None:
    """The echo model's slots of ``cfg`` (``planner.echo_model``) and the size gate of a target burst:
    two diameters of the target and two cells, the wider a burst (a wall) is not the target."""
    echo, task = scenario.sonar.echo, scenario.task
    cfg[L.C_ECHO_MODEL] = ECHO_UNLABELLED if echo.unlabelled else ECHO_LABELLED
    cfg[L.C_ECHO_FOM] = echo.figure_of_merit_db
    cfg[L.C_ECHO_ABSORB] = echo.absorption_db_per_m
    cfg[L.C_ECHO_TS_WALL] = echo.wall_strength_db
    cfg[L.C_ECHO_TS_OBSTACLE] = echo.obstacle_strength_db
    cfg[L.C_ECHO_CLUTTER] = echo.clutter_prob
    cfg[L.C_ECHO_CLUTTER_DB] = echo.clutter_mean_db
    cfg[L.C_ECHO_MULTIPATH] = echo.multipath_prob
    cfg[L.C_ECHO_MP_LOSS] = echo.multipath_loss_db
    cfg[L.C_ECHO_DEPTH] = scenario.start.depth_m
    cfg[L.C_ECHO_FREE_REACH] = free_reach_m(echo, scenario.sonar.range_m)
    if isinstance(task, TargetFollowingTask):
        cfg[L.C_ECHO_TS_TARGET] = task.target.strength_db
        cfg[L.C_TRK_MAX_EXTENT] = 4.0 * task.target.radius_m + 2.0 * scenario.grid.cell_m


def _pack_navigation(cfg: NDArray[np.float64], nav: NavigationParams) -> None:
    """The navigation sensors' slots of ``cfg`` (``planner.navigation``)."""
    cfg[L.C_NAV_MODEL] = NAV_DEAD_RECKONING if nav.dead_reckoning else NAV_IDEAL
    cfg[L.C_NAV_DVL] = nav.dvl_noise_mps
    # a standard normal draw below this is a dropout (probability dvl_dropout_prob)
    p = nav.dvl_dropout_prob
    cfg[L.C_NAV_DROPOUT_Z] = NormalDist().inv_cdf(p) if p > 0.0 else -1e300
    near = nav.dvl_near_wall_dropout_prob
    cfg[L.C_NAV_DROPOUT_NEAR_Z] = NormalDist().inv_cdf(near) if near > 0.0 else -1e300
    cfg[L.C_NAV_DVL_REACH] = nav.dvl_reach_m
    cfg[L.C_NAV_WATER] = nav.water_track_noise_mps
    cfg[L.C_NAV_AHRS] = nav.ahrs_noise_rad
    cfg[L.C_NAV_CUR_TAU] = nav.current_filter_tau_s
    cfg[L.C_NAV_FIX_PERIOD] = nav.fix_period_s
    cfg[L.C_NAV_FIX_NOISE] = nav.fix_noise_m


def _stack_rules(rules: Sequence[FuzzyRules | None]) -> tuple[NDArray[np.float64], ...]:
    filled = [r if r is not None else fixed_rules() for r in rules]
    return (np.ascontiguousarray(np.stack([r.centres for r in filled])),
            np.ascontiguousarray(np.stack([r.widths for r in filled])),
            np.ascontiguousarray(np.stack([r.consequents for r in filled])))


def simulate(scenario: Scenario, *, rngs: Sequence[np.random.Generator] | None = None,
             rules: Sequence[FuzzyRules] | None = None, record_pings: bool | None = None,
             on_frame: FrameCallback | None = None, chunk_steps: int = CHUNK_STEPS,
             workspace: SimWorkspace | None = None) -> SimResult:
    """Fly ``len(rngs)`` vehicles (default: one, seeded from ``scenario.sim.seed``).

    Args:
        rngs: one Generator per vehicle; each drives that vehicle's sonar noise, dropouts and gust.
        rules: one rule base per vehicle for fuzzy planners (default: ``rules_for(scenario)``).
        record_pings: keep every raw ping (default: only for a batch of one).
        on_frame: called after every ``chunk_steps`` steps (rounded up to a multiple of 5; a run never
            depends on it); returning False stops the run early.
        workspace: reuse its buffers (the result's grids and history are then views into it, valid
            until the next call given the same workspace).
    """
    if rngs is None:
        rngs = [np.random.default_rng(scenario.sim.seed)]
    n_vehicles = len(rngs)
    if n_vehicles < 1:
        raise PlannerError("simulate needs at least one Generator")
    if rules is not None and len(rules) != n_vehicles:
        raise PlannerError("simulate: give one rule base per Generator")
    if record_pings is None:
        record_pings = n_vehicles == 1
    if rules is None:
        base = rules_for(scenario)
        rules = [base] * n_vehicles if base is not None else [fixed_rules()] * n_vehicles
    centres, widths, consequents = _stack_rules(rules)
    layout = grid_layout_for(scenario)
    cfg = pack_config(scenario, layout)
    batch = _initial_state(scenario, n_vehicles, centres.shape[1])
    sources = _stream_sources(rngs)
    _start_gusts(batch.loop, rngs, sources, scenario.current.gust.sigma_mps)
    if scenario.navigation.dead_reckoning:
        _start_navigation(batch.nav, rngs, sources, scenario.navigation)
    grid = _batch_grid(layout, n_vehicles, workspace)
    records = _records(scenario, batch.vehicle, record_pings, workspace)
    route, env, current = _inputs(scenario)
    rule_arrays = RuleArrays(centres, widths, consequents, CANDIDATE_SCALES)
    flight = _Flight(cfg, batch, grid, route, env, current, rule_arrays, records)
    step, stopped = _fly(flight, rngs, sources, n_steps=scenario.sim.n_steps, slots=_ping_slots(scenario),
                         chunk_steps=chunk_steps, on_frame=on_frame)
    mark_kernels_compiled("serial" if n_vehicles == 1 else "parallel")
    _share_final_states(rngs, sources)
    return _result(scenario, flight, layout, step, stopped, workspace)


def _ping_slots(scenario: Scenario) -> int:
    """Pings a step can hold at most (the draws per step and vehicle)."""
    return int(math.ceil(scenario.sim.dt_s / scenario.sonar.ping_period_s)) + 1


def _initial_state(scenario: Scenario, n_vehicles: int, n_rules: int) -> BatchState:
    """The batch's state rows at the start (``planner.state``): every vehicle at the start pose."""
    start = scenario.start
    sonar = scenario.sonar
    vstate = np.zeros((n_vehicles, N_VEHICLE))
    vstate[:, V_N], vstate[:, V_E] = start.position_m
    vstate[:, V_YAW] = start.yaw_rad
    vstate[:, V_SPEED] = min(start.speed_mps, scenario.vehicle.max_speed_mps)
    loop = np.zeros((n_vehicles, N_LOOP))
    loop[:, A_HEAD_DIR] = 1.0
    loop[:, A_WALL_T] = -math.inf
    loop[:, A_LAST_ECHO_T] = -math.inf
    loop[:, A_NEXT_PING] = 0.0
    loop[:, A_VG_N] = vstate[:, V_SPEED] * math.cos(start.yaw_rad)
    loop[:, A_VG_E] = vstate[:, V_SPEED] * math.sin(start.yaw_rad)
    capacity = int(min(max(math.ceil(2.5 * sonar.sector_rad / sonar.step_rad), 64), 512))
    nav = np.zeros((n_vehicles, N_NAV))
    nav[:, :N_VEHICLE] = vstate  # it starts knowing where it is
    nav[:, NV_PREV:NV_PREV + N_VEHICLE] = vstate
    nav[:, NV_DVL_X] = vstate[:, V_SPEED]
    track = np.zeros((n_vehicles, T.N_TRACK))
    track[:, T.T_UR_PRINTED] = 1.0 if scenario.planner.tracker.uncertainty_form == "as_printed" else 0.0
    track[:, T.T_UR_FIX] = -math.inf  # the first fix restarts eqs 7-8's state
    return BatchState(vstate, loop, track, np.zeros((n_vehicles, capacity, 3)),
                      np.zeros((n_vehicles, 2), dtype=np.int64),
                      np.zeros((n_vehicles, q_state_size(n_rules))), nav)


def _start_gusts(loop: NDArray[np.float64], rngs: Sequence[np.random.Generator], sources: NDArray[np.int64],
                 sigma_mps: float) -> None:
    """The gust's stationary start, drawn by each vehicle's stream (shared streams share it)."""
    for b, rng in enumerate(rngs):
        if sources[b] == b:
            loop[b, A_GUST_N:A_GUST_E + 1] = sigma_mps * rng.standard_normal(2)
        else:
            loop[b, A_GUST_N:A_GUST_E + 1] = loop[sources[b], A_GUST_N:A_GUST_E + 1]


def _start_navigation(nav: NDArray[np.float64], rngs: Sequence[np.random.Generator],
                      sources: NDArray[np.int64], params: NavigationParams) -> None:
    """Each episode's AHRS heading bias and DVL scale error, drawn by each vehicle's stream after its
    gust (shared streams share them); the first fix one period in. Ideal navigation draws nothing."""
    for b, rng in enumerate(rngs):
        if sources[b] == b:
            bias, scale = rng.standard_normal(2)
            nav[b, NV_BIAS] = params.ahrs_bias_sigma_rad * bias
            nav[b, NV_SCALE] = params.dvl_scale_sigma * scale
        else:
            nav[b, NV_BIAS:NV_SCALE + 1] = nav[sources[b], NV_BIAS:NV_SCALE + 1]
    nav[:, NV_NEXT_FIX] = params.fix_period_s


def _batch_grid(layout: GridLayout, n_vehicles: int, workspace: SimWorkspace | None) -> BatchGrid:
    """The batch's grids: m(O), m(E) and the last ping that touched a cell, side by side (one cache
    line per cell visit; zeros: untouched pages stay unallocated, ping ids start at 1)."""
    grid_shape = (n_vehicles, *layout.shape, 3)
    if workspace is not None:
        grid, dirty = workspace.take_grid(grid_shape)
    else:
        grid = np.zeros(grid_shape)
        dirty = np.zeros((n_vehicles, *dirty_map_shape(layout.shape)), dtype=np.uint8)
    return BatchGrid(grid[..., 0], grid[..., 1], grid[..., 2], dirty)


def _records(scenario: Scenario, vstate: NDArray[np.float64], record_pings: bool,
             workspace: SimWorkspace | None) -> Records:
    """The history (row 0 the start) and the ping rows (none unless ``record_pings``)."""
    n_vehicles = vstate.shape[0]
    n_steps = scenario.sim.n_steps
    history_shape = (n_vehicles, n_steps + 1, N_HISTORY)
    history = (workspace.take_history(history_shape) if workspace is not None
               else np.full(history_shape, np.nan))
    history[:, 0, H_T] = 0.0
    history[:, 0, H_N:H_N + N_VEHICLE] = vstate  # north, east, yaw, speed, yaw rate: as the vehicle state
    history[:, 0, H_NAV_N:H_NAV_YAW + 1] = vstate[:, V_N:V_YAW + 1]  # the estimate starts at the truth
    history[:, 0, H_TRACK] = 0.0  # track status: none
    history[:, 0, H_TRACK_SOURCE] = 0.0
    history[:, 0, H_WALL_MODE] = 0.0
    pings = np.full((n_vehicles, (n_steps * _ping_slots(scenario)) if record_pings else 0, N_PING), np.nan)
    return Records(history, pings, record_pings)


def _inputs(scenario: Scenario) -> tuple[RouteArrays, Environment, CurrentArrays]:
    """What every vehicle reads: the route, the world the sonar sees, the current field."""
    world = scenario.world
    index = build_segment_index(world.segments, scenario.sonar.range_m)
    task = scenario.task
    if isinstance(task, TargetFollowingTask):
        has_target, tgt_times, tgt_pos = True, task.target.times_s, task.target.positions_m
    else:
        has_target, tgt_times, tgt_pos = False, np.zeros(1), np.zeros((1, 2))
    cur = scenario.current
    return (RouteArrays(scenario.route.waypoints_m, np.asarray(scenario.start.position_m, dtype=np.float64)),
            Environment(world.segments, index.meta, index.starts, index.items, world.circles, has_target,
                        tgt_times, tgt_pos),
            CurrentArrays(cur.times_s, cur.origin_m, cur.cell_m, cur.north_mps, cur.east_mps))


@dataclass(frozen=True)
class _Flight:
    """What ``advance`` flies: the packed config and the batch's bundles (``planner.state``)."""

    cfg: NDArray[np.float64]
    batch: BatchState
    grid: BatchGrid
    route: RouteArrays
    env: Environment
    current: CurrentArrays
    rules: RuleArrays
    records: Records


def _fly(flight: _Flight, rngs: Sequence[np.random.Generator], sources: NDArray[np.int64], *, n_steps: int,
         slots: int, chunk_steps: int, on_frame: FrameCallback | None) -> tuple[int, bool]:
    """Advance the batch until every vehicle is done, the mission's time is up or ``on_frame`` says
    stop; returns the steps flown and whether it was stopped.

    Random numbers are drawn per block of CHUNK_STEPS steps whatever ``chunk_steps`` is, so the
    frame rate a caller asks for never changes a run (same mission and seed, same result). Each call
    of the kernel re-checks its obstacle points on the grid's once-a-second schedule only from a
    step on that schedule: frames come every chunk_steps rounded up to a multiple of it.
    """
    chunk_steps = max(VALIDITY_EVERY_STEPS, -(-chunk_steps // VALIDITY_EVERY_STEPS) * VALIDITY_EVERY_STEPS)
    learning = flight.cfg[L.C_QL_ENABLED] > 0.5
    n_explore = 2 * flight.rules.centres.shape[1]
    drawing, streams = _stream_rows(sources)
    loop = flight.batch.loop
    step, block_start, block_len = 0, 0, 0
    navigating = flight.cfg[L.C_NAV_MODEL] == NAV_DEAD_RECKONING
    unlabelled = flight.cfg[L.C_ECHO_MODEL] == ECHO_UNLABELLED
    printed = flight.cfg[L.C_UNCERTAINTY_FORM] > 0.5
    no_uncertainty = np.zeros((drawing.shape[0], 1, 1))
    noise = uniform = gust_noise = explore = nav_noise = uncertainty = np.empty((drawing.shape[0], 0, 0))
    echo = no_echo = np.zeros((drawing.shape[0], 1, 1, ECHO_DRAWS))
    no_explore = np.zeros((drawing.shape[0], 1, n_explore))
    no_nav = np.zeros((drawing.shape[0], 1, NAV_DRAWS))
    while step < n_steps:
        if step >= block_start + block_len:
            block_start, block_len = step, min(CHUNK_STEPS, n_steps - step)
            noise, uniform, gust_noise, explore, nav_noise, echo, uncertainty = _draw_block(
                rngs, drawing, block_len, slots, n_explore, learning, navigating, unlabelled, printed)
        chunk = min(chunk_steps, block_start + block_len - step)
        lo, hi = step - block_start, step - block_start + chunk
        draws = Draws(streams, np.ascontiguousarray(noise[:, lo:hi]), np.ascontiguousarray(uniform[:, lo:hi]),
                      np.ascontiguousarray(gust_noise[:, lo:hi]),
                      np.ascontiguousarray(explore[:, lo:hi]) if learning else no_explore,
                      np.ascontiguousarray(nav_noise[:, lo:hi]) if navigating else no_nav,
                      np.ascontiguousarray(echo[:, lo:hi]) if unlabelled else no_echo,
                      np.ascontiguousarray(uncertainty[:, lo:hi]) if printed else no_uncertainty)
        advance(step, chunk, flight.cfg, flight.batch, flight.grid, flight.route, flight.env, flight.current,
                flight.rules, draws, flight.records)
        step += chunk
        done = loop[:, A_DONE] > 0.5
        if on_frame is not None:
            pings = flight.records.pings if flight.records.record_pings else None
            progress = SimProgress(step, n_steps, flight.records.history, flight.grid.occupied,
                                   flight.grid.empty, done, pings, loop[:, A_N_PINGS].astype(np.int64))
            if on_frame(progress) is False:
                return step, True
        if np.all(done):
            break
    return step, False


def _result(scenario: Scenario, flight: _Flight, layout: GridLayout, step: int, stopped: bool,
            workspace: SimWorkspace | None) -> SimResult:
    """The ``SimResult`` of a flown batch."""
    batch, records = flight.batch, flight.records
    loop, track = batch.loop, batch.track
    done = loop[:, A_DONE] > 0.5
    n_rows = np.where(done, loop[:, A_DONE_STEP], float(step)).astype(np.int64) + 1
    if workspace is not None:
        workspace.note_history_rows(int(n_rows.max()))
    n_pings = loop[:, A_N_PINGS].astype(np.int64)
    if isinstance(scenario.task, TargetFollowingTask):
        reached = done & (track[:, T.T_STATUS] == T.STATUS_TRACKING)
    else:  # the vehicle stops where it believes the goal is: reached if it truly is there (how far
        # from it the run truly ended is the metric goal_miss_m)
        goal = scenario.route.waypoints_m[-1]
        final = flight.records.history[np.arange(n_rows.shape[0]), n_rows - 1]
        miss_m = np.hypot(final[:, H_N] - goal[0], final[:, H_E] - goal[1])
        reached = done & (miss_m <= scenario.route.goal_tolerance_m)
    pings = ([records.pings[b, : n_pings[b]] for b in range(loop.shape[0])] if records.record_pings else None)
    return SimResult(
        scenario=scenario, history=records.history, n_rows=n_rows, pings=pings, grid_layout=layout,
        grid_occupied=flight.grid.occupied, grid_empty=flight.grid.empty,
        track_losses=track[:, T.T_LOSSES].astype(np.int64), reached_goal=reached, stopped=stopped,
        final_state={"vehicle": batch.vehicle, "aux": loop, "track": track, "points": batch.points,
                     "point_meta": batch.point_meta, "config": flight.cfg, "q_learning": batch.q_learning},
    )

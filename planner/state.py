"""The one declared layout of the closed loop's state, history and pings, read by name everywhere.

The compiled loop keeps its state in flat float rows (one per vehicle), so that a batch is a few
contiguous arrays the threads share; this module names every column of them, and bundles the arrays
a phase of the step needs into named tuples (numba compiles a named tuple's field access to a
constant index: no cost). The simulator, the recorder, the metrics, the trajectory export and the
server read these names; no other module numbers a column.

Columns, per vehicle:

- vehicle state ``(B, N_VEHICLE)``: the true pose and motion (``planner.vehicle``).
- navigation ``(B, N_NAV)``: what the vehicle believes of its pose and of the current
  (``planner.navigation``): the planner, grid and tracker read it, never the truth.
- loop state ``(B, N_LOOP)``: what the loop carries from step to step besides the vehicle, the
  tracker (``planner.target_tracker``, ``T_*``) and the obstacle points: gust, sonar head, route
  progress, episode end, the last wall line, the detour's carrot.
- history ``(B, T+1, N_HISTORY)``: one row per step, row 0 the start (``HISTORY_COLUMNS``).
- pings ``(B, P, N_PING)``: one row per ping (``PING_COLUMNS``).
"""

from __future__ import annotations

from collections import namedtuple

__all__ = [
    "V_N", "V_E", "V_YAW", "V_SPEED", "V_RATE", "N_VEHICLE",
    "HISTORY_COLUMNS", "N_HISTORY", "PING_COLUMNS", "N_PING", "N_LOOP",
    "PING_TARGET", "PING_DROPOUT", "PING_NO_RETURN", "PING_FALSE", "PING_TRACKED", "PING_BEHIND",
    "LEGACY_PING_COLUMNS",
    "P_INTENSITY", "H_TRACK_SOURCE",
    "WALL_MODE_NONE", "WALL_MODE_LINE", "WALL_MODE_ROUNDING", "WALL_MODE_CORNER", "WALL_MODE_SLOWING",
    "Environment", "CurrentArrays", "RuleArrays", "Draws", "BatchState", "BatchGrid", "Records",
    "RouteArrays",
    "VehicleRows", "GridRows", "VehicleDraws", "VehicleRecords", "StepConstants", "Scratch", "PingScratch",
    "UsablePoints", "WallScratch", "SectorScratch", "RuleScratch", "GuardScratch", "DetourScratch",
    "H_T", "H_N", "H_E", "H_YAW", "H_SPEED", "H_RATE", "H_COURSE_CMD", "H_SPEED_CMD", "H_HEADING_CMD",
    "H_WALL_SENSED", "H_TGT_N", "H_TGT_E", "H_THETA_UR", "H_TRACK", "H_CUR_N", "H_CUR_E", "H_VG_N", "H_VG_E",
    "H_WALL_MODE", "H_NAV_N", "H_NAV_E", "H_NAV_YAW", "H_CUR_EST_N", "H_CUR_EST_E", "LEGACY_HISTORY_COLUMNS",
    "NV_PREV", "NV_CUR_N", "NV_CUR_E", "NV_BIAS", "NV_SCALE", "NV_NEXT_FIX", "NV_DVL_X", "NV_DVL_Y", "N_NAV",
    "NAV_DRAWS", "P_T", "P_N", "P_E", "P_YAW", "P_BEAM", "P_RANGE", "P_FLAGS",
    "A_GUST_N", "A_GUST_E", "A_HEAD", "A_HEAD_DIR", "A_NEXT_PING", "A_INTEGRAL", "A_WAYPOINT", "A_DONE",
    "A_DONE_STEP", "A_PING_ID", "A_VG_N", "A_VG_E", "A_N_PINGS", "A_WALL_N", "A_WALL_E", "A_WALL_NN",
    "A_WALL_NE", "A_WALL_T", "A_WALL_ROUNDING", "A_DETOUR_N", "A_DETOUR_E", "A_DETOUR_ON", "A_DETOUR_SIDE",
    "A_ECHO_N", "A_ECHO_E", "A_ECHO_PENDING", "A_LAST_ECHO_N", "A_LAST_ECHO_E", "A_LAST_ECHO_T",
    "A_CORNER", "A_CORNER_N", "A_CORNER_E", "A_CORNER_TN", "A_CORNER_TE", "A_CORNER_NEXT_TN",
    "A_CORNER_NEXT_TE",
]

# --- vehicle state: north, east (m), yaw (rad), surge speed (m/s), yaw rate (rad/s) ----------------
V_N, V_E, V_YAW, V_SPEED, V_RATE = range(5)
N_VEHICLE = 5

# --- history ---------------------------------------------------------------------------------------
HISTORY_COLUMNS = (
    "t_s", "north_m", "east_m", "yaw_rad", "speed_mps", "yaw_rate_rad_s", "course_cmd_rad",
    "speed_cmd_mps", "heading_cmd_rad", "wall_sensed_m", "target_est_north_m", "target_est_east_m",
    "theta_ur", "track_status", "current_north_mps", "current_east_mps", "ground_velocity_north_mps",
    "ground_velocity_east_mps", "wall_mode", "nav_north_m", "nav_east_m", "nav_yaw_rad",
    "current_est_north_mps", "current_est_east_mps", "track_source",
)
H_T, H_N, H_E, H_YAW, H_SPEED, H_RATE, H_COURSE_CMD, H_SPEED_CMD, H_HEADING_CMD = range(9)
H_WALL_SENSED, H_TGT_N, H_TGT_E, H_THETA_UR, H_TRACK, H_CUR_N, H_CUR_E, H_VG_N, H_VG_E = range(9, 18)
H_WALL_MODE = 18
# what the vehicle believed: its position and heading (navigation), the current it corrected for
H_NAV_N, H_NAV_E, H_NAV_YAW, H_CUR_EST_N, H_CUR_EST_E = range(19, 24)
# what the followed track followed by the simulator's truth (target_tracker.SOURCE_*: metrics only)
H_TRACK_SOURCE = 24
N_HISTORY = len(HISTORY_COLUMNS)
# the columns recorded before navigation was simulated (the golden histories hold these)
LEGACY_HISTORY_COLUMNS = HISTORY_COLUMNS[:19]
# history wall_mode: no wall; following a line; rounding an end; a corner ahead; the end of the wall
# ahead while the vehicle is faster than the rounding speed (it slows to round it)
WALL_MODE_NONE, WALL_MODE_LINE, WALL_MODE_ROUNDING = 0.0, 1.0, 2.0
WALL_MODE_CORNER, WALL_MODE_SLOWING = 3.0, 4.0

# --- pings -----------------------------------------------------------------------------------------
# time, sensor north/east and yaw at the ping, beam angle relative to the bow, range (nan: none), flags
# and, for unlabelled echoes, the echo's excess over the detection threshold (dB; nan: labelled)
PING_COLUMNS = ("t_s", "sensor_north_m", "sensor_east_m", "yaw_rad", "beam_rad", "range_m", "flags",
                "intensity_db")
P_T, P_N, P_E, P_YAW, P_BEAM, P_RANGE, P_FLAGS, P_INTENSITY = range(8)
N_PING = len(PING_COLUMNS)
LEGACY_PING_COLUMNS = PING_COLUMNS[:7]
# flags: from the target, lost ping, no echo (the truth: the records and viewer read them); a false
# echo (clutter, multipath: the truth); taken by the vehicle for the followed target's, and ignored
# by it as coming from behind a wall it has mapped (its beliefs)
PING_TARGET, PING_DROPOUT, PING_NO_RETURN = 1.0, 2.0, 4.0
PING_FALSE, PING_TRACKED, PING_BEHIND = 8.0, 16.0, 32.0

# --- loop state ------------------------------------------------------------------------------------
# gust (m/s); sonar head angle (rad, rel. bow) and sweep direction; time of the next ping; LOS
# integral; index of the waypoint aimed at; episode over (1) and the step it ended at
A_GUST_N, A_GUST_E, A_HEAD, A_HEAD_DIR, A_NEXT_PING, A_INTEGRAL, A_WAYPOINT, A_DONE, A_DONE_STEP = range(9)
# pings so far (their ids start at 1), ground velocity over the last step (m/s), pings recorded
A_PING_ID, A_VG_N, A_VG_E, A_N_PINGS = range(9, 13)
# the last wall line found: point (n, e), normal (n, e), time, 1 if rounding its end
A_WALL_N, A_WALL_E, A_WALL_NN, A_WALL_NE, A_WALL_T, A_WALL_ROUNDING = range(13, 19)
# a detour's carrot round obstacles across a route's leg (planner.detour): north, east, 1 if in use,
# and the side of the leg's line it keeps to (+1 right, -1 left, 0 none)
A_DETOUR_N, A_DETOUR_E, A_DETOUR_ON, A_DETOUR_SIDE = range(19, 23)
# the last unlabelled echo not yet taken for an obstacle point (planner.echoes.confirm_echo): north,
# east (m), 1 if it waits for the next ping to confirm it
A_ECHO_N, A_ECHO_E, A_ECHO_PENDING = range(23, 26)
# the last ping's echo on its beam's axis, north, east (m), and its time (-inf: no echo), against
# which the next one finds the side of its beam the echo came from (planner.echoes.echo_point)
A_LAST_ECHO_N, A_LAST_ECHO_E, A_LAST_ECHO_T = range(26, 29)
# the corner ahead of the last step's wall (planner.wall_following.perceive_wall): 1 if there was
# one, the offset path's corner (n, e), the direction of the wall before it and of the wall after it
A_CORNER, A_CORNER_N, A_CORNER_E, A_CORNER_TN, A_CORNER_TE, A_CORNER_NEXT_TN, A_CORNER_NEXT_TE = range(29, 36)
N_LOOP = 36

# --- navigation: the estimated vehicle row (V_* layout), the row before the step, the current
# estimate (m/s), the episode's AHRS bias (rad) and DVL scale error, the time of the next position
# fix (s), the last DVL body velocity (m/s, held through dropouts) -----------------------------------
NV_PREV = N_VEHICLE
NV_CUR_N, NV_CUR_E, NV_BIAS, NV_SCALE, NV_NEXT_FIX, NV_DVL_X, NV_DVL_Y = range(10, 17)
N_NAV = 2 * N_VEHICLE + 7
NAV_DRAWS = 8  # standard normal draws per step: AHRS, DVL x y, water track x y, fix n e, DVL dropout

# --- bundles of arrays the step's phases take (numba compiles field access to an index) -------------
# the world the sonar sees: wall segments (S, 4) with their spatial index, circles (C, 5: n, e,
# radius, v_n, v_e), the target's track if there is one
Environment = namedtuple("Environment", ["segments", "seg_meta", "seg_starts", "seg_items", "circles",
                                         "has_target", "target_times_s", "target_positions_m"])
# the current field (``planner.current``): sample times, grid origin and cell, north/east components
CurrentArrays = namedtuple("CurrentArrays", ["times_s", "origin_m", "cell_m", "north_mps", "east_mps"])
# per vehicle rule bases (B, R, ...) and the Q-learning candidates' consequent scales
RuleArrays = namedtuple("RuleArrays", ["centres", "widths", "consequents", "scales"])
# the drawn random numbers, one row per stream (``planner.simulator``), and each vehicle's stream
Draws = namedtuple("Draws", ["streams", "noise", "uniform", "gust_noise", "explore", "nav_noise", "echo",
                             "uncertainty"])
# the batch's per-vehicle state rows
BatchState = namedtuple("BatchState", ["vehicle", "loop", "track", "points", "point_meta", "q_learning",
                                       "nav"])
# the batch's evidential grids: m(O), m(E), last ping id per cell, dirty tiles
BatchGrid = namedtuple("BatchGrid", ["occupied", "empty", "stamp", "dirty"])
# what the loop records: history (B, T+1, N_HISTORY), pings (B, P, N_PING), and whether to record pings
Records = namedtuple("Records", ["history", "pings", "record_pings"])
RouteArrays = namedtuple("RouteArrays", ["waypoints", "start"])
# constants of a call, worked out once: the speed an end of a wall is rounded at, how often (steps)
# and how far ahead a detour is planned, how near a point must come to the straight run to plan one
StepConstants = namedtuple("StepConstants", ["rounding_speed_mps", "detour_every_steps", "detour_reach_m",
                                             "detour_near_m"])

# --- one vehicle's rows inside the kernel (borrowed views: ``planner.jit.borrowed``) ----------------
# ``vs``, ``prev``: the vehicle row now and before the step (the truth for the simulator's moves and the
# sonar's ray cast; the navigation estimate's rows in the planner's view of the vehicle), ``nav``: the
# navigation row
VehicleRows = namedtuple("VehicleRows", ["vs", "prev", "loop", "track", "points", "point_meta", "q_learning",
                                         "nav"])
GridRows = namedtuple("GridRows", ["occupied", "empty", "stamp", "dirty"])
# its draws for the steps of this call, its rule base, its records
VehicleDraws = namedtuple("VehicleDraws", ["noise", "uniform", "gust_noise", "explore", "nav_noise", "echo",
                                           "uncertainty"])
VehicleRecords = namedtuple("VehicleRecords", ["history", "pings", "record_pings"])
# the step's scratch, in small bundles so that a phase takes only what it uses (numba counts references
# of every array of a bundle handed on, even of borrowed ones: a null check each)
# the usable points of the step: north, east, distance from the vehicle (the first ``n_use``)
UsablePoints = namedtuple("UsablePoints", ["north_m", "east_m", "distance_m"])
# the wall fit's: the estimate row (``planner.perception.W_*``), line members, the line ahead, and the
# anchor search's distances and scores
WallScratch = namedtuple("WallScratch", ["wall", "fit_member", "ahead_line", "front_dist", "score"])
# the planner's sectors round the bow: nearest obstacle distance, its north and east; the field rows
SectorScratch = namedtuple("SectorScratch", ["distance_m", "north_m", "east_m", "field"])
# the fuzzy decider's inputs, normalised firing, and the Q-learning candidates chosen per rule
RuleScratch = namedtuple("RuleScratch", ["inputs", "firing", "choice"])
# the pings': the beam's ray offsets, directions and hits, the grid update's ray table
# (``occupancy_grid.ray_starts``) and its cell and mass buffers
PingScratch = namedtuple("PingScratch", ["ray_offsets", "ray_hits", "ray_dirs", "ray_starts", "masses",
                                         "cells"])
# the collision guard's rollout state and samples; the detour search's cells and heap
GuardScratch = namedtuple("GuardScratch", ["state", "samples"])
DetourScratch = namedtuple("DetourScratch", ["blocked", "cost", "parent", "heap_key", "heap_item"])
# all of them, and the point buffer's marks (1: the grid still confirms the point)
Scratch = namedtuple("Scratch", ["points", "grid_ok", "wall", "sectors", "rules", "ping", "guard", "detour"])

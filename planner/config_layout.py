"""Index layout of the flat parameter vector ``cfg`` that the compiled closed loop reads.

numba kernels take one ``float64`` vector instead of dozens of scalars; these module constants name
its slots (they are compile-time constants inside the kernels). ``planner.simulator.pack_config``
is the only writer.
"""

__all__ = ["N_CONFIG"]

# vehicle
C_MAX_SPEED, C_MAX_YAW_RATE, C_SPEED_TAU, C_YAW_TAU, C_HEADING_GAIN, C_CRUISE, C_SAFETY = range(7)
# sonar
C_SONAR_RANGE, C_HALF_BEAM, C_HEAD_STEP, C_HALF_SECTOR, C_FULL_CIRCLE, C_RANGE_NOISE = range(7, 13)
C_DROPOUT, C_RAYS, C_PING_PERIOD, C_TOLERANCE, C_BEAM_WIDTH = range(13, 18)
# grid and perception
C_GRID_N0, C_GRID_E0, C_CELL, C_MAX_OCC, C_DISCOUNT, C_OCC_BELIEF = range(18, 24)
C_MAX_AGE, C_K_TANGENT, C_FIT_WINDOW, C_EXPLAINED = range(24, 28)
# task
C_TASK, C_SIDE, C_WALL_DISTANCE, C_FOLLOW_DISTANCE, C_GOAL_TOL, C_TARGET_END, C_TARGET_RADIUS = range(28, 35)
C_GOAL_CAPTURE, C_WAYPOINT_ACCEPT = range(35, 37)
# planner
C_KIND, C_FIRING, C_TYPE2_SPREAD, C_SENSE_RANGE, C_GOAL_SCALE = range(37, 42)
C_K_REP, C_K_ATT, C_D_MAX, C_LAMBDA, C_GAMMA_GOAL, C_GAMMA_TARGET, C_XI, C_ATT_FORM = range(42, 50)
C_LOOKAHEAD, C_LOS_SIGMA, C_LOS_LIMIT, C_RANGE_GAIN = range(50, 54)
# tracker
C_TRK_Q, C_TRK_R, C_TRK_TIMEOUT, C_TRK_REF_RADIUS, C_TRK_GATE = range(54, 59)
# simulation
C_DT, C_GUST_A, C_GUST_B = range(59, 62)
C_WALL_MEMORY, C_WALL_SWITCH_PENALTY, C_WALL_SEARCH_S = range(62, 65)
# fuzzy Q-learning
C_QL_ENABLED, C_QL_GAMMA, C_QL_STEP, C_QL_EPSILON = range(65, 69)
C_TARGET_SEARCH_S, C_START_YAW = range(69, 71)
# the collision guard's clearance (m); 0: no guard
C_GUARD_CLEARANCE = 71
# detours round obstacles seen across a route's leg: the search window's half side (m); 0: none
C_DETOUR_HALF = 72
# following a target, the sonar sweeps the bow and the tracked target only: 1, else 0
C_SCAN_TARGET = 73
# navigation (planner.navigation): model (0 ideal, 1 dead reckoning), DVL noise (m/s), the DVL dropout
# draw's threshold (a standard normal below it: no bottom lock), water-track noise (m/s), AHRS noise
# (rad), the current filter's time constant (s), position fixes' period (s, 0: none) and noise (m)
C_NAV_MODEL, C_NAV_DVL, C_NAV_DROPOUT_Z, C_NAV_WATER, C_NAV_AHRS, C_NAV_CUR_TAU = range(74, 80)
C_NAV_FIX_PERIOD, C_NAV_FIX_NOISE = range(80, 82)
# the sonar's echoes (planner.echo_model): model (0 labelled, 1 unlabelled), figure of merit (dB),
# absorption (dB/m), target strengths of walls, obstacles and the target (dB), clutter per ping and
# its mean excess (dB), surface multipath per wall echo and its loss (dB), the sonar's depth (m)
C_ECHO_MODEL, C_ECHO_FOM, C_ECHO_ABSORB, C_ECHO_TS_WALL, C_ECHO_TS_OBSTACLE, C_ECHO_TS_TARGET = range(82, 88)
C_ECHO_CLUTTER, C_ECHO_CLUTTER_DB, C_ECHO_MULTIPATH, C_ECHO_MP_LOSS, C_ECHO_DEPTH = range(88, 93)
# unlabelled echoes: the widest burst of contacts that can be the target (m)
C_TRK_MAX_EXTENT = 93
# navigation: how far from the vehicle its DVL's beams meet the bottom (m; 0: never near a wall), the
# DVL dropout draw's threshold when a wall is nearer than that
C_NAV_DVL_REACH, C_NAV_DROPOUT_NEAR_Z = 94, 95
# unlabelled echoes: how far a ping without an echo reads the water as free (m; echo_model.free_reach_m)
C_ECHO_FREE_REACH = 96
# the fuzzy rules: eq 12's consequent form (planner.fuzzy.CONSEQUENT_FORMS), the ninth input (SPEED_INPUTS)
C_CONSEQUENT_FORM, C_SPEED_INPUT = 97, 98
# wall following: 1 when every planner's carrot takes the ILOS integral (LosParams.every_planner_on_wall)
C_WALL_INTEGRAL = 99
# the target's uncertainty: 1 for eqs 7-8 as printed (TrackerParams.uncertainty_form), their X's sigma (m)
C_UNCERTAINTY_FORM, C_UNCERTAINTY_SIGMA = 100, 101
# 1 when an obstacle's echo is put on the edge of the beam towards which the range falls, 0 on the
# beam's axis (PlannerConfig.echo_bearing; planner.echoes.echo_point)
C_ECHO_BEARING = 102
# wall following: 1 when the wall ahead at a corner, the next wall to follow, repels as an obstacle
# does (PlannerConfig.wall_ahead_repels; planner.local_planner.sector_obstacles), 0 when it is left
# to the corner carrot's arc while that is flown and clear
C_WALL_AHEAD_REPELS = 103
# wall following: 1 when what lies abaft the beam further off than the standoff repels as the rest
# does (PlannerConfig.astern_repels; planner.local_planner.sector_obstacles), 0 when it is left out
C_ASTERN_REPELS = 104
N_CONFIG = 105

KIND_FUZZY, KIND_APF, KIND_LOS, KIND_CARROT = 0, 1, 2, 3
TASK_WAYPOINTS, TASK_WALL, TASK_TARGET = 0, 1, 2

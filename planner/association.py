"""Find the target among unlabelled echoes: classify, gather, gate, associate, confirm, promote.

With unlabelled echoes (``planner.echo_model``) nothing says which return is the target's. Each echo
is classified before the ping enters the evidential grid (``classify_echo``):

1. a contact of the followed track: the track is held and the echo's centre (the near side of a
   disc of the target's radius, as with labelled echoes) lies within the track's contact gate about
   its prediction (``_contact_gate_m``: the 99 % gate of the prediction's and one contact's spread,
   and the target's radius). It joins the followed track's burst and gives the grid no occupied
   evidence (a moving target must not become a wall);
2. a dynamic candidate: the grid believes no static object in its cell or the 8 round it. That is
   free water, or water never seen: a target receding from the vehicle moves in its own acoustic
   shadow, which no ping has seen, so "believed free" alone would never find it. Evidence written by
   the pings of the burst being gathered does not count (a burst's own echoes would make every next
   one static). Walls and moored obstacles are candidates only where first seen; their next pass
   finds them mapped;
3. static: an obstacle point once the grid believes its cell occupied (``planner.perception``).

Candidates' echoes still give the grid its occupied evidence (a first-seen wall must be mapped) and
become obstacle points where it then believes them occupied (a crossing boat is avoided).

Consecutive contacts of one class within ``JOIN_M`` of the last form a burst: one beam's pass over
one object (``planner.target_tracker``). A burst is refused as a target if it has fewer than
``MIN_BURST_CONTACTS`` contacts (single clutter echoes), spans more than ``cfg[C_TRK_MAX_EXTENT]``
(two target diameters and a margin: a wall's run of echoes), or its echoes' ranges spread more than
the target's radius and twice the grid's range tolerance (a disc echoes from its near side; a wall
seen obliquely runs away from the sonar along the sweep). A kept burst is one measurement: its
centroid, moved on from its mean time, and its mean target strength read off the echoes.

Association is nearest neighbour (each burst is one measurement and arrives alone: global nearest
neighbour and nearest neighbour coincide) with a chi-square gate on the Mahalanobis distance of the
centroid to each track's prediction, position (2 dof) and, once the track has one, target strength
(1 dof more): ``d^2 <= CHI2_GATE_2`` or ``CHI2_GATE_3`` (99 %). A followed-track burst must pass the
same gate; one that fails goes to the candidates. An unassociated burst starts a tentative
candidate track (a free slot, else the one silent longest), if it lies within
``START_RANGE_FRACTION`` of the sonar's range: as the vehicle advances, a wall comes into view at the
edge of the range pass after pass, and its first-seen pieces would march along with the vehicle like
a moving object. Rules:

- confirm: ``CONFIRM_HITS`` bursts, a measured velocity (``target_tracker.velocity_known``), a
  speed of at least ``MIN_TARGET_SPEED_MPS``, and the grid reading free water where the track's
  first burst put the object, now ``VACATE_M`` away (``T_VACATED``): a moving object leaves water
  behind it, while a
  wall seen anew at the edge of the sonar's range, burst after burst as the vehicle advances, looks
  like an object moving with the vehicle but leaves wall. A track as slow after as many bursts, or
  never seen to vacate a cell in ``STATIC_AFTER_HITS``, is a static object and is dropped;
- promote: with no followed track, the confirmed candidate nearest the vehicle becomes the followed
  track; with a lost one, the nearest to its estimate within its gate, position and strength (the
  lost track's prediction has grown; what the target's echoes say of it has not);
- drop: a candidate silent for the tracker's timeout is dropped; the followed track is lost after
  it, as with labelled echoes, and re-acquired by a burst within its grown gate or by promotion.

What each burst came from (the simulator's truth) rides along only for the metrics
(``target_track_switches``): the planner never reads it.
"""

from __future__ import annotations

import math

from planner import config_layout as L
from planner import target_tracker as T
from planner.echo_model import RAYLEIGH_STD_DB
from planner.jit import jit
from planner.occupancy_grid import believed_occupied, cell_of
from planner.tasks import TARGET_BAND_BELOW_M

__all__ = [
    "ECHO_NONE",
    "nearest_open_candidate",
    "ECHO_FOLLOWED",
    "ECHO_CANDIDATE",
    "ECHO_STATIC",
    "ECHO_CANDIDATE_NEAR",
    "may_be_target",
    "B_SUM_N",
    "B_K",
    "B_EXTENT",
    "JOIN_M",
    "MIN_BURST_CONTACTS",
    "CONFIRM_HITS",
    "MIN_TARGET_SPEED_MPS",
    "CHI2_GATE_2",
    "CHI2_GATE_3",
    "classify_echo",
    "add_to_burst",
    "joins_burst",
    "end_followed_burst",
    "end_candidate_burst",
    "drop_silent_candidates",
    "behind_static",
    "candidate",
    "static_near",
    "strength_d2",
]

# ECHO_CANDIDATE_NEAR: a candidate within a candidate track's gate (a candidate, which the grid's
# stale trail of the object in front of it must not hide: ``behind_static``)
ECHO_NONE, ECHO_FOLLOWED, ECHO_CANDIDATE, ECHO_STATIC, ECHO_CANDIDATE_NEAR = 0, 1, 2, 3, 4
# a burst being gathered: sums of north, east, time and target strength, contacts, of them the
# target's by the truth, the first and the last contact, the widest span from the first, and the
# id of its first ping
B_SUM_N, B_SUM_E, B_SUM_T, B_SUM_TS, B_K, B_TRUE = range(6)
B_FIRST_N, B_FIRST_E, B_LAST_N, B_LAST_E, B_EXTENT, B_PING0 = range(6, 12)
B_RANGE_MIN, B_RANGE_MAX = 12, 13  # the nearest and farthest echo's range (m)
JOIN_M = 2.0  # a contact further than this from the last is another object (grid cells are ~1 m)
MIN_BURST_CONTACTS = 2
CONFIRM_HITS = 3
MIN_TARGET_SPEED_MPS = 0.2
START_RANGE_FRACTION = 0.8  # no track is started beyond this share of the sonar's range
VACATE_M = 2.0  # an object this far from where it was first seen has left that cell
STATIC_AFTER_HITS = 8  # never seen to vacate a cell in this many bursts: a static object
CHI2_GATE_1 = 6.6349  # chi-square 99 % quantiles, 1, 2 and 3 degrees of freedom
CHI2_GATE_2 = 9.2103
CHI2_GATE_3 = 11.3449
# the change of velocity a followed object may make between two fixes and stay followed (m/s): a
# diver or a small AUV stops, starts or turns within it. (Under dead reckoning the widened gate
# took a boat crossing 3.5 m ahead of the target on 1 of 6 seeds: docs/sonar_returns.md.)
MANOEUVRE_MPS = 1.0


@jit
def candidate(trk, k):
    """The ``k``-th candidate track's slot of the tracker row (a view, ``T_*`` layout)."""
    start = T.CANDIDATES + k * T.TRACK_SLOT
    return trk[start : start + T.TRACK_SLOT]


@jit
def static_near(grid, cfg, north_m, east_m, before_ping, reach):
    """True if the cell of a point or one within ``reach`` cells of it is believed occupied by
    evidence older than ping ``before_ping`` (a cell's stamp is the last ping that wrote it)."""
    occ, emp, stamp = grid.occupied, grid.empty, grid.stamp
    n_i, n_j = occ.shape
    i, j = cell_of(cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL], n_i, n_j, north_m, east_m)
    if i < 0:
        return False
    threshold = cfg[L.C_OCC_BELIEF]
    for a in range(max(i - reach, 0), min(i + reach + 1, n_i)):
        for b in range(max(j - reach, 0), min(j + reach + 1, n_j)):
            if stamp[a, b] < before_ping and believed_occupied(occ[a, b], emp[a, b], threshold):
                return True
    return False


@jit
def behind_static(grid, cfg, s_n, s_e, axis_n, axis_e, range_m):
    """Whether the beam from ``(s_n, s_e)`` along ``(axis_n, axis_e)`` crosses a cell believed
    occupied short of ``range_m`` (a cell and a half short of it: the echo's own cell and its
    neighbour are its business). An echo from behind a wall the grid has mapped came round it (a
    multipath ghost) or runs along it (a beam grazing the wall passes the cells the nearest echoes
    of earlier beams put in front of it): either way no candidate for the target."""
    occ, emp = grid.occupied, grid.empty
    cell = cfg[L.C_CELL]
    threshold = cfg[L.C_OCC_BELIEF]
    n_steps = int((range_m - 1.5 * cell) / cell)
    for k in range(1, n_steps + 1):
        d = k * cell
        i, j = cell_of(cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cell, occ.shape[0], occ.shape[1],
                       s_n + d * axis_n, s_e + d * axis_e)
        if i >= 0 and believed_occupied(occ[i, j], emp[i, j], threshold):
            return True
    return False


@jit
def _contact_gate_m(cfg, trk):
    """How far a contact's centre may lie from the followed track's prediction: the 99 % gate of
    the prediction's and one contact's spread, and the target's radius (the contacts of one pass
    sweep its width)."""
    r = cfg[L.C_TRK_R]
    return math.sqrt(CHI2_GATE_2 * (max(trk[T.T_PN], trk[T.T_PE]) + r * r)) + cfg[L.C_TARGET_RADIUS]


@jit
def classify_echo(cfg, trk, grid, t_s, ping_id, c_n, c_e, hit_n, hit_e):
    """Which class (``ECHO_*``) an echo at ``(hit_n, hit_e)``, a contact centred at ``(c_n, c_e)``,
    seen at ``t_s`` by ping ``ping_id`` belongs to (module docstring)."""
    if trk[T.T_STATUS] == T.STATUS_TRACKING and _predicted_within(cfg, trk, t_s, c_n, c_e):
        return ECHO_FOLLOWED
    cb = trk[T.CANDIDATE_BURST : T.CANDIDATE_BURST + T.N_BURST]
    before = cb[B_PING0] if cb[B_K] > 0.0 else float(ping_id)
    # a track is started only clear of static cells round it; one held goes on in cells of its own
    # trail (a target moves about a cell between two passes of the beam)
    near = _near_candidate(cfg, trk, t_s, c_n, c_e)
    if static_near(grid, cfg, hit_n, hit_e, before, 0 if near else 1):
        return ECHO_STATIC
    return ECHO_CANDIDATE_NEAR if near else ECHO_CANDIDATE


@jit
def _predicted_within(cfg, track, t_s, c_n, c_e):
    """Whether a contact centred at ``(c_n, c_e)`` at ``t_s`` lies within ``track``'s contact gate
    about its prediction, widened for a manoeuvre since its last fix, or about the last fix: the
    object may have stopped since (``end_followed_burst``'s hypotheses)."""
    dt = t_s - track[T.T_TIME]
    d_n = c_n - (track[T.T_N] + track[T.T_VN] * dt)
    d_e = c_e - (track[T.T_E] + track[T.T_VE] * dt)
    gate = _contact_gate_m(cfg, track)
    reach = gate + _manoeuvre_allowance_m(track, t_s)
    if d_n * d_n + d_e * d_e <= reach * reach:
        return True
    f_n = c_n - track[T.T_FIX_N]
    f_e = c_e - track[T.T_FIX_E]
    return track[T.T_HITS] > 0.0 and f_n * f_n + f_e * f_e <= gate * gate


@jit
def _manoeuvre_allowance_m(track, t_s):
    """How much further than its gate a contact may lie from a track's prediction at ``t_s``:
    ``MANOEUVRE_MPS`` times the time since its last fix (it may have moved off, turned or sped
    up); none for a track without fixes."""
    if track[T.T_HITS] == 0.0:
        return 0.0
    return MANOEUVRE_MPS * max(t_s - track[T.T_LAST], 0.0)


@jit
def _near_candidate(cfg, trk, t_s, c_n, c_e, moving_only=False):
    """Whether a contact lies within the contact gate of a candidate track (with ``moving_only``, of
    one not measured still: a wall or a moored obstacle seen anew)."""
    for c in range(T.N_CANDIDATES):
        track = candidate(trk, c)
        if track[T.T_STATUS] != T.STATUS_TRACKING:
            continue
        if moving_only and T.velocity_known(track) and (
                math.hypot(track[T.T_VN], track[T.T_VE]) < MIN_TARGET_SPEED_MPS):
            continue
        if _predicted_within(cfg, track, t_s, c_n, c_e):
            return True
    return False


@jit
def may_be_target(cfg, trk, t_s, echo_class, c_n, c_e, range_m):
    """Whether an echo of class ``echo_class``, a contact centred at ``(c_n, c_e)`` at ``t_s``, may
    be the target's: a candidate's, or one classed static within the gate of a candidate track not
    measured still (a target's own trail, marked occupied by its echoes before a track took them,
    looks static; a bank seen anew starts a candidate too, still, and its echoes stay points), seen
    ``range_m`` off, no nearer than the near side of a target at the inner edge of the band round
    the follow distance (the far side of one there echoes from as near).
    Such an echo is no obstacle point: the collision guard and the planner's field would steer the
    vehicle off the target it is to close on, and its trail lies where the vehicle follows."""
    if range_m < cfg[L.C_FOLLOW_DISTANCE] - TARGET_BAND_BELOW_M - 2.0 * cfg[L.C_TARGET_RADIUS]:
        return False  # nearer than a target's near side at the band's inner edge: an obstacle
    if echo_class == ECHO_CANDIDATE or echo_class == ECHO_CANDIDATE_NEAR:
        return True
    # a candidate measured still is a wall or a moored obstacle seen anew: its echoes are points
    return echo_class == ECHO_STATIC and _near_candidate(cfg, trk, t_s, c_n, c_e, True)


@jit
def joins_burst(acc, c_n, c_e):
    """Whether a contact at ``(c_n, c_e)`` continues the burst ``acc`` (or starts it)."""
    if acc[B_K] == 0.0:
        return True
    return math.hypot(c_n - acc[B_LAST_N], c_e - acc[B_LAST_E]) <= JOIN_M


@jit
def add_to_burst(acc, t_s, c_n, c_e, strength_db, from_target, ping_id, range_m):
    """Add a contact centred at ``(c_n, c_e)``, its echo at ``range_m``, seen at ``t_s`` by ping
    ``ping_id`` to burst ``acc``."""
    if acc[B_K] == 0.0:
        acc[B_FIRST_N] = c_n
        acc[B_FIRST_E] = c_e
        acc[B_EXTENT] = 0.0
        acc[B_PING0] = ping_id
        acc[B_RANGE_MIN] = range_m
        acc[B_RANGE_MAX] = range_m
    else:
        acc[B_EXTENT] = max(acc[B_EXTENT], math.hypot(c_n - acc[B_FIRST_N], c_e - acc[B_FIRST_E]))
        acc[B_RANGE_MIN] = min(acc[B_RANGE_MIN], range_m)
        acc[B_RANGE_MAX] = max(acc[B_RANGE_MAX], range_m)
    acc[B_SUM_N] += c_n
    acc[B_SUM_E] += c_e
    acc[B_SUM_T] += t_s
    acc[B_SUM_TS] += strength_db
    acc[B_K] += 1.0
    acc[B_TRUE] += 1.0 if from_target else 0.0
    acc[B_LAST_N] = c_n
    acc[B_LAST_E] = c_e


@jit
def _take_burst(cfg, acc):
    """The burst's measurement and clear it: ``(kept, k, north, east, mean time, mean strength,
    source)``; not kept if too few contacts, too wide to be the target, or too deep: the echoes of
    a disc come from its near side, within its radius and the range's tolerance of each other in
    range, while a wall seen obliquely runs away from the sonar along the sweep."""
    k = acc[B_K]
    depth_m = acc[B_RANGE_MAX] - acc[B_RANGE_MIN]
    kept = (k >= MIN_BURST_CONTACTS and acc[B_EXTENT] <= cfg[L.C_TRK_MAX_EXTENT]
            and depth_m <= cfg[L.C_TARGET_RADIUS] + 2.0 * cfg[L.C_TOLERANCE])
    inv = 1.0 / max(k, 1.0)
    z_n, z_e, t_mean, ts = acc[B_SUM_N] * inv, acc[B_SUM_E] * inv, acc[B_SUM_T] * inv, acc[B_SUM_TS] * inv
    source = T.SOURCE_TARGET if acc[B_TRUE] >= 0.5 * k else T.SOURCE_OTHER
    for m in range(T.N_BURST):
        acc[m] = 0.0
    return kept, k, z_n, z_e, t_mean, ts, source


@jit
def strength_d2(track, strength_db, k):
    """The squared normalised difference of a burst's mean strength (``k`` contacts) from a track's
    (0 while the track has none)."""
    n = track[T.T_STRENGTH_K]
    if n == 0.0:
        return 0.0
    var = RAYLEIGH_STD_DB * RAYLEIGH_STD_DB * (1.0 / k + 1.0 / n)
    diff = strength_db - track[T.T_STRENGTH]
    return diff * diff / var


@jit
def _position_d2(track, z_n, z_e, r2):
    """The squared Mahalanobis distance of a measurement from the track's prediction (its axes are
    independent: ``planner.target_tracker``)."""
    d_n = z_n - track[T.T_N]
    d_e = z_e - track[T.T_E]
    return d_n * d_n / (track[T.T_PN] + r2) + d_e * d_e / (track[T.T_PE] + r2)


@jit
def _vacated(cfg, grid, north_m, east_m):
    """Whether the grid reads the cell of ``(north_m, east_m)`` as water: seen through by a ping,
    and not believed occupied."""
    occ, emp = grid.occupied, grid.empty
    i, j = cell_of(cfg[L.C_GRID_N0], cfg[L.C_GRID_E0], cfg[L.C_CELL], occ.shape[0], occ.shape[1], north_m,
                   east_m)
    return i >= 0 and emp[i, j] > 0.0 and not believed_occupied(occ[i, j], emp[i, j], cfg[L.C_OCC_BELIEF])


@jit
def _left_water_at(cfg, grid, was_n, was_e, z_n, z_e):
    """Whether an object now at ``(z_n, z_e)`` was at ``(was_n, was_e)``, ``VACATE_M`` or more away,
    and the grid now reads water there."""
    return math.hypot(z_n - was_n, z_e - was_e) >= VACATE_M and _vacated(cfg, grid, was_n, was_e)


@jit
def _fuse(cfg, grid, track, t_s, z_n, z_e, k, strength_db, source):
    """Fuse a kept burst into ``track`` (predicted to ``t_s``): the Kalman update, the strength's
    running mean, the count, the source, and whether the grid now reads free water where the first
    burst or the last fix put the object, the object ``VACATE_M`` or more from there."""
    if track[T.T_HITS] == 0.0:
        track[T.T_START_N] = z_n
        track[T.T_START_E] = z_e
    elif track[T.T_VACATED] == 0.0 and (
        _left_water_at(cfg, grid, track[T.T_START_N], track[T.T_START_E], z_n, z_e)
        or _left_water_at(cfg, grid, track[T.T_FIX_N], track[T.T_FIX_E], z_n, z_e)
    ):
        track[T.T_VACATED] = 1.0
    r_m = cfg[L.C_TRK_R] / math.sqrt(k)
    T.update_track(track, t_s, z_n, z_e, r_m, cfg[L.C_TRK_Q], math.inf)
    n = track[T.T_STRENGTH_K]
    track[T.T_STRENGTH] = (track[T.T_STRENGTH] * n + strength_db * k) / (n + k)
    track[T.T_STRENGTH_K] = n + k
    track[T.T_HITS] += 1.0
    track[T.T_SOURCE] = source
    track[T.T_FIX_N] = track[T.T_N]
    track[T.T_FIX_E] = track[T.T_E]


@jit
def end_followed_burst(cfg, trk, grid, t_s, v_n, v_e):
    """Fuse the followed track's burst gathered so far at ``t_s``; one that fails the gate or the
    strength test is handed to the candidates (the vehicle at ``(v_n, v_e)``). Returns True if
    fused."""
    acc = trk[T.FOLLOWED_BURST : T.FOLLOWED_BURST + T.N_BURST]
    if acc[B_K] == 0.0:
        return False
    kept, k, z_n, z_e, t_mean, ts, source = _take_burst(cfg, acc)
    if not kept or trk[T.T_STATUS] != T.STATUS_TRACKING:
        return False
    last_n, last_e = trk[T.T_FIX_N], trk[T.T_FIX_E]
    T.predict_track(trk, t_s, cfg[L.C_TRK_Q])
    r2 = cfg[L.C_TRK_R] * cfg[L.C_TRK_R] / k
    gate = CHI2_GATE_3 if trk[T.T_STRENGTH_K] > 0.0 else CHI2_GATE_2
    moved_n = z_n + trk[T.T_VN] * (t_s - t_mean)
    moved_e = z_e + trk[T.T_VE] * (t_s - t_mean)
    strength = strength_d2(trk, ts, k)
    if _position_d2(trk, moved_n, moved_e, r2) + strength <= gate:
        _fuse(cfg, grid, trk, t_s, moved_n, moved_e, k, ts, source)
        return True
    stopped = _stopped_d2(trk, last_n, last_e, z_n, z_e, r2) + strength <= gate
    allowance = _manoeuvre_allowance_m(trk, t_s)
    reach_m = math.sqrt(gate * (max(trk[T.T_PN], trk[T.T_PE]) + r2)) + allowance
    moved_off = allowance > 0.0 and (moved_n - trk[T.T_N]) ** 2 + (moved_e - trk[T.T_E]) ** 2 <= reach_m**2
    if stopped or (moved_off and strength <= CHI2_GATE_1):
        # it stopped since its last fix (a diver, a boat at a buoy), or moved off, turned or sped
        # up: the prediction missed it. The track restarts from the last fix (stopped) or its
        # prediction, its velocity unknown again, and takes the burst
        if stopped:
            trk[T.T_N], trk[T.T_E], trk[T.T_VN], trk[T.T_VE] = last_n, last_e, 0.0, 0.0
        v2 = T.INITIAL_SPEED_STD_MPS * T.INITIAL_SPEED_STD_MPS
        trk[T.T_VVN] = max(trk[T.T_VVN], v2)
        trk[T.T_VVE] = max(trk[T.T_VVE], v2)
        trk[T.T_PNV] = 0.0
        trk[T.T_PEV] = 0.0
        _fuse(cfg, grid, trk, t_s, z_n if stopped else moved_n, z_e if stopped else moved_e, k, ts, source)
        return True
    _associate(cfg, grid, trk, t_s, moved_n, moved_e, k, ts, source, v_n, v_e)
    return False


@jit
def _stopped_d2(track, last_n, last_e, z_n, z_e, r2):
    """The squared Mahalanobis distance of a measurement from ``(last_n, last_e)`` under a track's
    predicted spread: had the object stopped there, where it would be."""
    d_n = z_n - last_n
    d_e = z_e - last_e
    return d_n * d_n / (track[T.T_PN] + r2) + d_e * d_e / (track[T.T_PE] + r2)


@jit
def end_candidate_burst(cfg, trk, grid, v_n, v_e):
    """Associate the candidates' burst gathered so far with a candidate track,
    start a track if none takes it, then confirm, drop a static one, and promote (the vehicle at
    ``(v_n, v_e)``)."""
    acc = trk[T.CANDIDATE_BURST : T.CANDIDATE_BURST + T.N_BURST]
    if acc[B_K] == 0.0:
        return
    kept, k, z_n, z_e, t_mean, ts, source = _take_burst(cfg, acc)
    if kept:  # at the burst's mean time: the candidates are predicted there
        _associate(cfg, grid, trk, t_mean, z_n, z_e, k, ts, source, v_n, v_e)
    _promote(cfg, trk, v_n, v_e)


@jit
def _associate(cfg, grid, trk, t_s, z_n, z_e, k, ts, source, v_n, v_e):
    """Nearest-neighbour association of a kept burst's measurement at ``t_s`` (module docstring)."""
    r2 = cfg[L.C_TRK_R] * cfg[L.C_TRK_R] / k
    q = cfg[L.C_TRK_Q]
    best = -1
    best_d2 = math.inf
    new_slot = 0  # a free slot, else the candidate silent longest
    new_key = math.inf
    for c in range(T.N_CANDIDATES):
        track = candidate(trk, c)
        if track[T.T_STATUS] != T.STATUS_TRACKING:
            if new_key > -math.inf:
                new_slot, new_key = c, -math.inf
            continue
        if track[T.T_LAST] < new_key:
            new_slot, new_key = c, track[T.T_LAST]
        T.predict_track(track, t_s, q)
        d2 = _position_d2(track, z_n, z_e, r2) + strength_d2(track, ts, k)
        if d2 <= (CHI2_GATE_3 if track[T.T_STRENGTH_K] > 0.0 else CHI2_GATE_2) and d2 < best_d2:
            best, best_d2 = c, d2
    if best >= 0:
        _fuse(cfg, grid, candidate(trk, best), t_s, z_n, z_e, k, ts, source)
        _confirm_or_drop(candidate(trk, best))
        return
    if math.hypot(z_n - v_n, z_e - v_e) > START_RANGE_FRACTION * cfg[L.C_SONAR_RANGE]:
        return  # a wall first seen at the edge of the range, pass after pass, would march along
    track = candidate(trk, new_slot)
    for m in range(T.TRACK_SLOT):
        track[m] = 0.0
    _fuse(cfg, grid, track, t_s, z_n, z_e, k, ts, source)  # a new track: update_track starts it


@jit
def _moving(track):
    """``(confirmed moving, confirmed static)`` of a candidate track."""
    if track[T.T_HITS] < CONFIRM_HITS or not T.velocity_known(track):
        return False, False
    fast = math.hypot(track[T.T_VN], track[T.T_VE]) >= MIN_TARGET_SPEED_MPS
    if not fast:
        return False, True
    if track[T.T_VACATED] < 1.0:  # not yet seen to leave where it was: perhaps a wall seen anew
        return False, track[T.T_HITS] >= STATIC_AFTER_HITS
    return True, False


@jit
def _confirm_or_drop(track):
    """Drop a candidate confirmed static (a wall or a moored obstacle on first sight)."""
    moving, static = _moving(track)
    if static:
        track[T.T_STATUS] = T.STATUS_NONE


@jit
def _promote(cfg, trk, v_n, v_e):
    """With no followed track, the confirmed moving candidate nearest the vehicle becomes the
    followed track; with a lost one, the nearest to its estimate that passes its gate (position and
    strength: the lost track's prediction has grown, its strength has not)."""
    status = trk[T.T_STATUS]
    if status == T.STATUS_TRACKING:
        return
    lost = status == T.STATUS_LOST
    ref_n, ref_e = (trk[T.T_N], trk[T.T_E]) if lost else (v_n, v_e)
    r2 = cfg[L.C_TRK_R] * cfg[L.C_TRK_R]
    best = -1
    best_d = math.inf
    for c in range(T.N_CANDIDATES):
        track = candidate(trk, c)
        if track[T.T_STATUS] != T.STATUS_TRACKING or not _moving(track)[0]:
            continue
        if lost:
            d2 = _position_d2(trk, track[T.T_N], track[T.T_E], r2 + track[T.T_PN])
            d2 += strength_d2(trk, track[T.T_STRENGTH], track[T.T_STRENGTH_K])
            if d2 > (CHI2_GATE_3 if trk[T.T_STRENGTH_K] > 0.0 else CHI2_GATE_2):
                continue
        d = math.hypot(track[T.T_N] - ref_n, track[T.T_E] - ref_e)
        if d < best_d:
            best, best_d = c, d
    if best < 0:
        return
    track = candidate(trk, best)
    first = trk[T.T_FIRST] if status != T.STATUS_NONE else track[T.T_FIRST]
    losses = trk[T.T_LOSSES]
    for m in range(T.TRACK_SLOT):
        if m < T.T_BURST_N or m > T.T_BURST_K:
            trk[m] = track[m]
        track[m] = 0.0
    trk[T.T_FIRST] = first
    trk[T.T_LOSSES] = losses


@jit
def nearest_open_candidate(trk, pos_n, pos_e):
    """The candidate track nearest ``(pos_n, pos_e)`` that is live and not yet judged (neither
    confirmed moving nor static: one the sonar must see again to decide), or -1."""
    best = -1
    best_d = math.inf
    for c in range(T.N_CANDIDATES):
        track = candidate(trk, c)
        if track[T.T_STATUS] != T.STATUS_TRACKING:
            continue
        moving, static = _moving(track)
        if moving or static:
            continue
        d = math.hypot(track[T.T_N] - pos_n, track[T.T_E] - pos_e)
        if d < best_d:
            best, best_d = c, d
    return best


@jit
def drop_silent_candidates(trk, t_s, timeout_s):
    """Drop candidate tracks without a burst for ``timeout_s`` by ``t_s``."""
    for c in range(T.N_CANDIDATES):
        track = candidate(trk, c)
        if track[T.T_STATUS] == T.STATUS_TRACKING and t_s - track[T.T_LAST] > timeout_s:
            track[T.T_STATUS] = T.STATUS_NONE

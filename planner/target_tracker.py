"""Target tracking from sonar contacts: constant-velocity Kalman filter + uncertainty radius (eqs 7-8).

The filter is two independent 1-D constant-velocity filters (north, east): with isotropic process and
measurement noise and a diagonal start the 4 x 4 covariance stays block diagonal, so each axis keeps
``[p_pp, p_pv, p_vv]``. Discrete white-noise-acceleration model with spectral density ``q^2``.

Eqs 7-8 propagate the target's uncertainty radius ``Theta_tr`` with a rate that grows while the
target is unobserved and an uncertainty rate ``Theta_Ur``. We read them as: the radius is two
standard deviations of the filter's position estimate (it grows by the filter's prediction, the
``M_1`` / ``M_2`` terms, and shrinks on contact), and ``Theta_Ur = r_ref / (r_ref + radius)`` in
(0, 1] weights the target's attraction in eq 9 (1 = well tracked, towards 0 = lost).

A mechanically scanned sonar's beam crosses the target in a burst of pings, each placing the contact
on its own axis: across the burst the contacts sweep the target's width (about 2.3 m for a 1 m
radius at 8.5 m), in the direction the head turns, which alternates from pass to pass. Fused one by
one they read as a cross-range velocity (over 0.5 m/s for a still target), and between passes
(seconds) the estimate ran off along it. So a burst is one measurement (``add_contact``,
``end_contact_burst``): the contacts' centroid, which lies on the bearing of the target's centre,
moved on from the burst's mean time.

Tracker row layout ``(N_TRACK,)``: the followed track (the ``T_*`` indices), then what
``planner.association`` keeps to find it among unlabelled echoes: the bursts being gathered and the
candidate tracks.
"""

from __future__ import annotations

import math

from planner.jit import jit

__all__ = ["N_TRACK", "T_N", "T_E", "T_VN", "T_VE", "T_LAST", "T_STATUS", "T_LOSSES", "T_FIRST",
           "STATUS_NONE", "STATUS_TRACKING", "STATUS_LOST", "predict_track", "update_track",
           "uncertainty_radius", "uncertainty_rate", "check_timeout", "add_contact", "end_contact_burst",
           "BURST_MAX_SWEEP_RAD", "velocity_known", "T_HITS", "T_STRENGTH", "T_STRENGTH_K", "T_SOURCE",
           "T_START_N", "T_START_E", "T_VACATED", "T_FIX_N", "T_FIX_E",
           "TRACK_SLOT", "SOURCE_NONE", "SOURCE_TARGET", "SOURCE_OTHER", "N_BURST", "FOLLOWED_BURST",
           "CANDIDATE_BURST", "CANDIDATES", "N_CANDIDATES", "T_UR_PRINTED", "T_UR_RADIUS", "T_UR_RATE",
           "T_UR_THIRD", "T_UR_FIX", "step_printed_uncertainty"]

T_N, T_E, T_VN, T_VE = 0, 1, 2, 3
T_PN, T_PNV, T_VVN, T_PE, T_PEV, T_VVE = 4, 5, 6, 7, 8, 9
T_LAST, T_STATUS, T_LOSSES, T_FIRST, T_TIME = 10, 11, 12, 13, 14
# the burst of contacts being gathered: sums of north, east and time, and their count
T_BURST_N, T_BURST_E, T_BURST_T, T_BURST_K = 15, 16, 17, 18
# unlabelled echoes (planner.association): bursts fused, the mean target strength read off the
# contacts (dB) and how many contacts it averages, and what the track last followed by the
# simulator's truth (SOURCE_*: the metrics read it, the planner never does)
T_HITS, T_STRENGTH, T_STRENGTH_K, T_SOURCE = 19, 20, 21, 22
# the centroid of the track's first burst, and 1 once the grid read free water there with the object
# gone (a moving object vacates where it was; a wall seen anew at the range's edge does not)
T_START_N, T_START_E, T_VACATED = 23, 24, 25
# the estimate's position just after its last fix (the step's prediction moves T_N, T_E on): where
# the object is if it stopped since (association.end_followed_burst's stopped hypothesis)
T_FIX_N, T_FIX_E = 26, 27
TRACK_SLOT = 28
SOURCE_NONE, SOURCE_TARGET, SOURCE_OTHER = 0.0, 1.0, 2.0
# the tracker's row: the followed track (the T_* above, the planner reads it), then, for unlabelled
# echoes, two bursts being gathered (planner.association.B_*: the followed track's and the
# candidates') and N_CANDIDATES candidate tracks of TRACK_SLOT each
N_BURST = 14
FOLLOWED_BURST = TRACK_SLOT
CANDIDATE_BURST = FOLLOWED_BURST + N_BURST
CANDIDATES = CANDIDATE_BURST + N_BURST
N_CANDIDATES = 4
# after the candidates, eqs 7-8 as printed (``step_printed_uncertainty``): 1 when they give Theta_Ur,
# the state Theta_tr's three components, and the time of the fix they were last reset at
T_UR_PRINTED = CANDIDATES + N_CANDIDATES * TRACK_SLOT
T_UR_RADIUS, T_UR_RATE, T_UR_THIRD, T_UR_FIX = (T_UR_PRINTED + k for k in range(1, 5))
N_TRACK = T_UR_PRINTED + 5
STATUS_NONE, STATUS_TRACKING, STATUS_LOST = 0.0, 1.0, 2.0
INITIAL_SPEED_STD_MPS = 1.0
# a burst over more pings than the head takes to sweep this angle is fused as it stands (a sector
# narrower than the target's width holds the beam on it; the estimate must not wait for the beam to
# leave); no target spans as much, so a pass over one is never split
BURST_MAX_SWEEP_RAD = 0.5 * math.pi


@jit
def _predict_axis(track, i_x, i_v, i_pp, i_pv, i_vv, dt, q2):
    track[i_x] += dt * track[i_v]
    p_pp = track[i_pp]
    p_pv = track[i_pv]
    p_vv = track[i_vv]
    track[i_pp] = p_pp + dt * (2.0 * p_pv + dt * p_vv) + q2 * dt * dt * dt / 3.0
    track[i_pv] = p_pv + dt * p_vv + q2 * dt * dt / 2.0
    track[i_vv] = p_vv + q2 * dt


@jit
def _update_axis(track, i_x, i_v, i_pp, i_pv, i_vv, z, r2):
    p_pp = track[i_pp]
    p_pv = track[i_pv]
    s = p_pp + r2
    k_p = p_pp / s
    k_v = p_pv / s
    innovation = z - track[i_x]
    track[i_x] += k_p * innovation
    track[i_v] += k_v * innovation
    track[i_pp] = (1.0 - k_p) * p_pp
    track[i_pv] = (1.0 - k_p) * p_pv
    track[i_vv] = track[i_vv] - k_v * p_pv


@jit
def predict_track(track, t_s, accel_noise_mps2):
    """Propagate the estimate to time ``t_s`` (no-op before the first contact)."""
    if track[T_STATUS] == STATUS_NONE:
        track[T_TIME] = t_s
        return
    dt = t_s - track[T_TIME]
    if dt <= 0.0:
        return
    q2 = accel_noise_mps2 * accel_noise_mps2
    _predict_axis(track, T_N, T_VN, T_PN, T_PNV, T_VVN, dt, q2)
    _predict_axis(track, T_E, T_VE, T_PE, T_PEV, T_VVE, dt, q2)
    track[T_TIME] = t_s


@jit
def update_track(track, t_s, z_n, z_e, measurement_noise_m, accel_noise_mps2, gate_m):
    """Fuse a contact at ``(z_n, z_e)`` seen at ``t_s``; (re)start the track if none is held.

    Returns True if the contact was accepted (within the gate of a held track, or a new track).
    """
    r2 = measurement_noise_m * measurement_noise_m
    if track[T_STATUS] != STATUS_TRACKING:
        track[T_N] = z_n
        track[T_E] = z_e
        track[T_VN] = 0.0
        track[T_VE] = 0.0
        v2 = INITIAL_SPEED_STD_MPS * INITIAL_SPEED_STD_MPS
        track[T_PN] = r2
        track[T_PNV] = 0.0
        track[T_VVN] = v2
        track[T_PE] = r2
        track[T_PEV] = 0.0
        track[T_VVE] = v2
        track[T_TIME] = t_s
        track[T_LAST] = t_s
        if track[T_STATUS] == STATUS_NONE:
            track[T_FIRST] = t_s
        track[T_STATUS] = STATUS_TRACKING
        return True
    predict_track(track, t_s, accel_noise_mps2)
    d_n = z_n - track[T_N]
    d_e = z_e - track[T_E]
    gate = gate_m + 3.0 * math.sqrt(max(track[T_PN], track[T_PE]))
    if d_n * d_n + d_e * d_e > gate * gate:
        return False
    _update_axis(track, T_N, T_VN, T_PN, T_PNV, T_VVN, z_n, r2)
    _update_axis(track, T_E, T_VE, T_PE, T_PEV, T_VVE, z_e, r2)
    track[T_LAST] = t_s
    return True


@jit
def check_timeout(track, t_s, timeout_s):
    """Mark a held track lost after ``timeout_s`` without contact; counts the loss."""
    if track[T_STATUS] == STATUS_TRACKING and t_s - track[T_LAST] > timeout_s:
        track[T_STATUS] = STATUS_LOST
        track[T_LOSSES] += 1.0
        # the estimate holds where the target was last predicted: a velocity not confirmed for a
        # timeout is no longer worth extrapolating (searching along it runs away from the target)
        track[T_VN] = 0.0
        track[T_VE] = 0.0


@jit
def uncertainty_radius(track):
    """Two standard deviations of the position estimate (eq 7's Theta_tr as we read it)."""
    return 2.0 * math.sqrt(max(track[T_PN], track[T_PE], 0.0))


@jit
def uncertainty_rate(track, reference_radius_m):
    """``Theta_Ur`` in [0, 1]: 0 without a track, ``r_ref / (r_ref + radius)`` with one; the radius
    is the filter's (``uncertainty_radius``) or, with eqs 7-8 as printed, their ``Theta_tr``'s first
    component (``step_printed_uncertainty``)."""
    if track[T_STATUS] == STATUS_NONE:
        return 0.0
    if track[T_UR_PRINTED] > 0.5:
        return reference_radius_m / (reference_radius_m + max(track[T_UR_RADIUS], 0.0))
    return reference_radius_m / (reference_radius_m + uncertainty_radius(track))


@jit
def step_printed_uncertainty(track, x_draw, sigma_m, reference_radius_m):
    """One step of eqs 7-8 as printed: ``Theta_tr(t) = M1 Theta_tr(t-1) + M2 X(t-1) + M3`` with
    ``M1 = [[1, Theta_Ur(t), 0], [0, 1, 0], [0, 0, 1]]``, ``M2 = [0, 1, 1]^T``, ``M3 = [0, 0,
    Theta_Ur]^T`` and ``X = sigma_m x_draw``, ``x_draw ~ N(0, 1)``. We read ``Theta_tr = [radius,
    radius rate, third]``: the radius grows by ``Theta_Ur`` times a rate that walks at random; the
    third component (the rate's walk plus ``Theta_Ur``) weighs in nowhere in eq 9. ``Theta_Ur(t)`` is
    ``r_ref / (r_ref + radius(t-1))`` (the radius is floored at 0 where it is read). The paper says
    nothing of a contact: a fix (a new ``T_LAST``) restarts the state at the filter's radius, with
    no rate. No-op without a track."""
    if track[T_STATUS] == STATUS_NONE:
        return
    if track[T_LAST] != track[T_UR_FIX]:
        track[T_UR_RADIUS] = uncertainty_radius(track)
        track[T_UR_RATE] = 0.0
        track[T_UR_THIRD] = 0.0
        track[T_UR_FIX] = track[T_LAST]
        return
    rate = uncertainty_rate(track, reference_radius_m)
    x = sigma_m * x_draw
    track[T_UR_RADIUS] = track[T_UR_RADIUS] + rate * track[T_UR_RATE]
    track[T_UR_RATE] = track[T_UR_RATE] + x
    track[T_UR_THIRD] = track[T_UR_THIRD] + x + rate


@jit
def add_contact(track, t_s, z_n, z_e):
    """Add a contact at ``(z_n, z_e)`` seen at ``t_s`` to the burst being gathered."""
    track[T_BURST_N] += z_n
    track[T_BURST_E] += z_e
    track[T_BURST_T] += t_s
    track[T_BURST_K] += 1.0


@jit
def end_contact_burst(track, t_s, measurement_noise_m, accel_noise_mps2, gate_m):
    """Fuse the burst gathered so far as one contact at ``t_s`` and start a new one.

    The centroid is seen at the contacts' mean time; a held track moves it on to ``t_s`` along the
    estimated velocity (the filter's state is at ``t_s`` after its prediction). Returns True if a
    burst was fused (``update_track``'s gate accepted it).
    """
    k = track[T_BURST_K]
    if k == 0.0:
        return False
    z_n = track[T_BURST_N] / k
    z_e = track[T_BURST_E] / k
    t_mean = track[T_BURST_T] / k
    track[T_BURST_N] = 0.0
    track[T_BURST_E] = 0.0
    track[T_BURST_T] = 0.0
    track[T_BURST_K] = 0.0
    if track[T_STATUS] == STATUS_TRACKING:
        z_n += track[T_VN] * (t_s - t_mean)
        z_e += track[T_VE] * (t_s - t_mean)
    # the mean of k contacts: a k-th of one contact's variance, as k contacts fused one by one give
    return update_track(track, t_s, z_n, z_e, measurement_noise_m / math.sqrt(k), accel_noise_mps2, gate_m)


@jit
def velocity_known(track):
    """Whether a held track's velocity is measured: a track starts with the prior's velocity (0, with
    ``INITIAL_SPEED_STD_MPS``), and a second fix (the beam's next pass) brings its variance down."""
    v2 = 0.25 * INITIAL_SPEED_STD_MPS * INITIAL_SPEED_STD_MPS
    return track[T_STATUS] == STATUS_TRACKING and track[T_VVN] < v2 and track[T_VVE] < v2


"""Constant-velocity target tracker (planner.target_tracker): convergence on a noiseless
constant-velocity target, the Kalman covariance algebra, the uncertainty radius/rate, time-outs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import target_tracker as T
from planner.errors import PlannerError
from planner.scenario import TrackerParams
from planner.sonar import SonarParams

MEAS_NOISE_M = 0.5
ACCEL_NOISE = 0.05
GATE_M = 5.0
VELOCITY = (1.2, -0.5)
START = (10.0, 20.0)


def _new_track() -> np.ndarray:
    track = np.zeros(T.N_TRACK)
    assert track[T.T_STATUS] == T.STATUS_NONE
    return track


def _update(track: np.ndarray, t_s: float, z_n: float, z_e: float) -> bool:
    return bool(T.update_track(track, t_s, z_n, z_e, MEAS_NOISE_M, ACCEL_NOISE, GATE_M))


def _target(t_s: float) -> tuple[float, float]:
    return START[0] + VELOCITY[0] * t_s, START[1] + VELOCITY[1] * t_s


def _tracked(until_s: float = 60.0) -> np.ndarray:
    track = _new_track()
    for k in range(int(until_s) + 1):
        if k > 0:
            T.predict_track(track, k - 0.5, ACCEL_NOISE)
        assert _update(track, float(k), *_target(float(k)))
    return track


def test_first_contact_starts_a_track() -> None:
    track = _new_track()
    assert _update(track, 3.0, 7.0, -2.0)
    assert track[T.T_STATUS] == T.STATUS_TRACKING
    assert (track[T.T_N], track[T.T_E], track[T.T_VN], track[T.T_VE]) == (7.0, -2.0, 0.0, 0.0)
    assert track[T.T_FIRST] == 3.0 and track[T.T_LAST] == 3.0
    # the radius starts at two measurement standard deviations
    assert T.uncertainty_radius(track) == pytest.approx(2.0 * MEAS_NOISE_M)
    assert T.uncertainty_rate(track, 4.0) == pytest.approx(4.0 / (4.0 + 2.0 * MEAS_NOISE_M))


def test_converges_on_a_constant_velocity_target() -> None:
    track = _tracked(60.0)
    assert track[T.T_VN] == pytest.approx(VELOCITY[0], abs=0.05)
    assert track[T.T_VE] == pytest.approx(VELOCITY[1], abs=0.05)
    n, e = _target(60.0)
    assert math.hypot(track[T.T_N] - n, track[T.T_E] - e) < 0.1
    # predicting ahead extrapolates along the estimated velocity
    T.predict_track(track, 70.0, ACCEL_NOISE)
    n, e = _target(70.0)
    assert math.hypot(track[T.T_N] - n, track[T.T_E] - e) < 0.6


def test_predict_covariance_matches_the_white_noise_acceleration_model() -> None:
    """P' = F P F^T + Q, F = [[1, dt], [0, 1]], Q = q^2 [[dt^3/3, dt^2/2], [dt^2/2, dt]]."""
    track = _new_track()
    _update(track, 0.0, 0.0, 0.0)
    dt, q = 2.0, 0.3
    T.predict_track(track, dt, q)
    p0 = np.diag([MEAS_NOISE_M**2, T.INITIAL_SPEED_STD_MPS**2])
    f = np.array([[1.0, dt], [0.0, 1.0]])
    qm = q**2 * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])
    p = f @ p0 @ f.T + qm
    for i_pp, i_pv, i_vv in ((T.T_PN, T.T_PNV, T.T_VVN), (T.T_PE, T.T_PEV, T.T_VVE)):
        expected = (p[0, 0], p[0, 1], p[1, 1])
        assert (track[i_pp], track[i_pv], track[i_vv]) == pytest.approx(expected, rel=1e-12)
    assert T.uncertainty_radius(track) == pytest.approx(2.0 * math.sqrt(p[0, 0]), rel=1e-12)


def test_update_matches_the_kalman_equations() -> None:
    track = _new_track()
    _update(track, 0.0, 0.0, 0.0)
    T.predict_track(track, 1.0, ACCEL_NOISE)
    p = np.array([[track[T.T_PN], track[T.T_PNV]], [track[T.T_PNV], track[T.T_VVN]]])
    x = np.array([track[T.T_N], track[T.T_VN]])
    h = np.array([[1.0, 0.0]])
    s = h @ p @ h.T + MEAS_NOISE_M**2
    gain = p @ h.T / s
    x_new = x + (gain * (1.5 - x[0])).ravel()
    p_new = (np.eye(2) - gain @ h) @ p
    assert _update(track, 1.0, 1.5, 0.0)
    assert (track[T.T_N], track[T.T_VN]) == pytest.approx(tuple(x_new), rel=1e-12)
    assert (track[T.T_PN], track[T.T_PNV], track[T.T_VVN]) == pytest.approx(
        (p_new[0, 0], p_new[0, 1], p_new[1, 1]), rel=1e-12)


def test_radius_grows_while_predicting_and_shrinks_on_contact() -> None:
    track = _tracked(10.0)
    radii = [T.uncertainty_radius(track)]
    rates = [T.uncertainty_rate(track, 5.0)]
    for k in range(1, 41):
        T.predict_track(track, 10.0 + 0.5 * k, ACCEL_NOISE)
        radii.append(T.uncertainty_radius(track))
        rates.append(T.uncertainty_rate(track, 5.0))
    assert np.all(np.diff(radii) > 0.0)
    assert np.all(np.diff(rates) < 0.0)
    assert all(0.0 < r <= 1.0 for r in rates)
    before = T.uncertainty_radius(track)
    assert _update(track, 30.0, *_target(30.0))
    assert T.uncertainty_radius(track) < before


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 1e4), st.floats(1e-3, 1e3))
def test_uncertainty_rate_in_unit_interval(horizon_s: float, reference_m: float) -> None:
    track = _new_track()
    assert T.uncertainty_rate(track, reference_m) == 0.0  # no track
    _update(track, 0.0, 1.0, 2.0)
    T.predict_track(track, horizon_s, ACCEL_NOISE)
    rate = T.uncertainty_rate(track, reference_m)
    assert 0.0 < rate <= 1.0
    assert rate == pytest.approx(reference_m / (reference_m + T.uncertainty_radius(track)))


def test_predict_before_a_track_is_a_no_op() -> None:
    track = _new_track()
    T.predict_track(track, 5.0, ACCEL_NOISE)
    assert track[T.T_STATUS] == T.STATUS_NONE
    assert np.all(np.delete(track, T.T_TIME) == 0.0)


def test_timeout_marks_lost_once_and_restart_keeps_first_time() -> None:
    track = _new_track()
    _update(track, 2.0, 0.0, 0.0)
    T.check_timeout(track, 7.0, 10.0)
    T.check_timeout(track, 12.0, 10.0)  # exactly timeout_s: still held
    assert track[T.T_STATUS] == T.STATUS_TRACKING
    T.check_timeout(track, 12.5, 10.0)
    assert track[T.T_STATUS] == T.STATUS_LOST
    assert track[T.T_LOSSES] == 1.0
    for t in (13.0, 20.0, 100.0):
        T.check_timeout(track, t, 10.0)
    assert track[T.T_LOSSES] == 1.0  # counted once
    assert _update(track, 30.0, 50.0, 60.0)  # far from the old estimate: a new track, no gate
    assert track[T.T_STATUS] == T.STATUS_TRACKING
    assert (track[T.T_N], track[T.T_E]) == (50.0, 60.0)
    assert track[T.T_FIRST] == 2.0
    assert track[T.T_LAST] == 30.0
    T.check_timeout(track, 41.0, 10.0)
    assert track[T.T_LOSSES] == 2.0


def test_contact_outside_the_gate_is_rejected() -> None:
    track = _tracked(20.0)
    last = track[T.T_LAST]
    n, e = _target(21.0)
    assert not _update(track, 21.0, n + 30.0, e)
    assert track[T.T_STATUS] == T.STATUS_TRACKING
    assert track[T.T_LAST] == last
    # the gate is gate_m + 3 sigma of the predicted position
    sigma = math.sqrt(max(track[T.T_PN], track[T.T_PE]))
    assert _update(track, 21.0, n + 0.9 * (GATE_M + 3.0 * sigma), e)
    assert track[T.T_LAST] == 21.0


def test_a_lost_track_holds_where_the_target_was_last_predicted() -> None:
    """A target seen moving east at 1 m/s, then not at all: until the timeout the estimate coasts
    on that velocity (constant-velocity prediction); once the track is lost it stays where it was
    last predicted, however long the search takes."""
    track = _new_track()
    for k in range(11):
        _update(track, float(k), 0.0, float(k))  # 1 m/s east, contacts every second
    assert track[T.T_VE] == pytest.approx(1.0, abs=0.05)
    T.predict_track(track, 15.0, ACCEL_NOISE)
    T.check_timeout(track, 15.0, 4.0)  # 5 s without contact
    assert track[T.T_STATUS] == T.STATUS_LOST
    held_e = track[T.T_E]
    assert held_e == pytest.approx(15.0, abs=0.3)  # coasted 5 s at about 1 m/s
    for t in (20.0, 60.0):
        T.predict_track(track, t, ACCEL_NOISE)
        assert (track[T.T_VN], track[T.T_VE]) == (0.0, 0.0)
        assert track[T.T_E] == held_e


def _pass_contacts(range_m: float, radius_m: float, step_deg: float, sweep_sign: float) -> list[float]:
    """Bearings (rad) of the pings of one pass of a scanning beam over a still target ``range_m``
    due north of the sonar: every axis within the target's angular half-width, in the order the
    head turns (``sweep_sign`` +1 clockwise, -1 back)."""
    half = math.asin(radius_m / range_m)
    bearings = np.arange(-half, half + 1e-12, math.radians(step_deg))
    return list(sweep_sign * bearings)


def test_a_pass_over_a_still_target_is_one_contact_on_its_bearing() -> None:
    """A still target 8.5 m north, radius 1 m, scanned at 1.8 degrees and 0.04 s a ping: each
    ping places its contact on its own axis, so one pass sweeps 2.3 m of cross range. Fused one
    by one, the passes (2.7 s apart, the head turning the other way each time) read as a cross
    (east) velocity of more than 0.5 m/s, and the estimate runs off between passes; as one burst
    per pass the estimate stays on the target's bearing and nearly still."""
    range_m, radius_m = 8.5, 1.0
    centre = range_m + radius_m  # the echo's range plus the radius, as the simulator tracks it
    one_by_one, by_burst = _new_track(), _new_track()
    max_cross_speed = 0.0
    for p in range(6):
        t0 = 2.7 * p
        bearings = _pass_contacts(range_m, radius_m, 1.8, 1.0 if p % 2 == 0 else -1.0)
        for i, bearing in enumerate(bearings):
            t = t0 + 0.04 * i
            z_n, z_e = centre * math.cos(bearing), centre * math.sin(bearing)
            _update(one_by_one, t, z_n, z_e)
            T.add_contact(by_burst, t, z_n, z_e)
            max_cross_speed = max(max_cross_speed, abs(one_by_one[T.T_VE]))
        assert T.end_contact_burst(by_burst, t0 + 0.04 * len(bearings), MEAS_NOISE_M, ACCEL_NOISE, GATE_M)
        assert by_burst[T.T_BURST_K] == 0.0
        # the pings' bearings are a grid of 1.8 degrees: within half a step's cross range
        assert abs(by_burst[T.T_E]) < centre * math.radians(1.8) / 2.0
        assert math.hypot(by_burst[T.T_VN], by_burst[T.T_VE]) < 0.1
    assert max_cross_speed > 0.5


def test_a_burst_is_its_centroid_moved_on_along_the_velocity() -> None:
    """A burst's contacts at their mean time are the centroid; a held track moves it on to the
    fusing time along its velocity; k contacts count as one with a k-th of the variance."""
    track = _new_track()
    for t, z in ((0.0, (0.0, 0.0)), (0.1, (2.0, 0.0)), (0.2, (1.0, 3.0))):
        T.add_contact(track, t, *z)
    assert T.end_contact_burst(track, 0.3, MEAS_NOISE_M, ACCEL_NOISE, GATE_M)
    assert (track[T.T_N], track[T.T_E]) == pytest.approx((1.0, 1.0))  # a new track: no velocity yet
    assert track[T.T_PN] == pytest.approx(MEAS_NOISE_M**2 / 3.0)
    assert not T.velocity_known(track)
    held = _tracked(20.0)  # moving at VELOCITY
    reference = held.copy()
    for t in (20.5, 20.7):
        T.add_contact(held, t, *_target(t))
    assert T.end_contact_burst(held, 21.0, MEAS_NOISE_M, ACCEL_NOISE, GATE_M)
    # the same as one contact at 21.0: the centroid (where the target was at 20.6) moved on 0.4 s
    # at the estimated velocity, with half the variance
    mean_n, mean_e = _target(20.6)
    z = (mean_n + 0.4 * reference[T.T_VN], mean_e + 0.4 * reference[T.T_VE])
    assert T.update_track(reference, 21.0, *z, MEAS_NOISE_M / math.sqrt(2.0), ACCEL_NOISE, GATE_M)
    assert held[:T.T_BURST_N] == pytest.approx(reference[:T.T_BURST_N], rel=1e-9, abs=1e-12)
    assert T.velocity_known(held)
    assert not T.end_contact_burst(held, 22.0, MEAS_NOISE_M, ACCEL_NOISE, GATE_M)  # nothing gathered


def test_the_velocity_is_known_from_the_second_fix() -> None:
    track = _new_track()
    assert not T.velocity_known(track)
    _update(track, 0.0, *_target(0.0))
    assert not T.velocity_known(track)  # the prior's velocity, 0
    T.predict_track(track, 2.7, ACCEL_NOISE)
    _update(track, 2.7, *_target(2.7))
    assert T.velocity_known(track)
    assert (track[T.T_VN], track[T.T_VE]) == pytest.approx(VELOCITY, abs=0.15)


def test_the_default_timeout_waits_for_the_sonar_to_come_round_again() -> None:
    """The shipped target mission's sonar (120 degrees, 30 m) passes a bearing at least every 5.3
    s: 12 s stands. The defaults (180 degrees, 60 m: 0.08 s a ping, 200 pings there and back) take
    16 s at the sector's edge, so a track is lost after 1.5 of that, 24 s; a timeout given stands."""
    shipped = SonarParams(range_m=30.0, sector_rad=math.radians(120.0))
    assert TrackerParams().timeout_for(shipped) == TrackerParams.DEFAULT_TIMEOUT_S == 12.0
    defaults = SonarParams()
    assert defaults.revisit_s == pytest.approx(200 * 0.08)
    assert TrackerParams().timeout_for(defaults) == pytest.approx(24.0)
    assert TrackerParams(timeout_s=5.0).timeout_for(defaults) == 5.0
    with pytest.raises(PlannerError):
        TrackerParams(timeout_s=0.0)

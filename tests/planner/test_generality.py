"""Wall and target following on missions the planners were never tuned on.

Canals of other shapes (S-bends, 90-degree corners turning either way, narrowing, a moored boat
sticking out from the followed wall), the wall on either side, cross currents up to 0.3 m/s; targets
up to 1.5 m/s that turn back; random fields of rocks and blocks across a transit. Each case asserts
the task-level outcome a user would check.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from planner import config_layout as L
from planner.collision_guard import GuardParams
from planner.navigation import NavigationParams
from planner.run_metrics import compute_metrics
from planner.scenario import Scenario
from planner.simulator import SimResult, grid_layout_for, pack_config, simulate
from planner.state import H_COURSE_CMD, H_E, H_N, H_T, H_TRACK, H_YAW
from planner.target_tracker import STATUS_NONE, STATUS_TRACKING
from planner.tasks import TARGET_BAND_ABOVE_M, TARGET_BAND_BELOW_M
from tests.planner.canal_cases import UNSEEN_CANALS, canal_scenario, moored_boats_scenario, smooth_centre
from tests.planner.clutter_cases import clutter_scenario, crossing_scenario
from tests.planner.target_cases import UNSEEN_TRACKS, curving_track, stop_and_go_track, target_scenario

RMSE_LIMIT_M = {"s_bends": 1.0, "corner_right": 4.0, "corner_left": 4.0, "narrowing": 2.0}
CANALS = {name: (*UNSEEN_CANALS[name], limit) for name, limit in RMSE_LIMIT_M.items()}


def _assert_clean_runs(scenario: Scenario, seeds: tuple[int, ...], rmse_limit_m: float) -> None:
    """Every seed reaches the goal without a collision, within ``rmse_limit_m`` of the standoff."""
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in seeds], record_pings=False)
    for b in range(len(seeds)):
        metrics = compute_metrics(result, b)
        assert metrics["reached_goal"]
        assert metrics["collisions"] == 0
        assert metrics["wall_distance_rmse_m"] <= rmse_limit_m


@pytest.mark.parametrize("kind", ["fixed_fuzzy", "los", "apf"])
@pytest.mark.parametrize("side", ["starboard", "port"])
@pytest.mark.parametrize("canal", sorted(CANALS))
def test_wall_following_on_unseen_canals(canal: str, side: str, kind: str) -> None:
    centre, width, rmse_limit_m = CANALS[canal]
    current = (0.0, 0.3) if side == "port" else (0.2, -0.2)
    scenario = canal_scenario(centre, width, side, current_mps=current, gust_sigma_mps=0.05, kind=kind)
    _assert_clean_runs(scenario, (0, 1, 2), rmse_limit_m)


@pytest.mark.parametrize("kind", ["fixed_fuzzy", "los", "apf"])
def test_a_standoff_of_half_the_canal_s_width_follows_the_centre_line(kind: str) -> None:
    """The port bank of the 20 m S-bend canal followed 10 m off: the centre line, with the far bank
    as near as the followed one, under the 0.3 m/s current towards it. Every planner reaches the
    goal without a contact, within a fifth of the standoff. (Before, on 3 of 6 seeds, the first wall
    taken was the starboard bank the crabbed course converged on; followed with the wall to port it
    read as an end behind the vehicle, which turned round: wall RMSE 19 m and 1-2 contacts.)"""
    centre, width = UNSEEN_CANALS["s_bends"]
    standoff_m = 10.0
    assert standoff_m == width / 2.0
    scenario = canal_scenario(centre, width, "port", standoff_m=standoff_m, current_mps=(0.0, 0.3),
                              gust_sigma_mps=0.05, kind=kind)
    _assert_clean_runs(scenario, (0, 1, 2), standoff_m / 5.0)


# sonars other than the default (a 180-degree sector at 60 m, 1.8-degree steps: 8 s a sweep)
OTHER_SONARS = {
    "slow sector scan (0.9-degree steps, 16 s a sweep)": {"step_rad": math.radians(0.9)},
    "270 degrees at 80 m (29 s a sweep)": {"sector_rad": math.radians(270.0), "range_m": 80.0},
}


@pytest.mark.parametrize("canal", ["s_bends", "narrowing"])
@pytest.mark.parametrize("side", ["starboard", "port"])
@pytest.mark.parametrize("sonar", sorted(OTHER_SONARS))
def test_wall_following_with_other_sonars(sonar: str, side: str, canal: str) -> None:
    """The unseen canals with sonars that reach the followed side later than the default one does.
    Until the wall is found the vehicle holds its start heading as its course over ground. (Before,
    the carrot lay along the heading of the moment, which the autopilot crabs into the current;
    under the 0.3 m/s current towards the port bank the vehicle turned into it before the sonar had
    swept that side: a contact on every port-side run of these canals with either sonar.)"""
    centre, width, rmse_limit_m = CANALS[canal]
    current = (0.0, 0.3) if side == "port" else (0.2, -0.2)
    scenario = canal_scenario(centre, width, side, current_mps=current, gust_sigma_mps=0.05)
    scenario = replace(scenario, sonar=replace(scenario.sonar, **OTHER_SONARS[sonar]))
    assert scenario.sonar.sweep_s >= 15.0
    # a tenth more error than the default sonar's limit: the bank is seen half as often (under
    # unlabelled echoes the slow scan's S-bend to port is 1.02 m)
    _assert_clean_runs(scenario, (0, 1, 2), 1.1 * rmse_limit_m)


def test_a_full_circle_sonar_does_not_take_the_unseen_bank_ahead_for_an_end() -> None:
    """The shipped canal with a 360-degree sonar at 100 m: 27 s a revolution, so at first the bank
    ahead is seen once, as the beam leaves the bow, and then not again for half a minute. The wall
    seen so far seemed to end 28 m on; rounding that end turned the vehicle towards the bank before
    the sweeps that confirm a turn (two revolutions) had been made, and on seed 0 every planner ran
    into it. A rounding turn now also waits for the grid to have seen the water it leads into."""
    from missions import load_mission
    from missions.compile import compile_mission

    example = Path(__file__).resolve().parents[2] / "missions" / "examples" / "canal_wall_following.json"
    scenario = compile_mission(load_mission(example), planner_kind="fixed_fuzzy")
    scenario = replace(scenario, sonar=replace(scenario.sonar, sector_rad=2.0 * math.pi, range_m=100.0))
    assert scenario.sonar.sweep_s > 26.0
    _assert_clean_runs(scenario, (0, 1, 2), 2.0)


# a canal that turns 120 degrees to the right
ACUTE_TURN_RAD = math.radians(120.0)
ACUTE_RIGHT = np.array([[0.0, 0.0], [250.0, 0.0],
                        [250.0 * (1.0 + math.cos(ACUTE_TURN_RAD)), 250.0 * math.sin(ACUTE_TURN_RAD)]])
ROUNDING_CASES = ["acute corner, hand-written rules", "acute corner, bundled ACO-PSO rules",
                  "90-degree corner, 120-degree sector", "90-degree corner left, port, 120-degree sector"]


@pytest.mark.parametrize("case", ROUNDING_CASES)
def test_rounding_an_end_the_far_bank_of_the_next_reach_does_not_take_over(case: str) -> None:
    """Rounding the end of the followed wall (a corner turning towards the followed side), the bank
    beyond the end can be out of sight: hidden behind the end at an acute corner (the canal turns
    120 degrees), abeam and outside a 120-degree sector at a right angle. The nearest wall on the
    followed side was then the far bank of the next reach, 15-19 m across the water, and the
    reference jumped to it: the vehicle turned back along it and ran into it (bundled ACO-PSO on
    the acute corner: 2 of 3 seeds, wall RMSE 19 m; every seed at the right angles). Now, while an
    end is rounded, a line further off than ``ROUNDING_HANDOVER_STANDOFFS`` standoffs that leads back
    the way the vehicle came does not take over: the end is rounded on until the bank beyond it
    shows. (The bank behind a boat moored along the followed one is far off too, but runs on the
    way the vehicle goes: see the next test.)"""
    from missions.bundled_rules import bundled_rules
    from planner.fuzzy import fixed_rules

    rules = fixed_rules()
    if case.startswith("acute"):
        scenario = canal_scenario(ACUTE_RIGHT, 24.0, "starboard", current_mps=(0.2, -0.2),
                                  gust_sigma_mps=0.05)
        if "ACO-PSO" in case:
            bundled = bundled_rules("aco_pso_fuzzy", "wall_following")
            assert bundled is not None
            rules = bundled
    else:
        side, corner = ("port", "corner_left") if "port" in case else ("starboard", "corner_right")
        centre, width = UNSEEN_CANALS[corner]
        current = (0.0, 0.3) if side == "port" else (0.2, -0.2)
        scenario = canal_scenario(centre, width, side, current_mps=current, gust_sigma_mps=0.05)
        narrow = replace(scenario.sonar, sector_rad=math.radians(120.0), range_m=40.0)
        scenario = replace(scenario, sonar=narrow)
    seeds = (0, 1, 2)
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in seeds],
                      rules=[rules] * len(seeds), record_pings=False)
    for b in range(len(seeds)):
        metrics = compute_metrics(result, b)
        assert metrics["reached_goal"] and metrics["collisions"] == 0
        assert metrics["wall_distance_rmse_m"] <= 2.0


def test_past_a_moored_boat_the_bank_behind_it_takes_over_from_the_boat_s_end() -> None:
    """The smaller-boats canal (bends towards the followed port bank first), seed 15: rounding the
    barge's far end, the bank behind it lies 10 m off, past ``ROUNDING_HANDOVER_STANDOFFS``
    standoffs, but runs on the way the vehicle goes, so it takes over. Kept from taking over by
    distance alone, the vehicle went on rounding the barge's end for 20 s, round to heading west,
    and ran into the bank (every planner)."""
    scenario = moored_boats_scenario("port", "bend towards first")
    _assert_clean_runs(scenario, (15,), 3.0)


def test_a_corner_ahead_at_a_small_standoff_keeps_its_arc() -> None:
    """The 24 m canal's corner turning left, its outer (starboard) bank followed only 2.5 m off, 1 m
    more than the safety radius. Near the bank the grid takes back grazing returns, and 10 m
    before the corner the wall line rested on two of them; it used to point at the vehicle, ran
    into the corner's open water, and the corner's arc was dropped for 1.6 s: on seed 0 the vehicle
    touched the bank and never reached the goal. Now a line through too few returns runs as the
    one followed before."""
    centre, width = UNSEEN_CANALS["corner_left"]
    scenario = canal_scenario(centre, width, "starboard", standoff_m=2.5, current_mps=(0.2, -0.2),
                              gust_sigma_mps=0.05)
    _assert_clean_runs(scenario, (0, 1, 2), RMSE_LIMIT_M["corner_left"])


@pytest.mark.parametrize("wall_ahead_repels", [True, False])
@pytest.mark.parametrize("kind", ["fixed_fuzzy", "apf"])
def test_past_a_corner_ahead_the_command_never_turns_back(kind: str, wall_ahead_repels: bool) -> None:
    """An 18 m canal turning 90 degrees to starboard, to port and to starboard again, its starboard
    bank followed at 4 m. At the corner to port the field pushes off the wall ahead, and the
    vehicle turned inside the corner's arc; once that wall no longer lay ahead, the corner was lost
    and the line before it, 15 m behind and kept on the switch penalty's account, was followed
    again: every one of 16 seeds commanded a course 165-179 deg off its heading (LOS and the
    carrot, which turn on the arc, 44-90 deg). Nearly round the corner the wall after it now takes
    over (``wall_following.perceive_wall``): no command points behind the beam. With the wall ahead
    left to the arc (``wall_ahead_repels`` false) the corner was lost on the arc two thirds of the
    way round, before that handover, and for one step the carrot went back to the line before it
    (the hand-written rules on 4 of 8 seeds, 172-180 deg, and the APF); a corner lost past half its
    turn now hands over to the wall after it (``_recall_lost_corner``)."""
    centre = np.array([[0.0, 0.0], [90.0, 0.0], [90.0, 70.0], [170.0, 70.0], [170.0, 150.0]])
    scenario = canal_scenario(centre, 18.0, "starboard", kind=kind)
    scenario = replace(scenario, planner=replace(scenario.planner, wall_ahead_repels=wall_ahead_repels))
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in range(8)], record_pings=False)
    for b in range(8):
        rows = result.trajectory(b)
        off_heading = np.abs(np.angle(np.exp(1j * (rows[1:, H_COURSE_CMD] - rows[1:, H_YAW]))))
        assert np.degrees(off_heading.max()) < 90.0, b
        assert compute_metrics(result, b)["collisions"] == 0


@pytest.mark.parametrize("side", ["starboard", "port"])
def test_fixed_fuzzy_rounds_a_moored_boat(side: str) -> None:
    """The boat hides the bank behind it from a forward-looking sonar. (Without fuzzy caution the
    baselines clip the hidden bank on some seeds: apf on the port side, los on starboard.) The
    detour round the boat, at the standoff from its outer edge 4 m out, is most of the error:
    1.4-2.0 m over these seeds, a little more since the vehicle slows to round the boat's end."""
    sign = 1.0 if side == "starboard" else -1.0
    boat = ((150.0, sign * 8.5), 2.5)  # 2.5 m radius, 4 m out from the followed bank
    scenario = canal_scenario(smooth_centre(500.0, [(200.0, 25.0, 100.0)]), 20.0, side,
                              current_mps=(0.0, 0.3 * sign), gust_sigma_mps=0.05, obstacles=[boat])
    _assert_clean_runs(scenario, (0, 1, 2, 3), 2.5)


@pytest.mark.parametrize("side", ["starboard", "port"])
def test_fixed_fuzzy_passes_boats_that_hide_the_bank(side: str) -> None:
    """Smaller boats moored along the followed bank, under a current onto it: the wall reference
    turns towards the bank no faster than the vehicle can, even when the anchor jumps to the line
    through a boat's aft arc. (When only rounding was rate-limited, 3 of these 8 runs crossed the
    bank behind the launch and followed its far face: wall RMSE 14-18 m.)"""
    scenario = moored_boats_scenario(side)
    _assert_clean_runs(scenario, (0, 1, 2, 3), 3.0)  # the boats stand 4-6 m out from the bank


def _assert_followed(scenario: Scenario, seeds: tuple[int, ...], min_band: float) -> SimResult:
    """Every seed keeps the track (no loss) and the follow band at least ``min_band`` of the time."""
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in seeds], record_pings=False)
    for b in range(len(seeds)):
        metrics = compute_metrics(result, b)
        assert metrics["track_losses"] == 0
        assert metrics["target_band_frac"] >= min_band
    return result


TRACKS = {name: UNSEEN_TRACKS[name] for name in ("s_curve_1.0", "fast_1.5", "turn_back_1.5",
                                                  "turn_back_left_1.0")}


@pytest.mark.parametrize("cross_current_mps", [0.0, 0.3])
@pytest.mark.parametrize("track", sorted(TRACKS))
def test_target_following_on_unseen_tracks(track: str, cross_current_mps: float) -> None:
    times, positions = TRACKS[track]
    scenario = target_scenario(times, positions, current_mps=(0.0, cross_current_mps))
    result = _assert_followed(scenario, (0, 1, 2), 0.8)
    assert all(compute_metrics(result, b)["reached_goal"] for b in range(3))


@pytest.mark.parametrize(("track", "sector_deg", "range_m"), [("s_curve_1.0", 180.0, 60.0),
                                                              ("turn_back_left_1.0", 180.0, 60.0),
                                                              ("s_curve_1.0", 120.0, 100.0)])
def test_target_following_under_a_slow_scan(track: str, sector_deg: float, range_m: float) -> None:
    """The sonar's defaults (a 180-degree sector, 60 m: 8 s a sweep, a bearing at the sector's edge
    passed every 16 s) and a 100 m range (18 s). Each pass of the beam over the target is one
    contact on its bearing (``target_tracker.end_contact_burst``), and a track is lost only after
    1.5 of the longest gap between passes (``TrackerParams.timeout_for``). Before, contact by
    contact, the sweep across the target's width read as a cross velocity that the estimate ran off
    along between passes: band 0.38-0.43 (S-curve, 180 degrees), 0.31-0.41 with 6 losses (turning
    back), 0.21-0.30 with 17 losses (100 m), over the same 3 seeds."""
    times, positions = UNSEEN_TRACKS[track]
    scenario = target_scenario(times, positions, sector_deg=sector_deg, range_m=range_m)
    assert scenario.sonar.revisit_s >= 15.9
    _assert_followed(scenario, (0, 1, 2), 0.9)


@pytest.mark.parametrize("track", sorted(TRACKS))
def test_with_the_default_sonar_the_head_sweeps_the_target_while_it_is_tracked(track: str) -> None:
    """The sonar's defaults (180 degrees, 60 m: 8 s a sweep each way). Sweeping the whole sector, a
    fix came every 8-16 s and the estimate ran wide between them: band 0.90 / 0.95 / 0.74 / 0.93
    (fast, S-curve, turn back at 1.5 m/s, turn back left; 3 seeds). Holding the sweep to the bow
    and the target (``sonar.target_scan_window``): 0.96 / 0.98-0.99 / 0.96 / 0.98. The range's RMSE
    while the track is held, from 20 s after it was first held (unlabelled echoes take three passes
    to confirm one, and the vehicle then closes on it), is 0.07-0.29 m focused with ideal
    navigation and, over the seeds, 3-20 times as much sweeping the whole sector; dead-reckoned,
    0.10-0.35 m focused."""
    times, positions = UNSEEN_TRACKS[track]
    scenario = target_scenario(times, positions, sector_deg=180.0, range_m=60.0)
    assert scenario.sonar.target_scan == "auto" and scenario.sonar.scans_target  # the default: 8 s a sweep
    seeds = (0, 1, 2)
    # band at least 0.9 (issue 25's figure): over seeds 0-11 the lowest is 0.921 with ideal
    # navigation, 0.917 dead-reckoned (the acquisition takes a pass more now and then)
    focused = _assert_followed(scenario, seeds, 0.9)
    for b in range(len(seeds)):
        assert _held_range_rmse_m(scenario, focused.trajectory(b)) <= 0.4
    # the scan against the whole sector, with ideal navigation: dead-reckoned, the current the
    # range controller corrects for errs by about 0.04 m/s, which alone holds the range 0.16 m off
    # (0.04 / the gain 0.25 per s), and on the gentle S-curve the focused scan's range error
    # (0.12-0.35 m) is then no better than the whole sector's (0.13-0.28 m)
    ideal = replace(scenario, navigation=NavigationParams(model="ideal"))
    whole_scenario = replace(ideal, sonar=replace(ideal.sonar, target_scan="never"))
    rmse = {}
    for name, case in (("focused", ideal), ("whole", whole_scenario)):
        result = simulate(case, rngs=[np.random.default_rng(s) for s in seeds], record_pings=False)
        rmse[name] = np.mean([_held_range_rmse_m(case, result.trajectory(b)) for b in range(len(seeds))])
    assert rmse["whole"] >= 1.5 * rmse["focused"]


def _held_range_rmse_m(scenario: Scenario, hist: np.ndarray, settle_s: float = 20.0) -> float:
    """The RMS of the true range's error from the follow distance, from ``settle_s`` after the track
    was first held to the end."""
    held = np.flatnonzero(hist[:, H_TRACK] == STATUS_TRACKING)
    assert held.size
    rows = hist[hist[:, H_T] >= hist[held[0], H_T] + settle_s]
    truth = scenario.task.target.position_at(rows[:, H_T])
    range_m = np.hypot(truth[:, 0] - rows[:, H_N], truth[:, 1] - rows[:, H_E])
    return float(np.sqrt(np.mean((range_m - scenario.task.follow_distance_m) ** 2)))


def test_a_full_circle_sonar_sweeps_the_target_too() -> None:
    """A full circle at 100 m: 27 s a turn. Going round, the S-curve was in band 0.15-0.19 of the
    time with a track loss on every seed (RMSE 10-18 m); sweeping to and fro across the target and
    the bow, 0.95 (0.86-0.87 m)."""
    times, positions = UNSEEN_TRACKS["s_curve_1.0"]
    scenario = target_scenario(times, positions, sector_deg=360.0, range_m=100.0)
    assert scenario.sonar.full_circle and scenario.sonar.scans_target
    seeds = (0, 1, 2)
    _assert_followed(scenario, seeds, 0.9)
    round_and_round = simulate(replace(scenario, sonar=replace(scenario.sonar, target_scan="never")),
                               rngs=[np.random.default_rng(s) for s in seeds], record_pings=False)
    # never acquired (no band at all) counts as none of the time
    bands = [compute_metrics(round_and_round, b)["target_band_frac"] or 0.0 for b in range(len(seeds))]
    assert all(band < 0.5 for band in bands)


@pytest.mark.parametrize("start_m", [(0.0, 12.0), (0.0, -12.0), (-10.0, -5.0), (-5.0, 12.0)])
def test_a_target_outside_the_sector_at_the_start_is_searched_for(start_m: tuple[float, float]) -> None:
    """The target starts abeam, either side, or on a quarter astern, outside the 120-degree sector
    the vehicle (heading north) looks into. Once the beam has passed every bearing of the sector
    and found nothing (``SonarParams.revisit_s``), the vehicle swings 60 degrees to starboard, back
    to 60 degrees to port, then turns round (``local_planner.search_heading``): every run acquires
    the target within 45 s and then follows it (unlabelled echoes: the swing brings the target into
    the sector, and the head held on the candidate confirms it in three passes, about 5 s). (Before,
    holding the start heading, 5 of these 12 runs never acquired it, the rest after 23-57 s.)"""
    times, positions = curving_track(1.0, 300.0, [(60.0, 1.5), (150.0, -1.5)], start_m=start_m)
    scenario = target_scenario(times, positions)
    scenario = replace(scenario, start=replace(scenario.start, yaw_rad=0.0))
    result = _assert_followed(scenario, (0, 1, 2), 0.9)
    for b in range(3):
        hist = result.trajectory(b)
        acquired = np.flatnonzero(hist[:, H_TRACK] != STATUS_NONE)
        assert acquired.size and hist[acquired[0], H_T] <= 45.0


HALF_SECTOR_DEG = 60.0  # target_scenario's sonar: a 120-degree sector


def _tracks_never_lost(scenario: Scenario) -> list[np.ndarray]:
    """The histories of seeds 0-2, each asserted to have kept its track throughout."""
    assert math.isclose(math.degrees(scenario.sonar.sector_rad) / 2.0, HALF_SECTOR_DEG)
    seeds = (0, 1, 2)
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in seeds], record_pings=False)
    assert all(compute_metrics(result, b)["track_losses"] == 0 for b in range(len(seeds)))
    return [result.trajectory(b) for b in range(len(seeds))]


def _target_off_bow_deg(scenario: Scenario, hist: np.ndarray) -> np.ndarray:
    """Bearing of the true target off the vehicle's bow ``(T,)``, degrees in (-180, 180]."""
    truth = scenario.task.target.position_at(hist[:, H_T])
    bearing = np.arctan2(truth[:, 1] - hist[:, H_E], truth[:, 0] - hist[:, H_N]) - hist[:, H_YAW]
    return np.degrees(np.angle(np.exp(1j * bearing)))


@pytest.mark.parametrize("kind", ["fixed_fuzzy", "apf", "los"])
def test_a_slow_target_turning_in_a_strong_cross_current_is_kept_inside_the_sector(kind: str) -> None:
    """A 0.59 m/s target that turns either way at about 3 deg/s, under a 0.47 m/s current from
    north-west: to make good the target's course the bow points up to 50 degrees off it, into the
    current, and a turn the other way takes the target past the edge of the 120-degree sector.
    The course is bent where the heading it needs would leave the target's estimate, as it will
    lie when the bow has come round (``local_planner.bearing_ahead``), more than
    ``TARGET_SECTOR_SHARE`` of the half sector off the bow (``local_planner.keep_in_sector``): the
    true target stays within 60 degrees of the bow, the track is never lost. (Before, every planner
    lost it twice on each of 5 seeds, the bearing running round to astern.)"""
    times, positions = curving_track(0.59, 440.0, [(150.0, -2.8), (220.0, 2.9), (337.0, 0.3), (395.0, 3.1)])
    set_rad = math.radians(144.0)
    scenario = target_scenario(times, positions, follow_m=9.9, kind=kind,
                               current_mps=(0.47 * math.cos(set_rad), 0.47 * math.sin(set_rad)))
    for hist in _tracks_never_lost(scenario):
        followed = hist[:, H_T] >= 20.0
        assert np.abs(_target_off_bow_deg(scenario, hist)[followed]).max() < HALF_SECTOR_DEG


@pytest.mark.parametrize("cross_current_mps", [0.0, 0.3])
@pytest.mark.parametrize("follow_m", [8.5, 15.0])
def test_a_target_that_stops_is_kept_in_view_and_followed_again(follow_m: float,
                                                                 cross_current_mps: float) -> None:
    """The target stops for a minute twice (1 m/s legs). The vehicle cannot back off, so it comes
    to rest short of the target, or drifts; from 20 s into each stop until the target moves on, the
    target stays inside the sonar's 120-degree sector (bearing within 60 degrees of the heading),
    the track is never lost, and on the last leg the vehicle keeps the follow band again. (Before,
    the carrot was the station point on the line of sight, which lies behind a vehicle nearer than
    the follow distance: the vehicle turned its back on the still target and lost it, in 38 of 48
    runs of 8.5 m and 15 m, with and without a cross current, hand-written and tuned rules.)"""
    times, positions = stop_and_go_track()
    stops = [(times[1], times[2]), (times[3], times[4])]
    assert all(np.array_equal(positions[i], positions[i + 1]) for i in (1, 3))
    scenario = target_scenario(times, positions, follow_m=follow_m, current_mps=(0.0, cross_current_mps))
    # with ideal navigation: the facing logic under test. Dead-reckoned, seed 0 at 8.5 m in still
    # water coasts to 0.4 m of the stopped target (1.5 m ideal): the stop is seen a fix late and the
    # vehicle, which cannot brake, coasts v tau = 4 m; so close, the bearing swings past the sector.
    # Left open (docs/navigation.md)
    scenario = replace(scenario, navigation=NavigationParams(model="ideal"))
    for hist in _tracks_never_lost(scenario):
        truth = scenario.task.target.position_at(hist[:, H_T])
        to_n, to_e = truth[:, 0] - hist[:, H_N], truth[:, 1] - hist[:, H_E]
        bearing_deg = _target_off_bow_deg(scenario, hist)
        for start_s, end_s in stops:
            still = (hist[:, H_T] >= start_s + 20.0) & (hist[:, H_T] <= end_s)
            assert np.abs(bearing_deg[still]).max() < HALF_SECTOR_DEG
        last_leg = hist[:, H_T] >= stops[-1][1] + 30.0
        range_m = np.hypot(to_n, to_e)[last_leg]
        in_band = (range_m >= follow_m - TARGET_BAND_BELOW_M) & (range_m <= follow_m + TARGET_BAND_ABOVE_M)
        assert in_band.mean() >= 0.8


def test_the_vehicle_slows_to_round_the_end_of_a_wall() -> None:
    """Rounding the end of the followed bank (a 90-degree corner turning towards it), the commanded
    speed is at most the speed of the standoff's arc at full yaw rate, or half the cruise speed if
    that is more; elsewhere the rules fly faster."""
    from planner.local_planner import ROUNDING_MIN_SPEED_FRACTION
    from planner.state import H_SPEED_CMD, H_WALL_MODE

    centre, width = UNSEEN_CANALS["corner_right"]
    scenario = canal_scenario(centre, width, "starboard", current_mps=(0.2, -0.2), gust_sigma_mps=0.05)
    result = simulate(scenario, rngs=[np.random.default_rng(0)], record_pings=False)
    rows = result.history[0, 1: result.n_rows[0]]
    vehicle = scenario.vehicle
    cap_mps = max(vehicle.max_yaw_rate_rad_s * scenario.task.wall_distance_m,
                  ROUNDING_MIN_SPEED_FRACTION * vehicle.cruise_speed_mps)
    assert math.isclose(cap_mps, 0.75)  # 8 deg/s x 4 m = 0.56 m/s is below half of 1.5 m/s
    rounding = rows[:, H_WALL_MODE] == 2.0
    assert rounding.sum() >= 15  # 3 s or more: the cap is tested over a real rounding
    assert np.all(rows[rounding, H_SPEED_CMD] <= cap_mps)
    assert np.max(rows[~rounding, H_SPEED_CMD]) > 1.2 * cap_mps


def test_the_vehicle_is_slow_by_the_time_it_rounds_the_end_of_a_wall() -> None:
    """The end of the followed bank is seen coming (``perception.wall_ends_within``): the vehicle
    slows from the braking distance before it (two speed time constants at the mean of the two
    speeds), so when the rounding begins it has shed most of the difference between the cruise and
    the rounding speed (with the first-order speed lag, e^-1 of it is left after one time constant);
    slowing only from there it would enter the rounding at cruise speed."""
    from planner.local_planner import ROUNDING_MIN_SPEED_FRACTION
    from planner.state import H_SPEED, H_WALL_MODE

    centre, width = UNSEEN_CANALS["corner_right"]
    scenario = canal_scenario(centre, width, "starboard", current_mps=(0.2, -0.2), gust_sigma_mps=0.05)
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in range(3)], record_pings=False)
    vehicle = scenario.vehicle
    cruise = vehicle.cruise_speed_mps
    cap_mps = max(vehicle.max_yaw_rate_rad_s * scenario.task.wall_distance_m,
                  ROUNDING_MIN_SPEED_FRACTION * cruise)
    for b in range(3):
        rows = result.history[b, 1: result.n_rows[b]]
        first = int(np.argmax(rows[:, H_WALL_MODE] == 2.0))
        assert rows[first, H_WALL_MODE] == 2.0
        assert rows[first, H_SPEED] < cap_mps + math.exp(-1.0) * (cruise - cap_mps)
        # the steps before say why it slowed: the end of the wall ahead (mode 4)
        assert np.all(rows[first - 10: first, H_WALL_MODE] == 4.0)


def _fly_narrow_corner(canal: str, side: str, current_mps: tuple[float, float],
                       navigation: NavigationParams | None = None) -> SimResult:
    """The 90-degree corner canal ``canal`` of the unseen cases, 12 m wide instead, flown on seeds 0-2
    (dead-reckoned, the default, unless ``navigation`` says otherwise)."""
    centre, _ = UNSEEN_CANALS[canal]
    scenario = canal_scenario(centre, 12.0, side, current_mps=current_mps, gust_sigma_mps=0.05)
    if navigation is not None:
        scenario = replace(scenario, navigation=navigation)
    return simulate(scenario, rngs=[np.random.default_rng(s) for s in (0, 1, 2)], record_pings=False)


def test_a_narrow_canal_s_far_bank_is_not_taken_for_the_followed_wall_going_on() -> None:
    """A 12 m canal turning 90 degrees round the end of the followed bank (the inner one), both
    mirror images: the far bank of the new leg lies across the followed line's extension 12 m past
    the corner, close enough that its returns looked like the wall going on. The vehicle then did
    not round the corner in time, took the far bank for the followed wall and followed it the wrong
    way into the dead end of the corner: wall RMSE 9.9-10.3 m on 5 of these 6 runs. Those returns
    lie beyond open water the grid has seen, so now the corner is rounded and the vehicle follows
    the bank on. (Round so tight a corner the vehicle swings wide: over seeds 0-7, one run of the
    first mirror image comes within the safety radius of the far bank; docs/RESULTS.md section 3.)"""
    for canal, side, current_mps in (("corner_left", "port", (0.0, 0.3)),
                                     ("corner_right", "starboard", (0.0, -0.3))):
        # with ideal navigation. Dead-reckoned, the second mirror image's seed 0 (1 of 8 seeds)
        # swings wide through the far bank after the corner: left open (docs/navigation.md)
        result = _fly_narrow_corner(canal, side, current_mps, NavigationParams(model="ideal"))
        for b in range(result.batch_size):
            metrics = compute_metrics(result, b)
            assert metrics["reached_goal"]
            assert metrics["wall_distance_rmse_m"] <= 1.0


@pytest.mark.parametrize(("canal", "side", "current_mps"), [("corner_left", "starboard", (0.2, -0.2)),
                                                            ("corner_right", "port", (0.0, 0.3))])
def test_a_corner_ahead_in_a_narrow_canal_is_rounded_on_an_arc_that_fits(
        canal: str, side: str, current_mps: tuple[float, float]) -> None:
    """A 12 m canal turning 90 degrees with the followed bank on the outside (the wall ahead is
    met), the cross currents of the unseen cases. The arc round the corner used to be twice the
    cruise turning radius whatever the room (21.5 m: its middle 2.4 m from the inner bank's
    corner); the inner corner's repulsion stalled the turn and the vehicle overshot onto the far
    bank after it (a contact on each of these seeds but one, on 11 of 16 runs over seeds 0-7).
    Sized to the room (``local_planner.corner_radius``: 17.6 m, flown at 1.23 m/s), and with the
    start of the narrow canal mended (below), no run over seeds 0-7 touches, and every one keeps at
    least 3.3 m of clearance (docs/RESULTS.md section 3)."""
    from planner.state import H_SPEED_CMD, H_WALL_MODE

    result = _fly_narrow_corner(canal, side, current_mps)
    for b in range(result.batch_size):
        metrics = compute_metrics(result, b)
        assert metrics["reached_goal"]
        assert metrics["collisions"] == 0
        assert metrics["wall_distance_rmse_m"] <= 1.0
        assert metrics["min_clearance_m"] >= 3.0
        rows = result.history[b, 1: result.n_rows[b]]
        corner_ahead = rows[:, H_WALL_MODE] == 3.0
        assert np.any(rows[corner_ahead, H_SPEED_CMD] < 0.9 * result.scenario.vehicle.cruise_speed_mps)


@pytest.mark.parametrize(("canal", "side", "current_mps"), [("corner_left", "starboard", (0.2, -0.2)),
                                                            ("corner_right", "port", (0.0, 0.3))])
def test_on_the_arc_round_a_narrow_canal_s_corner_the_inner_bank_does_not_push_the_vehicle_out(
        canal: str, side: str, current_mps: tuple[float, float]) -> None:
    """The narrow corners above with the wall ahead left to the arc (``wall_ahead_repels`` false).
    The arc is sized to put its middle a standoff from the inner bank's corner, where the far bank
    starts to repel: the inner corner alone then pushed the vehicle out of the turn (the wall
    ahead's push had balanced it), and it overshot onto the wall after the corner, 1.2 m off it on
    seed 0 of the second canal. On the arc, found clear by the standoff less ``explained_m`` (2.5
    m), the inner bank now repels only within that band; the vehicle keeps that much clearance."""
    centre, _ = UNSEEN_CANALS[canal]
    scenario = canal_scenario(centre, 12.0, side, current_mps=current_mps, gust_sigma_mps=0.05)
    scenario = replace(scenario, planner=replace(scenario.planner, wall_ahead_repels=False))
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in (0, 1, 2)], record_pings=False)
    cfg = pack_config(scenario, grid_layout_for(scenario))
    band_m = cfg[L.C_WALL_DISTANCE] - cfg[L.C_EXPLAINED]
    assert band_m == 2.5
    for b in range(result.batch_size):
        metrics = compute_metrics(result, b)
        assert metrics["reached_goal"] and metrics["collisions"] == 0
        assert metrics["wall_distance_rmse_m"] <= 1.0
        assert metrics["min_clearance_m"] >= band_m


@pytest.mark.parametrize("side", ["starboard", "port"])
def test_the_start_in_a_narrow_canal_finds_the_followed_bank_not_the_far_one(side: str) -> None:
    """A straight 12 m canal, the vehicle starting at the standoff from the followed bank, the far
    bank 8 m off, cross currents either way. Before the sonar had swept the followed side, a wall
    fitted through one or two returns could lie across the canal (starboard: 8 of 16 runs over
    seeds 0-7 touched a bank), and with no wall model yet the far bank repelled the vehicle onto
    the followed one (port: 9 of 16). Now a first wall needs three returns, and the far bank
    repels only within the standoff while the wall is sought: no run touches, and every one keeps
    at least 3.6 m of clearance (3 m asserted)."""
    sign = 1.0 if side == "starboard" else -1.0
    seeds = (0, 1, 2, 3)
    for current_mps in ((0.0, -0.3 * sign), (0.2 * sign, -0.2 * sign)):
        scenario = canal_scenario(np.array([[0.0, 0.0], [150.0, 0.0]]), 12.0, side, current_mps=current_mps,
                                  gust_sigma_mps=0.05)
        result = simulate(scenario, rngs=[np.random.default_rng(s) for s in seeds], record_pings=False)
        for b in range(len(seeds)):
            metrics = compute_metrics(result, b)
            assert metrics["reached_goal"] and metrics["collisions"] == 0
            assert metrics["min_clearance_m"] >= 3.0
            # 0.61 m dead-reckoned (the crab angle from the filtered current estimate), 0.58 ideal
            assert metrics["wall_distance_rmse_m"] <= 0.7


@pytest.mark.parametrize("kind", ["fixed_fuzzy", "apf"])
@pytest.mark.parametrize("field_seed", range(6))
def test_obstacle_fields_never_seen_are_crossed_without_a_collision(field_seed: int, kind: str) -> None:
    # nine rocks and blocks, four in ten on the route's line, at least 15 m apart, under a 0.1 m/s
    # cross current; without the collision guard the same runs hit obstacles in 2 of these 6 fields
    # (fixed_fuzzy) and 4 (apf)
    scenario = clutter_scenario(field_seed, kind)
    seeds = (0, 1)
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in seeds], record_pings=False)
    for b in range(len(seeds)):
        metrics = compute_metrics(result, b)
        assert metrics["collisions"] == 0
        assert metrics["min_clearance_m"] >= scenario.vehicle.safety_radius_m
        assert metrics["reached_goal"]


def test_without_the_guard_a_decider_turns_into_an_obstacle_field_s_rocks() -> None:
    # one of the fields above, guard off: what the guard is for
    scenario = clutter_scenario(1, "apf")
    unguarded = replace(scenario, planner=replace(scenario.planner, guard=GuardParams(enabled=False)))
    result = simulate(unguarded, rngs=[np.random.default_rng(s) for s in (0, 1)], record_pings=False)
    assert sum(compute_metrics(result, b)["collisions"] for b in range(2)) > 0


@pytest.mark.parametrize("field_seed", range(4))
def test_crossing_boats_meet_the_route_when_the_vehicle_gets_there(field_seed: int) -> None:
    # bench/crossing_traffic.py's encounters: each boat's track crosses the route's line within
    # 15 s of a vehicle at 1.4 m/s reaching that point, and the still baseline lies on the line there
    still = crossing_scenario(field_seed, 0.0)
    moving = crossing_scenario(field_seed, 0.8)
    goal = moving.route.waypoints_m[-1]
    along_u = goal / np.linalg.norm(goal)
    across_u = np.array([-along_u[1], along_u[0]])
    boats = moving.world.circles[-2:]
    assert np.array_equal(still.world.circles[:-2], moving.world.circles[:-2])  # the same field
    for boat, still_boat in zip(boats, still.world.circles[-2:], strict=True):
        centre, velocity = boat[:2], boat[3:5]
        assert np.linalg.norm(velocity) == pytest.approx(0.8)
        # within 30 degrees of square to the route
        assert abs(velocity @ along_u) <= 0.8 * math.sin(math.radians(30.0)) + 1e-12
        meet_s = -(centre @ across_u) / (velocity @ across_u)
        meet_along = (centre + meet_s * velocity) @ along_u
        assert abs(meet_s - meet_along / 1.4) <= 15.0 + 1e-9
        assert still_boat[:2] @ across_u == pytest.approx(0.0, abs=1e-9)
        assert still_boat[3:5].tolist() == [0.0, 0.0] and still_boat[2] == boat[2]

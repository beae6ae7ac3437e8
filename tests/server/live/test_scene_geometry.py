"""The 3-D view's geometry and the replay: NED to the Z-up view, headings as rotations, grid colours,
and a replayed grid that ends as the simulator's grid (to the 1/255 the replay stores)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from missions.compile import compile_mission
from missions.schema import load_mission
from planner.simulator import simulate
from planner.state import PING_BEHIND, PING_FALSE, PING_NO_RETURN, PING_TARGET, PING_TRACKED
from server.live.geometry import (
    OTHER_ECHO_COLOUR,
    PING_COLOURS,
    enu,
    grid_tile_rgba,
    nice_length_m,
    ping_colours,
    ping_returns,
    torpedo_mesh,
    view_aids,
    yaw_quaternion,
)
from server.live.replay import GRID_EVERY_STEPS, GridPlayer, GridRecorder, decode_replay, encode_replay
from tests.server.api_helpers import short_target


def _rotate(wxyz: tuple[float, float, float, float], v: np.ndarray) -> np.ndarray:
    w, x, y, z = wxyz
    q = np.array([x, y, z])
    return v + 2.0 * np.cross(q, np.cross(q, v) + w * v)


def test_enu_swaps_north_and_east_and_puts_depth_down() -> None:
    np.testing.assert_array_equal(enu([[10.0, 3.0]], depth_m=5.0), [[3.0, 10.0, -5.0]])


@pytest.mark.parametrize(
    ("heading_deg", "bow"),
    [
        (0.0, (0, 1, 0)),
        (90.0, (1, 0, 0)),
        (180.0, (0, -1, 0)),
        (270.0, (-1, 0, 0)),
        (45.0, (math.sqrt(0.5), math.sqrt(0.5), 0)),
    ],
)
def test_a_heading_turns_the_bow_where_the_compass_says(
    heading_deg: float, bow: tuple[float, float, float]
) -> None:
    """The torpedo's bow is +x; heading 0 must point it north (+y), 90 east (+x)."""
    rotated = _rotate(yaw_quaternion(math.radians(heading_deg)), np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(rotated, bow, atol=1e-12)


def test_the_torpedo_points_its_nose_forward() -> None:
    verts, faces = torpedo_mesh(5.5)
    assert verts[:, 0].max() == pytest.approx(2.75) and verts[:, 0].min() == pytest.approx(-2.75)
    assert faces.min() == 0 and faces.max() == len(verts) - 1
    nose = verts[np.argmax(verts[:, 0])]
    np.testing.assert_allclose(nose[1:], 0.0, atol=1e-6)


def test_grid_colours_tell_occupied_empty_and_unknown_apart() -> None:
    occupied = np.array([[1.0, 0.0, 0.0]], np.float32)
    empty = np.array([[0.0, 1.0, 0.0]], np.float32)
    rgba = grid_tile_rgba(occupied, empty)[0]
    assert rgba[0, 0] > 200 and rgba[0, 2] < 60  # occupied: red
    assert rgba[1, 2] > 200 and rgba[1, 0] < 150  # empty: blue
    assert rgba[2, 3] < 40 < rgba[0, 3]  # unknown: grey and nearly transparent
    assert rgba[0, 3] == rgba[1, 3] == 230


def test_ping_returns_lie_at_range_along_the_beam() -> None:
    # sensor at (2, 3), heading east (yaw 90 deg), beam 90 deg to starboard: the echo is due south
    pings = np.array(
        [[0.0, 2.0, 3.0, math.pi / 2, math.pi / 2, 10.0, 1.0], [0.1, 2.0, 3.0, 0.0, 0.0, np.nan, 4.0]],
        np.float32,
    )
    points, from_target = ping_returns(pings)
    np.testing.assert_allclose(points, [[-8.0, 3.0]], atol=1e-5)
    assert from_target.tolist() == [True]


def test_echoes_are_coloured_by_what_the_vehicle_made_of_them_then_by_the_truth() -> None:
    flags = [PING_TRACKED + PING_TARGET, PING_TARGET, PING_FALSE, PING_FALSE + PING_BEHIND, 0.0,
             PING_NO_RETURN]
    pings = np.zeros((len(flags), 8), np.float32)
    pings[:, 5] = [5.0, 5.0, 5.0, 5.0, 5.0, np.nan]
    pings[:, 6] = flags
    colours = ping_colours(pings)
    assert colours.shape == (5, 3)  # the ping without an echo is dropped, as ping_returns drops it
    expected = [dict(PING_COLOURS)[f] for f in (PING_TRACKED, PING_TARGET, PING_FALSE, PING_BEHIND)]
    assert [tuple(c) for c in colours[:4]] == expected
    assert tuple(colours[4]) == OTHER_ECHO_COLOUR


def test_a_replayed_grid_ends_as_the_simulators_grid() -> None:
    scenario = compile_mission(load_mission(short_target()))
    recorder = GridRecorder(scenario.sim.dt_s)
    result = simulate(
        scenario,
        rngs=[np.random.default_rng(4)],
        record_pings=True,
        on_frame=recorder,
        chunk_steps=GRID_EVERY_STEPS,
    )
    replay = decode_replay(encode_replay(result, recorder))
    assert replay.pings.shape == result.pings[0].shape
    player = GridPlayer(replay)
    halfway = player.advance_to(20.0)
    assert halfway.size > 0
    player.advance_to(1e9)
    rows, cols = replay.grid_shape
    np.testing.assert_allclose(
        player.occupied.reshape(rows, cols), result.grid_occupied[0], atol=0.5 / 255 + 1e-6
    )
    np.testing.assert_allclose(player.empty.reshape(rows, cols), result.grid_empty[0], atol=0.5 / 255 + 1e-6)
    # going back in time replays from the start: the grid at 20 s again
    player.advance_to(20.0)
    again = GridPlayer(replay)
    again.advance_to(20.0)
    np.testing.assert_array_equal(player.occupied, again.occupied)


@pytest.mark.parametrize(("length_m", "nice_m"), [(0.3, 1.0), (1.0, 1.0), (7.0, 5.0), (23.0, 20.0),
                                                  (140.0, 100.0), (999.0, 500.0), (1000.0, 1000.0)])
def test_nice_lengths_are_1_2_5_steps_not_above_the_length(length_m: float, nice_m: float) -> None:
    assert nice_length_m(length_m) == nice_m


def test_view_aids_cover_the_mission_and_measure_in_metres() -> None:
    lo, hi = np.array([-30.0, -150.0]), np.array([1030.0, 40.0])  # the canal example's bounds
    aids = view_aids(lo, hi)
    # the grid square covers the bounds, its lines at round metres
    half = aids.grid_size_m / 2.0
    assert aids.grid_centre_ne_m[0] - half <= lo[0] and aids.grid_centre_ne_m[0] + half >= hi[0]
    assert aids.grid_centre_ne_m[1] - half <= lo[1] and aids.grid_centre_ne_m[1] + half >= hi[1]
    assert aids.grid_section_m == nice_length_m(aids.grid_section_m)
    assert aids.grid_cell_m < aids.grid_section_m
    # the scale bar is scale_m long in the view (x east), south of everything
    bar = aids.scale_segments[0]
    assert math.isclose(float(np.linalg.norm(bar[1] - bar[0])), aids.scale_m, rel_tol=1e-6)
    assert aids.scale_m == 200.0 and bar[0][1] < lo[0]
    # the north arrow points to +y (north) and its tip is the arrowheads' meeting point
    shaft = aids.north_segments[0]
    assert shaft[1][1] > shaft[0][1] and math.isclose(float(shaft[1][0]), float(shaft[0][0]))
    assert all(np.allclose(head[0], shaft[1]) for head in aids.north_segments[1:])

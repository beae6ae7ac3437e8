"""Boats moored close together along the followed bank: the reference does not lead the vehicle into a
gap between them that it cannot leave before the next boat (``perception.hold_out_for_protrusion``)."""

from __future__ import annotations

import numpy as np
import pytest

from planner.perception import (
    N_WALL,
    W_DIST,
    W_E,
    W_FOUND,
    W_N,
    W_NE,
    W_NN,
    W_TE,
    W_TN,
    hold_out_for_protrusion,
    s_turn_length_m,
)
from planner.run_metrics import compute_metrics
from planner.simulator import simulate
from tests.planner.canal_cases import canal_scenario


def test_an_s_turn_of_two_arcs_is_as_long_as_its_geometry_says() -> None:
    """Two arcs of radius R turning phi each shift a course by 2R(1 - cos phi) over 2R sin phi:
    4 m on 10 m arcs is cos phi = 0.8 (a 3-4-5 triangle), 12 m along; two radii, a quarter turn
    each, 2R along; nothing for no shift."""
    assert s_turn_length_m(4.0, 10.0) == pytest.approx(12.0)
    assert s_turn_length_m(20.0, 10.0) == pytest.approx(20.0)
    assert s_turn_length_m(0.0, 10.0) == 0.0


def _starboard_wall_at(east_m: float, pos_e_m: float) -> np.ndarray:
    """A wall row for a starboard bank along north at ``east_m``, the vehicle at ``(0, pos_e_m)``."""
    wall = np.zeros(N_WALL)
    wall[W_FOUND] = 1.0
    wall[W_N], wall[W_E] = 0.0, east_m
    wall[W_NN], wall[W_NE] = 0.0, -1.0  # from the wall towards the vehicle
    wall[W_TN], wall[W_TE] = 1.0, 0.0
    wall[W_DIST] = east_m - pos_e_m
    return wall


def _hold(wall: np.ndarray, points: list[tuple[float, float]], pos_e_m: float) -> float:
    pts = np.array(points, dtype=np.float64).reshape(-1, 2)
    return hold_out_for_protrusion(wall, pts[:, 0].copy(), pts[:, 1].copy(), pts.shape[0], 0.0, pos_e_m,
                                   4.0, 10.0, 8.0)


def test_a_boat_close_ahead_holds_the_vehicle_out_by_its_excess() -> None:
    """Bank at 10 m east, vehicle at 2 m east: 8 m off, 4 m beyond the 4 m standoff. Its S-turns in
    and out take 2 x 12 m, so with an 8 m lookahead a boat whose front stands 5 m out of the bank 20 m
    ahead lies in the way out: the line moves 4 m towards the vehicle (its excess, not the boat's
    5 m), and the vehicle holds its offset. The same boat 40 m ahead (beyond 32 m) holds nothing."""
    wall = _starboard_wall_at(10.0, 2.0)
    boat_front = [(20.0, 5.0), (21.0, 4.8), (23.0, 5.3)]
    assert _hold(wall, boat_front + [(5.0, 10.0), (15.0, 10.1)], 2.0) == pytest.approx(4.0)
    assert wall[W_DIST] == pytest.approx(4.0)
    assert wall[W_E] == pytest.approx(6.0)
    far = _starboard_wall_at(10.0, 2.0)
    assert _hold(far, [(40.0, 5.0), (41.0, 4.8)], 2.0) == 0.0
    assert far[W_DIST] == pytest.approx(8.0)


def test_a_bend_of_the_wall_or_a_vehicle_on_its_standoff_holds_nothing() -> None:
    """The bank bending towards the track stands out further still beyond the horizon: a bend, which
    the vehicle follows in; and a vehicle on its standoff (1 m in excess, within a line's width) has
    nowhere to be held from."""
    bend = [(float(a), 10.0 - 0.15 * max(a - 10.0, 0.0)) for a in range(0, 45, 3)]
    wall = _starboard_wall_at(10.0, 2.0)
    assert _hold(wall, bend, 2.0) == 0.0
    assert wall[W_DIST] == pytest.approx(8.0)
    near = _starboard_wall_at(10.0, 5.0)
    assert _hold(near, [(20.0, 7.0)], 5.0) == 0.0


# a 20 m canal along north, its starboard bank at 10 m east, three boats of 2.9-3.0 m moored 22-28 m
# apart (edge to edge) at it, each standing 5.5 m out of the bank; 0.18 m/s of current onto it
CLOSE_BOATS = [((60.0, 7.4), 2.9), ((89.0, 7.2), 2.95), ((122.0, 7.35), 3.0)]


@pytest.mark.parametrize("kind", ["carrot", "los", "apf", "fixed_fuzzy"])
def test_boats_moored_close_together_are_passed_without_a_contact(kind: str) -> None:
    """Past the first boat the bank behind it is the wall again, 9-10 m off, and the reference led
    the vehicle in; the next boat stood 5.5 m out of the bank 22 m on, and on arcs of 10 m the vehicle
    could not turn out again in time. The carrot and LOS, whose course follows the reference alone,
    touched a boat on all 8 of these seeds, the APF on 2, the hand-written rules on 1 (the bundled
    ACO-PSO set on 5); now every one holds its offset across the gaps (closest 1.8-2.9 m)."""
    centre = np.array([[0.0, 0.0], [200.0, 0.0]])
    scenario = canal_scenario(centre, 20.0, "starboard", current_mps=(0.0, 0.18), gust_sigma_mps=0.05,
                              kind=kind, obstacles=CLOSE_BOATS)
    seeds = tuple(range(8))
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in seeds], record_pings=False)
    for b in range(len(seeds)):
        metrics = compute_metrics(result, b)
        assert metrics["reached_goal"]
        assert metrics["collisions"] == 0, f"seed {seeds[b]}: {metrics['min_clearance_m']:.2f} m"
        # off the bank by the standoff from the boats' sides, which stand 5.5 m out of it, and the
        # swing round them (4.2-5.3 m); a vehicle that crossed into the bank behind a boat: 16 m
        assert metrics["wall_distance_rmse_m"] < 6.0

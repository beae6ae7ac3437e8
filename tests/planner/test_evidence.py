"""Dempster-Shafer evidence (planner.evidence) against the worked examples of NOTES 1 and the rule's
algebra (masses sum to 1, commutative, associative, vacuous identity, conflict in [0, 1])."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planner.evidence import combine, combine_masses, evidence_layers, murphy_evidence, murphy_masses

FAST = settings(max_examples=200, deadline=None)
ATOL = 1e-9


@st.composite
def bpas(draw: st.DrawFn) -> tuple[float, float, float]:
    """A basic probability assignment (m(O), m(E), m(Theta)) with the masses summing to 1."""
    occ = draw(st.floats(0.0, 1.0))
    emp = draw(st.floats(0.0, 1.0)) * (1.0 - occ)
    return occ, emp, 1.0 - occ - emp


def _combine3(m1: tuple[float, ...], m2: tuple[float, ...]) -> tuple[float, float, float, float]:
    occ, emp, conflict = combine(m1[0], m1[1], m2[0], m2[1])
    return occ, emp, 1.0 - occ - emp, conflict


# ---- worked examples (NOTES 1) ---------------------------------------------------------------------

@pytest.mark.parametrize(
    ("m1", "m2", "fused", "conflict"),
    [
        ((0.4, 0.0, 0.6), (0.6, 0.0, 0.4), (0.76, 0.0, 0.24), 0.0),
        ((0.4, 0.0, 0.6), (0.0, 0.6, 0.4), (0.2105, 0.4737, 0.3158), 0.24),
        ((0.0, 0.0, 1.0), (0.3, 0.5, 0.2), (0.3, 0.5, 0.2), 0.0),  # vacuous start (eq 4)
        ((0.5, 0.5, 0.0), (0.5, 0.5, 0.0), (0.5, 0.5, 0.0), 0.5),  # K = .25 + .25; (.25/.5, .25/.5)
    ],
)
def test_combine_worked_examples(m1: tuple[float, ...], m2: tuple[float, ...], fused: tuple[float, ...],
                                 conflict: float) -> None:
    occ, emp, unk, k = _combine3(m1, m2)
    assert (occ, emp, unk) == pytest.approx(fused, abs=5e-5)
    assert k == pytest.approx(conflict, abs=1e-12)
    vec, k_vec = combine_masses(m1, m2)
    np.testing.assert_allclose(vec, fused, atol=5e-5)
    assert float(k_vec) == pytest.approx(conflict, abs=1e-12)


def test_conflicting_example_exact_fractions() -> None:
    # (0.4, 0, 0.6) + (0, 0.6, 0.4): K = 0.24, m(O) = 0.16/0.76, m(E) = 0.36/0.76, m(T) = 0.24/0.76
    occ, emp, unk, k = _combine3((0.4, 0.0, 0.6), (0.0, 0.6, 0.4))
    assert (occ, emp, unk, k) == pytest.approx((4 / 19, 9 / 19, 6 / 19, 0.24), abs=1e-12)


@pytest.mark.parametrize(
    ("r_m", "alpha_deg", "expected"),
    [
        (6.0, 5.0, 0.5333333333),  # ((10-6)/10 + (15-5)/15) / 2
        (3.5, 0.0, 0.825),  # ((10-3.5)/10 + 1) / 2
        (0.0, 0.0, 1.0),
        (10.0, 15.0, 0.0),  # edge of range and of the beam
        (12.0, 20.0, 0.0),  # beyond both: clipped, never negative
    ],
)
def test_murphy_evidence_weight(r_m: float, alpha_deg: float, expected: float) -> None:
    assert murphy_evidence(r_m, math.radians(alpha_deg), 10.0, math.radians(15.0)) == pytest.approx(
        expected, abs=1e-9)


def test_murphy_region_one_worked_example() -> None:
    # R = 10, r = s = 6, beta = 15 deg, alpha = 5 deg, Max_occ = 0.98 -> m(O) = 0.5227
    masses = murphy_masses(6.0, math.radians(5.0), 6.0, 10.0, math.radians(15.0), 0.5, max_occupied=0.98)
    np.testing.assert_allclose(masses, [0.5227, 0.0, 0.4773], atol=5e-5)


def test_murphy_region_two_worked_example() -> None:
    # R = 10, r = 3.5 < s - tolerance, beta = 15 deg, alpha = 0 -> m(E) = 0.825
    masses = murphy_masses(3.5, 0.0, 6.0, 10.0, math.radians(15.0), 0.5)
    np.testing.assert_allclose(masses, [0.0, 0.825, 0.175], atol=1e-12)


@pytest.mark.parametrize(
    ("r_m", "region"),
    [(1.0, "empty"), (5.5, "empty"), (5.6, "occupied"), (6.0, "occupied"), (6.4, "occupied"),
     (6.5, "vacuous"), (9.0, "vacuous")],
)
def test_murphy_regions_along_the_beam(r_m: float, region: str) -> None:
    """Measured 6 m, tolerance 0.5 m: region II up to 5.5 m, region I (5.5, 6.5), nothing beyond."""
    occ, emp, unk = murphy_masses(r_m, 0.0, 6.0, 10.0, math.radians(15.0), 0.5)
    assert occ + emp + unk == pytest.approx(1.0, abs=1e-12)
    assert (occ > 0.0, emp > 0.0) == {"empty": (False, True), "occupied": (True, False),
                                      "vacuous": (False, False)}[region]


def test_murphy_masses_vectorised_and_symmetric_in_alpha() -> None:
    r = np.array([[1.0, 3.5], [6.0, 8.0]])
    alpha = np.radians([[2.0, -2.0], [-5.0, 5.0]])
    masses = murphy_masses(r, alpha, 6.0, 10.0, math.radians(15.0), 0.5)
    assert masses.shape == (2, 2, 3)
    mirrored = murphy_masses(r, -alpha, 6.0, 10.0, math.radians(15.0), 0.5)
    np.testing.assert_array_equal(masses, mirrored)
    np.testing.assert_allclose(masses.sum(axis=-1), 1.0, atol=1e-12)


def test_murphy_evidence_is_symmetric_in_alpha() -> None:
    # murphy_masses takes |alpha|: weight 0.5333 either side of the axis; murphy_evidence gives 0.7 at -5 deg
    plus = murphy_evidence(6.0, math.radians(5.0), 10.0, math.radians(15.0))
    minus = murphy_evidence(6.0, math.radians(-5.0), 10.0, math.radians(15.0))
    assert minus == pytest.approx(plus, abs=1e-12)


# ---- properties of Dempster's rule ------------------------------------------------------------------

@FAST
@given(bpas(), bpas())
def test_fused_masses_are_a_bpa(m1: tuple[float, ...], m2: tuple[float, ...]) -> None:
    occ, emp, unk, conflict = _combine3(m1, m2)
    assert 0.0 <= conflict <= 1.0 + 1e-12
    # Dempster's rule is undefined at total conflict, and ill-conditioned next to it: 1 - K loses
    # its digits to cancellation (m1 = (1, 0, 0), m2 = (1.1e-9, 1 - 1.1e-9, 0) gives m(O) = 1 + 5e-8;
    # the grid renormalises a sum above 1, occupancy_grid._fuse_cells)
    assume(conflict < 1.0 - 1e-6)
    assert -1e-12 <= occ <= 1.0 + 1e-12
    assert -1e-12 <= emp <= 1.0 + 1e-12
    assert -1e-12 <= unk <= 1.0 + 1e-12
    fused, _ = combine_masses(m1, m2)
    assert float(fused.sum()) == pytest.approx(1.0, abs=1e-9)
    assert np.all(fused >= -1e-12)


@FAST
@given(bpas(), bpas())
def test_combine_is_commutative(m1: tuple[float, ...], m2: tuple[float, ...]) -> None:
    assert _combine3(m1, m2) == pytest.approx(_combine3(m2, m1), abs=1e-12)


@FAST
@given(bpas(), bpas(), bpas())
def test_combine_is_associative(m1: tuple[float, ...], m2: tuple[float, ...], m3: tuple[float, ...]) -> None:
    *m12, k12 = _combine3(m1, m2)
    *m23, k23 = _combine3(m2, m3)
    assume(k12 < 0.9 and k23 < 0.9)
    *left, k_left = _combine3(tuple(m12), m3)
    *right, k_right = _combine3(m1, tuple(m23))
    assume(k_left < 0.9 and k_right < 0.9)  # no (near) total conflict: the normalisation is well posed
    assert left == pytest.approx(right, abs=1e-9)


@FAST
@given(bpas())
def test_vacuous_bpa_is_the_identity(m: tuple[float, ...]) -> None:
    occ, emp, unk, conflict = _combine3(m, (0.0, 0.0, 1.0))
    assert conflict == 0.0
    assert (occ, emp, unk) == pytest.approx(m, abs=1e-12)
    fused, k = combine_masses((0.0, 0.0, 1.0), m)
    np.testing.assert_allclose(fused, m, atol=1e-12)
    assert float(k) == 0.0


@FAST
@given(bpas(), bpas())
def test_conflict_formula(m1: tuple[float, ...], m2: tuple[float, ...]) -> None:
    *_, conflict = _combine3(m1, m2)
    assert conflict == pytest.approx(m1[0] * m2[1] + m1[1] * m2[0], abs=1e-15)


@FAST
@given(st.lists(st.tuples(bpas(), bpas()), min_size=1, max_size=20))
def test_combine_masses_matches_scalar_combine(
        pairs: list[tuple[tuple[float, ...], tuple[float, ...]]]) -> None:
    m1 = np.array([p[0] for p in pairs])
    m2 = np.array([p[1] for p in pairs])
    fused, conflict = combine_masses(m1, m2)
    assert fused.shape == (len(pairs), 3)
    assert conflict.shape == (len(pairs),)
    for row, (a, b) in enumerate(pairs):
        occ, emp, unk, k = _combine3(a, b)
        assume(k < 1.0 - 1e-6)
        np.testing.assert_allclose(fused[row], [occ, emp, unk], atol=1e-9)
        assert conflict[row] == pytest.approx(k, abs=1e-15)


def test_combine_masses_broadcasts() -> None:
    grid = np.tile([0.2, 0.3, 0.5], (4, 5, 1))
    fused, conflict = combine_masses(grid, [0.6, 0.0, 0.4])
    assert fused.shape == (4, 5, 3)
    assert conflict.shape == (4, 5)
    occ, emp, unk, k = _combine3((0.2, 0.3, 0.5), (0.6, 0.0, 0.4))
    np.testing.assert_allclose(fused, np.broadcast_to([occ, emp, unk], (4, 5, 3)), atol=1e-12)
    np.testing.assert_allclose(conflict, k, atol=1e-15)


def test_total_conflict_scalar_leaves_the_cell_unknown() -> None:
    occ, emp, conflict = combine(1.0, 0.0, 0.0, 1.0)
    assert conflict == 1.0
    assert (occ, emp) == (0.0, 0.0)


def test_total_conflict_vectorised_is_a_bpa_like_scalar() -> None:
    fused, conflict = combine_masses([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    assert float(conflict) == 1.0
    np.testing.assert_allclose(fused, [0.0, 0.0, 1.0])


# ---- layers ------------------------------------------------------------------------------------------

def test_evidence_layers_example() -> None:
    layers = evidence_layers([0.2, 0.0], [0.3, 1.0])
    np.testing.assert_allclose(layers["belief"], [0.2, 0.0])
    np.testing.assert_allclose(layers["plausibility"], [0.7, 0.0])
    np.testing.assert_allclose(layers["unknown"], [0.5, 0.0])
    np.testing.assert_allclose(layers["pignistic"], [0.45, 0.0])  # 0.2 + 0.5/2


@FAST
@given(st.lists(bpas(), min_size=1, max_size=30))
def test_pignistic_between_belief_and_plausibility(masses: list[tuple[float, ...]]) -> None:
    m = np.array(masses)
    layers = evidence_layers(m[:, 0], m[:, 1])
    np.testing.assert_allclose(layers["pignistic"], m[:, 0] + 0.5 * m[:, 2], atol=1e-12)
    np.testing.assert_allclose(layers["unknown"], m[:, 2], atol=1e-12)
    assert np.all(layers["belief"] <= layers["pignistic"] + 1e-12)
    assert np.all(layers["pignistic"] <= layers["plausibility"] + 1e-12)
    assert np.all((layers["pignistic"] >= 0.0) & (layers["pignistic"] <= 1.0))

"""Golden histories: every example mission, two seeds, bit-identical to the recorded digests.

The digests in ``golden_histories.json`` were recorded before the closed loop was split into phases;
a change that moves them on purpose regenerates them in that same commit and says why
(``tests/planner/golden_histories.py``).
"""

from __future__ import annotations

import pytest

from tests.planner.golden_histories import SEEDS, example_scenarios, fly, load_golden, run_digests

GOLDEN = load_golden()
SCENARIOS = example_scenarios()


def test_every_example_mission_has_recorded_digests() -> None:
    assert sorted(GOLDEN) == sorted(SCENARIOS)
    assert all(sorted(GOLDEN[name]) == sorted(str(seed) for seed in SEEDS) for name in GOLDEN)


@pytest.mark.parametrize("name", sorted(SCENARIOS))
@pytest.mark.parametrize("seed", SEEDS)
def test_a_run_alone_matches_its_golden_digests(name: str, seed: int) -> None:
    assert run_digests(fly(SCENARIOS[name], (seed,)), 0) == GOLDEN[name][str(seed)]


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_the_seeds_flown_as_one_batch_match_the_same_digests(name: str) -> None:
    """The batch (parallel kernel, shared workspace) must give each vehicle its run alone."""
    result = fly(SCENARIOS[name], SEEDS)
    assert [run_digests(result, b) for b in range(len(SEEDS))] == [GOLDEN[name][str(s)] for s in SEEDS]

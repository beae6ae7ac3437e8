"""Compile a mission and fly it: the one path from an ``auv-mission/1`` document to a flown result.

The CLI's ``run``, ``compare`` and ``bench``, the workers' runs and sweeps (``server.jobs.tasks``), the
live runs and the plots all fly through ``fly``; ``compile_flight`` is the compile step they share.
A vehicle's random streams come from its seed alone (``numpy.random.default_rng(seed)``), so a seed
flown alone, in a batch, live or in a worker gives the same run.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from missions.compile import compile_mission
from missions.schema import Mission
from planner.fuzzy import FuzzyRules
from planner.scenario import Scenario
from planner.sim_result import SimResult
from planner.simulator import CHUNK_STEPS, FrameCallback, simulate

__all__ = ["compile_flight", "fly"]


def compile_flight(mission: Mission, planner_kind: str | None = None, seed: int | None = None,
                   rules: FuzzyRules | None = None) -> Scenario:
    """The scenario of ``mission`` flown by ``planner_kind`` (default: its own) with ``rules``."""
    return compile_mission(mission, planner_kind=planner_kind, seed=seed, rules=rules)


def fly(scenario: Scenario, seeds: Sequence[int] | None = None, *, record_pings: bool | None = None,
        on_frame: FrameCallback | None = None, chunk_steps: int = CHUNK_STEPS) -> SimResult:
    """Fly one vehicle per seed (default: the scenario's own seed), all in one batch.

    ``record_pings`` keeps every raw ping (default: for a batch of one); ``on_frame`` sees every
    ``chunk_steps`` steps and ends the flight by returning False (see ``planner.simulator.simulate``).
    """
    chosen = [scenario.sim.seed] if seeds is None else list(seeds)
    return simulate(scenario, rngs=[np.random.default_rng(seed) for seed in chosen],
                    record_pings=record_pings, on_frame=on_frame, chunk_steps=chunk_steps)

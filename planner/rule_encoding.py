"""A rule base as one real vector, for the optimisers (SPEC 4.6; Juang's encoding).

The antecedent structure is kept from a template rule base (by default the hand-written one): an
input a template rule ignores ("don't care") stays ignored, so the vector holds, per rule, the
centre and width of each input the rule uses, then its six consequent gains::

    [c_p,i, s_p,i for the inputs rule p uses] ... [k_att, k_rep, d_max_m, xi, lambda, speed_factor]_p

Bounds: centres in [0, 1] (inputs are scaled to [0, 1]); widths in [0.05, 1] (Juang's floor 0.05);
``k_att`` [0.1, 3], ``k_rep`` [0, 150], ``d_max_m`` [2, 25], ``xi`` [0, 2], ``lambda`` [0, 1],
``speed_factor`` [0.2, 1.2]. With the fixed template that is 2 x 15 + 8 x 6 = 78 dimensions; the
``open_water`` scope holds only the consequents of rules 0, 6 and 7 (18 dimensions).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.errors import PlannerError
from planner.fuzzy import DONT_CARE_WIDTH, N_CONSEQUENTS, FuzzyRules, fixed_rules
from planner.kinds import TUNING_SCOPES

__all__ = ["RuleEncoding", "CONSEQUENT_BOUNDS", "WIDTH_BOUNDS", "TUNING_SCOPES", "OPEN_WATER_RULES"]

WIDTH_BOUNDS = (0.05, 1.0)
CONSEQUENT_BOUNDS = ((0.1, 3.0), (0.0, 150.0), (2.0, 25.0), (0.0, 2.0), (0.0, 1.0), (0.2, 1.2))


OPEN_WATER_RULES = (0, 6, 7)  # cruise, goal near, fast and clear ahead (see ``fixed_rules``)


@dataclass(frozen=True, eq=False)
class RuleEncoding:
    """Maps vectors ``(N,)`` / populations ``(S, N)`` to rule bases shaped like ``template``.

    ``tuned`` lists the rules whose consequents the vector holds (None: all) and ``antecedents``
    whether it holds the membership centres and widths; what it does not hold stays as in the
    template. ``cautious`` bounds each rule's caution by the template's: ``k_rep`` and ``d_max_m``
    no lower, ``speed_factor`` no higher.
    """

    template: FuzzyRules
    tuned: tuple[int, ...] | None = None
    antecedents: bool = True
    cautious: bool = False

    @classmethod
    def default(cls) -> RuleEncoding:
        return cls(fixed_rules())

    @classmethod
    def for_scope(cls, scope: str) -> RuleEncoding:
        """``all``: the 78-D encoding; ``open_water``: only the consequents of the rules for open
        water (cruise, goal near, fast and clear ahead; 18-D), the obstacle rules and every
        membership as hand-written; ``cautious``: every consequent (48-D), none less cautious than
        written (repulsion and its reach no lower, speed no higher), memberships as written. A
        mission without obstacles gives the obstacle rules nothing to learn from but the followed
        wall (or the target); these scopes keep more of the caution they were written for
        (docs/RESULTS.md measures them)."""
        if scope == "all":
            return cls.default()
        if scope == "open_water":
            return cls(fixed_rules(), tuned=OPEN_WATER_RULES, antecedents=False)
        if scope == "cautious":
            return cls(fixed_rules(), antecedents=False, cautious=True)
        raise PlannerError(f"tuning scope must be one of {', '.join(TUNING_SCOPES)}")

    @property
    def used(self) -> NDArray[np.bool_]:
        """``(8, 9)``: inputs each rule uses."""
        return self.template.widths < DONT_CARE_WIDTH

    def _tunes(self, p: int) -> bool:
        return self.tuned is None or p in self.tuned

    @property
    def size(self) -> int:
        n_rules = self.template.centres.shape[0]
        tuned = sum(self._tunes(p) for p in range(n_rules))
        return int((2 * self.used.sum() if self.antecedents else 0) + tuned * N_CONSEQUENTS)

    def bounds(self, trust: float | None = None) -> NDArray[np.float64]:
        """``(N, 2)`` box of the encoding; with ``trust`` in (0, 1], only the template's value plus or
        minus ``trust`` times each full range (clipped to it): a trust region that fine-tunes the
        hand-written rules instead of replacing them, so the caution they encode survives in
        situations the training missions never show (an obstacle on a canal trained without one)."""
        box = self._full_box()
        if trust is None:
            return box
        if not 0.0 < trust <= 1.0:
            raise PlannerError("trust must be in (0, 1]")
        centre = np.clip(self._vector(self.template), box[:, 0], box[:, 1])
        half = trust * (box[:, 1] - box[:, 0])
        return np.stack([np.maximum(box[:, 0], centre - half), np.minimum(box[:, 1], centre + half)], axis=1)

    def _full_box(self) -> NDArray[np.float64]:
        rows: list[tuple[float, float]] = []
        for p in range(self.template.centres.shape[0]):
            if self.antecedents:
                for _ in np.nonzero(self.used[p])[0]:
                    rows.append((0.0, 1.0))
                    rows.append(WIDTH_BOUNDS)
            if self._tunes(p):
                if self.cautious:
                    k_att, k_rep, d_max, xi, lam, speed = CONSEQUENT_BOUNDS
                    own = self.template.consequents[p]
                    rows.extend((k_att, (own[1], k_rep[1]), (own[2], d_max[1]), xi, lam, (speed[0], own[5])))
                else:
                    rows.extend(CONSEQUENT_BOUNDS)
        return np.array(rows, dtype=np.float64)

    def encode(self, rules: FuzzyRules) -> NDArray[np.float64]:
        """The vector of ``rules`` (which must share the template's structure), clipped to bounds."""
        box = self._full_box()
        return np.clip(self._vector(rules), box[:, 0], box[:, 1])

    def _vector(self, rules: FuzzyRules) -> NDArray[np.float64]:
        if not np.array_equal(rules.widths < DONT_CARE_WIDTH, self.used):
            raise PlannerError("rules do not share the encoding's antecedent structure")
        parts: list[float] = []
        for p in range(rules.centres.shape[0]):
            if self.antecedents:
                for i in np.nonzero(self.used[p])[0]:
                    parts.extend((float(rules.centres[p, i]), float(rules.widths[p, i])))
            if self._tunes(p):
                parts.extend(float(v) for v in rules.consequents[p])
        return np.array(parts)

    def decode(self, vector: ArrayLike, name: str = "optimised") -> FuzzyRules:
        """The rule base of one vector ``(N,)``."""
        v = np.asarray(vector, dtype=np.float64).reshape(-1)
        if v.shape[0] != self.size:
            raise PlannerError(f"rule vector has {v.shape[0]} values, the encoding needs {self.size}")
        return self._decode_rows(v[None, :], name)[0]

    def decode_population(self, population: ArrayLike) -> list[FuzzyRules]:
        """Rule bases of a population ``(S, N)``."""
        rows = np.atleast_2d(np.asarray(population, dtype=np.float64))
        if rows.ndim != 2 or rows.shape[1] != self.size:
            raise PlannerError(f"rule vectors have {rows.shape[-1]} values, the encoding needs {self.size}")
        return self._decode_rows(rows, "optimised")

    def _decode_rows(self, rows: NDArray[np.float64], name: str) -> list[FuzzyRules]:
        """Rule bases of ``rows (S, N)``: every row scattered into the template's arrays at once
        (the optimiser decodes 60 candidates per iteration)."""
        centre_at, width_at, consequent_at = self._slots
        n = rows.shape[0]
        centres = np.tile(self.template.centres.reshape(1, -1), (n, 1))
        widths = np.tile(self.template.widths.reshape(1, -1), (n, 1))
        consequents = np.tile(self.template.consequents.reshape(1, -1), (n, 1))
        centres[:, centre_at[1]] = rows[:, centre_at[0]]
        widths[:, width_at[1]] = np.maximum(rows[:, width_at[0]], WIDTH_BOUNDS[0])
        consequents[:, consequent_at[1]] = rows[:, consequent_at[0]]
        lo = np.array([b[0] for b in CONSEQUENT_BOUNDS])
        hi = np.array([b[1] for b in CONSEQUENT_BOUNDS])
        shape_c = self.template.centres.shape
        shape_k = self.template.consequents.shape
        clipped = np.clip(consequents.reshape(n, *shape_k), lo, hi)
        return [FuzzyRules(centres[s].reshape(shape_c), widths[s].reshape(shape_c), clipped[s], name=name)
                for s in range(n)]

    @cached_property
    def _slots(self) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
        """Where the vector's values go: ``(2, k)`` arrays of (vector index, flat index into the
        template's centres / widths / consequents), in the order of the module docstring."""
        n_inputs = self.template.centres.shape[1]
        centre_at: list[tuple[int, int]] = []
        width_at: list[tuple[int, int]] = []
        consequent_at: list[tuple[int, int]] = []
        k = 0
        for p in range(self.template.centres.shape[0]):
            if self.antecedents:
                for i in np.nonzero(self.used[p])[0]:
                    centre_at.append((k, p * n_inputs + int(i)))
                    width_at.append((k + 1, p * n_inputs + int(i)))
                    k += 2
            if self._tunes(p):
                consequent_at.extend((k + c, p * N_CONSEQUENTS + c) for c in range(N_CONSEQUENTS))
                k += N_CONSEQUENTS

        def as_array(pairs: list[tuple[int, int]]) -> NDArray[np.intp]:
            return np.array(pairs, dtype=np.intp).reshape(-1, 2).T

        return as_array(centre_at), as_array(width_at), as_array(consequent_at)

"""A rule base as one real vector, for the optimisers (SPEC 4.6; Juang's encoding).

The antecedent structure is kept from a template rule base (by default the hand-written one): an
input a template rule ignores ("don't care") stays ignored, so the vector holds, per rule, the
centre and width of each input the rule uses, then its six consequent gains::

    [c_p,i, s_p,i for the inputs rule p uses] ... [k_att, k_rep, d_max_m, xi, lambda, speed_factor]_p

Bounds: centres in [0, 1] (inputs are scaled to [0, 1]); widths in [0.05, 1] (Juang's floor 0.05);
``k_att`` [0.1, 3], ``k_rep`` [0, 150], ``d_max_m`` [2, 25], ``xi`` [0, 2], ``lambda`` [0, 1],
``speed_factor`` [0.2, 1.2]. With the fixed template that is 2 x 15 + 8 x 6 = 78 dimensions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.errors import PlannerError
from planner.fuzzy import DONT_CARE_WIDTH, N_CONSEQUENTS, FuzzyRules, fixed_rules

__all__ = ["RuleEncoding", "CONSEQUENT_BOUNDS", "WIDTH_BOUNDS"]

WIDTH_BOUNDS = (0.05, 1.0)
CONSEQUENT_BOUNDS = ((0.1, 3.0), (0.0, 150.0), (2.0, 25.0), (0.0, 2.0), (0.0, 1.0), (0.2, 1.2))


@dataclass(frozen=True, eq=False)
class RuleEncoding:
    """Maps vectors ``(N,)`` / populations ``(S, N)`` to rule bases shaped like ``template``."""

    template: FuzzyRules

    @classmethod
    def default(cls) -> RuleEncoding:
        return cls(fixed_rules())

    @property
    def used(self) -> NDArray[np.bool_]:
        """``(8, 9)``: inputs each rule uses."""
        return self.template.widths < DONT_CARE_WIDTH

    @property
    def size(self) -> int:
        return int(2 * self.used.sum() + self.template.consequents.size)

    def bounds(self) -> NDArray[np.float64]:
        """``(N, 2)`` box of the encoding."""
        rows: list[tuple[float, float]] = []
        for p in range(self.template.centres.shape[0]):
            for _ in np.nonzero(self.used[p])[0]:
                rows.append((0.0, 1.0))
                rows.append(WIDTH_BOUNDS)
            rows.extend(CONSEQUENT_BOUNDS)
        return np.array(rows, dtype=np.float64)

    def encode(self, rules: FuzzyRules) -> NDArray[np.float64]:
        """The vector of ``rules`` (which must share the template's structure), clipped to bounds."""
        if not np.array_equal(rules.widths < DONT_CARE_WIDTH, self.used):
            raise PlannerError("rules do not share the encoding's antecedent structure")
        parts: list[float] = []
        for p in range(rules.centres.shape[0]):
            for i in np.nonzero(self.used[p])[0]:
                parts.extend((float(rules.centres[p, i]), float(rules.widths[p, i])))
            parts.extend(float(v) for v in rules.consequents[p])
        box = self.bounds()
        return np.clip(np.array(parts), box[:, 0], box[:, 1])

    def decode(self, vector: ArrayLike, name: str = "optimised") -> FuzzyRules:
        """The rule base of one vector ``(N,)``."""
        v = np.asarray(vector, dtype=np.float64).reshape(-1)
        if v.shape[0] != self.size:
            raise PlannerError(f"rule vector has {v.shape[0]} values, the encoding needs {self.size}")
        centres = self.template.centres.copy()
        widths = self.template.widths.copy()
        consequents = np.empty_like(self.template.consequents)
        k = 0
        for p in range(centres.shape[0]):
            for i in np.nonzero(self.used[p])[0]:
                centres[p, i] = v[k]
                widths[p, i] = max(v[k + 1], WIDTH_BOUNDS[0])
                k += 2
            consequents[p] = v[k:k + N_CONSEQUENTS]
            k += N_CONSEQUENTS
        lo = np.array([b[0] for b in CONSEQUENT_BOUNDS])
        hi = np.array([b[1] for b in CONSEQUENT_BOUNDS])
        return FuzzyRules(centres, widths, np.clip(consequents, lo, hi), name=name)

    def decode_population(self, population: ArrayLike) -> list[FuzzyRules]:
        """Rule bases of a population ``(S, N)``."""
        return [self.decode(row) for row in np.atleast_2d(np.asarray(population, dtype=np.float64))]

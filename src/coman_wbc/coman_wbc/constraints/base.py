"""Constraint kinds. All of them hold at every level of the stack (`stack << constraint`).

- `BoundConstraint`: box bounds lb <= qdot <= ub, intersected over all bound constraints. `level_dependent`
  ones (velocity limits with allocation) get the level index. Every bound constraint must contain qdot = 0
  (so that qdot = 0 is always feasible for bounds + contacts and no level can be infeasible by construction).
- `EqualityConstraint`: E qdot = e (hard, e.g. stance feet).
- `InequalityConstraint`: l <= C qdot <= u (hard, generic rows).
`rows` is the number of rows a row constraint contributes this tick; a change is a structural change (the
solver re-sizes the QPs once).
"""
from __future__ import annotations

import numpy as np


class Constraint:
    kind = "constraint"
    type_name = "constraint"

    def __init__(self, name: str):
        self.name = name
        self.model = None

    def bind(self, model) -> "Constraint":
        if self.model is model:
            return self
        if self.model is not None:
            raise ValueError(f"constraint {self.name!r} is already bound to another model")
        self.model = model
        self._bind(model)
        return self

    def _bind(self, model):
        pass

    def parameters(self) -> dict:
        return {"type": self.type_name}

    # `a << b << c` on constraints alone builds nothing: constraints attach to a Stack (see stack.py)
    def __repr__(self):
        return f"{type(self).__name__}({self.name!r})"


class BoundConstraint(Constraint):
    kind = "bounds"
    level_dependent = False

    def apply(self, state, dt: float, level: int, n_levels: int, lb: np.ndarray, ub: np.ndarray) -> None:
        """Intersect [lb, ub] (size nv, in place) with this constraint's bounds for `level` (0-based)."""
        raise NotImplementedError

    def same_for_all_levels(self, n_levels: int) -> bool:
        """Whether every level of a stack of n_levels gets the same bounds from this constraint."""
        return not self.level_dependent


class EqualityConstraint(Constraint):
    kind = "equality"

    @property
    def rows(self) -> int:
        raise NotImplementedError

    def update(self, state, dt: float, E: np.ndarray, e: np.ndarray) -> None:
        """Fill E (rows x nv) and e (rows) in place."""
        raise NotImplementedError


class InequalityConstraint(Constraint):
    kind = "inequality"

    @property
    def rows(self) -> int:
        raise NotImplementedError

    def update(self, state, dt: float, C: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        raise NotImplementedError

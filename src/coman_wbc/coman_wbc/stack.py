"""The stack of tasks, written like the paper:

    stack = (l_wrist + r_wrist + com + swing_foot) / (postural + min_effort) << joint_limits << velocity_limits

- `a + b` aggregates tasks in one level (soft priority: the level minimises sum_k w_k ||A_k qdot - b_k||^2,
  the paper's augmented Jacobian with weights beta_k = w_k);
- `s * task` scales the task's weight in its level (e.g. `beta * postural + (1 - beta) * min_effort`);
- `a / b` puts b at a lower priority than a (hard priority: a new QP below);
- `stack << c` adds a constraint to the whole stack (every level).
Python's precedence (`*` > `/`, `+` > `<<`) makes the parentheses around each level necessary, exactly as
in the paper's notation. A weight belongs to the task *in its level*: `task.weight` is only the weight the
task enters a level with; afterwards `stack.set_weight(name, w)` / `stack.weight(name)` are the truth.
"""
from __future__ import annotations

from .constraints.base import Constraint
from .tasks.base import Task


class Level:
    """One priority level: a list of [task, weight] entries."""

    def __init__(self, entries=()):
        self.entries = [[t, float(w)] for t, w in entries]

    @classmethod
    def of(cls, x) -> "Level":
        if isinstance(x, Level):
            return x
        if isinstance(x, Task):
            return cls([(x, x.weight)])
        raise TypeError(f"a level is made of tasks, not {type(x).__name__}")

    @property
    def tasks(self) -> list[Task]:
        return [t for t, _ in self.entries]

    def __add__(self, other):
        if isinstance(other, Stack):
            raise TypeError("`+` binds tighter than `/`: put parentheses around each level, "
                            "(a + b) / (c + d)")
        return Level(self.entries + Level.of(other).entries)

    def __radd__(self, other):
        if other == 0:  # sum([...])
            return self
        return Level.of(other) + self

    def __mul__(self, scale):
        s = float(scale)
        return Level([(t, w * s) for t, w in self.entries])

    __rmul__ = __mul__

    def __truediv__(self, other):
        return Stack.of(self) / other

    def __lshift__(self, constraint):
        return Stack.of(self) << constraint

    def __repr__(self):
        return " + ".join(f"{w:g}*{t.name}" if w != 1.0 else t.name for t, w in self.entries)


class Stack:
    """Levels (highest priority first) and the constraints that hold at every level."""

    def __init__(self, levels=(), constraints=()):
        self.levels = [Level.of(x) for x in levels]
        self.constraints = list(constraints)
        self._check()

    @classmethod
    def of(cls, x) -> "Stack":
        if isinstance(x, Stack):
            return x
        return cls([Level.of(x)])

    def _check(self):
        names, ids = set(), set()
        for level in self.levels:
            for t in level.tasks:
                if t.name in names:
                    raise ValueError(f"task name {t.name!r} appears twice in the stack")
                if id(t) in ids:
                    raise ValueError(f"task {t.name!r} appears twice in the stack")
                names.add(t.name)
                ids.add(id(t))
        cnames = set()
        for c in self.constraints:
            if not isinstance(c, Constraint):
                raise TypeError(f"`<<` takes constraints, not {type(c).__name__}")
            if c.name in cnames:
                raise ValueError(f"constraint name {c.name!r} appears twice")
            cnames.add(c.name)

    def __truediv__(self, other):
        other = Stack.of(other)
        return Stack(self.levels + other.levels, self.constraints + other.constraints)

    def __lshift__(self, constraint):
        cs = list(constraint) if isinstance(constraint, (list, tuple)) else [constraint]
        return Stack(self.levels, self.constraints + cs)

    # ------------------------------------------------------------------ lookup and runtime settings
    @property
    def tasks(self) -> dict[str, Task]:
        return {t.name: t for level in self.levels for t in level.tasks}

    def task(self, name: str) -> Task:
        try:
            return self.tasks[name]
        except KeyError:
            raise KeyError(f"no task {name!r}; tasks are {', '.join(self.tasks)}") from None

    def constraint(self, name: str) -> Constraint:
        for c in self.constraints:
            if c.name == name:
                return c
        raise KeyError(f"no constraint {name!r}; constraints are {', '.join(c.name for c in self.constraints)}")

    def _entry(self, name):
        for i, level in enumerate(self.levels):
            for entry in level.entries:
                if entry[0].name == name:
                    return i, entry
        raise KeyError(f"no task {name!r}; tasks are {', '.join(self.tasks)}")

    def weight(self, name: str) -> float:
        return self._entry(name)[1][1]

    def set_weight(self, name: str, weight: float) -> None:
        if weight < 0:
            raise ValueError("weights are >= 0")
        self._entry(name)[1][1] = float(weight)

    def set_active(self, name: str, active: bool = True) -> None:
        self.task(name).active = bool(active)

    def bind(self, model) -> "Stack":
        for t in self.tasks.values():
            t.bind(model)
        for c in self.constraints:
            c.bind(model)
        return self

    # ------------------------------------------------------------------ comparison
    def describe(self) -> dict:
        """A plain description (levels of (name, weight, active, parameters), constraints) to compare stacks."""
        return {
            "levels": [[{"name": t.name, "weight": round(w, 12), "active": t.active, **t.parameters()}
                        for t, w in level.entries] for level in self.levels],
            "constraints": [{"name": c.name, **c.parameters()} for c in self.constraints],
        }

    def __repr__(self):
        s = " / ".join(f"({lv!r})" for lv in self.levels)
        return s + "".join(f" << {c.name}" for c in self.constraints)

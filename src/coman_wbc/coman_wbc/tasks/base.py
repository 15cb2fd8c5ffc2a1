"""The task model (OpenSoT's A/b): a task is m rows A qdot = b, the solver minimises w ||A qdot - b||^2.

Every task
- fills its preallocated A (m x nv) and b (m) in place in `update(state, dt)` from the tick's `RobotState`;
- keeps `error` (m), the task-space error e = x - x_ref with the paper's sign (b = -lambda/dt * e + feedforward);
- has a `gain` lambda: the paper's / OpenSoT's dimensionless gain, the fraction of the error the task asks to
  correct in one control tick (OpenSoT's variable is the step dq = qdot dt, b = lambda e; ours is qdot, hence
  b = lambda e / dt). lambda / dt is the task's bandwidth in 1/s: for a bandwidth k, set lambda = k dt;
- has a `weight` (its default weight when it enters a level; the level keeps the weight, see stack.py) and
  an `active` flag. An inactive task is simply not stacked (its rows leave the level and the level's
  optimality constraints below; A is never zeroed, so no zero rows reach a solver); the solver rebuilds the
  QPs whose size changed.
Row selection: `task[rows]` (a slice, int list, or axis names such as `com["x", "y"]`) is a SubTask that
shares the parent's computation and stacks only those rows.
"""
from __future__ import annotations

import numpy as np

from .. import structure


class Task:
    """Base class. Subclasses set `axes` (row names) and implement `_bind(model)` and `update(state, dt)`."""

    axes: tuple[str, ...] = ()
    kind = "task"
    full_rank = False  # A has rank nv whatever the state (then the levels below are determined)
    constant_A = False  # A is set once at bind and never changes (the solver then copies it only once)

    def gram(self, state):
        """A^T A if the task knows it without the product (M for the M-weighted posture, I), else None."""
        return None

    def __init__(self, name: str, dim: int, gain: float = 1.0, weight: float = 1.0):
        self.name = name
        self.dim = int(dim)
        self.gain = float(gain)
        self.weight = float(weight)
        self._active = True
        self.model = None
        self.A = np.zeros((0, 0))
        self.b = np.zeros(self.dim)
        self.error = np.zeros(self.dim)

    @property
    def active(self) -> bool:
        return self._active

    @active.setter
    def active(self, value: bool) -> None:
        if bool(value) != self._active:
            self._active = bool(value)
            structure.changed()

    # -- lifecycle
    def bind(self, model) -> "Task":
        """Allocate A, b for a RobotModel and register what the model must compute. Idempotent."""
        if self.model is model:
            return self
        if self.model is not None:
            raise ValueError(f"task {self.name!r} is already bound to another model")
        self.model = model
        self.A = np.zeros((self.dim, model.nv))
        self.b = np.zeros(self.dim)
        self.error = np.zeros(self.dim)
        self._bind(model)
        return self

    def _bind(self, model) -> None:
        pass

    def update(self, state, dt: float) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def update_rows(self, state, dt: float, rows: tuple) -> None:
        """Fill at least `rows` of A, b and error (a SubTask's); by default all of them."""
        self.update(state, dt)

    def hold(self, state) -> None:
        """Set the reference to the current value (used at reset: hold the present posture)."""

    def set_reference(self, *args, **kwargs) -> None:
        raise TypeError(f"task {self.name!r} ({type(self).__name__}) takes no reference")

    def parameters(self) -> dict:
        """What defines the task (for describe() / equality of stacks)."""
        return {"type": self.kind, "gain": self.gain}

    # -- row selection
    def rows_of(self, key) -> np.ndarray:
        if isinstance(key, slice):
            return np.arange(self.dim)[key]
        if isinstance(key, str):
            key = (key,)
        if isinstance(key, (int, np.integer)):
            key = (int(key),)
        rows = []
        for k in key:
            if isinstance(k, str):
                if k not in self.axes:
                    raise KeyError(f"task {self.name!r} has axes {self.axes}, not {k!r}")
                rows.append(self.axes.index(k))
            else:
                rows.append(int(k) % self.dim)
        if len(set(rows)) != len(rows):
            raise ValueError("repeated rows in a selection")
        return np.array(rows, dtype=np.intp)

    def __getitem__(self, key) -> "SubTask":
        return SubTask(self, self.rows_of(key))

    # -- the stack syntax (see stack.py)
    def __add__(self, other):
        from ..stack import Level
        return Level.of(self) + other

    def __radd__(self, other):
        from ..stack import Level
        return other + Level.of(self)

    def __mul__(self, scale):
        from ..stack import Level
        return Level.of(self) * scale

    __rmul__ = __mul__

    def __truediv__(self, other):
        from ..stack import Stack
        return Stack.of(self) / other

    def __lshift__(self, constraint):
        from ..stack import Stack
        return Stack.of(self) << constraint

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, dim={self.dim})"


class SubTask(Task):
    """A task restricted to some rows of a parent task (e.g. the CoM in x and y only). `rows` is anything
    `Task.rows_of` reads; names of rows the parent only knows once bound (the joints of a postural task) are
    resolved at bind time."""

    kind = "subtask"

    def __init__(self, parent: Task, rows, name: str | None = None, weight: float | None = None):
        self.parent = parent
        self._key = rows
        self.rows = None
        if isinstance(rows, np.ndarray) and rows.dtype.kind == "i":
            self.rows = rows.astype(np.intp)
        elif parent.axes or parent.model is not None:
            self.rows = parent.rows_of(rows)
        if name is None:
            if self.rows is not None and parent.axes:
                labels = ",".join(parent.axes[r] for r in self.rows)
            else:
                labels = ",".join(map(str, rows)) if isinstance(rows, (list, tuple)) else str(rows)
            name = f"{parent.name}[{labels}]"
        super().__init__(name, 0 if self.rows is None else len(self.rows), gain=parent.gain,
                         weight=parent.weight if weight is None else weight)

    @property
    def constant_A(self):
        return self.parent.constant_A

    @property
    def gain(self):
        return self.parent.gain

    @gain.setter
    def gain(self, value):
        self.parent.gain = value

    def _bind(self, model):
        self.parent.bind(model)
        if self.rows is None:
            self.rows = self.parent.rows_of(self._key)
        self.dim = len(self.rows)
        self.axes = tuple(self.parent.axes[r] for r in self.rows) if self.parent.axes else ()
        # contiguous ascending rows (the position rows of a pose, the joints of a posture): A, b and error are
        # views of the parent's, which fills them in place, so nothing is copied per tick
        self._row_tuple = tuple(int(r) for r in self.rows)  # (what the parent's update_rows reads)
        r0 = int(self.rows[0]) if self.dim else 0
        self.contiguous = bool(self.dim) and np.array_equal(self.rows, np.arange(r0, r0 + self.dim))
        if self.contiguous:
            sl = slice(r0, r0 + self.dim)
            self.A, self.b, self.error = self.parent.A[sl], self.parent.b[sl], self.parent.error[sl]
        else:
            self.A = np.zeros((self.dim, model.nv))
            self.b = np.zeros(self.dim)
            self.error = np.zeros(self.dim)

    def update(self, state, dt):
        self.parent.update_rows(state, dt, self._row_tuple)
        if not self.contiguous:
            np.take(self.parent.A, self.rows, axis=0, out=self.A)
            np.take(self.parent.b, self.rows, out=self.b)
            np.take(self.parent.error, self.rows, out=self.error)

    def hold(self, state):
        self.parent.hold(state)

    def set_reference(self, *args, **kwargs):
        self.parent.set_reference(*args, **kwargs)

    @property
    def reference(self):
        return self.parent.reference

    def pose(self, state):
        return self.parent.pose(state)

    def parameters(self):
        return {"type": "subtask", "of": self.parent.name, "parent": self.parent.parameters(),
                "rows": None if self.rows is None else self.rows.tolist()}

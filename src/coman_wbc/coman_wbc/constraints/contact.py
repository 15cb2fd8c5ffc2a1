"""Stance-foot contacts and generic linear constraints.

Contact: for every frame in contact, J_frame qdot = e with 6 rows (the foot neither slides nor rotates). With
`gain` = 0, e = 0: the paper's anchored stance foot (J qdot = 0). With gain > 0 (default 1, per tick like every
lambda) the placement stored when the contact was set is tracked, e = -(gain/dt) [p - p_c; log3(R R_c^T)], which
removes the second-order drift of integrating q_d open loop: measured on the 10 cm reach of the right wrist
(Table I gains, 1 ms ticks) the feet drift 0.39 mm with gain 0, 26 um with 0.1, 4 um with 1. The right-hand
side is then not exactly 0, so qdot = 0 is feasible only up to that drift-sized term; the correction is capped
per tick at `max_linear_step` (m) / `max_angular_step` (rad), i.e. at max_step/dt as a velocity: a cap in m/s
would let the feet walk when the tick is long (0.01 m/s at dt = 0.01 is 0.1 mm per tick, less than one tick's
second-order drift near the velocity limits: the feet walked 23-65 mm over 1000 steps in bench/ik_opensot_protocol). WholeBodyIK re-anchors the contacts where the feet are whenever
it is re-seeded with a configuration (reset, tick(q, ...)).
Double support: `Contact(["l_sole", "r_sole"])`; single support: `set_frames(["l_sole"])` (a structural
change: the solver re-sizes its QPs once).
"""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .. import structure
from .base import EqualityConstraint, InequalityConstraint


class Contact(EqualityConstraint):
    type_name = "contact"

    def __init__(self, frames=("l_sole", "r_sole"), name: str = "contacts", gain: float = 1.0,
                 max_linear_step: float = 1e-3, max_angular_step: float = 1e-2):
        super().__init__(name)
        self.frames = tuple(frames)
        self.gain = float(gain)
        self.max_linear_step = float(max_linear_step)    # m per tick, cap of the drift correction
        self.max_angular_step = float(max_angular_step)  # rad per tick
        self._placements: dict[str, tuple] = {}  # frame -> (p_c, R_c^T) of the contact
        self._R_err = np.zeros((3, 3))
        self._views, self._views_of = None, None  # see _rows

    def _bind(self, model):
        self._ids = model.require(frames=self.frames)

    def set_frames(self, frames) -> None:
        """Set the frames in contact (their current placements become the contact placements at the next
        update)."""
        frames = tuple(frames)
        if len(frames) != len(self.frames):
            structure.changed()
        self.frames = frames
        self._placements = {k: v for k, v in self._placements.items() if k in self.frames}
        if self.model is not None:
            self._ids = self.model.require(frames=self.frames)

    @property
    def frame_ids(self) -> list[int]:
        """The model's ids of the frames in contact (after binding)."""
        return list(self._ids)

    def reset_placements(self) -> None:
        self._placements.clear()

    @property
    def rows(self) -> int:
        return 6 * len(self.frames)

    def update(self, state, dt, E, e):
        rows = self._rows(E, e)
        for (E_k, _, _), fid in zip(rows, self._ids):
            E_k[...] = state.jacobian(fid)
        if self.gain <= 0.0:
            e[:] = 0.0
            return
        R_err = self._R_err
        for (_, e_lin, e_ang), name, fid in zip(rows, self.frames, self._ids):
            oMf = state.placement(fid)
            ref = self._placements.get(name)
            if ref is None:  # anchored where the foot is now, as arrays (p_c, R_c^T)
                ref = self._placements[name] = (oMf.translation.copy(), oMf.rotation.T.copy())
            np.subtract(oMf.translation, ref[0], out=e_lin)
            np.dot(oMf.rotation, ref[1], out=R_err)
            e_ang[...] = pin.log3(R_err)
        e *= -self.gain / dt
        # the caps, per 3-vector [linear, angular] of every foot; rarely active: none can be when the whole of e
        # is shorter than the smaller cap, else the norms of the few 3-vectors on Python floats (cheaper than
        # the numpy calls that would compute them)
        caps = (self.max_linear_step / dt, self.max_angular_step / dt)
        if np.dot(e, e) <= min(caps) ** 2:
            return
        values = iter(e.tolist())
        for k, (x, y, z) in enumerate(zip(values, values, values)):
            norm = math.sqrt(x * x + y * y + z * z)
            cap = caps[k % 2]
            if norm > cap:
                e[3 * k:3 * k + 3] *= cap / norm

    def _rows(self, E, e):
        """Per frame: its 6 rows of E and the linear and angular 3 entries of e (views, remade only when the
        solver hands other arrays: it re-sizes the QPs when the number of frames changes)."""
        if self._views_of is None or self._views_of[0] is not E or self._views_of[1] is not e:
            self._views = [(E[6 * k:6 * k + 6], e[6 * k:6 * k + 3], e[6 * k + 3:6 * k + 6])
                           for k in range(len(self.frames))]
            self._views_of = (E, e)
        return self._views

    def parameters(self):
        return {"type": self.type_name, "frames": list(self.frames), "gain": self.gain,
                "max_linear_step": self.max_linear_step, "max_angular_step": self.max_angular_step}


class LinearConstraint(InequalityConstraint):
    """Generic l <= C qdot <= u (C: rows x nv in pinocchio's v order), set by the user with `set`. Keep 0
    inside [l, u] for the cycle to stay feasible by construction (otherwise a level may fail, and the cycle
    returns qdot = 0)."""

    type_name = "linear"

    def __init__(self, name: str, C=None, lower=None, upper=None):
        super().__init__(name)
        self.C = np.zeros((0, 0))
        self.lower = np.zeros(0)
        self.upper = np.zeros(0)
        if C is not None:
            self.set(C, lower, upper)

    def set(self, C, lower=None, upper=None):
        C = np.atleast_2d(np.asarray(C, dtype=float))
        n = C.shape[0]
        if n != self.C.shape[0]:
            structure.changed()
        self.C = C
        self.lower = np.full(n, -np.inf) if lower is None else np.broadcast_to(np.asarray(lower, float), (n,)).copy()
        self.upper = np.full(n, np.inf) if upper is None else np.broadcast_to(np.asarray(upper, float), (n,)).copy()

    @property
    def rows(self) -> int:
        return self.C.shape[0]

    def update(self, state, dt, C, lower, upper):
        C[:] = self.C
        lower[:] = self.lower
        upper[:] = self.upper

    def parameters(self):
        return {"type": self.type_name, "rows": self.rows}

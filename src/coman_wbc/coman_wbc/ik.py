"""WholeBodyIK: the front-end that owns the model, the stack and the hierarchical solver.

    ik = WholeBodyIK.from_yaml()                       # config/wbc_stack.yaml: the paper's Table I
    ik.set_reference("r_wrist", target_pose)           # pin.SE3 / 4x4 / [xyz qxyzw] / xyz
    qdot = ik.tick(None, dt)                           # solve at q_d, integrate q_d <- q_d (+) qdot dt
    ik.joint_positions(), ik.joint_velocities()        # in the project's joint order, for /cartesian/solution
    ik.status.ok, ik.status.levels, ik.errors()

State: `q` (pinocchio order, nq = 36) is the IK's own configuration q_d, integrated open loop; `tick(q, dt)`
re-seeds it with q first when q is given (e.g. from measured joints via `configuration_from_joints`).
"""
from __future__ import annotations

import time

import numpy as np

from .config import load_stack
from .integrator import integrate as _integrate
from .model import BASE_NV, RobotModel
from .solver import HierarchicalSolver, SolverSettings
from .stack import Stack


class WholeBodyIK:
    def __init__(self, stack: Stack, model: RobotModel | None = None, settings: SolverSettings | None = None,
                 q0: np.ndarray | None = None):
        self.model = model if model is not None else RobotModel()
        self.stack = stack.bind(self.model)
        self.solver = HierarchicalSolver(self.stack, self.model, settings)
        self.q = np.array(q0 if q0 is not None else self.model.home_configuration(), dtype=float)
        self.qdot = self.solver.qdot  # the solver's result array (filled in place every tick)
        self.reset(self.q)

    @classmethod
    def from_yaml(cls, source=None, model: RobotModel | None = None, q0=None, **settings) -> "WholeBodyIK":
        """From config/wbc_stack.yaml (or a path / dict); keyword arguments override solver settings."""
        model = model if model is not None else RobotModel()
        stack, s = load_stack(source)
        for k, v in settings.items():
            if not hasattr(s, k):
                raise TypeError(f"unknown solver setting {k!r}")
            setattr(s, k, v)
        return cls(stack, model, s, q0)

    @property
    def settings(self) -> SolverSettings:
        return self.solver.settings

    # ------------------------------------------------------------------ state
    def reset(self, q: np.ndarray | None = None, hold: bool = True) -> None:
        """Set q_d (default: keep it); with hold, every Cartesian/CoM reference becomes its present value; the
        contacts are re-anchored where the feet are; warm starts are dropped."""
        if q is not None:
            np.copyto(self.q, q)
        state = self.model.update(self.q)
        if hold:
            for t in self.stack.tasks.values():
                t.hold(state)
        self._reanchor_contacts()
        self.qdot[:] = 0.0
        self.solver.reset()

    def _reanchor_contacts(self) -> None:
        for c in self.stack.constraints:
            if hasattr(c, "reset_placements"):
                c.reset_placements()

    def configuration_from_joints(self, joints, base=None) -> np.ndarray:
        """A q with these joint positions (project order, or dict) and the base of q_d (or `base`)."""
        return self.model.q_from_joints(joints, base=base, out=self.q)

    def joint_positions(self) -> np.ndarray:
        """q_d's joints in the project's order."""
        return self.model.joints_from_q(self.q)

    def joint_velocities(self, qdot: np.ndarray | None = None) -> np.ndarray:
        """The last qdot's joint part in the project's order."""
        return self.model.joint_velocities(self.qdot if qdot is None else qdot)

    # ------------------------------------------------------------------ tasks and constraints
    def task(self, name: str):
        return self.stack.task(name)

    def constraint(self, name: str):
        return self.stack.constraint(name)

    def set_reference(self, name: str, reference, velocity=None) -> None:
        """Cartesian: a pose (world, or the task's base frame), optional twist; CoM: a position, optional
        velocity; postural: joint positions (project order or dict)."""
        t = self.stack.task(name)
        if velocity is None:
            t.set_reference(reference)
        else:
            t.set_reference(reference, velocity)

    def reference(self, name: str):
        return self.stack.task(name).reference

    def set_weight(self, name: str, weight: float) -> None:
        self.stack.set_weight(name, weight)

    def weight(self, name: str) -> float:
        return self.stack.weight(name)

    def set_gain(self, name: str, gain: float) -> None:
        self.stack.task(name).gain = float(gain)

    def set_active(self, name: str, active: bool = True) -> None:
        """Activate / deactivate a task (an inactive task is not stacked; the QPs are re-sized once)."""
        self.stack.set_active(name, active)

    def set_posture_beta(self, beta: float, postural: str = "postural", min_effort: str = "min_effort") -> None:
        """The paper's mixing of the last level: weight beta on the posture, 1 - beta on the minimum effort."""
        if not 0.0 <= beta <= 1.0:
            raise ValueError("beta is in [0, 1]")
        self.stack.set_weight(postural, beta)
        self.stack.set_weight(min_effort, 1.0 - beta)

    def set_contacts(self, frames, constraint: str = "contacts") -> None:
        """Frames in contact (e.g. ["l_sole", "r_sole"] double support, ["l_sole"] single support)."""
        self.stack.constraint(constraint).set_frames(frames)

    # ------------------------------------------------------------------ the cycle
    def tick(self, q: np.ndarray | None, dt: float, integrate: bool = True) -> np.ndarray:
        """One cycle: (re-seed q_d with q if given, re-anchoring the contacts,) update the model at q_d, solve
        the stack, and (if
        `integrate`) q_d <- q_d (+) qdot dt with the joints clipped to their limits. Returns qdot (pinocchio v
        order, a copy). `status` and `errors()` describe the cycle (errors at the configuration solved)."""
        if dt <= 0:
            raise ValueError("dt must be > 0")
        t0 = time.perf_counter()
        if q is not None:  # re-seeded: the feet are where q puts them
            np.copyto(self.q, q)
            self._reanchor_contacts()
        state = self.model.update(self.q)
        t1 = time.perf_counter()
        self.solver.solve(state, dt)  # into self.qdot
        status = self.solver.status
        status.t_model = t1 - t0
        if integrate:
            _integrate(self.model, self.q, self.qdot, dt, out=self.q)
        status.t_total = time.perf_counter() - t0
        return self.qdot.copy()

    @property
    def status(self):
        return self.solver.status

    def errors(self) -> dict[str, np.ndarray]:
        """Task-space error e = x - x_ref of every active task at the last solved configuration."""
        return {name: t.error.copy() for name, t in self.stack.tasks.items() if t.active}

    def velocity_with_contacts(self, joint_velocities: np.ndarray, constraint: str = "contacts") -> np.ndarray:
        """The velocity (pinocchio v) of joint velocities (29, project order) whose base twist keeps the frames of
        the contact constraint still (least squares), as the stack's contacts make the IK's own qdot; at the last
        updated configuration. (What another IK's published q_d velocities meant, for a takeover.)"""
        state, model = self.model.state, self.model
        v = np.zeros(model.nv)
        v[model.idx_v] = joint_velocities
        ids = self.stack.constraint(constraint).frame_ids
        if ids:
            jacobian = np.vstack([state.jacobian(fid) for fid in ids])
            v[:BASE_NV] = -np.linalg.lstsq(jacobian[:, :BASE_NV], jacobian @ v, rcond=None)[0]
        return v

    def twist(self, name: str, v: np.ndarray) -> np.ndarray | None:
        """Velocity of a task's frame ([v, w], world axes; a CoM task: its 3-vector) for the velocity `v`; None
        for a frame tracked relative to another (its reference is not in world)."""
        task, state = self.stack.task(name), self.model.state
        if not hasattr(task, "fid"):
            return state.J_com @ v
        return None if task.bid is not None else state.jacobian(task.fid) @ v

    def pose(self, name: str):
        """Present pose of a Cartesian task's frame at the last updated configuration."""
        return self.stack.task(name).pose(self.model.state)

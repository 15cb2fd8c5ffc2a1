"""The robot model and the per-tick state every task reads (pink's `Configuration` idea, made explicit).

`RobotModel` wraps the floating-base pinocchio model of `coman_description` (free-flyer, armature) and keeps
the one mapping between the project's joint order (`load_description().joint_names`) and pinocchio's q / v
(`model_joint_index`). `RobotModel.update(q)` computes, once per tick, what the stack registered as needed
(`require`: the placements and Jacobians of those frames only, the CoM from the same kinematics pass) and
returns the `RobotState` that is then passed explicitly to every task and constraint: no task asks the model
anything on its own, so the update order cannot matter.

Conventions
- q (nq = 36) and v / qdot (nv = 35) are pinocchio's: q = [base xyz, base quaternion xyzw, joints], v = [base
  linear, base angular (both in the base frame, pinocchio's free-flyer convention), joints]; the joints in
  pinocchio's depth-first order. `joints_from_q`, `q_from_joints`, `joint_velocities` convert to and from the
  project's order.
- Frame Jacobians are LOCAL_WORLD_ALIGNED: J v = [linear velocity of the frame origin in world; angular
  velocity in world]. This is the frame in which a world pose error (p - p_ref, log3(R R_ref^T)) is
  differentiated, so A = J with no further rotation.
- M(q) is the joint-space inertia with armature (crba; pinocchio 4.1's Python crba returns the full symmetric
  matrix, checked at construction, else the upper triangle is mirrored into the preallocated array).
  Its factorisation M = U D U^T (pinocchio.cholesky) is also kept when requested (the M-weighted posture).
- g(q) is the generalized gravity of the free-floating model (no contact forces); dg/dq its analytic
  derivative in the tangent space (computeGeneralizedGravityDerivatives).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from coman_description.robot import build_pinocchio_model, load_description, model_joint_index

REFERENCE_FRAME = pin.LOCAL_WORLD_ALIGNED
BASE_NV = 6
BASE_NQ = 7


class RobotState:
    """Model quantities at one configuration, as `RobotModel.update` left them: valid for this tick only (do not
    keep its arrays across ticks: they are overwritten or replaced)."""

    def __init__(self, model: "RobotModel"):
        nv = model.nv
        self.model = model
        self.q = np.zeros(model.nq)
        self.M = np.zeros((nv, nv))
        self.U = np.zeros((nv, nv))  # M = U diag(D) U^T (unit upper triangular U)
        self.D = np.zeros(nv)
        self.g = np.zeros(nv)
        self.dg_dq = np.zeros((nv, nv))
        # the CoM and its Jacobian are views of pinocchio's data (its Data keeps them at fixed addresses), which
        # every update refills: nothing to copy
        self.com = model.data.com[0]
        self.J_com = model.data.Jcom
        # registered frames: what pinocchio's Python API returns, new objects every tick (it has no variant that
        # writes into given arrays, so a preallocated copy would only add a copy)
        self.placements: dict[int, pin.SE3] = {}
        self.jacobians: dict[int, np.ndarray] = {}
        self.tick = 0

    def placement(self, frame_id: int) -> pin.SE3:
        """World placement of a registered frame."""
        try:
            return self.placements[frame_id]
        except KeyError:
            raise self._unregistered(frame_id) from None

    def jacobian(self, frame_id: int) -> np.ndarray:
        """6 x nv LOCAL_WORLD_ALIGNED Jacobian of a registered frame."""
        try:
            return self.jacobians[frame_id]
        except KeyError:
            raise self._unregistered(frame_id) from None

    def _unregistered(self, frame_id: int) -> KeyError:
        name = self.model.model.frames[frame_id].name
        return KeyError(f"frame {name!r} was not registered with RobotModel.require(frames=...)")


class RobotModel:
    """COMAN's pinocchio model, the joint-order mapping, joint limits in pinocchio order, and the tick state."""

    def __init__(self, model: pin.Model | None = None):
        self.description = load_description()
        self.model = model if model is not None else build_pinocchio_model()
        self.data = self.model.createData()
        self._helper_data = self.model.createData()  # the helpers' own (a Data costs ~1 ms to create here)
        self.nq, self.nv = self.model.nq, self.model.nv
        self.n_joints = self.nv - BASE_NV
        if self.nq - BASE_NQ != self.n_joints or self.n_joints != self.description.n_joints:
            raise ValueError("expected a free-flyer model whose joints are all one-dof and are the description's")
        # project order -> pinocchio q / v indices (the single place the mapping lives)
        self.idx_q, self.idx_v = model_joint_index(self.model)
        self.joint_names = self.description.joint_names
        # pinocchio-order joint names (v[6:])
        order = np.argsort(self.idx_v)
        self.pin_joint_names = tuple(self.joint_names[i] for i in order)
        # joint limits / velocity limits / effort limits in pinocchio's v order of the joint part (size n_joints)
        self.lower = self._to_pin(self.description.lower)
        self.upper = self._to_pin(self.description.upper)
        self.velocity_limit = self._to_pin(self.description.velocity_limit)
        self.effort_limit = self._to_pin(self.description.effort_limit)
        self.home_joints = self._to_pin(self.description.home)
        # what update() computes
        self._frames: dict[int, str] = {}
        self.need_com = False
        self.need_mass = False
        self.need_cholesky = False
        self.need_gravity = False
        self.need_gravity_derivatives = False
        self.state = RobotState(self)
        self._crba_symmetric = self._check_crba_symmetric()

    # ------------------------------------------------------------------ joint order
    def _to_pin(self, project_values) -> np.ndarray:
        out = np.empty(self.n_joints)
        out[self.idx_v - BASE_NV] = np.asarray(project_values, dtype=float)
        out.setflags(write=False)
        return out

    def joints_from_q(self, q: np.ndarray) -> np.ndarray:
        """The 29 joint positions of a pinocchio q, in the project's order."""
        return np.asarray(q)[self.idx_q]

    def joint_velocities(self, v: np.ndarray) -> np.ndarray:
        """The 29 joint velocities of a pinocchio v, in the project's order."""
        return np.asarray(v)[self.idx_v]

    def q_from_joints(self, joints, base=None, out: np.ndarray | None = None) -> np.ndarray:
        """A pinocchio q from joint positions in the project's order (array of 29, or dict name -> value; a
        dict leaves the other joints at `out`'s values or at home) and a base placement (pin.SE3, 7-vector
        [xyz, qxyzw], or None = keep `out`'s base / the identity)."""
        q = np.array(out, dtype=float) if out is not None else self.neutral()
        if isinstance(joints, dict):
            idx = self.description.index(list(joints))
            q[self.idx_q[idx]] = np.fromiter(joints.values(), dtype=float)
        elif joints is not None:
            q[self.idx_q] = np.asarray(joints, dtype=float)
        if base is not None:
            q[:BASE_NQ] = pin.SE3ToXYZQUAT(base) if isinstance(base, pin.SE3) else np.asarray(base, dtype=float)
        return q

    def neutral(self) -> np.ndarray:
        """Base at the origin (identity orientation), joints at the description's home posture."""
        q = pin.neutral(self.model)
        q[self.idx_q] = self.description.home
        return q

    def home_configuration(self, feet=("l_sole", "r_sole")) -> np.ndarray:
        """Home posture with the base placed so that the feet's midpoint is at the world origin and the lowest
        sole at z = 0 (upright base)."""
        q = self.neutral()
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, q)
        p = np.array([data.oMf[self.frame_id(f)].translation for f in feet])
        q[0:2] -= p[:, :2].mean(axis=0)
        q[2] -= p[:, 2].min()
        return q

    def base_pose(self, q: np.ndarray) -> pin.SE3:
        return pin.XYZQUATToSE3(np.asarray(q)[:BASE_NQ])

    # ------------------------------------------------------------------ frames and requirements
    def frame_id(self, name: str) -> int:
        if not self.model.existFrame(name):
            raise KeyError(f"unknown frame {name!r}")
        return self.model.getFrameId(name)

    def require(self, frames=(), com=False, mass=False, cholesky=False, gravity=False,
                gravity_derivatives=False) -> list[int]:
        """Register what update() must compute; returns the frame ids of `frames`."""
        ids = []
        for name in frames:
            fid = self.frame_id(name)
            self._frames.setdefault(fid, name)
            ids.append(fid)
        self.need_com |= com
        self.need_mass |= mass or cholesky
        self.need_cholesky |= cholesky
        self.need_gravity |= gravity or gravity_derivatives
        self.need_gravity_derivatives |= gravity_derivatives
        return ids

    def _check_crba_symmetric(self) -> bool:
        q = self.neutral()
        M = pin.crba(self.model, self.model.createData(), q)
        return bool(np.array_equal(M, M.T))

    # ------------------------------------------------------------------ per tick
    def update(self, q: np.ndarray) -> RobotState:
        """Compute the tick's model quantities at q (pinocchio order) into `self.state` and return it."""
        m, d, s = self.model, self.data, self.state
        s.q[...] = q
        pin.computeJointJacobians(m, d, s.q)  # runs the forward kinematics too
        for fid in self._frames:  # the registered frames only (the model has 129)
            s.placements[fid] = pin.updateFramePlacement(m, d, fid)
            s.jacobians[fid] = pin.getFrameJacobian(m, d, fid, REFERENCE_FRAME)
        if self.need_com:  # into s.com, s.J_com (views), from the kinematics above: no second pass over q
            pin.jacobianCenterOfMass(m, d, False)
        if self.need_mass:
            pin.crba(m, d, s.q)
            if self._crba_symmetric:
                np.copyto(s.M, d.M)
            else:  # mirror the upper triangle (pinocchio's C++ convention)
                np.copyto(s.M, np.triu(d.M))
                s.M += np.triu(d.M, 1).T
            if self.need_cholesky:
                pin.cholesky.decompose(m, d)
                np.copyto(s.U, d.U)
                np.copyto(s.D, d.D)
        if self.need_gravity_derivatives:
            s.dg_dq[:] = pin.computeGeneralizedGravityDerivatives(m, d, s.q)  # also fills d.g
            np.copyto(s.g, d.g)
        elif self.need_gravity:
            np.copyto(s.g, pin.computeGeneralizedGravity(m, d, s.q))
        s.tick += 1
        return s

    # ------------------------------------------------------------------ helpers outside the tick
    def gravity(self, q: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
        """g(q) with a separate data (does not touch the tick state)."""
        return pin.computeGeneralizedGravity(self.model, data if data is not None else self._helper_data, q).copy()

    def frame_placement(self, q: np.ndarray, name: str) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self._helper_data, q)
        return self._helper_data.oMf[self.frame_id(name)].copy()

    def com_position(self, q: np.ndarray) -> np.ndarray:
        return pin.centerOfMass(self.model, self._helper_data, q).copy()

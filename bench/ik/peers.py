"""pink (pinocchio) and mink (MuJoCo) on L1, with their own public API, as close to our L1 as their APIs allow.

Both are single weighted QPs on the step dq = v dt with cost ||W (J dq + gain e)||^2, W = diag(cost):
our weight w is their cost^2 (cost = sqrt(w)), their `gain` is OpenSoT's / our lambda, their `damping` on
||dq||^2 equals our mu on ||qdot||^2 (both objectives scaled by dt^2).
  r_wrist  FrameTask position_cost 1, orientation_cost 0, gain 0.1 (target: goal position, start orientation)
  l_wrist  FrameTask position and orientation cost sqrt(0.1), gain 0.1, held at its start pose
  com      ComTask cost 1, gain 0.1, held
  postural PostureTask cost sqrt(1e-4) = 0.01, gain 0.01, homing posture (joints only, as theirs are)
  feet     FrameTasks passed as `constraints` (their hard equality rows J dq = -gain e, gain 1)
  limits   configuration limit (gain 1), joint velocity limit (URDF 4 rad/s), floating-base velocity limit
           (1 m/s, 2 rad/s in the base frame)
One step = what their `solve_ik` does (build_ik, then qpsolvers.solve_problem) without `check_limits` (a
configuration check, not IK work; it raises or logs), then `Configuration.integrate_inplace` (integration and
the next forward kinematics). Timed: the whole step ("tick") and solve_problem alone ("QP").
"""
from __future__ import annotations

import time
from importlib import metadata

import numpy as np

from .protocol import BASE_ANGULAR, BASE_LINEAR, DT, FEET, LAMBDA_POSTURE, LAMBDA_TASK, MU

W_L, W_POST = 0.1, 1e-4


def version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


class _PeerRunner:
    """One step of a pink-style library `lib` (pink, mink: the same build_ik / Configuration API)."""

    lib = None
    conf = None
    solver = ""
    failures = 0

    def step(self):
        conf = self.conf
        t0 = time.perf_counter()
        problem = self.lib.build_ik(conf, self.tasks, DT, damping=MU, limits=self.limits, constraints=self.feet)
        t1 = time.perf_counter()
        result = self.qpsolvers.solve_problem(problem, solver=self.solver)
        t2 = time.perf_counter()
        if result.found and result.x is not None:
            v = result.x / DT
        else:
            self.failures += 1
            v = np.zeros(self.model.nv)
        conf.integrate_inplace(v, DT)
        t3 = time.perf_counter()
        return t3 - t0, t2 - t1


class PinkRunner(_PeerRunner):
    label = "pink"

    def __init__(self, solver: str):
        import pink
        import pinocchio as pin
        import qpsolvers
        from pink.limits import ConfigurationLimit, FloatingBaseVelocityLimit, VelocityLimit
        from pink.tasks import ComTask, FrameTask, PostureTask

        from coman_description.robot import build_pinocchio_model

        self.pin, self.lib, self.qpsolvers = pin, pink, qpsolvers
        self.name, self.solver, self.levels = "L1", solver, 1
        self.model = build_pinocchio_model()   # its own model: pink attaches attributes to it
        self.data = self.model.createData()
        self.r = FrameTask("r_wrist", position_cost=1.0, orientation_cost=0.0, gain=LAMBDA_TASK)
        self.l = FrameTask("l_wrist", position_cost=np.sqrt(W_L), orientation_cost=np.sqrt(W_L), gain=LAMBDA_TASK)
        self.com = ComTask(cost=1.0, gain=LAMBDA_TASK)
        self.post = PostureTask(cost=np.sqrt(W_POST), gain=LAMBDA_POSTURE)
        self.feet = [FrameTask(f, position_cost=1.0, orientation_cost=1.0, gain=1.0) for f in FEET]
        self.tasks = [self.l, self.r, self.com, self.post]
        self.limits = [ConfigurationLimit(self.model, config_limit_gain=1.0), VelocityLimit(self.model),
                       FloatingBaseVelocityLimit(self.model, None, BASE_LINEAR, BASE_ANGULAR)]
        self.failures = 0
        self.retries = 0
        self.conf = None

    def start(self, q0, goal):
        pin = self.pin
        self.conf = self.lib.Configuration(self.model, self.data, q0)
        for t in [self.l, self.r, self.com, self.post] + self.feet:
            t.set_target_from_configuration(self.conf)
        R0 = self.conf.get_transform_frame_to_world("r_wrist").rotation
        self.r.set_target(pin.SE3(R0.copy(), np.asarray(goal, dtype=float).copy()))

    def q(self):
        return self.conf.q


class MinkRunner(_PeerRunner):
    label = "mink"

    def __init__(self, solver: str, rm):
        import mink
        import mujoco
        import qpsolvers

        from coman_description.robot import urdf_path

        self.lib, self.mujoco, self.qpsolvers = mink, mujoco, qpsolvers
        self.name, self.solver, self.levels = "L1", solver, 1
        spec = mujoco.MjSpec.from_file(str(urdf_path()))  # the URDF's <mujoco> block keeps every link a body
        root = spec.worldbody.first_body()
        if root.name != "Waist":
            raise RuntimeError(f"expected the URDF root Waist, got {root.name}")
        root.add_freejoint(name="root")
        self.model = m = spec.compile()
        # pinocchio q <-> MuJoCo qpos: base [xyz, quat xyzw] <-> [xyz, quat wxyz], joints by name
        self.idx_mj = np.array([m.jnt_qposadr[m.joint(n).id] for n in rm.description.joint_names])
        self.idx_pin = rm.idx_q
        self.r = mink.FrameTask("r_wrist", "body", position_cost=1.0, orientation_cost=0.0, gain=LAMBDA_TASK)
        self.l = mink.FrameTask("l_wrist", "body", position_cost=np.sqrt(W_L), orientation_cost=np.sqrt(W_L),
                                gain=LAMBDA_TASK)
        self.com = mink.ComTask(cost=1.0, gain=LAMBDA_TASK)
        self.post = mink.PostureTask(m, cost=np.sqrt(W_POST), gain=LAMBDA_POSTURE)
        self.feet = [mink.FrameTask(f, "body", position_cost=1.0, orientation_cost=1.0, gain=1.0) for f in FEET]
        self.tasks = [self.l, self.r, self.com, self.post]
        # the URDF's joint velocity limits, by name
        vel = {n: float(v) for n, v in zip(rm.description.joint_names, rm.description.velocity_limit)}
        self.limits = [mink.ConfigurationLimit(m, gain=1.0), mink.VelocityLimit(m, vel),
                       mink.FreeJointVelocityLimit(m, BASE_LINEAR, BASE_ANGULAR)]
        self.conf = mink.Configuration(m)
        self.failures = 0
        self.retries = 0
        self._qpin = np.zeros(rm.nq)

    def to_mj(self, q):
        qm = np.zeros(self.model.nq)
        qm[:3] = q[:3]
        qm[3] = q[6]
        qm[4:7] = q[3:6]
        qm[self.idx_mj] = q[self.idx_pin]
        return qm

    def to_pin(self, qm):
        q = self._qpin
        q[:3] = qm[:3]
        q[3:6] = qm[4:7]
        q[6] = qm[3]
        q[self.idx_pin] = qm[self.idx_mj]
        return q

    def start(self, q0, goal):
        mink = self.lib
        self.conf.update(self.to_mj(q0))
        for t in [self.l, self.r, self.com, self.post] + self.feet:
            t.set_target_from_configuration(self.conf)
        T0 = self.conf.get_transform_frame_to_world("r_wrist", "body")
        self.r.set_target(mink.SE3.from_rotation_and_translation(T0.rotation(), np.asarray(goal, dtype=float)))

    def q(self):
        return self.to_pin(self.conf.q)

"""Our stacks (coman_wbc) for the protocol: L1-L4 and the paper's Table I stack in double support.

Tasks: r_wrist = the position rows [x, y, z] of a Cartesian task (orientation free), l_wrist = a full
Cartesian task held at its start pose, com = the 3-D CoM held, postural = the joint rows of an identity-weighted
postural task (like pink's and mink's PostureTask, the floating base is not in it), reference = the homing
posture. Regularisation mu = 1e-6 (the library's default) unless a variant says otherwise. Gains: lambda 0.1
(wrists, CoM), 0.01 (postural); b = -(lambda/dt) e, i.e. OpenSoT's lambda on the step dq. Constraints: both soles
(Contact, drift correction gain 1, the library's per-tick caps: see CONTACT_CAP), joint limits (gain 1), velocity limits (URDF,
alpha 1 on every level: no velocity allocation; base 1 m/s, 2 rad/s in the base frame).
"""
from __future__ import annotations

import time

import numpy as np

from coman_wbc import (Cartesian, CoM, Contact, JointLimits, Postural, RobotModel, SolverSettings, Stack,
                       SubTask, VelocityLimits, WholeBodyIK)

from .protocol import BASE_ANGULAR, BASE_LINEAR, DT, FEET, LAMBDA_POSTURE, LAMBDA_TASK, MU

# Contact drift correction e = -(gain/dt) [p - p_c; log3(R R_c^T)], capped by coman_wbc per tick at
# max_linear_step (m) / max_angular_step (rad). The library's earlier caps were velocities (0.01 m/s, 0.05 rad/s):
# at dt = 0.01 only 0.1 mm per tick, and the feet walked 23-65 mm in 1000 steps on L2-L4. CONTACT_CAP = None keeps
# the library's defaults (1 mm, 10 mrad per tick); a number sets both caps (per tick) for a comparison run.
CONTACT_CAP = None

STACKS = {
    "L1": "(0.1 l_wrist + r_wrist + com + 1e-4 postural)",
    "L2": "(com + 0.1 l_wrist + r_wrist) / postural",
    "L3": "com / (0.1 l_wrist + r_wrist) / postural",
    "L4": "com / l_wrist / r_wrist / postural",
}


def build_stack(name: str, nv: int, cap=CONTACT_CAP) -> Stack:
    r = SubTask(Cartesian("r_wrist", "r_wrist", gain=LAMBDA_TASK), ["x", "y", "z"], name="r_wrist")
    l = Cartesian("l_wrist", "l_wrist", gain=LAMBDA_TASK)
    com = CoM(gain=LAMBDA_TASK)
    post = SubTask(Postural(gain=LAMBDA_POSTURE, weighting="identity"), np.arange(6, nv), name="postural")
    stack = {
        "L1": lambda: Stack([0.1 * l + r + com + 1e-4 * post]),
        "L2": lambda: (com + 0.1 * l + r) / post,
        "L3": lambda: com / (0.1 * l + r) / post,
        "L4": lambda: com / l / r / post,
    }[name]()
    return (stack << contact(cap) << JointLimits()
            << VelocityLimits(alpha=1.0, base_linear=BASE_LINEAR, base_angular=BASE_ANGULAR))


def contact(cap=CONTACT_CAP):
    c = Contact(list(FEET))
    if cap is not None:
        c.max_linear_step = c.max_angular_step = float(cap)
    return c


class OursRunner:
    """One WholeBodyIK, reset at the homing pose for every goal; a step is one `tick` (model update at q_d,
    assembly, all QPs, integration of q_d)."""

    label = "ours"

    def __init__(self, name: str, backend: str = "daqp", paper: bool = False, mu: float = MU,
                 cap=CONTACT_CAP, tag: str = "", hierarchy: str | None = None, dt: float = DT):
        self.name = name
        self.dt = dt
        self.backend = backend
        self.tag = tag
        model = RobotModel()
        if paper:
            extra = {} if hierarchy is None else {"hierarchy": hierarchy}
            self.ik = WholeBodyIK.from_yaml(model=model, backend=backend, **extra)
            self.ik.set_contacts(list(FEET))
            self.ik.set_active("swing_foot", False)
            if cap is not None:
                c = self.ik.constraint("contacts")
                c.max_linear_step = c.max_angular_step = float(cap)
            self.ik.reset()
        else:
            settings = SolverSettings(backend=backend, regularization=mu)
            if hierarchy is not None:
                settings.hierarchy = hierarchy
            self.ik = WholeBodyIK(build_stack(name, model.nv, cap), model, settings)
        self.failures = 0
        self.retries = 0

    @property
    def levels(self) -> int:
        return len(self.ik.stack.levels)

    def start(self, q0, goal):
        self.ik.reset(q0)
        self.ik.set_reference("r_wrist", np.asarray(goal, dtype=float))

    def step(self):
        ik = self.ik
        t0 = time.perf_counter()
        ik.tick(None, self.dt)
        t1 = time.perf_counter()
        st = ik.status
        self.failures += not st.ok
        self.retries += any(lv.retried for lv in st.levels)
        return t1 - t0, st.t_qp

    def q(self):
        return self.ik.q

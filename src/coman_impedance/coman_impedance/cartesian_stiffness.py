"""A Cartesian stiffness at a wrist or a sole, realised by the decentralized (diagonal) joint impedance of its limb.

The conservative congruence transformation (Ott; Albu-Schaeffer et al., IROS 2004) gives the joint stiffness
that realises a Cartesian stiffness K_x at frame x(q):

    K_q = J^T K_x J + G,    G = d(J(q)^T F)/dq at a fixed external wrench F on the frame

(J: the frame's Jacobian in the request's axes, columns of the limb's joints only). G, the geometric term, is the
stiffness the load F adds by turning with the chain; it is zero unloaded and the default here (the impedance law
compensates gravity at the measured q, so the robot's own weight adds no such term). A limb's joints are
decentralized: they can only realise a diagonal K_q = diag(k). With the joint compliances c = 1/k the Cartesian
compliance they give is linear in c,

    C(c) = J diag(c) J^T,   and the achieved Cartesian stiffness is C(c)^-1,

so the approximation is chosen in the compliance space, where the deflection under a force is C f:

    min_c  || C_req^-1/2 C(c) C_req^-1/2 - I ||_F     subject to  1/k_max <= c <= 1/k_min

(C_req = K_x^-1). The weighting makes the error relative, unit-free (translation and rotation mix in a 6x6
request) and independent of the request's scale: an anisotropic request is matched as well along its soft axes
as along its stiff ones. It is a bounded linear least squares, solved exactly (scipy's BVLS); the joints' gain
ranges (gains.gain_ranges, the stability ranges) bound k from above, and k_min = MIN_STIFFNESS_FRACTION k_max keeps
every joint holding its setpoint. Joints the request does not constrain (e.g. the wrist joints under a 3x3
translational request) are drawn, with a tiny weight, towards `preferred` (default PREFERRED_FRACTION k_max,
the geometric middle of the bounds: 200 N m/rad for a shoulder or elbow, 50 for a wrist, near the nominal
gains). When J is square and invertible and J^T K_x J is diagonal the optimum is exact (C = J K_q^-1 J^T = K_x^-1); the naive
choice k = diag(J^T K_x J) is feasible for the same problem, so the optimum is never worse than it.

Damping follows a damping ratio zeta on each joint alone: d_i = 2 zeta sqrt(k_i M_ii), M_ii the joint-space
inertia's diagonal (with armature) at the present configuration, clipped to the joint's damping range.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.optimize import lsq_linear

from coman_description.robot import build_pinocchio_model, load_description, model_joint_index
from coman_impedance.gains import check_gain_set, gain_ranges

# frame -> limb whose joints realise its stiffness (the chain from the Waist)
FRAMES = {"l_wrist": "left_arm", "r_wrist": "right_arm", "l_sole": "left_leg", "r_sole": "right_leg"}
MIN_STIFFNESS_FRACTION = 0.01
PREFERRED_FRACTION = 0.1
PREFERENCE_WEIGHT = 1e-4  # towards `preferred` in the unit-free variables: changes the squared error < 1e-5
FD_STEP = 1e-6  # rad, central differences of J^T F for the geometric term


def stiffness_matrix(values) -> np.ndarray:
    """The requested K_x from a flat list: 3 or 6 values = diagonal, 9 or 36 = row-major 3x3 or 6x6 (first
    the translational rows, N/m, then the rotational ones, N m/rad). ValueError says why a request is bad."""
    v = np.asarray(values, dtype=float).ravel()
    shapes = {3: 3, 6: 6, 9: 3, 36: 6}
    if v.size not in shapes:
        raise ValueError(f"stiffness needs 3, 6 (diagonal), 9 or 36 (full) values, got {v.size}")
    if not np.isfinite(v).all():
        raise ValueError("stiffness contains NaN or inf")
    m = shapes[v.size]
    k = np.diag(v) if v.size == m else v.reshape(m, m)
    if np.abs(k - k.T).max() > 1e-9 * max(1.0, np.abs(k).max()):
        raise ValueError("stiffness matrix must be symmetric")
    if np.linalg.eigvalsh(k).min() <= 0.0:
        raise ValueError("stiffness matrix must be positive definite")
    return k


def compliance_error(jacobian: np.ndarray, compliance: np.ndarray, requested: np.ndarray) -> float:
    """|| C_req^-1/2 J diag(c) J^T C_req^-1/2 - I ||_F with C_req = requested^-1 (0: exact)."""
    w = _sqrt_spd(requested)  # C_req^-1/2 = K_x^1/2
    m = w @ (jacobian * compliance) @ jacobian.T @ w
    return float(np.linalg.norm(m - np.eye(len(m))))


def achieved_stiffness(jacobian: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """(J diag(k)^-1 J^T)^-1: the Cartesian stiffness diagonal joint stiffnesses give (pinv if singular)."""
    return np.linalg.pinv((jacobian / stiffness) @ jacobian.T)


def best_diagonal(jacobian: np.ndarray, requested: np.ndarray, k_min: np.ndarray, k_max: np.ndarray,
                  preferred: np.ndarray | None = None) -> np.ndarray:
    """The joint stiffnesses k minimising `compliance_error` within [k_min, k_max] (module docstring)."""
    w = _sqrt_spd(requested)
    wj = w @ jacobian  # columns w j_i: C-weighted term i is (w j_i)(w j_i)^T
    n, m = jacobian.shape[1], len(requested)
    # unknowns u_i = c_i k_max_i in [1, k_max_i / k_min_i]: all of order one
    a = np.einsum("ai,bi->abi", wj, wj).reshape(m * m, n) / k_max
    b = np.eye(m).ravel()
    preferred = PREFERRED_FRACTION * k_max if preferred is None else preferred
    pref = np.clip(k_max / preferred, 1.0, k_max / k_min)
    a = np.vstack((a, PREFERENCE_WEIGHT * np.eye(n)))
    b = np.concatenate((b, PREFERENCE_WEIGHT * pref))
    u = lsq_linear(a, b, bounds=(np.ones(n), k_max / k_min), method="bvls").x
    return k_max / u


def _sqrt_spd(k: np.ndarray) -> np.ndarray:
    values, vectors = np.linalg.eigh(k)
    return (vectors * np.sqrt(values)) @ vectors.T


@dataclass
class StiffnessSolution:
    """A request and what the limb's diagonal joint impedance makes of it (arrays in the limb's joint order)."""

    frame: str
    limb: str
    joints: tuple[str, ...]
    reference_frame: str
    jacobian: np.ndarray  # m x n, the request's axes
    requested: np.ndarray  # K_x, m x m
    congruence: np.ndarray  # full K_q = J^T K_x J + G, n x n
    geometric: np.ndarray  # G, n x n (zero without a wrench)
    stiffness: np.ndarray  # diagonal joint stiffness applied, N m/rad
    damping: np.ndarray  # N m s/rad
    achieved: np.ndarray  # Cartesian stiffness of diag(stiffness - diag(G)), m x m
    error: float  # compliance_error of the solution
    naive_error: float  # compliance_error of k = diag(J^T K_x J), clipped to the same bounds

    @property
    def relative_stiffness_error(self) -> float:
        return float(np.linalg.norm(self.achieved - self.requested) / np.linalg.norm(self.requested))


class CartesianStiffness:
    """COMAN's model (coman_description) and the congruence + diagonal approximation at a configuration."""

    def __init__(self, model=None):
        self.description = load_description()
        self.model = model if model is not None else build_pinocchio_model()
        self.data = self.model.createData()
        self.idx_q, self.idx_v = model_joint_index(self.model)
        armature = self.description.armature
        ranges = [gain_ranges(a) for a in armature]
        self.k_max = np.array([r[0][1] for r in ranges])
        self.d_max = np.array([r[1][1] for r in ranges])

    def _configuration(self, joints_q) -> np.ndarray:
        q = pin.neutral(self.model)  # the base at the origin, upright: frames are in the Waist's axes
        q[self.idx_q] = joints_q
        return q

    def jacobian(self, joints_q, frame: str, reference_frame: str = "Waist") -> tuple[np.ndarray, np.ndarray]:
        """(6 x n Jacobian of `frame`'s origin in `reference_frame`'s axes, [linear; angular], columns of the
        frame's limb, R_base_reference). Only relative kinematics: the base pose does not matter."""
        if frame not in FRAMES:
            raise ValueError(f"frame {frame!r} is not one of {', '.join(FRAMES)}")
        if not self.model.existFrame(reference_frame):
            raise ValueError(f"reference_frame {reference_frame!r} is not a frame of the URDF")
        q = self._configuration(joints_q)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        j = pin.getFrameJacobian(self.model, self.data, self.model.getFrameId(frame), pin.LOCAL_WORLD_ALIGNED)
        r = self.data.oMf[self.model.getFrameId(reference_frame)].rotation
        columns = self.idx_v[self.description.limb_index(FRAMES[frame])]
        out = j[:, columns]
        return np.vstack((r.T @ out[:3], r.T @ out[3:])), r

    def geometric_term(self, joints_q, frame: str, wrench, reference_frame: str = "Waist") -> np.ndarray:
        """G = d(J^T F)/dq over the limb's joints, F (6: force, moment) in reference_frame's axes at `joints_q`
        and held fixed in the world while the joints move (central differences)."""
        _, r = self.jacobian(joints_q, frame, reference_frame)
        f = np.concatenate((r @ np.asarray(wrench[:3], dtype=float), r @ np.asarray(wrench[3:], dtype=float)))
        index = self.description.limb_index(FRAMES[frame])
        g = np.zeros((index.size, index.size))
        for col, i in enumerate(index):
            sides = []
            for sign in (1.0, -1.0):
                q = np.array(joints_q, dtype=float)
                q[i] += sign * FD_STEP
                j_world, r_moved = self.jacobian(q, frame, reference_frame)
                j_world = np.vstack((r_moved @ j_world[:3], r_moved @ j_world[3:]))
                sides.append(j_world.T @ f)
            g[:, col] = (sides[0] - sides[1]) / (2.0 * FD_STEP)
        return g

    def joint_inertia_diagonal(self, joints_q, limb: str) -> np.ndarray:
        q = self._configuration(joints_q)
        m = pin.crba(self.model, self.data, q)
        v = self.idx_v[self.description.limb_index(limb)]
        return np.diag(m)[v].copy()

    def solve(self, joints_q, frame: str, requested, reference_frame: str = "Waist", wrench=None,
              damping_ratio: float = 0.7, preferred=None) -> StiffnessSolution:
        """The diagonal joint impedance of `frame`'s limb for Cartesian stiffness `requested` (3x3 translational
        or 6x6) at joint positions `joints_q` (29, project order). `wrench`: the external load (6, the request's
        axes) for the geometric term (None: unloaded). `preferred`: see `best_diagonal`. ValueError
        if the frame, the request or the resulting gains are not acceptable."""
        requested = stiffness_matrix(np.asarray(requested, dtype=float).ravel())
        j6, _ = self.jacobian(joints_q, frame, reference_frame)
        j = j6[:len(requested)]
        limb = FRAMES[frame]
        index = self.description.limb_index(limb)
        k_max, d_max = self.k_max[index], self.d_max[index]
        k_min = MIN_STIFFNESS_FRACTION * k_max
        geometric = (np.zeros((index.size, index.size)) if wrench is None else
                     self.geometric_term(joints_q, frame, wrench, reference_frame))
        congruence = j.T @ requested @ j + geometric
        effective = best_diagonal(j, requested, k_min, k_max, preferred)
        naive = np.clip(np.diag(j.T @ requested @ j), k_min, k_max)
        # decentralized joints realise only G's diagonal: it is added to what the spring part needs
        stiffness = np.clip(effective + np.diag(geometric), 0.0, k_max)
        inertia = self.joint_inertia_diagonal(joints_q, limb)
        damping = np.minimum(2.0 * damping_ratio * np.sqrt(stiffness * inertia), d_max)
        joints = self.description.limbs[limb]
        reason = check_gain_set(joints, stiffness, damping, self.description.armature[index])
        if reason:
            raise ValueError(reason)
        return StiffnessSolution(
            frame=frame, limb=limb, joints=joints, reference_frame=reference_frame, jacobian=j,
            requested=requested, congruence=congruence, geometric=geometric, stiffness=stiffness, damping=damping,
            achieved=achieved_stiffness(j, effective), error=compliance_error(j, 1.0 / effective, requested),
            naive_error=compliance_error(j, 1.0 / naive, requested))

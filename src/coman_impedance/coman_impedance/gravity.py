"""Gravity torques on the measured state: whole-body floating-base model, contact-consistent for stance legs.

The robot is not fixed to the world: the free-flyer rows of the generalized gravity, g_base, are the wrench that
the contacts must supply to hold the body. With stance feet S, the contact wrenches f (ground on robot, one 6-D
wrench [force, moment] per stance foot at the centre of its sole, world-aligned axes) solve

    min f^T W f   subject to   J_c,base^T f = g_base

(quasi-static balance of the whole body; W penalises moments, so load moves between the feet before the CoP
moves off the centre of a foot), and the joints get tau_gravity = g_joints - J_c,joints^T f. Only leg joints
appear in J_c,joints, so the arms and the waist get their plain gravity torques (the weight of the links beyond
them), and a swing leg (not in S) gets its own gravity. With no foot in stance the robot hangs from its pelvis:
plain g_joints.

Base orientation comes from the IMU (imu_link in world); base position does not change gravity torques.
"""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from coman_description.quaternion import quat_multiply
from coman_description.robot import IMU_FRAME, build_pinocchio_model, load_description, model_joint_index

FEET = ("left", "right")
SOLE_FRAMES = {"left": "l_sole", "right": "r_sole"}
# the four corner frames of each sole in the URDF (<l|r>_foot_<corner>_link): their mean is the sole's centre
_SOLE_CORNERS = ("upper_left", "upper_right", "lower_left", "lower_right")

# A moment of rho * F at the contact costs as much as a force F. rho = half the sole's width (0.05 m): the
# distribution prefers shifting load between the feet over moving the CoP off the centre of a foot.
DEFAULT_MOMENT_LENGTH = 0.05


class ContactConsistentGravity:
    """Gravity torques of all the robot's joints (project order) for a measured state and a set of stance feet.

    `set_base_orientation` takes an IMU sample; `compute` fills `tau_gravity` (29, project order) and
    `contact_wrenches` (2 x 6, rows in FEET order: the wrench [force, moment] the ground exerts on each foot at
    its sole centre, world axes; zero for a swing foot).

    One instance may serve several limbs of one process (coman_impedance.host): a `compute` with the same joint
    positions, stance and orientation as the one before returns its result without computing it again, so the
    two legs of a process pay for one contact distribution per tick.
    """

    def __init__(self, moment_length: float = DEFAULT_MOMENT_LENGTH):
        self.model = build_pinocchio_model()  # its own copy: the sole-centre frames are added to it
        self._contact_frame_ids = [self._add_sole_centre_frame(foot) for foot in FEET]
        self.data = self.model.createData()
        self.joint_names = load_description().joint_names
        self._idx_q, self._idx_v = model_joint_index(self.model)
        # The free-flyer is the Waist; imu_link is fixed to it.
        imu = self.model.frames[self.model.getFrameId(IMU_FRAME)]
        waist = self.model.frames[self.model.getFrameId("Waist")]
        if imu.parentJoint != 1 or waist.parentJoint != 1 or not waist.placement.isIdentity():
            raise ValueError("expected Waist at the free-flyer's origin and imu_link fixed to it")
        rot = pin.Quaternion(imu.placement.rotation).normalized()
        self.imu_in_waist = (rot.x, rot.y, rot.z, rot.w)
        self._waist_in_imu = (-rot.x, -rot.y, -rot.z, rot.w)
        self._q = pin.neutral(self.model)  # base at the origin, upright until the IMU says otherwise
        self._moment_length = float(moment_length)
        self._jacobian = np.zeros((6 * len(FEET), self.model.nv))
        self.tau_gravity = np.zeros(len(self.joint_names))
        self.contact_wrenches = np.zeros((len(FEET), 6))
        self.total_weight = pin.computeTotalMass(self.model) * float(np.linalg.norm(self.model.gravity.linear))
        self._last_imu = None  # the last IMU orientation taken (a rejected one is never kept)
        self._last_q = b""  # the inputs of the last compute (its joint positions' bytes; none yet)
        self._last_stance: tuple | None = None

    def _add_sole_centre_frame(self, foot: str) -> int:
        sole_id = self.model.getFrameId(SOLE_FRAMES[foot])
        sole = self.model.frames[sole_id]
        prefix = SOLE_FRAMES[foot][0]
        corners = [self.model.frames[self.model.getFrameId(f"{prefix}_foot_{c}_link")] for c in _SOLE_CORNERS]
        if any(c.parentJoint != sole.parentJoint for c in corners):
            raise ValueError(f"the corner frames of {SOLE_FRAMES[foot]} are not on its foot")
        centre = np.mean([c.placement.translation for c in corners], axis=0)
        placement = pin.SE3(sole.placement.rotation, centre)  # placements are relative to the parent joint
        frame = pin.Frame(f"{SOLE_FRAMES[foot]}_centre", sole.parentJoint, sole_id, placement, pin.FrameType.OP_FRAME)
        return self.model.addFrame(frame)

    def set_base_orientation(self, imu_orientation) -> str | None:
        """Take the orientation (x, y, z, w) of imu_link in world; returns a reason if it is unusable."""
        x, y, z, w = imu_orientation
        if (x, y, z, w) == self._last_imu:  # the same sample again (each limb of a process offers it)
            return None
        norm = math.sqrt(x * x + y * y + z * z + w * w)
        if not math.isfinite(norm) or abs(norm - 1.0) > 0.01:
            return f"IMU orientation is not a unit quaternion (norm {norm:.3g})"
        waist = quat_multiply((x / norm, y / norm, z / norm, w / norm), self._waist_in_imu)
        if tuple(self._q[3:7]) != waist:
            self._q[3:7] = waist
            self._last_stance = None  # the last result is not this orientation's
        self._last_imu = (x, y, z, w)
        return None

    @property
    def waist_orientation(self) -> np.ndarray:
        """Orientation (x, y, z, w) of the Waist in world used by `compute`."""
        return self._q[3:7].copy()

    def compute(self, q_joints: np.ndarray, stance: tuple[bool, bool]) -> np.ndarray:
        """Gravity torques for joint positions `q_joints` (29, project order) with the feet in `stance`
        (left, right). Returns `tau_gravity` (overwritten by the next call)."""
        stance = tuple(stance)
        q_bytes = q_joints.tobytes()  # (comparing bytes: ~10x cheaper here than np.array_equal)
        if stance == self._last_stance and q_bytes == self._last_q:
            return self.tau_gravity
        model, data = self.model, self.data
        self._q[self._idx_q] = q_joints
        g = pin.computeGeneralizedGravity(model, data, self._q)
        self.contact_wrenches[:] = 0.0
        feet = [k for k, in_stance in enumerate(stance) if in_stance]
        if feet:
            pin.computeJointJacobians(model, data, self._q)
            jacobian = self._jacobian
            for k in feet:
                jacobian[6 * k: 6 * k + 6] = pin.getFrameJacobian(
                    model, data, self._contact_frame_ids[k], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            self._distribute(g[:6], feet)
            g = g - jacobian.T @ self.contact_wrenches.reshape(-1)
        self.tau_gravity[:] = g[self._idx_v]
        self._last_q = q_bytes
        self._last_stance = stance
        return self.tau_gravity

    def _distribute(self, g_base: np.ndarray, feet: list[int]) -> None:
        """The least-W-norm contact wrenches with J_c,base^T f = g_base, in closed form.

        J_c,base^T f = g_base says: the wrenches, moved to the base origin and rotated to world axes, sum to
        [F; M] = blockdiag(R, R) g_base (R: Waist in world). About the centroid c of the stance contacts the
        optimum is F_i = F / k + lambda x r_i, M_i = rho^2 lambda with r_i = p_i - c and
        (k rho^2 I + sum_i (|r_i|^2 I - r_i r_i^T)) lambda = M - c x F.
        Plain float arithmetic: on 3-vectors it is several times cheaper than numpy calls.
        """
        data = self.data
        rotation = data.oMi[1].rotation
        fx, fy, fz = (rotation @ g_base[:3]).tolist()
        # moment about the base origin, which is the world origin in this model
        mx, my, mz = (rotation @ g_base[3:]).tolist()
        points = [data.oMf[self._contact_frame_ids[k]].translation.tolist() for k in feet]
        n = len(feet)
        cx = sum(p[0] for p in points) / n
        cy = sum(p[1] for p in points) / n
        cz = sum(p[2] for p in points) / n
        mx, my, mz = mx - (cy * fz - cz * fy), my - (cz * fx - cx * fz), mz - (cx * fy - cy * fx)
        rho2 = self._moment_length**2
        if n == 1:
            lx, ly, lz = mx / rho2, my / rho2, mz / rho2
        else:
            # two feet at c +- h: S = 2 rho^2 I + 2 |h|^2 (I - u u^T), inverted along u = h/|h| and across it
            hx, hy, hz = points[0][0] - cx, points[0][1] - cy, points[0][2] - cz
            h2 = hx * hx + hy * hy + hz * hz
            along = (hx * mx + hy * my + hz * mz) / h2
            ax, ay, az = along * hx, along * hy, along * hz
            a, b = 1.0 / (2.0 * rho2), 1.0 / (2.0 * rho2 + 2.0 * h2)
            lx, ly, lz = a * ax + b * (mx - ax), a * ay + b * (my - ay), a * az + b * (mz - az)
        for k, (px, py, pz) in zip(feet, points):
            rx, ry, rz = px - cx, py - cy, pz - cz
            self.contact_wrenches[k] = (fx / n + ly * rz - lz * ry, fy / n + lz * rx - lx * rz,
                                        fz / n + lx * ry - ly * rx, rho2 * lx, rho2 * ly, rho2 * lz)

"""Helpers for scenarios and tests that drive the graph like a user: wait on the robot's clock, read series."""
from __future__ import annotations

import numpy as np

from coman_description import load_description


def wait_sim_time(rec, graph, t: float, timeout_s: float) -> bool:
    """Wait until the robot's clock (stamps of /joint_states) reaches `t`; False if a process died or timeout."""
    def reached():
        return rec.latest_joint_stamp >= t or not all(graph.status().values())

    return rec.wait_for(reached, timeout_s) and rec.latest_joint_stamp >= t


def limb_series(rec, limb: str):
    """(stamps, positions, efforts) of /impedance/<limb>/command."""
    desc = load_description()
    n = len(desc.limbs[limb])
    a = rec.array(f"limb_{limb}")
    if len(a) == 0:
        return np.zeros(0), np.zeros((0, n)), np.zeros((0, n))
    return a[:, 0], a[:, 1:1 + n], a[:, 1 + n:1 + 2 * n]


def joint_series(rec):
    """(stamps, q, qdot, tau) of /joint_states in the project's joint order."""
    n = load_description().n_joints
    a = rec.array("joint_states")
    return a[:, 0], a[:, 1:1 + n], a[:, 1 + n:1 + 2 * n], a[:, 1 + 2 * n:1 + 3 * n]


class graph_without:
    """A graph's status without a process stopped on purpose (wait_sim_time gives up when a process dies)."""

    def __init__(self, graph, name: str):
        self._graph, self._name = graph, name

    def status(self) -> dict[str, bool]:
        return {n: ok for n, ok in self._graph.status().items() if n != self._name}


# ---------------------------------------------------------------------------------------------- support polygon
SOLE_CORNERS = ("upper_left", "upper_right", "lower_right", "lower_left")  # <l|r>_foot_<corner>_link, in order


def support_geometry(joints: np.ndarray, base=None) -> dict:
    """Soles and CoM for joint positions `joints` (project order), from the URDF's frames with pinocchio.

    Without `base`, in the IK's world frame convention (coman_wbc.base_estimation): the floor frame at the
    midpoint of the soles, axes aligned with the (flat) left sole. With `base` = [x y z qx qy qz qw] (e.g. the
    ground truth of /ground_truth/odom, for evaluation), in the simulation's world.
    Returns {"l_sole"/"r_sole": {"corners": (4, 3), "centre": (3,)}, "com": (3,)}.
    """
    import pinocchio as pin

    from coman_description import model_joint_index

    model = _cached_model()
    data = model.createData()
    idx_q, _ = model_joint_index(model)
    q = pin.neutral(model)
    q[idx_q] = joints
    if base is not None:
        q[:7] = base
    pin.framesForwardKinematics(model, data, q)
    com = pin.centerOfMass(model, data, q)
    out = {}
    for side in ("l", "r"):
        corners = np.array([data.oMf[model.getFrameId(f"{side}_foot_{c}_link")].translation for c in SOLE_CORNERS])
        out[f"{side}_sole"] = {"corners": corners, "centre": corners.mean(axis=0)}
    out["com"] = com
    if base is None:  # express everything in the floor frame at the soles' midpoint
        R = data.oMf[model.getFrameId("l_sole")].rotation.T  # the sole is flat in the world
        mid = 0.5 * (data.oMf[model.getFrameId("l_sole")].translation + data.oMf[model.getFrameId("r_sole")].translation)
        for side in ("l_sole", "r_sole"):
            out[side]["corners"] = (out[side]["corners"] - mid) @ R.T
            out[side]["centre"] = R @ (out[side]["centre"] - mid)
        out["com"] = R @ (com - mid)
    return out


_MODEL = []


def _cached_model():
    if not _MODEL:
        from coman_description import build_pinocchio_model

        _MODEL.append(build_pinocchio_model())
    return _MODEL[0]


def polygon_margin(point_xy, corners_xy) -> float:
    """Signed distance [m] from a point to the edges of a convex polygon (corners in order): > 0 inside."""
    c = np.asarray(corners_xy, dtype=float)[:, :2]
    p = np.asarray(point_xy, dtype=float)[:2]
    centre = c.mean(axis=0)
    margins = []
    for a, b in zip(c, np.roll(c, -1, axis=0)):
        edge = b - a
        normal = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
        if np.dot(centre - a, normal) < 0:  # make the normal point inwards
            normal = -normal
        margins.append(float(np.dot(p - a, normal)))
    return min(margins)


# ---------------------------------------------------------------------------------------------- parameters
class ParameterSetter:
    """Sets a node's parameters through its parameter services (rcl_interfaces/srv/SetParameters), as
    `ros2 param set` does. Spun by the executor of `node` (e.g. the Recorder's thread)."""

    def __init__(self, node, target: str = "/wbc"):
        from rclpy.parameter_client import AsyncParameterClient

        self.target = target
        self.client = AsyncParameterClient(node, target)

    def set(self, name: str, value, timeout_s: float = 20.0, attempt_s: float = 2.0) -> tuple[bool, str]:
        """(successful, reason) of one parameter change, within `timeout_s` of wall time.

        A request is sent again after `attempt_s` without an answer: just after a restart of the target node the
        service may still be matched to the dead process (until its lease ends) and not yet to the new one."""
        import time

        from rclpy.parameter import Parameter

        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if not self.client.wait_for_services(timeout_sec=max(0.1, deadline - time.monotonic())):
                break
            future = self.client.set_parameters([Parameter(name, value=value)])
            attempt_end = min(deadline, time.monotonic() + attempt_s)
            while not future.done() and time.monotonic() < attempt_end:
                time.sleep(0.01)
            if future.done():
                result = future.result().results[0]
                return bool(result.successful), result.reason
        return False, f"no answer from {self.target}'s parameter services within {timeout_s:g} s"

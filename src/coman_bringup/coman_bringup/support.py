"""The support polygon of the feet (corner frames of the soles) and a point's margin inside it."""
from __future__ import annotations

import numpy as np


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

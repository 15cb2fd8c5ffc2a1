"""Summaries and plots of a run, computed from recorded topics (ground truth is used for evaluation only)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from coman_description import build_pinocchio_model, load_description, model_joint_index

FALL_HEIGHT_DROP_M = 0.15  # a pelvis this much lower than at start means the robot is down
FALL_TILT_RAD = 0.6  # or tilted more than ~35 degrees


def _tilt(quat_xyzw: np.ndarray) -> np.ndarray:
    """Angle between the pelvis z axis and the world z axis."""
    x, y = quat_xyzw[:, 0], quat_xyzw[:, 1]
    zz = 1.0 - 2.0 * (x * x + y * y)
    return np.arccos(np.clip(zz, -1.0, 1.0))


def frame_positions(joint_states: np.ndarray, odom: np.ndarray, frames=("l_sole", "r_sole")) -> dict:
    """World positions of URDF frames at the odometry stamps (joint states matched by nearest stamp)."""
    import pinocchio as pin

    desc = load_description()
    model = build_pinocchio_model()
    data = model.createData()
    idx_q, _ = model_joint_index(model)
    fids = {f: model.getFrameId(f) for f in frames}
    out = {f: np.zeros((len(odom), 3)) for f in frames}
    js_t = joint_states[:, 0]
    q = pin.neutral(model)
    for k, row in enumerate(odom):
        j = min(int(np.searchsorted(js_t, row[0])), len(js_t) - 1)
        q[:7] = row[1:8]
        q[idx_q] = joint_states[j, 1:1 + desc.n_joints]
        pin.framesForwardKinematics(model, data, q)
        for f, fid in fids.items():
            out[f][k] = data.oMf[fid].translation
    return out


def stand_summary(rec, wall_time_s: float, extra: dict | None = None) -> dict:
    js, odom = rec.array("joint_states"), rec.array("odom")
    if len(odom) < 2 or len(js) < 2:
        return {"fell": None, "error": "no data recorded", **(extra or {})}
    z = odom[:, 3]
    tilt = _tilt(odom[:, 4:8])
    soles = frame_positions(js, odom[:: max(1, len(odom) // 2000)])
    slip = max(float(np.max(np.linalg.norm(p[:, :2] - p[0, :2], axis=1))) for p in soles.values())
    sim_time = float(odom[-1, 0] - odom[0, 0])
    drop = float(z[0] - z.min())
    summary = {
        "fell": bool(drop > FALL_HEIGHT_DROP_M or tilt.max() > FALL_TILT_RAD),
        "sim_time_s": round(sim_time, 3),
        "pelvis_height_drop_mm": round(1e3 * drop, 3),
        "max_pelvis_tilt_deg": round(float(np.degrees(tilt.max())), 3),
        "max_foot_slip_mm": round(1e3 * slip, 3),
        "real_time_factor": round(sim_time / wall_time_s, 3) if wall_time_s > 0 else None,
        "wall_time_s": round(wall_time_s, 3),
    }
    summary.update(extra or {})
    return summary


def write_summary(run_dir: Path, summary: dict) -> Path:
    path = Path(run_dir) / "summary.json"
    path.write_text(json.dumps(summary, indent=2) + "\n")
    return path


def plot_stand(rec, run_dir: Path, events=()) -> list[Path]:
    """PNG figures of a run: pelvis height and tilt, foot forces, joint torques against their limits."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    desc = load_description()
    js, odom = rec.array("joint_states"), rec.array("odom")
    paths = []
    if len(odom) > 1:
        fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
        axes[0].plot(odom[:, 0], 1e3 * (odom[:, 3] - odom[0, 3]))
        axes[0].set_ylabel("pelvis height change [mm]")
        axes[1].plot(odom[:, 0], np.degrees(_tilt(odom[:, 4:8])))
        axes[1].set_ylabel("pelvis tilt [deg]")
        axes[1].set_xlabel("sim time [s]")
        for t, label in events:
            for ax in axes:
                ax.axvline(t, color="k", ls="--", lw=0.8)
            axes[0].annotate(label, (t, axes[0].get_ylim()[1]), fontsize=8, rotation=90, va="top")
        fig.suptitle("COMAN base (ground truth)")
        fig.tight_layout()
        paths.append(Path(run_dir) / "base.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    ft = {k: rec.array(f"ft_{k}") for k in ("l_ankle", "r_ankle")}
    if all(len(v) > 1 for v in ft.values()):
        fig, ax = plt.subplots(figsize=(9, 3.5))
        for k, v in ft.items():
            ax.plot(v[:, 0], v[:, 3], label=f"{k} F_z")
        ax.set_xlabel("sim time [s]")
        ax.set_ylabel("normal force [N]")
        ax.legend()
        fig.tight_layout()
        paths.append(Path(run_dir) / "foot_forces.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    if len(js) > 1:
        n = desc.n_joints
        tau = js[:, 1 + 2 * n: 1 + 3 * n]
        fig, axes = plt.subplots(len(desc.limbs), 1, figsize=(9, 11), sharex=True)
        for ax, (limb, joints) in zip(axes, desc.limbs.items()):
            for j in desc.limb_index(limb):
                ax.plot(js[:, 0], tau[:, j] / desc.effort_limit[j], lw=0.8, label=desc.joint_names[j])
            ax.axhline(1.0, color="r", lw=0.8)
            ax.axhline(-1.0, color="r", lw=0.8)
            ax.set_ylabel(f"{limb}\ntau / limit")
            ax.legend(fontsize=6, ncol=4, loc="upper right")
        axes[-1].set_xlabel("sim time [s]")
        fig.suptitle("joint torques relative to their limits")
        fig.tight_layout()
        paths.append(Path(run_dir) / "torques.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths

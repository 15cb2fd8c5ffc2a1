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


def _configurations(joint_states: np.ndarray, odom: np.ndarray):
    """The pinocchio model, its data and, for each odometry row, (k, q) with the FK of q already computed: the
    base from /ground_truth/odom, the joints from the /joint_states message of the nearest following stamp."""
    import pinocchio as pin

    desc = load_description()
    model = build_pinocchio_model()
    data = model.createData()
    idx_q, _ = model_joint_index(model)
    js_t = joint_states[:, 0]
    q = pin.neutral(model)

    def rows():
        for k, row in enumerate(odom):
            j = min(int(np.searchsorted(js_t, row[0])), len(js_t) - 1)
            q[:7] = row[1:8]
            q[idx_q] = joint_states[j, 1:1 + desc.n_joints]
            pin.framesForwardKinematics(model, data, q)
            yield k, q

    return model, data, rows()


def frame_positions(joint_states: np.ndarray, odom: np.ndarray, frames=("l_sole", "r_sole")) -> dict:
    """World positions of URDF frames at the odometry stamps (joint states matched by nearest stamp)."""
    model, data, rows = _configurations(joint_states, odom)
    fids = {f: model.getFrameId(f) for f in frames}
    out = {f: np.zeros((len(odom), 3)) for f in frames}
    for k, _ in rows:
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
        _mark_events(axes, events)
        fig.suptitle("COMAN base (ground truth)")
        fig.tight_layout()
        paths.append(Path(run_dir) / "base.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    ft = {k: rec.array(f"ft_{k}") for k in ("l_ankle", "r_ankle")}
    if all(len(v) > 1 for v in ft.values()):
        fig, ax = plt.subplots(figsize=(9, 4.5))
        for k, v in ft.items():
            ax.plot(v[:, 0], v[:, 3], label=f"{k} F_z")
        _mark_events(ax, events)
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


# ---------------------------------------------------------------------------------------------- the demo
def _decimate(a: np.ndarray, period_s: float) -> np.ndarray:
    """Rows of a time series (column 0 = time) about `period_s` apart."""
    if len(a) < 2:
        return a
    step = max(1, int(round(period_s / max(np.median(np.diff(a[:, 0])), 1e-6))))
    return a[::step]


def ground_truth_series(joint_states: np.ndarray, odom: np.ndarray, period_s: float = 0.01) -> dict:
    """From /joint_states and /ground_truth/odom (evaluation only), every `period_s`: time, soles (corners and
    centres), CoM (world) and ||g(q)|| of the joints (pinocchio's free-flyer gravity at the measured state).

    Keys: t, com (n, 3), l_sole / r_sole (n, 3) sole-frame origins, l_corners / r_corners (n, 4, 3),
    tau_g_norm (n,)."""
    import pinocchio as pin

    from coman_bringup.support import SOLE_CORNERS

    odom = _decimate(odom, period_s)
    model, data, rows = _configurations(joint_states, odom)
    n = len(odom)
    out = {"t": odom[:, 0].copy(), "com": np.zeros((n, 3)), "tau_g_norm": np.zeros(n)}
    fids = {s: model.getFrameId(s) for s in ("l_sole", "r_sole")}
    cids = {s: [model.getFrameId(f"{s}_foot_{c}_link") for c in SOLE_CORNERS] for s in ("l", "r")}
    for s in ("l_sole", "r_sole"):
        out[s] = np.zeros((n, 3))
    for s in ("l", "r"):
        out[f"{s}_corners"] = np.zeros((n, 4, 3))
    for k, q in rows:
        out["com"][k] = pin.centerOfMass(model, data, q)
        out["tau_g_norm"][k] = np.linalg.norm(pin.computeGeneralizedGravity(model, data, q)[6:])
        for s, fid in fids.items():
            out[s][k] = data.oMf[fid].translation
        for s, ids in cids.items():
            out[f"{s}_corners"][k] = [data.oMf[i].translation for i in ids]
    return out


def window_mean(t: np.ndarray, y: np.ndarray, t0: float, t1: float) -> float | None:
    sel = (t >= t0) & (t <= t1)
    return float(np.mean(y[sel])) if sel.any() else None


def _intervals_max(t, y, intervals) -> float | None:
    vals = [y[(t >= a) & (t <= b)] for a, b in intervals]
    vals = [v for v in vals if len(v)]
    return float(max(v.max() for v in vals)) if vals else None


def task_error_maxima(rec, intervals=None) -> dict:
    """Max of |position rows| (mm) and |orientation rows| (mrad) of /cartesian/<task>/task_error, per task, over
    what the IK published (a task's error is published only while it is active) or within `intervals`."""
    from coman_bringup.recorder import IK_TASK_TOPICS

    out = {}
    for task in IK_TASK_TOPICS:
        a = rec.array(f"error_{task}")
        if len(a) == 0 or a.shape[1] < 4:
            continue
        t = a[:, 0]
        span = intervals.get(task) if isinstance(intervals, dict) else intervals
        span = span if span is not None else [(-np.inf, np.inf)]
        pos = _intervals_max(t, 1e3 * np.linalg.norm(a[:, 1:4], axis=1), span)
        entry = {"position_mm": None if pos is None else round(pos, 4)}
        if a.shape[1] >= 7:
            rot = _intervals_max(t, 1e3 * np.linalg.norm(a[:, 4:7], axis=1), span)
            entry["orientation_mrad"] = None if rot is None else round(rot, 4)
        out[task] = entry
    return out


def ik_lifetimes(d: np.ndarray) -> list[np.ndarray]:
    """The rows of /diagnostics ('wbc: cycle': [t, ticks, failures, ...], in arrival order) split per IK process.
    `ticks` and `failures` count from zero in each process: a report with no tick, or either counter lower than
    in the report before, is a new process (a restart whose first reports were all lost and whose counters
    already exceed the old process's last ones cannot be told apart: it would count as the same one)."""
    lifetimes, start = [], 0
    for k in range(1, len(d)):
        if d[k, 1] == 0 or d[k, 1] < d[k - 1, 1] or d[k, 2] < d[k - 1, 2]:
            lifetimes.append(d[start:k])
            start = k
    if len(d):
        lifetimes.append(d[start:])
    return lifetimes


def ik_tick_times(rec) -> dict:
    """From /diagnostics ('wbc: cycle', one per second of robot time over the ticks of that second): the median
    of the per-second p50 and p99, the largest per-second p99, and the number of seconds; the failed cycles
    and the ticks reported, each summed over the IK processes (their counters restart with each process)."""
    d = rec.array("diagnostics")
    if len(d) == 0 or d.shape[1] < 5:
        return {"ik_tick_p50_us": None, "ik_tick_p99_us": None, "ik_tick_p99_max_us": None, "ik_diagnostics": 0}
    lifetimes = ik_lifetimes(d)
    d = d[d[:, 1] > 0]  # the first report after a (re)start covers no tick
    if len(d) == 0:
        return {"ik_tick_p50_us": None, "ik_tick_p99_us": None, "ik_tick_p99_max_us": None, "ik_diagnostics": 0}
    return {"ik_tick_p50_us": round(float(np.median(d[:, 3])), 1), "ik_tick_p99_us": round(float(np.median(d[:, 4])), 1),
            "ik_tick_p99_max_us": round(float(d[:, 4].max()), 1),
            "ik_failed_cycles": int(sum(life[:, 2].max() for life in lifetimes)),
            "ik_ticks_reported": int(sum(life[:, 1].max() for life in lifetimes)),
            "ik_processes": len(lifetimes), "ik_diagnostics": int(len(d))}


def _mark_events(axes, events, label_axis=0):
    """Dashed lines at the events on every axis, labels along the top of one (above the plot area)."""
    axes = np.atleast_1d(axes)
    ax0 = axes[label_axis]
    merged = []  # events closer than 0.15 s share one line and one label
    for t, label in sorted(events):
        if merged and t - merged[-1][0] < 0.15:
            merged[-1] = (merged[-1][0], merged[-1][1] + " / " + label)
        else:
            merged.append((t, label))
    for t, label in merged:
        for ax in axes:
            ax.axvline(t, color="k", ls="--", lw=0.6, alpha=0.6)
        ax0.annotate(label, (t, 1.0), xycoords=("data", "axes fraction"), xytext=(0, 3), textcoords="offset points",
                     fontsize=6.5, rotation=45, va="bottom", ha="left")


def plot_demo(rec, run_dir: Path, events, truth: dict, swing=None) -> list[Path]:
    """Figures of the demo: task errors with the events, CoM against the support polygon, ||tau_g|| over time,
    IK tick times (from /diagnostics). `swing`: (t_start, t_end) of the left foot's swing phase."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from coman_bringup.recorder import IK_TASK_TOPICS

    run_dir = Path(run_dir)
    paths = []
    tasks = [t for t in IK_TASK_TOPICS if len(rec.array(f"error_{t}")) > 0]
    if tasks:
        fig, axes = plt.subplots(len(tasks), 1, figsize=(10, 1.9 * len(tasks) + 1), sharex=True, squeeze=False)
        axes = axes[:, 0]
        for ax, task in zip(axes, tasks):
            a = rec.array(f"error_{task}")
            ax.plot(a[:, 0], 1e3 * np.linalg.norm(a[:, 1:4], axis=1), ".", ms=1.5, label="position [mm]")
            if a.shape[1] >= 7:
                ax.plot(a[:, 0], 1e3 * np.linalg.norm(a[:, 4:7], axis=1), ".", ms=1.5, label="orientation [mrad]")
            ax.set_ylabel(task)
            ax.legend(fontsize=7, loc="upper left", markerscale=6)
        axes[-1].set_xlabel("robot time [s]")
        _mark_events(axes, events)
        fig.suptitle("IK task errors |x - x_ref| (/cartesian/<task>/task_error)")
        fig.tight_layout()
        paths.append(run_dir / "task_errors.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    if len(truth.get("t", ())) > 1:
        t = truth["t"]
        fig, ax = plt.subplots(figsize=(7, 6))
        for side, colour in (("l", "tab:blue"), ("r", "tab:red")):
            start = truth[f"{side}_corners"][0][:, :2]
            ax.add_patch(Polygon(start, closed=True, fill=False, ec=colour, lw=1.2,
                                 label=f"{side}_sole at start (0.2 x 0.1 m)"))
        if swing is not None:
            sel = (t >= swing[0]) & (t <= swing[1])
            if sel.any():
                k = int(np.argmax(truth["l_sole"][:, 2] * sel))  # highest point of the swing foot
                ax.add_patch(Polygon(truth["l_corners"][k][:, :2], closed=True, fill=False, ec="tab:blue", ls=":",
                                     label=f"l_sole lifted ({1e3 * (truth['l_sole'][k, 2] - truth['l_sole'][0, 2]):.0f} mm up)"))
                ax.plot(*truth["com"][sel, :2].T, color="tab:orange", lw=2.5, label="CoM in single support")
        sc = ax.scatter(truth["com"][:, 0], truth["com"][:, 1], c=t, s=2, cmap="viridis")
        fig.colorbar(sc, ax=ax, label="robot time [s]")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m] (world)")
        ax.set_ylabel("y [m] (world)")
        ax.legend(fontsize=7, loc="upper right")
        ax.set_title("CoM ground projection (ground truth) and the soles")
        ax.margins(0.15)
        fig.tight_layout()
        paths.append(run_dir / "support_polygon.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
        fig, ax = plt.subplots(figsize=(10, 4.5))
        ax.plot(t, truth["tau_g_norm"], lw=1)
        ax.set_ylabel("||g(q)|| joints [N m]")
        ax.set_xlabel("robot time [s]")
        _mark_events(ax, events)
        fig.suptitle("gravity torques of the measured joints (pinocchio, free-flyer model)")
        fig.tight_layout()
        paths.append(run_dir / "tau_gravity.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    d = rec.array("diagnostics")
    if len(d) > 1 and d.shape[1] >= 5:
        d = d[d[:, 1] > 0]
        fig, ax = plt.subplots(figsize=(7, 3.5))
        lo, hi = max(1.0, float(d[:, 3:5].min())), float(d[:, 3:5].max())
        bins = np.geomspace(lo / 1.2, hi * 1.2, 30)
        ax.hist(d[:, 3], bins=bins, alpha=0.7, label="p50 of each second")
        ax.hist(d[:, 4], bins=bins, alpha=0.7, label="p99 of each second")
        ax.set_xscale("log")
        ax.set_xlabel("IK tick time [us] (/diagnostics: p50 and p99 over the 250 ticks of each second)")
        ax.set_ylabel("seconds of robot time")
        ax.legend(fontsize=8)
        fig.tight_layout()
        paths.append(run_dir / "ik_tick_times.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths

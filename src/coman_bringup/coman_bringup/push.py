"""`coman push`: a Cartesian stiffness requested at the right wrist, checked by pushing the wrist in MuJoCo.

The robot (bridge in lockstep, five impedance nodes) and cartesian_stiffness_node; no IK. The impedance nodes
then hold the posture they measured first, so the setpoint cannot move under the push and the deflection is
the impedance's alone (the IK would integrate its own tasks, with a wrist reference that does not see the push
and a posture that other joints could drift to). For each request (stiff, soft, anisotropic: soft along y):

  request   SetParameters on /cartesian_stiffness (stiffness of r_wrist in the Waist's axes), wait for
            /cartesian_stiffness/result applied, then the gain ramp and a settle
  push      per axis x, y, z of the world: a force on r_wrist through /sim/external_wrench for `push_s`, the mean
            over its last `measure_s`, release, settle

Measured deflection: the wrist's displacement due to the arm's joints alone, in the Waist's axes (forward
kinematics of the measured arm joints, everything else at its value before the push), so that it is the
deflection the arm's stiffness sets; the waist and the legs are further springs in series and the standing
body sways, both reported apart (`world`: ground truth). Predicted: C f with the force in the Waist's axes and
C = K_x^-1 (requested) or C = J diag(k)^-1 J^T (achieved: the diagonal joint stiffnesses applied, the arm's J at
the configuration before the push). Gravity needs no term: the impedance law compensates g(q) at the measured q
and base orientation, so the static deflection is set by the stiffness alone (to first order in the force).
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

CASES = {"stiff": (3000.0, 3000.0, 3000.0), "soft": (300.0, 300.0, 300.0), "anisotropic": (3000.0, 300.0, 3000.0)}
AXES = {"x": 0, "y": 1, "z": 2}
FRAME, BODY, LIMB = "r_wrist", "r_wrist", "right_arm"


class PushError(RuntimeError):
    """The scenario cannot go on (a process died, a request was refused, something did not happen in time)."""


@dataclass
class PushTiming:
    stand: float = 1.0  # robot time before the first request [s]
    ramp_settle: float = 0.8  # after a request is applied: the gain ramp (0.5 s) and a settle
    baseline_s: float = 0.2  # mean before a push
    # the soft arm's slowest mode (the URDF's joint damping adds to the impedance's) has a time constant of
    # ~0.25 s: 1.5 s leaves < 0.3 % of the deflection to go, and 1.2 s of release lets the next push start still
    push_s: float = 1.5
    measure_s: float = 0.3  # mean over the end of the push
    release_s: float = 1.2
    force: float = 5.0  # N


@dataclass
class PushResult:
    case: str
    axis: str
    force_world: np.ndarray
    force_waist: np.ndarray
    measured: np.ndarray  # arm-only deflection, Waist axes [m]
    predicted_achieved: np.ndarray
    predicted_requested: np.ndarray
    world: np.ndarray  # ground-truth wrist displacement in the world [m]
    drift: float  # |mean of the last half of the window - mean of the first half| [m]: is it steady?

    @property
    def error_vs_achieved(self) -> float:
        return float(np.linalg.norm(self.measured - self.predicted_achieved) / np.linalg.norm(self.predicted_achieved))

    def along_force(self, v) -> float:
        return float(np.dot(v, self.force_waist) / np.linalg.norm(self.force_waist))

    def row(self) -> dict:
        mm = lambda v: np.round(1e3 * np.asarray(v), 4).tolist()  # noqa: E731
        return {"case": self.case, "axis": self.axis, "force_N": self.force_world.tolist(),
                "measured_mm": mm(self.measured), "predicted_achieved_mm": mm(self.predicted_achieved),
                "predicted_requested_mm": mm(self.predicted_requested), "world_mm": mm(self.world),
                "error_vs_achieved": round(self.error_vs_achieved, 4), "drift_mm": round(1e3 * self.drift, 4)}


@dataclass
class CaseResult:
    case: str
    requested: np.ndarray
    status: dict
    pushes: list[PushResult] = field(default_factory=list)


class PushScenario:
    """Drives the graph like a user (parameters and topics); every wait is on the robot's clock."""

    def __init__(self, graph, rec, timing: PushTiming | None = None, out=print):
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import DurabilityPolicy, QoSProfile

        from coman_bringup.parameter_client import ParameterSetter
        from coman_impedance.cartesian_stiffness import CartesianStiffness
        from diagnostic_msgs.msg import DiagnosticStatus

        self.graph, self.rec, self.timing, self.out = graph, rec, timing or PushTiming(), out
        self._Wrench = WrenchStamped
        node = rec.node
        self.wrench = node.create_publisher(WrenchStamped, "/sim/external_wrench", QoSProfile(depth=10))
        self.results: list[DiagnosticStatus] = []
        node.create_subscription(DiagnosticStatus, "/cartesian_stiffness/result", self.results.append,
                                 QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.params = ParameterSetter(node, "/cartesian_stiffness")
        self.model = CartesianStiffness()
        desc = self.model.description
        self.arm = desc.limb_index(LIMB)

    # ---- clock -------------------------------------------------------------------------------------------
    @property
    def now(self) -> float:
        return self.rec.latest_joint_stamp

    def wait_until(self, t: float, timeout_s: float = 300.0) -> None:
        from coman_bringup.series import wait_sim_time

        if not wait_sim_time(self.rec, self.graph, t, timeout_s):
            dead = [n for n, ok in self.graph.status().items() if not ok]
            raise PushError(f"robot time did not reach {t:.3f} s" + (f" ({', '.join(dead)} died)" if dead else ""))

    def _window(self, t0: float, t1: float):
        """(mean joint positions, ground-truth wrist positions) of the samples stamped in [t0, t1]."""
        from coman_bringup.series import joint_series

        t, q, _, _ = joint_series(self.rec)
        pick = (t >= t0) & (t <= t1)
        if pick.sum() < 3:
            raise PushError(f"fewer than 3 joint states recorded in [{t0:.3f}, {t1:.3f}] s")
        return q[pick]

    def _base_rotation(self, t: float) -> np.ndarray:
        """R_world_Waist at robot time ~t (ground truth, for evaluation only)."""
        import pinocchio as pin

        odom = self.rec.array("odom")
        row = odom[np.searchsorted(odom[:, 0], t).clip(0, len(odom) - 1)]
        return pin.Quaternion(row[7], row[4], row[5], row[6]).toRotationMatrix()

    def _wrist_world(self, t0: float, t1: float) -> np.ndarray:
        """Mean ground-truth position of the wrist frame over [t0, t1] (odom + joints)."""
        import pinocchio as pin

        from coman_bringup.series import joint_series

        model, data = self.model.model, self.model.data
        frame = model.getFrameId(FRAME)
        t, q, _, _ = joint_series(self.rec)
        odom = self.rec.array("odom")
        points = []
        for stamp, joints in zip(t, q):
            if t0 <= stamp <= t1:
                row = odom[np.searchsorted(odom[:, 0], stamp).clip(0, len(odom) - 1)]
                full = pin.neutral(model)
                full[:7] = row[1:8]
                full[self.model.idx_q] = joints
                pin.framesForwardKinematics(model, data, full)
                points.append(data.oMf[frame].translation.copy())
        return np.mean(points, axis=0)

    def _wrist_in_waist(self, joints) -> np.ndarray:
        import pinocchio as pin

        model, data = self.model.model, self.model.data
        q = pin.neutral(model)
        q[self.model.idx_q] = joints
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[model.getFrameId(FRAME)].translation.copy()

    # ---- steps -------------------------------------------------------------------------------------------
    def request(self, case: str, stiffness) -> dict:
        seen = len(self.results)
        ok, reason = self.params.set("stiffness", [float(v) for v in stiffness])
        if not ok:
            raise PushError(f"request {case} refused: {reason}")
        if not self.rec.wait_for(lambda: any(_applied(r) is not None for r in self.results[seen:]), 60.0):
            raise PushError(f"no applied result for request {case}")
        status = next(r for r in self.results[seen:] if _applied(r) is not None)
        if not _applied(status):
            raise PushError(f"request {case}: {status.message}")
        values = {kv.key: kv.value for kv in status.values}
        self.out(f"  t = {self.now:6.3f} s  request {case} {list(stiffness)} N/m applied: joint stiffness "
                 f"{values['joint_stiffness']} N m/rad, achieved diagonal "
                 f"{np.round(np.diag(json.loads(values['achieved'])), 1).tolist()} N/m, compliance error "
                 f"{float(values['compliance_error']):.3f} (diagonal of J^T K J: "
                 f"{float(values['naive_compliance_error']):.3f})")
        return values

    def push(self, force_world) -> None:
        msg = self._Wrench()
        msg.header.frame_id = BODY
        f = msg.wrench.force
        f.x, f.y, f.z = (float(v) for v in force_world)
        self.wrench.publish(msg)

    def run_case(self, case: str, stiffness, axes) -> CaseResult:
        timing = self.timing
        status = self.request(case, stiffness)
        result = CaseResult(case, np.array(json.loads(status["requested"])), status)
        self.wait_until(self.now + timing.ramp_settle)
        k = np.array(json.loads(status["joint_stiffness"]))
        for axis in axes:
            t_base = self.now
            q_base = self._window(t_base - timing.baseline_s, t_base).mean(axis=0)
            j, _ = self.model.jacobian(q_base, FRAME)
            compliance = (j[:3] / k) @ j[:3].T
            force_world = np.zeros(3)
            force_world[AXES[axis]] = timing.force
            force_waist = self._base_rotation(t_base).T @ force_world
            world_before = self._wrist_world(t_base - timing.baseline_s, t_base)
            self.push(force_world)
            t_push = self.now
            self.wait_until(t_push + timing.push_s)
            t_end = t_push + timing.push_s
            window = self._window(t_end - timing.measure_s, t_end)
            x_base = self._wrist_in_waist(q_base)

            def arm_only(joints):
                mixed = q_base.copy()
                mixed[self.arm] = joints[self.arm]
                return self._wrist_in_waist(mixed) - x_base

            half = len(window) // 2
            first, last = arm_only(window[:half].mean(axis=0)), arm_only(window[half:].mean(axis=0))
            push = PushResult(case, axis, force_world, force_waist, measured=arm_only(window.mean(axis=0)),
                              predicted_achieved=compliance @ force_waist,
                              predicted_requested=np.linalg.solve(result.requested, force_waist),
                              world=self._wrist_world(t_end - timing.measure_s, t_end) - world_before,
                              drift=float(np.linalg.norm(last - first)))
            result.pushes.append(push)
            self.push(np.zeros(3))
            self.out(f"  t = {self.now:6.3f} s  {case} push {timing.force:g} N along {axis}: measured "
                     f"{1e3 * push.along_force(push.measured):.3f} mm, achieved predicts "
                     f"{1e3 * push.along_force(push.predicted_achieved):.3f} mm (error "
                     f"{100 * push.error_vs_achieved:.1f} %), requested predicts "
                     f"{1e3 * push.along_force(push.predicted_requested):.3f} mm")
            self.wait_until(self.now + timing.release_s)
        return result


def _applied(status) -> bool | None:
    """True / False once the limb answered a request, None while it is pending."""
    values = {kv.key: kv.value for kv in status.values}
    return {"true": True, "false": False}.get(values.get("applied"))


def start_push_graph(graph) -> None:
    from coman_bringup.graph_start import start_robot

    start_robot(graph, "lockstep")
    graph.add_cartesian_stiffness()


def run_cases(graph, rec, cases: dict, axes, timing: PushTiming | None = None, out=print) -> list[CaseResult]:
    """Start-up wait, then every case in order (the graph already started with `start_push_graph`)."""
    scenario = PushScenario(graph, rec, timing, out)
    if not rec.wait_for(lambda: rec.latest_joint_stamp > 0.0 or not all(graph.status().values()), 120.0) \
            or rec.latest_joint_stamp <= 0.0:
        raise PushError("the simulation did not start")
    scenario.wait_until(scenario.timing.stand)
    return [scenario.run_case(case, stiffness, axes) for case, stiffness in cases.items()]


def table(results: list[CaseResult]) -> str:
    lines = ["| request (N/m, x y z) | push | measured [mm] | achieved predicts [mm] | requested predicts [mm] | "
             "error vs achieved | world [mm] |", "|---|---|---|---|---|---|---|"]
    for case in results:
        requested = " ".join(f"{v:g}" for v in np.diag(case.requested))
        for p in case.pushes:
            lines.append(f"| {case.case} ({requested}) | {np.linalg.norm(p.force_world):g} N {p.axis} | "
                         f"{1e3 * p.along_force(p.measured):.3f} | {1e3 * p.along_force(p.predicted_achieved):.3f} | "
                         f"{1e3 * p.along_force(p.predicted_requested):.3f} | {100 * p.error_vs_achieved:.1f} % | "
                         f"{1e3 * p.along_force(p.world):.3f} |")
    return "\n".join(lines)


def _plot(results: list[CaseResult], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels, series = [], {"measured": [], "achieved predicts": [], "requested predicts": []}
    for case in results:
        for p in case.pushes:
            labels.append(f"{case.case}\n{p.axis}")
            series["measured"].append(1e3 * p.along_force(p.measured))
            series["achieved predicts"].append(1e3 * p.along_force(p.predicted_achieved))
            series["requested predicts"].append(1e3 * p.along_force(p.predicted_requested))
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(labels)), 4))
    for i, (name, values) in enumerate(series.items()):
        ax.bar(x + (i - 1) * 0.27, values, 0.27, label=name)
    ax.set_xticks(x, labels)
    ax.set_ylabel("wrist deflection along the push [mm]")
    ax.set_title(f"r_wrist pushed with {np.linalg.norm(results[0].pushes[0].force_world):g} N")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def add_arguments(parser) -> None:
    parser.add_argument("--cases", default=",".join(CASES), help=f"comma-separated, of {', '.join(CASES)}")
    parser.add_argument("--axes", default="x,z,y", help="push axes (world), comma-separated")
    parser.add_argument("--force", type=float, default=PushTiming.force, help="push force [N]")
    parser.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID (default: a random one in 30-90)")
    parser.add_argument("--out", default=None, help="where run folders go (default ./out)")


def run_push(args) -> int:
    import random

    from coman_bringup.env import apply_to_this_process
    from coman_bringup.graph_start import new_run_dir
    from coman_bringup.processes import Graph
    from coman_bringup.recorder import Recorder

    cases = {c: CASES[c] for c in args.cases.split(",") if c}
    axes = [a for a in args.axes.split(",") if a]
    if not cases or not set(axes) <= set(AXES) or not axes:
        print(f"coman push: cases from {', '.join(CASES)}, axes from {', '.join(AXES)}")
        return 2
    domain = args.domain if args.domain is not None else random.randint(30, 90)
    run_dir = new_run_dir(args.out, "push")
    apply_to_this_process(domain, run_dir / "ros_logs")
    print(f"coman push: lockstep, no IK; cases {', '.join(cases)}; axes {', '.join(axes)}; {args.force:g} N; "
          f"domain {domain}; output {run_dir}", flush=True)
    wall = time.monotonic()
    with Graph(domain, run_dir) as graph:
        rec = Recorder(domain, ik_topics=False)
        try:
            start_push_graph(graph)
            results = run_cases(graph, rec, cases, axes, PushTiming(force=args.force))
        except PushError as err:
            print(f"coman push: {err}; logs in {run_dir / 'logs'}")
            return 1
        finally:
            rec.close()
    summary = {"cases": [{"case": c.case, "requested": c.requested.tolist(),
                          "achieved": json.loads(c.status["achieved"]),
                          "joint_stiffness": json.loads(c.status["joint_stiffness"]),
                          "joint_damping": json.loads(c.status["joint_damping"]),
                          "compliance_error": float(c.status["compliance_error"]),
                          "naive_compliance_error": float(c.status["naive_compliance_error"]),
                          "pushes": [p.row() for p in c.pushes]} for c in results],
               "wall_s": round(time.monotonic() - wall, 1)}
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=1))
    _plot(results, run_dir / "deflection.png")
    print(table(results))
    for c in results:
        print(f"{c.case}: joint stiffness {json.loads(c.status['joint_stiffness'])} N m/rad; compliance error "
              f"{float(c.status['compliance_error']):.3f} (diagonal of J^T K J: "
              f"{float(c.status['naive_compliance_error']):.3f})")
    print(f"coman push: {summary['wall_s']} s wall; summary.json and deflection.png in {run_dir}")
    return 0

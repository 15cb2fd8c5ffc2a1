"""wbc_node: the whole-body stack-of-tasks IK as a ROS 2 node (a thin adapter around coman_wbc.WholeBodyIK).

Interface (names as in CartesI/O):
  sub  /joint_states                              the robot's clock (the IK ticks on its stamps) and seed fallback
  sub  /imu/data                                  base orientation for the seed
  sub  /impedance/command                        the setpoints the limbs hold: the seed, so a restart does not jump
  sub  /cartesian/<task>/reference                geometry_msgs/PoseStamped (frame_id world or any model frame)
  sub  /cartesian/<task>/velocity_reference       geometry_msgs/TwistStamped, valid for velocity_timeout_s
  pub  /cartesian/solution                        sensor_msgs/JointState, 29 joints: q_d and qdot
  pub  /cartesian/<task>/current_reference        geometry_msgs/PoseStamped, the filtered reference tracked
  pub  /cartesian/<task>/task_error               std_msgs/Float64MultiArray, e = x - x_ref
  pub  /cartesian/com_position                    geometry_msgs/PointStamped, CoM of q_d
  pub  /diagnostics                               per-level status, iterations and time; tick time p50/p99
Tasks on topics: l_wrist, r_wrist, l_sole, r_sole (the swing foot only), com.

A managed (lifecycle) node: `configure` loads the model and the stack and subscribes; `activate` seeds q_d from
the limbs' held setpoints (as a restart does) and starts ticking and publishing; `deactivate` stops publishing
and ticking, and keeps the model, the stack, the subscriptions and the parameters (warm: the next activation
seeds again from what the limbs hold then); `cleanup` releases what `configure` made; `shutdown` ends the
process. Started plainly (`autostart` true, the default) it configures and activates itself.

Configured but inactive it is a hot standby (coman_bringup.ik_supervisor): it follows what a takeover needs
without ticking: the active IK's newest /cartesian/solution (which the limbs hold), the latest reference of each
task (kept, not applied), and the parameters set online on the active IK (/parameter_events of the other /wbc*
nodes). Activated while that solution is fresh (a takeover), it seeds q_d from it, applies the latest
references, skips the start ramp of the last level (the robot is already in the stack's regime) and ticks at
once: its first solution continues the active one's. Otherwise it seeds from the limbs' commands, as a restart.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pinocchio as pin
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped, TwistStamped
from rcl_interfaces.msg import ParameterEvent, SetParametersResult
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from coman_description import build_pinocchio_model, load_description
from coman_ros.cdr import CdrError, JointStateDecoder, JointStateEncoder
from coman_ros.joint_state import JointStateReader
from coman_ros.limb_command import COMMAND_DEPTH, COMMAND_TOPIC
from coman_ros.loop import WaitLoop
from coman_ros.params import check_choice, declare
from coman_ros.qos import sensor_qos
from coman_ros.robot_clock import RobotClock
from coman_ros.run import run_node
from coman_ros.sampled import InputSampler
from coman_ros.stamp import header_seconds
from coman_ros.throttle import ThrottledLogger
from coman_wbc.base_estimation import BaseEstimator
from coman_wbc.ik import WholeBodyIK
from coman_wbc.integrator import tick_span
from coman_wbc.ramp import LinearRamp
from coman_wbc.reference_filter import PointReferenceFilter, PoseReferenceFilter, TaskReferences

CARTESIAN_TOPICS = ("l_wrist", "r_wrist", "l_sole", "r_sole")
SOLES = ("l_sole", "r_sole")
SWING_CHOICES = ("none",) + SOLES
LEVEL_ONE = ("l_wrist", "r_wrist", "com", "swing_foot")  # tasks with their own weight parameter
LOWER_LEVEL = ("postural", "min_effort")
GAIN_TASKS = LEVEL_ONE + LOWER_LEVEL
QUAT_NORM_TOLERANCE = 1e-3
# The robot's clock (the /joint_states stamps) runs at most this many times faster than the wall clock (lockstep
# runs below 1 on these machines, realtime at 1), plus a slack: a late IK takes queued, older states and then a
# current one (realtime on a loaded machine: 0.15 s apart within 12 ms of wall time, measured). A stamp further
# ahead of the IK's clock is not the robot's: taken, it would stop the ticks until the robot's time caught up with
# it. Within the bound a wrong stamp pauses the ticks by at most the bound (the limbs hold meanwhile); after a
# stall of the IK the bound has grown with the wall time, so a real jump is taken.
MAX_CLOCK_RATE = 5.0
CLOCK_SLACK_S = 0.5
# Position targets farther than this from the pelvis of q_d are out of reach of any COMAN task (the robot is
# 0.95 m tall): a reference there is an error and would only pull the CoM along.
WORKSPACE_RADIUS_M = 1.0
# References read per tick and topic at most (the depth of their DDS queue): a burst between two ticks is checked
# message by message, a flood costs at most this many per tick.
REFERENCE_QUEUE = 8
# Between ticks the loop sleeps until this long (wall) before the next tick is due on the robot's clock, then
# takes the newest /joint_states: the IK wakes about once per tick instead of once per joint state.
HOLD_OFF_MARGIN_S = 0.0015
# A standby (configured, inactive) reads what it follows this often (the newest solution; the references, which
# come at teleop rates); between reads it waits in its executor, which serves an activation the moment it comes.
STANDBY_FOLLOW_S = 0.02
# A takeover seeds from the active IK's last solution if it is at most this old (robot time).
CARRY_MAX_AGE_S = 0.1


def _pose_msg(msg: PoseStamped, pose: pin.SE3) -> None:
    p = pose.translation
    q = pin.Quaternion(pose.rotation).coeffs()  # x y z w
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(p[0]), float(p[1]), float(p[2])
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = float(q[0]), float(q[1]), float(q[2]), float(q[3])


class WbcNode(LifecycleNode):
    def __init__(self):
        super().__init__("wbc")
        self.desc = load_description()
        self.log = ThrottledLogger(self.get_logger())
        self._declare_parameters()
        self.dt = 1.0 / self._param("rate")
        self.active = False  # ticking and publishing (the lifecycle state "active")
        self._activated_wall: float | None = None
        # Lines logged once a takeover's first solution is out: an rclpy log call costs 2-5 ms of CPU here (it
        # looks up its caller's source line), and a takeover's first solution waits for nothing.
        self._deferred_log: list[str] = []
        self.joint_states_input = None  # None: not configured (no model, stack or subscriptions)
        self.references = TaskReferences()
        self.filters = self.references.filters  # task -> its reference filter (the same dict)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.robot_clock = RobotClock()
        self.create_timer(0.25, self._check_silence)
        self.ticks = 0
        self.failures = 0
        if self._param("autostart"):
            for transition in (self.trigger_configure, self.trigger_activate):
                if transition() != TransitionCallbackReturn.SUCCESS:
                    raise SystemExit(f"wbc: {transition.__name__} failed; see the log above")
        elif self._param("autoconfigure"):
            # (failed: it stays unconfigured and says why; a configure request may try again)
            self.trigger_configure()
        else:
            self.get_logger().info("wbc: autostart false: unconfigured, waiting for the lifecycle transitions "
                                   "(ros2 lifecycle set /wbc configure, then activate)")

    # ------------------------------------------------------------------ lifecycle
    def _LifecycleNodeMixin__change_state(self, transition_id: int) -> TransitionCallbackReturn:
        """rclpy 7.1.6's LifecycleNode raises out of its change_state service for a transition the present state
        does not have, when it is asked by id (as `ros2 lifecycle set` and lifecycle managers ask), and the
        exception ends the process: here such a request is refused with the reason, the state unchanged, as ROS
        designs it (rclpy's own check, by label, does the same). The name is rclpy's private method as Python
        mangles it (LifecycleNodeMixin.__change_state): tests/test_wbc_lifecycle.py fails if it stops applying."""
        available = {t[0]: t[1] for t in self._state_machine.available_transitions}
        if transition_id not in available:
            state = self._state_machine.current_state[1]
            self.get_logger().warning(f"lifecycle transition {transition_id} refused: from {state} the transitions "
                                      f"are {', '.join(f'{i} ({label})' for i, label in available.items())}")
            return TransitionCallbackReturn.FAILURE
        return super()._LifecycleNodeMixin__change_state(transition_id)

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self._configure()
            self._follow_solutions(True)
        except Exception as exc:  # noqa: BLE001 - a stack file or back-end that cannot load: say why, stay unconfigured
            self.get_logger().error(f"wbc: configure failed: {exc}")
            self._release()
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Seed again from what the limbs hold now (as a restart does), carrying the active IK's state over if
        this standby followed one (a takeover), then tick and publish."""
        self._follow()
        self._takeover_solution = self._followed_solution
        self._followed_solution = None
        if self._takeover_solution is None:
            self._follow_solutions(False)  # (an active IK does not read its own solutions)
        # (a takeover reads them until it starts: the killed IK's last solution can still be on its way into
        # this process when the activation comes, within milliseconds of the kill)
        self._restart_seeding(seeds=self._takeover_solution is None)
        self.active = True
        self._activated_wall = time.monotonic()  # (the first solution's log says how long it took)
        self._log_info("wbc: active: seeding q_d from " + (
            "the limbs' setpoints (no solution of an active IK followed)" if self._takeover_solution is None
            else "the active IK's last solution") + ", then publishing", defer=self._takeover_solution is not None)
        return TransitionCallbackReturn.SUCCESS

    def _log_info(self, line: str, defer: bool) -> None:
        """Log now, or (`defer`: a takeover) once its first solution is out."""
        if defer:
            self._deferred_log.append(line)
        else:
            self.get_logger().info(line)

    def _flush_deferred_log(self) -> None:
        for line in self._deferred_log:
            self.get_logger().info(line)
        self._deferred_log.clear()

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self._flush_deferred_log()  # (deactivated before a first solution)
        self._follow_solutions(True)
        self.get_logger().info(f"wbc: inactive after {self.ticks} ticks: not publishing; model, stack and "
                               "subscriptions kept")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        # from inactive only: the loop is not waiting on these inputs (it waits on them only while active)
        self._release()
        self.get_logger().info("wbc: cleaned up: unconfigured")
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        # (from any state, possibly inside a wait on the inputs: released by close() once the loop has ended)
        self.active = False
        self.get_logger().info("wbc: shut down (finalized): the process ends")
        return TransitionCallbackReturn.SUCCESS

    @property
    def finalized(self) -> bool:
        return self._state_machine.current_state[1] == "finalized"

    def _restart_seeding(self, seeds: bool = True) -> None:
        """Seed at the next joint state from the limbs' held setpoints (waiting at most seed_timeout_s; `seeds`
        False: a takeover's solution is there, the limbs' commands are subscribed only if it proves stale)."""
        self.started = False
        self.ramping = True
        self.velocity_expiry.clear()
        self.start_wall = time.monotonic()
        self.robot_clock = RobotClock()  # (an inactive IK does not follow the robot's clock)
        self.clock_wall = None
        if seeds and not self._seed_inputs:
            self._subscribe_seeds()

    def _release(self) -> None:
        """Undo `_configure`: the subscriptions (the sampler node), the publishers, the model and the stack."""
        self.active = False
        sampler = getattr(self, "_sampler", None)
        if sampler is not None:
            sampler.destroy()
            self._sampler = None
        for publisher in getattr(self, "_publishers_made", ()):
            self.destroy_publisher(publisher)
        self._publishers_made = []
        if getattr(self, "_parameter_events", None) is not None:
            self.destroy_subscription(self._parameter_events)
            self._parameter_events = None
        self.joint_states_input = None
        self.references.clear()
        for name in ("ik", "estimator", "posture_beta"):
            if hasattr(self, name):
                delattr(self, name)

    def _configure(self) -> None:
        p = self._param
        self.ik = WholeBodyIK.from_yaml(p("stack_file") or None, backend=p("backend"), hierarchy=p("hierarchy"))
        self.estimator = BaseEstimator(build_pinocchio_model())
        self.posture_beta = LinearRamp(p("posture_beta"))  # the beta applied; set at the seed, ramped when changed
        self.dt = 1.0 / p("rate")

        qos = QoSProfile(depth=1)
        self.joint_reader = JointStateReader(self.desc.joint_names)
        self.imu_quat: np.ndarray | None = None
        # /joint_states drives the IK (its clock and its ticks); every other input is sampled when it is needed
        # (coman_ros.sampled): no callback per message, so a flood costs a bounded number of takes per tick. The
        # references are read in order, each checked (and a bad one logged), the newest good one winning; at most
        # REFERENCE_QUEUE per tick: a flood's older messages are dropped inside DDS.
        self._sampler = InputSampler(self)
        self.joint_states_input = self._sampler.subscribe(JointState, "/joint_states", qos, raw=True)
        self._joint_states_decoder = JointStateDecoder()
        self._imu_input = self._sampler.subscribe(Imu, "/imu/data", sensor_qos())
        self._seed_inputs = []  # the limbs' commands, subscribed while the IK seeds (activation)
        # What a standby follows for a takeover (see the module's docstring): the active IK's newest solution
        # (which the limbs hold: the seed, without the limbs' 1 kHz commands on a waiting process),
        # subscribed while inactive only; the latest reference of each task.
        self._solution_follow = None
        self._solution_decoder = JointStateDecoder()
        self._followed_solution = None  # (stamp [s], q_d, qdot_d or None) of the newest one taken
        self._takeover_solution = None
        self._latest_reference: dict[str, tuple[str, object, float]] = {}  # task -> (kind, message, wall time)
        self._parameter_events = self.create_subscription(ParameterEvent, "/parameter_events",
                                                          self._on_parameter_event, QoSProfile(depth=100))
        queue = QoSProfile(depth=REFERENCE_QUEUE)
        self._reference_inputs = [
            (task, self._sampler.subscribe(PoseStamped, f"/cartesian/{task}/reference", queue),
             self._sampler.subscribe(TwistStamped, f"/cartesian/{task}/velocity_reference", queue))
            for task in CARTESIAN_TOPICS + ("com",)]

        self.solution_pub = self.create_publisher(JointState, "/cartesian/solution", qos)
        self.solution = JointStateEncoder(self.desc.joint_names, effort=False)
        self.current_ref_pubs = {t: self.create_publisher(PoseStamped, f"/cartesian/{t}/current_reference", qos)
                                 for t in CARTESIAN_TOPICS + ("com",)}
        self.error_pubs = {t: self.create_publisher(Float64MultiArray, f"/cartesian/{t}/task_error", qos)
                           for t in CARTESIAN_TOPICS + ("com",)}
        self.com_pub = self.create_publisher(PointStamped, "/cartesian/com_position", qos)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", QoSProfile(depth=10))
        self._publishers_made = [self.solution_pub, *self.current_ref_pubs.values(), *self.error_pubs.values(),
                                 self.com_pub, self.diag_pub]

        self.started = False
        self.start_wall = time.monotonic()
        self.sim_time = 0.0
        self.clock_wall: float | None = None  # wall time when the IK's clock was last set from a stamp
        self.next_tick = None
        self.last_tick_time = 0.0
        self.seed_time = 0.0
        self.ramping = True
        self.next_monitor = 0.0
        self.next_diagnostics = 0.0
        self.velocity_expiry: dict[str, float] = {}
        self.tick_times: list[float] = []
        self.damped = False  # the IK's chatter damping on at the last tick
        self.references.clear()
        self._dry_cycle()
        self.get_logger().info(
            f"wbc: stack {self.ik.stack!r}; backend {p('backend')}, hierarchy {p('hierarchy')}; "
            f"{p('rate'):.0f} Hz on the robot's clock; waiting for the limbs' setpoints to seed q_d")

    def _dry_cycle(self) -> None:
        """One cycle at the homing posture, nothing published, so that a standby's takeover finds the solver's rows
        laid out for the stack as configured and every first call made (lazy imports, first allocations, numpy's
        first percentile imports numpy.ma): measured 36 ms of CPU for a takeover's activation and first tick
        without it, most of it first calls. The activation seeds everything again."""
        self._seed(self.desc.home.copy(), None)
        self.ik.tick(None, self.dt)
        self._carry_motion(np.zeros(self.desc.n_joints))
        np.percentile(np.zeros(2), (50, 99))
        self.references.clear()

    # ------------------------------------------------------------------ parameters
    def _param(self, name):
        return self.get_parameter(name).value

    def _declare_parameters(self):
        declare(self, "autostart", True, "configure and activate at start (false: wait for the lifecycle "
                "transitions, e.g. a standby IK)", read_only=True)
        declare(self, "autoconfigure", False, "with autostart false: configure at start, then wait inactive for "
                "an activation (a standby's start: its configure runs while DDS discovers it)", read_only=True)
        declare(self, "rate", 250.0, "IK ticks per second of robot time [Hz]", low=10.0, high=1000.0)
        declare(self, "stack_file", "", "stack YAML ('' = config/wbc_stack.yaml)", read_only=True)
        declare(self, "backend", "daqp", "QP back-end: daqp | proxsuite | qpsolvers:<name>", read_only=True)
        declare(self, "hierarchy", "daqp", "daqp: the stack in one DAQP hierarchical call where every level has "
                "the same bounds (alpha_1 = 1), else the cascade | cascade: one QP per level",
                choices=("daqp", "cascade"), read_only=True)
        declare(self, "posture_beta", 1.0, "beta_2: 1 = pure postural, lower mixes in minimum effort",
                low=0.0, high=1.0)
        declare(self, "posture_beta_ramp_s", 0.5, "a change of posture_beta while running reaches the last level "
                "linearly over this robot time (0: a step, every joint at its velocity limit; coman_wbc.ramp) [s]",
                low=0.0, high=10.0)
        declare(self, "swing_foot", "none", "none = double support; l_sole/r_sole: that foot is a task",
                choices=SWING_CHOICES)
        declare(self, "alpha_1", 0.5, "velocity allocation: share of the velocity limits of level 1",
                low=0.05, high=1.0)
        declare(self, "start_ramp_s", 1.0, "after seeding, the gains of postural and min_effort ramp from 0 over "
                "this robot time, so a (re)started IK does not move the robot towards the posture at once [s]",
                low=0.0, high=10.0)
        declare(self, "seed_timeout_s", 1.0, "wait this long for the limbs' setpoints, then seed from "
                "/joint_states [s, wall]", low=0.0, high=30.0)
        declare(self, "velocity_timeout_s", 0.1, "a velocity reference is valid this long [s]", low=0.01, high=2.0)
        declare(self, "monitor_rate", 50.0, "rate of current_reference/task_error/com_position [Hz]",
                low=1.0, high=500.0)
        declare(self, "max_linear_velocity", 0.2, "reference filter [m/s]", low=0.001, high=2.0, read_only=True)
        declare(self, "max_linear_acceleration", 1.0, "reference filter [m/s^2]", low=0.01, high=20.0, read_only=True)
        declare(self, "max_angular_velocity", 1.0, "reference filter [rad/s]", low=0.001, high=10.0, read_only=True)
        declare(self, "max_angular_acceleration", 4.0, "reference filter [rad/s^2]", low=0.01, high=100.0, read_only=True)
        declare(self, "max_com_velocity", 0.1, "CoM reference filter [m/s]", low=0.001, high=1.0, read_only=True)
        declare(self, "max_com_acceleration", 0.5, "CoM reference filter [m/s^2]", low=0.01, high=10.0, read_only=True)
        for task in GAIN_TASKS:
            declare(self, f"{task}.lambda", 1.0, f"gain of {task} (per tick, 0..1)", low=0.0, high=1.0)
            declare(self, f"{task}.active", task != "swing_foot", f"{task} is in the stack")
        for task in LEVEL_ONE:
            declare(self, f"{task}.weight", 1.0, f"soft-priority weight of {task} in level 1", low=0.0, high=1e3)

    def _validate_parameters(self, params):
        for param in params:
            if param.name == "swing_foot":
                reason = check_choice(param, SWING_CHOICES)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params):
        if not hasattr(self, "ik"):
            return
        for param in params:
            self._apply(param.name, param.value)

    def _apply(self, name: str, value) -> None:
        ik = self.ik
        if name == "rate":
            self.dt = 1.0 / float(value)
            for f in self.filters.values():
                f.set_dt(self.dt)
        elif name == "posture_beta":
            # ramped on the robot's clock from the last tick (the stamp of the last solution) or, on a standby, from
            # the stamp of the active IK's newest solution it followed: the same ramp as the active one's, so a
            # takeover mid-ramp continues it
            followed = getattr(self, "_followed_solution", None)
            if self.active and self.started:
                self.posture_beta.set_target(float(value), self.last_tick_time, self._param("posture_beta_ramp_s"))
            elif not self.active and followed is not None:
                self.posture_beta.set_target(float(value), followed[0], self._param("posture_beta_ramp_s"))
            else:
                self.posture_beta.reset(float(value))
            ik.set_posture_beta(self.posture_beta.value)
        elif name == "alpha_1":
            ik.constraint("velocity_limits").alpha = float(value)
        elif name == "swing_foot":
            self._set_swing_foot(value)
        elif name.endswith(".lambda"):
            if not (self.ramping and name.split(".")[0] in LOWER_LEVEL):  # the ramp reads the parameter itself
                ik.set_gain(name.split(".")[0], float(value))
        elif name.endswith(".weight"):
            ik.set_weight(name.split(".")[0], float(value))
        elif name.endswith(".active"):
            task = name.split(".")[0]
            if task == "swing_foot" and self._param("swing_foot") == "none" and value:
                self.log.warn("swing", "swing_foot.active needs swing_foot:=l_sole or r_sole; ignored")
                return
            self._set_active(task, bool(value))
        else:
            return
        self.get_logger().info(f"{name} = {value}")

    def _set_active(self, task: str, active: bool) -> None:
        """(De)activating never jumps: an activated task first takes its present value as reference."""
        if active and self.started:
            state = self.ik.model.update(self.ik.q)
            self.ik.task(task).hold(state)
            self._reset_filter(task)
        self.ik.set_active(task, active)

    def _set_swing_foot(self, value: str) -> None:
        if not self.started:
            return
        stance = [s for s in SOLES if s != value]
        self.ik.set_contacts(stance)
        if value == "none":
            self.ik.set_active("swing_foot", False)
        else:
            self.ik.task("swing_foot").set_frame(value)
            self._set_active("swing_foot", True)
        self.get_logger().info(f"stance feet: {', '.join(stance)}")

    # ------------------------------------------------------------------ inputs
    def _on_imu(self, msg: Imu):
        o = msg.orientation
        q = np.array([o.x, o.y, o.z, o.w])
        if not np.isfinite(q).all() or abs(np.linalg.norm(q) - 1.0) > QUAT_NORM_TOLERANCE:
            self.log.warn("imu", "/imu/data: orientation is not a finite unit quaternion; ignored")
            return
        self.imu_quat = q

    def _on_limb_command(self, msg: JointState):
        err = self.seed_reader.read(msg)
        if err:
            self.log.warn("seed", f"limb command rejected for seeding: {err}")

    def _subscribe_seeds(self) -> None:
        """The limbs' commands, until seeded: what they hold is where q_d starts."""
        self.seed_reader = JointStateReader(self.desc.joint_names, require_all=False, fields=("position",))
        self._seed_inputs = [self._sampler.subscribe(JointState, COMMAND_TOPIC, QoSProfile(depth=COMMAND_DEPTH))]

    def _take_seed_inputs(self) -> None:
        for imu in self._imu_input.queued():  # (depth 1: the newest, as for the seeds)
            self._on_imu(imu)
        for sampled in self._seed_inputs:
            for command in sampled.queued():
                self._on_limb_command(command)

    def _take_references(self) -> None:
        """The references and velocity references of each task since the last tick, in order."""
        for task, pose_input, velocity_input in self._reference_inputs:
            for pose in pose_input.queued():
                self._on_reference(task, pose)
            for velocity in velocity_input.queued():
                self._on_velocity_reference(task, velocity)

    def _observe_clock(self, now: float) -> None:
        """The robot's clock going back after a silence is a new robot session (the bridge restarted): seed again
        from what the limbs hold then (they hold their measured posture), as at start-up. A silence without the
        clock going back (a cut link, a stalled bridge) just resumes from q_d, which the limbs held meanwhile."""
        previous = self.robot_clock.latest
        restarted, gap = self.robot_clock.observe(now, time.monotonic())
        if restarted and self.started:
            self.started = False
            self.ramping = True
            self.velocity_expiry.clear()
            self.start_wall = time.monotonic()
            self._subscribe_seeds()
            self.get_logger().warning(
                f"/joint_states back after {gap:.1f} s with the robot's clock at {now:.3f} s (was {previous:.3f} s): "
                "the robot restarted; seeding again from the limbs' setpoints (targets = the present poses)")
        elif gap >= self.robot_clock.restart_silence_s:
            self.get_logger().info(f"/joint_states back after {gap:.1f} s at t = {now:.3f} s; resuming from q_d")

    def _check_silence(self) -> None:
        if self.active and self.robot_clock.went_silent(time.monotonic()):
            self.get_logger().warning(
                f"no /joint_states for {self.robot_clock.restart_silence_s:g} s (the bridge or the link is down): not "
                "ticking; q_d is kept for when they return")

    def run(self, executor, stop) -> None:
        """The node's loop: /joint_states drives it (raw, coman_ros.loop). Between ticks it does not wake for every
        joint state: robot time never runs faster than the wall clock, so until the next tick is due the loop
        only serves the executor, then takes the newest joint state (depth 1). Not active, it only serves the
        executor (the lifecycle and parameter services): an inactive IK costs no tick and no take. It waits in the
        executor, not in a sleep: a lifecycle request (the supervisor's activation of a standby) is served as it
        arrives, not at the next poll (a takeover's first step; the 5 ms poll before cost up to 5 ms of it and 200
        wake-ups a second)."""
        loop = None
        next_follow = 0.0
        while not stop.requested and self.context.ok() and not self.finalized:
            if not self.active or self.joint_states_input is None:
                loop = None
                wait_s = 0.05
                if self.joint_states_input is not None:  # a standby: follow what a takeover needs
                    now = time.monotonic()
                    if now >= next_follow:
                        next_follow = now + STANDBY_FOLLOW_S
                        self._follow()
                    wait_s = max(0.0, next_follow - time.monotonic())
                executor.spin_once(timeout_sec=wait_s)
                continue
            if loop is None:
                loop = WaitLoop(self, executor, [self.joint_states_input])
            if self.started and self.clock_wall is not None:
                hold_off = self.clock_wall + (self.next_tick - self.sim_time) - HOLD_OFF_MARGIN_S - time.monotonic()
                if hold_off > 0.0:
                    loop.sleep(min(hold_off, 0.05))
                    continue
            if loop.wait(0.05)[0] and self.active:  # (not if the executor, served by the wait, deactivated us)
                data = self.joint_states_input.take()
                if data is not None:
                    self._on_joint_states_bytes(data)

    def _on_joint_states_bytes(self, data: bytes) -> None:
        try:
            msg = self._joint_states_decoder.decode(data)
        except CdrError as err:
            self.log.warn("joint_states.malformed", f"/joint_states rejected: malformed ({err})")
            return
        self._on_joint_states(msg)

    def _on_joint_states(self, msg):
        stamp, wall = header_seconds(msg), time.monotonic()
        if self.robot_clock.is_restart(stamp, wall):
            self.clock_wall = None  # a new robot session (its clock starts again): the IK's clock follows it
        reason = self._check_clock(stamp, wall)
        if reason is None:
            reason = self.joint_reader.read(msg)
        if reason:
            self.log.warn("joint_states", f"/joint_states rejected: {reason}")
            return
        self.sim_time, self.clock_wall = stamp, wall
        self._observe_clock(self.sim_time)
        if not self.started:
            self._take_seed_inputs()
            if self._takeover_solution is not None:
                self._follow()  # kept for the takeover, applied once seeded
                if self._followed_solution is not None and self._followed_solution[0] > self._takeover_solution[0]:
                    self._takeover_solution = self._followed_solution  # (it came after the activation)
                self._followed_solution = None
            else:
                self._take_references()  # refused with a log until seeded, as they arrive
            self._try_start()
            if not self.started or self.sim_time + 1e-9 < self.next_tick:
                return  # (a takeover's first tick is now: next_tick is the seed's time)
        if self.sim_time + 1e-9 >= self.next_tick:
            self._take_references()
            # Tick on the robot's clock; if we fell behind (a loaded CPU), skip ahead rather than burst, and
            # integrate over the robot time that really elapsed so references move at their commanded speed.
            elapsed = self.sim_time - self.last_tick_time
            self.last_tick_time = self.sim_time
            self.next_tick = max(self.next_tick + self.dt, self.sim_time + 0.5 * self.dt)
            self._tick(tick_span(elapsed, self.dt))

    def _check_clock(self, stamp: float, wall: float) -> str | None:
        """None if `stamp` (received at `wall`) may set the IK's clock: never backwards, never faster than the
        robot's clock can run (MAX_CLOCK_RATE)."""
        if self.clock_wall is None:
            return None
        if stamp < self.sim_time:
            return f"stamped {stamp:.3f} s, before the robot's time {self.sim_time:.3f} s"
        bound = CLOCK_SLACK_S + MAX_CLOCK_RATE * (wall - self.clock_wall)
        if stamp - self.sim_time > bound:
            return (f"stamped {stamp:.3f} s, {stamp - self.sim_time:.3f} s after the robot's time {self.sim_time:.3f} s "
                    f"(at most {bound:.3f} s after {wall - self.clock_wall:.3f} s of wall time): not the robot's clock")
        return None

    def _try_start(self):
        if self._takeover_solution is not None and self.joint_reader.received.all():
            stamp, q_d, qdot_d = self._takeover_solution
            self._takeover_solution = None
            if abs(stamp - self.sim_time) <= CARRY_MAX_AGE_S:  # the active IK was running: take over from it
                self._start(q_d, "the active IK's last solution (what the limbs hold)", takeover=(stamp, qdot_d))
                return
            self.get_logger().info(f"the last solution followed is stamped {stamp:.3f} s, "
                                   f"{self.sim_time - stamp:.3f} s before the robot's time: seeding from the limbs' "
                                   "setpoints, as a restart")
            self._subscribe_seeds()  # a stale solution: seed from the limbs, as a restart does
        seeded_all = bool(self.seed_reader.received.all())
        waited = time.monotonic() - self.start_wall >= self._param("seed_timeout_s")
        if not (seeded_all or waited) or not self.joint_reader.received.all():
            return
        joints = self.joint_reader.values["position"].copy()
        seeded = self.seed_reader.received
        joints[seeded] = self.seed_reader.values["position"][seeded]
        source = "the limbs' setpoints" if seeded.all() else \
            f"/joint_states ({int(seeded.sum())} of {len(seeded)} joints from the limbs' setpoints)"
        self._start(joints, source)

    def _start(self, joints: np.ndarray, source: str, takeover: tuple | None = None) -> None:
        """Seed q_d from `joints` and run. A takeover ((stamp, qdot_d or None) of the active IK's last solution,
        whose q_d `joints` is) carries its motion and the latest references over, and ticks at once."""
        if self.imu_quat is None:
            self.get_logger().warning("no IMU data: assuming the pelvis is level")
        self._seed(joints, self.imu_quat, takeover_stamp=None if takeover is None else takeover[0])
        for sampled in self._seed_inputs:
            self._sampler.unsubscribe(sampled)
        self._seed_inputs = []
        self._follow_solutions(False)  # (a takeover read them until now; an active IK does not read its own)
        self.started = True
        self.next_tick = self.sim_time + self.dt
        self.last_tick_time = self.sim_time
        self.seed_time = self.sim_time
        carried = ""
        if takeover is not None:
            stamp, qdot_d = takeover
            if qdot_d is not None:
                self._carry_motion(qdot_d)
            carried = self._carry_over()
            # a takeover ticks at once (the limbs are waiting for q_d), integrating from the last solution's stamp:
            # q_d goes on where the active IK's would be now (tick_span bounds that tick as any other); at the
            # next joint state if no robot time has passed since that solution (a tick at its stamp would still
            # integrate MIN_TICK_SPAN, as every tick does at least: a step ahead of the trajectory)
            self.next_tick = max(self.sim_time, stamp + 1e-6)
            self.last_tick_time = min(stamp, self.sim_time)
        else:
            self._latest_reference.clear()
        self._log_info(f"seeded q_d from {source}; {carried or 'initial targets = present poses'}; running",
                       defer=takeover is not None)
        # the first tick publishes the solution only: the monitor and the diagnostics follow at their periods
        self.next_monitor = self.sim_time + 1.0 / self._param("monitor_rate")
        self.next_diagnostics = self.sim_time + 1.0

    # ------------------------------------------------------------------ standby and takeover
    def _follow_solutions(self, on: bool) -> None:
        if on and self._solution_follow is None:
            self._solution_follow = self._sampler.subscribe(JointState, "/cartesian/solution", QoSProfile(depth=1),
                                                            raw=True)
        elif not on and self._solution_follow is not None:
            self._sampler.unsubscribe(self._solution_follow)
            self._solution_follow = None

    def _follow(self) -> None:
        """A standby's reading: the active IK's newest solution, and the latest reference message of each task
        (pose or velocity, kept for a takeover)."""
        if self.joint_states_input is None:
            return
        data = self._solution_follow.take() if self._solution_follow is not None else None
        if data is not None:
            try:
                msg = self._solution_decoder.decode(data)
            except CdrError:
                msg = None  # (the limbs log a malformed solution; a takeover then seeds from the limbs)
            if msg is not None and list(msg.name) == list(self.desc.joint_names) and np.isfinite(msg.position).all():
                velocity = np.array(msg.velocity) if len(msg.velocity) == len(msg.position) else None
                if velocity is not None and not np.isfinite(velocity).all():
                    velocity = None
                self._followed_solution = (header_seconds(msg), np.array(msg.position), velocity)
        now = time.monotonic()
        for task, pose_input, velocity_input in self._reference_inputs:
            for pose in pose_input.queued():
                self._latest_reference[task] = ("pose", pose, now)
            for velocity in velocity_input.queued():
                self._latest_reference[task] = ("velocity", velocity, now)

    def _carry_motion(self, qdot_joints: np.ndarray) -> None:
        """A takeover: each reference filter moves on as the active IK's references were moving (the twist its
        last q_d's velocities give the task's frame, the base moving as the contacts let it), instead of
        starting from rest: a wrist moving on teleop keeps its speed through the switch. The active IK's last q_d
        realises its references at that solution's stamp (see TaskReferences), which are the poses the filters were reset
        to: the takeover's first tick, integrating over the span since that stamp, lands where the active IK's
        q_d would be now."""
        v = self.ik.velocity_with_contacts(qdot_joints)
        for name, f in self.filters.items():
            if not self.ik.task(name).active:
                continue
            twist = self.ik.twist(name, v)
            if twist is not None and np.isfinite(twist).all():
                f.carry(twist)
                self.references.moved(name)

    def _carry_over(self) -> str:
        """After seeding from the active IK's last solution (a takeover): the latest reference of each task
        applies, and the last level is not ramped in again. The filters start from the poses the seeded q_d
        realises, which are the active IK's last references within its task error (~0.01 mm): closer than its
        latest /cartesian/<task>/current_reference, published at monitor_rate (up to 20 ms of motion old).
        Returns what was carried (for the log)."""
        applied = sorted(self._latest_reference)
        stale_after = time.monotonic() - self._param("velocity_timeout_s")
        for task, (kind, msg, taken) in self._latest_reference.items():
            if kind == "pose":
                self._on_reference(task, msg)
            elif taken >= stale_after:
                self._on_velocity_reference(task, msg)
        self._latest_reference.clear()
        self.ramping = False  # the active IK's last level was at its full gains
        return ("took over from a running IK; latest references applied: "
                + (", ".join(applied) if applied else "none"))

    def _on_parameter_event(self, event: ParameterEvent) -> None:
        """A standby takes the parameters set online on the active IK (another /wbc* node) as its own."""
        if self.active or event.node == self.get_fully_qualified_name() or not event.node.startswith("/wbc"):
            return
        if self.joint_states_input is not None:
            self._follow()  # (the newest solution's stamp: when the active IK took the change, for posture_beta)
        changes = []
        for msg in list(event.new_parameters) + list(event.changed_parameters):
            if not self.has_parameter(msg.name) or self.describe_parameter(msg.name).read_only:
                continue
            value = Parameter.from_parameter_msg(msg)
            if value.value != self.get_parameter(msg.name).value:
                changes.append(value)
        for change, result in zip(changes, self.set_parameters(changes) if changes else ()):
            if not result.successful:
                self.log.warn(f"mirror_{change.name}", f"{event.node}'s {change.name} = {change.value!r} not taken: "
                              f"{result.reason}")

    def _seed(self, joints: np.ndarray, imu_quat, takeover_stamp: float | None = None) -> None:
        if imu_quat is None:
            R = np.eye(3)
            q = self.estimator.base_from_waist_orientation(joints, R, SOLES)
        else:
            q = self.estimator.estimate(joints, imu_quat, SOLES)
        swing = self._param("swing_foot")
        stance = [s for s in SOLES if s != swing]
        self.ik.set_contacts(stance)
        if swing != "none":
            self.ik.task("swing_foot").set_frame(swing)
        for task in GAIN_TASKS:
            self.ik.set_gain(task, self._param(f"{task}.lambda"))
            active = self._param(f"{task}.active") and (task != "swing_foot" or swing != "none")
            self.ik.set_active(task, active)
        for task in LEVEL_ONE:
            self.ik.set_weight(task, self._param(f"{task}.weight"))
        if takeover_stamp is None or not self.posture_beta.moving:
            self.posture_beta.reset(self._param("posture_beta"))
        self.ik.set_posture_beta(self.posture_beta.at(takeover_stamp or 0.0))  # (a takeover: mid-ramp as the active)
        self.ik.constraint("velocity_limits").alpha = self._param("alpha_1")
        self.ik.reset(q, hold=True)
        self._make_filters()

    def _make_filters(self):
        p = self._param
        self.references.clear()  # (the IK holds the present poses, where the filters start)
        state = self.ik.model.update(self.ik.q)
        for name in ("l_wrist", "r_wrist", "swing_foot"):
            f = PoseReferenceFilter(self.dt, p("max_linear_velocity"), p("max_linear_acceleration"),
                                    p("max_angular_velocity"), p("max_angular_acceleration"))
            f.reset(self.ik.task(name).pose(state))
            self.filters[name] = f
        com = PointReferenceFilter(self.dt, p("max_com_velocity"), p("max_com_acceleration"))
        com.reset(self.ik.model.com_position(self.ik.q))
        self.filters["com"] = com

    def _reset_filter(self, task: str) -> None:
        f = self.filters.get(task)
        if f is None:
            return
        state = self.ik.model.update(self.ik.q)
        if task == "com":
            f.reset(self.ik.model.com_position(self.ik.q))
        else:
            f.reset(self.ik.task(task).pose(state))

    def _stack_task(self, topic_task: str) -> str | None:
        """Stack task for a topic name; None (with a reason logged) if that task cannot take references now."""
        if topic_task in SOLES:
            if self._param("swing_foot") != topic_task:
                self.log.warn(f"stance_{topic_task}",
                              f"{topic_task} is a stance foot (swing_foot is {self._param('swing_foot')}); "
                              f"set swing_foot:={topic_task} to move it; reference ignored")
                return None
            return "swing_foot"
        return topic_task

    def _frame_to_world(self, frame_id: str) -> pin.SE3 | None:
        if frame_id in ("", "world"):
            return pin.SE3.Identity()
        if frame_id not in self.desc.frames:
            return None
        return self.ik.model.frame_placement(self.ik.q, frame_id)

    def _accept(self, topic: str, topic_task: str, values: np.ndarray, frame_id: str, position: bool = False):
        """(stack task, frame in world) for a reference on `topic`, or None after a clear, throttled reason.
        `position`: values[:3] is a position target, which must be within WORKSPACE_RADIUS_M of the pelvis."""
        if not np.isfinite(values).all():
            self.log.warn(f"nan_{topic}", f"{topic} contains NaN or inf; ignored")
            return None
        frame = self._frame_to_world(frame_id)
        if frame is None:
            self.log.warn(f"frame_{topic}", f"{topic}: unknown frame {frame_id!r} (world or a frame of the URDF); "
                          "ignored")
            return None
        if position:
            distance = float(np.linalg.norm(frame.act(values[:3]) - self.ik.q[:3]))
            if not distance <= WORKSPACE_RADIUS_M:  # also catches an overflow to inf
                self.log.warn(f"far_{topic}", f"{topic}: target {distance:.3g} m from the pelvis, beyond the "
                              f"{WORKSPACE_RADIUS_M:g} m any task can reach; ignored")
                return None
        task = self._stack_task(topic_task)
        return None if task is None else (task, frame)

    def _on_reference(self, topic_task: str, msg: PoseStamped):
        if not self.started:
            self.log.warn("not_started", "reference before the IK is seeded; ignored")
            return
        topic = f"/cartesian/{topic_task}/reference"
        p, o = msg.pose.position, msg.pose.orientation
        values = np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w])
        accepted = self._accept(topic, topic_task, values, msg.header.frame_id, position=True)
        if accepted is None:
            return
        task, frame = accepted
        if task == "com":
            self.filters["com"].set_target(frame.act(values[:3]))
        else:
            if abs(np.linalg.norm(values[3:]) - 1.0) > QUAT_NORM_TOLERANCE:
                self.log.warn(f"quat_{topic}", f"{topic}: quaternion norm {np.linalg.norm(values[3:]):.4f} is not 1; "
                              "ignored")
                return
            x, y, z, w = values[3:]
            local = pin.SE3(pin.Quaternion(w, x, y, z).toRotationMatrix(), values[:3])
            self.filters[task].set_target(frame * local)
        self.velocity_expiry.pop(task, None)

    def _on_velocity_reference(self, topic_task: str, msg: TwistStamped):
        if not self.started:
            return
        lin, ang = msg.twist.linear, msg.twist.angular
        v = np.array([lin.x, lin.y, lin.z, ang.x, ang.y, ang.z])
        accepted = self._accept(f"/cartesian/{topic_task}/velocity_reference", topic_task, v, msg.header.frame_id)
        if accepted is None:
            return
        task, frame = accepted
        R = frame.rotation
        if task == "com":
            self.filters["com"].set_velocity(R @ v[:3])
        else:
            self.filters[task].set_velocity(R @ v[:3], R @ v[3:])
        self.velocity_expiry[task] = self.sim_time + self._param("velocity_timeout_s")

    # ------------------------------------------------------------------ the cycle
    def _ramp_lower_level(self) -> None:
        """Gains of the last level ramped in after seeding: level 1 holds the present poses from the first tick
        (zero error), but the posture's reference is the homing posture and the minimum effort has a gradient, and
        at lambda 1 per tick either would move every joint at its velocity limit on the first tick."""
        ramp = self._param("start_ramp_s")
        if self.ramping:
            s = 1.0 if ramp <= 0.0 else min(1.0, (self.sim_time - self.seed_time) / ramp)
            for task in LOWER_LEVEL:
                self.ik.set_gain(task, s * self._param(f"{task}.lambda"))
            self.ramping = s < 1.0

    def _tick(self, dt: float):
        t0 = time.perf_counter()
        ik = self.ik
        self._ramp_lower_level()
        if self.posture_beta.moving:
            ik.set_posture_beta(self.posture_beta.at(self.sim_time))
        for task, expiry in list(self.velocity_expiry.items()):
            if self.sim_time >= expiry:
                f = self.filters[task]
                f.set_velocity(np.zeros(3)) if task == "com" else f.set_velocity(np.zeros(3), np.zeros(3))
                del self.velocity_expiry[task]
        self.references.hand_to(ik)  # (the references at the last tick: see TaskReferences)
        try:
            ik.tick(None, dt)
        except Exception as exc:  # the library never should; if it does, hold q_d (qdot = 0) and say so
            self.failures += 1
            self.log.warn("tick", f"IK cycle failed ({exc}); holding q_d")
            ik.qdot[:] = 0.0
        for name, exc in self.references.advance(ik, dt):
            self.log.warn(f"filter_{name}", f"{name}: reference trajectory failed ({exc}); holding")
        if ik.status.zeroed:
            self.failures += 1
            self.log.warn("status", f"IK cycle not solved: {ik.status.message}; qdot = 0")
        elif not ik.status.ok:
            self.log.warn("status", f"IK cycle partly solved: {ik.status.message}; keeping the upper levels")
        if (ik.status.damping > 0.0) != self.damped:
            self.damped = not self.damped
            self.get_logger().info(
                "the IK's solution turned back on itself (a target out of reach?): chatter damping on, q_d held still"
                if self.damped else "chatter damping off")
        q_joints = ik.joint_positions()
        qdot_joints = ik.joint_velocities()
        if np.isfinite(q_joints).all() and np.isfinite(qdot_joints).all():
            solution = self.solution
            stamp = self._stamp()
            solution.set_stamp_parts(stamp.sec, stamp.nanosec)
            np.copyto(solution.position, q_joints)
            np.copyto(solution.velocity, qdot_joints)
            self.solution_pub.publish(solution.data())
            if self._activated_wall is not None:
                took_ms = 1e3 * (time.monotonic() - self._activated_wall)
                self._activated_wall = None
                self._flush_deferred_log()
                self.get_logger().info(f"first solution published {took_ms:.1f} ms (wall) after the activation, "
                                       f"at t = {self.sim_time:.3f} s")
        else:  # never reaches a joint: a non-finite q_d is a bug, report it loudly
            self.log.warn("nonfinite", "IK produced a non-finite q_d; not published")
        self.ticks += 1
        self.tick_times.append(time.perf_counter() - t0)
        if self.sim_time >= self.next_monitor:
            self.next_monitor = self.sim_time + 1.0 / self._param("monitor_rate")
            self._publish_monitor()
        if self.sim_time >= self.next_diagnostics:
            self.next_diagnostics = self.sim_time + 1.0
            self._publish_diagnostics()

    def _stamp(self) -> Time:
        sec = math.floor(self.sim_time)
        return Time(sec=int(sec), nanosec=int(round((self.sim_time - sec) * 1e9)) % 1_000_000_000)

    def _publish_monitor(self):
        ik = self.ik
        stamp = self._stamp()
        state = ik.model.state
        errors = ik.errors()
        for topic_task in CARTESIAN_TOPICS + ("com",):
            task = topic_task if topic_task not in SOLES else (
                "swing_foot" if self._param("swing_foot") == topic_task else None)
            if task is None or task not in errors:
                continue
            ref = PoseStamped()
            ref.header.stamp = stamp
            ref.header.frame_id = "world"
            if task == "com":
                c = ik.reference("com")
                ref.pose.position.x, ref.pose.position.y, ref.pose.position.z = (float(c[0]), float(c[1]),
                                                                                  float(c[2]))
                ref.pose.orientation.w = 1.0
            else:
                _pose_msg(ref, ik.reference(task))
            self.current_ref_pubs[topic_task].publish(ref)
            self.error_pubs[topic_task].publish(Float64MultiArray(data=errors[task].tolist()))
        com = PointStamped()
        com.header.stamp = stamp
        com.header.frame_id = "world"
        c = state.com
        com.point.x, com.point.y, com.point.z = float(c[0]), float(c[1]), float(c[2])
        self.com_pub.publish(com)

    def _publish_diagnostics(self):
        ik = self.ik
        arr = DiagnosticArray()
        arr.header.stamp = self._stamp()
        times = np.array(self.tick_times) * 1e6 if self.tick_times else np.zeros(1)
        self.tick_times.clear()
        summary = DiagnosticStatus(name="wbc: cycle", hardware_id="coman")
        summary.level = DiagnosticStatus.OK if ik.status.ok else DiagnosticStatus.ERROR
        summary.message = ik.status.message or "ok"
        summary.values = [KeyValue(key=k, value=v) for k, v in (
            ("ticks", str(self.ticks)), ("failures", str(self.failures)),
            ("tick_p50_us", f"{np.percentile(times, 50):.0f}"), ("tick_p99_us", f"{np.percentile(times, 99):.0f}"),
            ("model_us", f"{1e6 * ik.status.t_model:.0f}"), ("qp_us", f"{1e6 * ik.status.t_qp:.0f}"),
            ("chatter_damping", f"{ik.status.damping:.3g}"))]
        arr.status.append(summary)
        for lv in ik.status.levels:
            s = DiagnosticStatus(name=f"wbc: level {lv.index + 1} ({' + '.join(lv.tasks)})", hardware_id="coman")
            s.level = DiagnosticStatus.OK if lv.ok else DiagnosticStatus.ERROR
            s.message = lv.status
            s.values = [KeyValue(key="iterations", value=str(lv.iterations)),
                        KeyValue(key="time_us", value=f"{1e6 * lv.time:.0f}"),
                        KeyValue(key="residual", value=f"{lv.final_residual:.3g}")]
            arr.status.append(s)
        self.diag_pub.publish(arr)

    def close(self):
        self.get_logger().info(f"wbc: {self.ticks} ticks, {self.failures} failed cycles")
        self._release()


def main(args=None) -> int:
    return run_node(WbcNode, args, loop=lambda node, executor, stop: node.run(executor, stop))


if __name__ == "__main__":
    raise SystemExit(main())

"""impedance_node: the joint impedance of one limb (parameter `limb`), answering every /joint_states.

Thin adapter around `coman_impedance.controller.LimbImpedance`: parameters in, decoded messages to numpy, the
torque out. Topics and QoS are those of docs/interfaces.md. The process's loop, inputs and command are
coman_impedance.host's (one limb per process here, several with `impedance_limbs`): the control-rate topics are
read and written as serialized bytes (coman_ros.cdr, coman_ros.loop), /joint_states drives the loop, the others
are sampled at its tick, and one /impedance/command (coman_ros.limb_command) answers each joint state for all
the process's limbs, stamped like it (the bridge's lockstep and paced protocols match on it).
"""
from __future__ import annotations

import time

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from coman_description.robot import LIMBS, load_description
from coman_impedance.controller import LimbImpedance
from coman_impedance.gains import check_gain_set, gain_ranges, scaled_gains
from coman_impedance.gravity import FEET
from coman_impedance.profiles import NOMINAL, load_profiles
from coman_impedance.setpoint import SetpointHold
from coman_impedance.stance import FOOT_FT_SENSORS
from coman_ros.finite import all_finite
from coman_ros.params import check_choice, declare
from coman_ros.qos import sensor_qos
from coman_ros.robot_clock import RobotClock
from coman_ros.stamp import stamp_seconds
from coman_ros.throttle import ThrottledLogger

QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
SENSOR_QOS = sensor_qos(depth=2)


class ImpedanceNode(Node):
    """One limb's node: its parameters, controller and command publisher. Its inputs come from the process's
    ImpedanceHost (coman_impedance.host), which takes and validates them once for every limb it hosts."""

    def __init__(self, name: str = "impedance", *, limb: str | None = None, namespace: str | None = None,
                 group=None):
        """`limb`: given by the host of several limbs (else the parameter `limb`); `group`: the
        controller.LimbGroup of the process's limbs (else one of its own)."""
        super().__init__(name, namespace=namespace,
                         parameter_overrides=None if limb is None else [Parameter("limb", value=limb)])
        self._warn = ThrottledLogger(self.get_logger())
        limb = declare(self, "limb", "", "the limb this node controls", choices=LIMBS, read_only=True)
        if check_choice(self.get_parameter("limb"), LIMBS):
            raise SystemExit(f"parameter limb must be one of {', '.join(LIMBS)} (got {limb!r})")
        desc = load_description()
        self.limb = limb
        self._armature = dict(zip(desc.joint_names, desc.armature))
        joints = desc.limbs[limb]
        # the gains the node starts with are the nominal ones that gain profiles scale
        self._nominal = {kind: {j: self._declare_gain(kind, j) for j in joints} for kind in ("stiffness", "damping")}
        scale = declare(self, "gain_scale", 1.0, "limb-wide scale: stiffness x scale, damping x sqrt(scale) (same "
                        "damping ratios); the scaled gains must stay inside their ranges", low=0.0, high=4.0)
        gain_ramp = declare(self, "gain_ramp_s", 0.5, "a gain change (gains, gain_scale, gain_profile) is ramped "
                            "linearly over this robot time (s)", low=0.01, high=10.0)
        profiles_file = declare(self, "gain_profiles_file", "", "gain profiles YAML ('' = "
                                "config/impedance_profiles.yaml)", read_only=True)
        try:
            self._profiles = load_profiles(profiles_file or None)
        except (OSError, ValueError) as err:
            raise SystemExit(f"gain profiles: {err}") from None
        profile = declare(self, "gain_profile", NOMINAL, "sets this limb's gains to the profile's factors times the "
                          "nominal gains (config/impedance.yaml), ramped", choices=tuple(self._profiles))
        stiffness, damping = scaled_gains([self._nominal["stiffness"][j] for j in joints],
                                          [self._nominal["damping"][j] for j in joints], scale)
        reason = check_gain_set(joints, stiffness, damping, [self._armature[j] for j in joints])
        if reason:
            raise SystemExit(reason)
        gravity_compensation = declare(self, "gravity_compensation", True,
                                       "add the gravity torques g(q) (contact-consistent for the legs)")
        threshold = declare(self, "contact_force_threshold", 40.0,
                            "ankle F/T normal force (N) above which a foot is in stance", low=1.0, high=300.0)
        hysteresis = declare(self, "contact_force_hysteresis", 20.0,
                             "a foot leaves stance below threshold - hysteresis (N)", low=0.0, high=300.0)
        timeout = declare(self, "setpoint_timeout", 0.1,
                          "robot time (s) without /cartesian/solution after which q_d is held with qdot_d = 0",
                          low=0.001, high=10.0)
        ramp = declare(self, "startup_ramp_s", 0.2, "at start, the torque ramps from what the joints get (the "
                       "/joint_states effort) to the law over this robot time (s); 0 = no ramp",
                       low=0.0, high=5.0, read_only=True)
        blend = declare(self, "solution_blend_s", 0.5, "the first /cartesian/solution after this node (re)started "
                        "is blended in from the held measured posture over this robot time (s), so a limb restarted "
                        "under a running IK takes its q_d without a torque step; 0 = at once",
                        low=0.0, high=5.0, read_only=True)
        self.controller = LimbImpedance(limb, dict(zip(joints, stiffness)), dict(zip(joints, damping)),
                                        gravity_compensation=gravity_compensation,
                                        contact_force_threshold=threshold, contact_force_hysteresis=hysteresis,
                                        setpoint_timeout_s=timeout, startup_ramp_s=ramp, gain_ramp_s=gain_ramp,
                                        solution_blend_s=blend, group=group)
        self.add_pre_set_parameters_callback(self._expand_profile)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        if profile != NOMINAL:  # a profile from the parameters file: its gains, through the same checks
            result = self.set_parameters([Parameter("gain_profile", value=profile)])[0]
            if not result.successful:
                raise SystemExit(f"gain_profile {profile}: {result.reason}")

        self._setpoint_state = self.controller.setpoint.state
        self._robot_clock = RobotClock()
        self.create_timer(0.25, self._check_silence)
        self.get_logger().info(
            f"{limb}: joint impedance on {', '.join(joints)}; gravity compensation "
            f"{'on' if gravity_compensation else 'off'}")

    def _declare_gain(self, kind: str, joint: str) -> float:
        """A gain has no safe default for every joint: from the parameters (--params-file, -p), else from the
        installed config/impedance.yaml (share/coman_impedance/config; the checkout's config/ in development)."""
        stiffness_range, damping_range = gain_ranges(self._armature[joint])
        low, high = stiffness_range if kind == "stiffness" else damping_range
        unit = "N m/rad" if kind == "stiffness" else "N m s/rad"
        descriptor = ParameterDescriptor(
            description=f"{kind} of {joint} ({unit}); pairs unstable with a 1 ms step and one step of delay "
                        f"are rejected", floating_point_range=[FloatingPointRange(from_value=low, to_value=high)])
        name = f"{kind}.{joint}"
        self.declare_parameter(name, Parameter.Type.DOUBLE, descriptor)
        try:
            return float(self.get_parameter(name).value)
        except ParameterUninitializedException:
            pass
        path, defaults = self._default_gains()
        if name not in defaults:
            raise SystemExit(f"parameter {name} is not set, and not in {path}: give it with -p {name}:=<value> "
                             f"or --params-file") from None
        try:
            result = self.set_parameters([Parameter(name, value=float(defaults[name]))])[0]
        except (TypeError, ValueError) as err:
            raise SystemExit(f"parameter {name} in {path}: {err}") from None
        if not result.successful:
            raise SystemExit(f"parameter {name} in {path}: {result.reason}")
        return float(defaults[name])

    def _default_gains(self) -> tuple[str, dict]:
        """(where, {name: value}): what the installed config/impedance.yaml gives this node, read once."""
        if getattr(self, "_gain_defaults", None) is None:
            from coman_ros.config import config_dir, node_parameters

            try:
                path = config_dir("coman_impedance") / "impedance.yaml"
            except LookupError:  # ament_index_python's PackageNotFoundError: not installed, no checkout
                self._gain_defaults = ("share/coman_impedance/config/impedance.yaml (package coman_impedance not "
                                       "found on AMENT_PREFIX_PATH)", {})
            else:
                try:
                    self._gain_defaults = (str(path), node_parameters(path, self.get_fully_qualified_name()))
                except (OSError, ValueError) as err:
                    self._gain_defaults = (f"{path} ({err})", {})
        return self._gain_defaults

    def _expand_profile(self, params):
        """gain_profile := P becomes P's gains for this limb's joints, in the same (atomic) change; gains named
        explicitly in that change win."""
        profile = next((p.value for p in params if p.name == "gain_profile"), None)
        # (this runs before rclpy checks the types: a value of the wrong type, e.g. a list, passes through
        # untouched and rclpy rejects it; found by coman fuzz)
        if not isinstance(profile, str) or profile not in self._profiles:
            return params  # no profile in this change, an unknown one (rejected by _check_parameters), a wrong type
        named = {p.name for p in params}
        factors = dict(zip(("stiffness", "damping"), self._profiles[profile][self.limb]))
        extra = [Parameter(f"{kind}.{j}", value=value * factors[kind]) for kind, gains in self._nominal.items()
                 for j, value in gains.items() if f"{kind}.{j}" not in named]
        return list(params) + extra

    def _gains(self, new: dict):
        """The limb's (stiffness, damping) arrays that the parameters give, with `new` overriding the current."""
        def value(name):
            return float(new[name] if name in new else self.get_parameter(name).value)

        joints = self.controller.joint_names
        return scaled_gains([value(f"stiffness.{j}") for j in joints], [value(f"damping.{j}") for j in joints],
                            value("gain_scale"))

    def _check_parameters(self, params) -> SetParametersResult:
        """Reject gain sets that would be unstable or out of range, unknown profiles and an inconsistent contact
        hysteresis, as one change."""
        new = {p.name: p.value for p in params}
        if "gain_profile" in new and new["gain_profile"] not in self._profiles:
            return SetParametersResult(successful=False, reason=f"gain_profile={new['gain_profile']!r} is not one "
                                       f"of {', '.join(self._profiles)}")
        if any(name.startswith(("stiffness.", "damping.")) or name == "gain_scale" for name in new):
            stiffness, damping = self._gains(new)
            joints = self.controller.joint_names
            reason = check_gain_set(joints, stiffness, damping, [self._armature[j] for j in joints])
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        if "contact_force_threshold" in new or "contact_force_hysteresis" in new:
            threshold = new.get("contact_force_threshold", self.get_parameter("contact_force_threshold").value)
            hysteresis = new.get("contact_force_hysteresis", self.get_parameter("contact_force_hysteresis").value)
            if hysteresis > threshold:
                return SetParametersResult(successful=False,
                                           reason=f"contact_force_hysteresis {hysteresis} exceeds the threshold "
                                                  f"{threshold}")
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params) -> None:
        controller = self.controller
        if any(p.name.startswith(("stiffness.", "damping.")) or p.name == "gain_scale" for p in params):
            controller.set_gains(*self._gains({}))
        for p in params:
            if p.name == "gain_ramp_s":
                controller.gain_ramp.duration_s = float(p.value)
            elif p.name == "gravity_compensation":
                controller.gravity_compensation = bool(p.value)
            elif p.name == "setpoint_timeout":
                controller.setpoint.timeout_s = float(p.value)
        if any(p.name.startswith("contact_force_") for p in params):
            controller.stance.set_threshold(self.get_parameter("contact_force_threshold").value,
                                            self.get_parameter("contact_force_hysteresis").value)

    def begin(self, now: float, values: dict) -> None:
        """A validated /joint_states at robot time `now` (`values`: its position/velocity/effort in the robot's
        joint order): the node's clock and the controller's part before the law (the host's group computes it)."""
        self._observe_clock(now)
        self.controller.begin(values["position"], now, values["effort"])

    def finish(self):
        """After the group's law: this limb's torque for the joint state being answered, or None if it must be
        withheld (the host then leaves the limb out of the command)."""
        controller = self.controller
        tau = controller.finish()
        if controller.setpoint.state != self._setpoint_state:
            self._log_setpoint_change(controller.setpoint.state)
        if not all_finite(tau):  # cannot happen with validated inputs; a NaN must never reach a motor
            self._warn.warn("nan", f"non-finite torque {tau.tolist()}; command withheld")
            return None
        return tau

    def _observe_clock(self, now: float) -> None:
        """The robot's clock going back after a silence is a new robot session: start again as at start-up."""
        previous = self._robot_clock.latest
        restarted, gap = self._robot_clock.observe(now, time.monotonic())
        if restarted:
            self.controller.restart()
            self.get_logger().warning(
                f"/joint_states back after {gap:.1f} s with the robot's clock at {now:.3f} s (was {previous:.3f} s): "
                "the robot restarted; holding its measured posture until new solutions arrive")
        elif gap >= self._robot_clock.restart_silence_s:
            self.get_logger().info(f"/joint_states back after {gap:.1f} s at t = {now:.3f} s; resuming")

    def _check_silence(self) -> None:
        if self._robot_clock.went_silent(time.monotonic()):
            self.get_logger().warning(
                f"no /joint_states for {self._robot_clock.restart_silence_s:g} s (the bridge or its link is down): "
                "no commands until they return; the setpoint is kept")

    def _log_setpoint_change(self, state: str) -> None:
        self._setpoint_state = state
        messages = {
            SetpointHold.MEASURED: "holding the measured posture until /cartesian/solution arrives",
            SetpointHold.FOLLOWING: "following /cartesian/solution",
            SetpointHold.HOLDING: f"/cartesian/solution silent for > {self.controller.setpoint.timeout_s:g} s: "
                                  "holding the last setpoint",
        }
        self.get_logger().info(messages[state])

    def take_solution(self, msg) -> None:
        """A decoded /cartesian/solution."""
        reason = self.controller.offer_solution(msg.name, msg.position, msg.velocity, stamp_seconds(msg.header.stamp))
        if reason:
            self._warn.warn("solution", f"/cartesian/solution rejected: {reason}; keeping the last setpoint")
        elif self.controller.setpoint.state != self._setpoint_state:
            self._log_setpoint_change(self.controller.setpoint.state)

    def take_imu(self, msg) -> None:
        """A decoded /imu/data sample."""
        reason = self.controller.set_base_orientation(msg.orientation, stamp_seconds(msg.header.stamp))  # x y z w
        if reason:
            self._warn.warn("imu", f"/imu/data rejected: {reason}; keeping the last orientation")

    def take_foot_wrench(self, foot: int, msg) -> None:
        """A decoded sample of foot `foot`'s ankle F/T (legs only)."""
        reason = self.controller.set_foot_force(foot, float(msg.force[2]), stamp_seconds(msg.header.stamp))
        if reason:
            self._warn.warn(f"ft{foot}", f"/ft/{FOOT_FT_SENSORS[FEET[foot]]} rejected: {reason}")


def main(args=None) -> int:
    """impedance_node: one limb (parameter `limb`) in its own process."""
    from coman_impedance.host import run_single

    return run_single(args)


if __name__ == "__main__":
    raise SystemExit(main())

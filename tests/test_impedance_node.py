"""impedance_node as a real process, driven through its topics like the bridge and the IK would drive it.

The test plays the bridge in lockstep: it publishes a /joint_states stamped t_k and waits for the command
stamped t_k. Nothing sleeps for a fixed time: every wait is for a message (or a parameter service reply).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import Log
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from coman_description import load_description
from coman_impedance.gravity import ContactConsistentGravity
from coman_ros.limb_command import COMMAND_TOPIC

DESC = load_description()
GAINS = yaml.safe_load((Path(__file__).resolve().parents[1] / "config" / "impedance.yaml").read_text())["/**"][
    "ros__parameters"]
QOS = QoSProfile(depth=1)
MAX_STEPS = 3000  # robot steps a test waits for a solution to be taken (3 s of robot time)
TIMEOUT_S = 20.0  # start-up of a Python process with rclpy and pinocchio on a loaded 2-core machine


def stamp(t: float) -> Time:
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class Bridge:
    """Publishes joint states and IK solutions, collects the limb's commands and the node's warnings."""

    def __init__(self, node, limb: str):
        self.node = node
        self.limb = limb
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        self.joint_states = node.create_publisher(JointState, "/joint_states", QOS)
        self.solutions = node.create_publisher(JointState, "/cartesian/solution", QOS)
        self.commands: list[JointState] = []
        self.warnings: list[str] = []
        node.create_subscription(JointState, COMMAND_TOPIC, self.commands.append, QOS)
        node.create_subscription(Log, "/rosout", self._on_log, 100)

    def _on_log(self, msg: Log) -> None:
        if msg.name == f"impedance.{self.limb}" and msg.level >= Log.WARN:
            self.warnings.append(msg.msg)

    def spin_until(self, predicate, timeout: float = TIMEOUT_S, repeat=None) -> None:
        """Spin until `predicate()`; call `repeat()` every 20 ms meanwhile (re-send, like the bridge's hold)."""
        deadline = time.monotonic() + timeout
        next_repeat = 0.0
        while not predicate():
            now = time.monotonic()
            if now > deadline:
                raise TimeoutError("condition not met in time")
            if repeat is not None and now >= next_repeat:
                repeat()
                next_repeat = now + 0.02
            self.executor.spin_once(timeout_sec=0.005)

    def publish_state(self, t: float, q, qdot=None) -> None:
        msg = JointState()
        msg.header.stamp = stamp(t)
        msg.name = list(DESC.joint_names)
        msg.position = [float(v) for v in q]
        msg.velocity = [0.0] * DESC.n_joints if qdot is None else [float(v) for v in qdot]
        msg.effort = [0.0] * DESC.n_joints
        self.joint_states.publish(msg)

    def command_for(self, t: float):
        wanted = stamp(t)
        for msg in reversed(self.commands):
            if msg.header.stamp == wanted:
                return msg
        return None

    def step(self, t: float, q, qdot=None, repeat=None) -> JointState:
        """Publish the state stamped t and wait for the answer stamped t (re-sending until it comes)."""
        def resend():
            self.publish_state(t, q, qdot)
            if repeat is not None:
                repeat()
        self.spin_until(lambda: self.command_for(t) is not None, repeat=resend)
        return self.command_for(t)

    def start(self, q) -> JointState:
        """Like the bridge before every limb is up: state stamped 0, re-sent until the limb answers."""
        return self.step(0.0, q)

    def publish_solution(self, names, position, velocity, t: float | None = None) -> None:
        """A solution, stamped `t` (the robot's time, as the IK stamps them) or unstamped."""
        msg = JointState()
        if t is not None:
            msg.header.stamp = stamp(t)
        msg.name = list(names)
        msg.position = [float(v) for v in position]
        msg.velocity = [float(v) for v in velocity]
        self.solutions.publish(msg)


@pytest.fixture
def gravity():
    return ContactConsistentGravity()


def test_answers_every_joint_state_with_its_stamp_and_starts_bumpless(graph, ros_node, gravity):
    limb = "left_leg"
    graph.add_impedance(limb)
    bridge = Bridge(ros_node, limb)
    index = DESC.limb_index(limb)
    q = DESC.home + 0.01
    first = bridge.start(q)
    assert list(first.name) == list(DESC.limbs[limb])
    np.testing.assert_array_equal(first.position, q[index])  # holds what it measured
    np.testing.assert_array_equal(first.velocity, 0.0)
    # torque = gravity only: upright (no IMU yet), both feet in stance (no F/T data yet), at rest on the setpoint
    np.testing.assert_allclose(first.effort, gravity.compute(q, (True, True))[index], atol=1e-9)
    for k in range(1, 51):
        command = bridge.step(k * 0.001, q)
        assert command.header.stamp == stamp(k * 0.001)
        np.testing.assert_array_equal(command.position, q[index])
        assert np.isfinite(command.effort).all()
    # a moving joint is damped: effort changes by -D qdot
    qdot = np.zeros(DESC.n_joints)
    qdot[index[3]] = 0.2
    moving = bridge.step(0.051, q, qdot)
    assert moving.effort[3] == pytest.approx(first.effort[3] - GAINS["damping"]["LKneeSag"] * 0.2, abs=1e-6)


def test_follows_the_solution_and_holds_the_last_setpoint_when_it_stops(graph, ros_node):
    """The solutions are stamped with the robot's time, as the IK's are (the limb refuses one 0.5 s off it), and
    each one sent is distinct, so the command shows which the limb took: a fresh clone's loaded run saw a
    solution arrive ~1 s late (most likely a reliable sample dropped by the shared-memory transport and sent
    again at the writer's next heartbeat), and a timeout is measured from the take of the newest one sent."""
    limb = "right_arm"
    graph.add_impedance(limb)
    bridge = Bridge(ros_node, limb)
    index = DESC.limb_index(limb)
    q = DESC.home.copy()
    bridge.start(q)
    velocity = np.full(DESC.n_joints, 0.1)
    sent = []

    def send_solution(t):
        sent.append(DESC.home + 0.05 + 1e-6 * len(sent))  # (distinct: 1 urad apart)
        bridge.publish_solution(DESC.joint_names, sent[-1], velocity, t)

    def took(command, solution) -> bool:
        return np.allclose(command.position, solution[index], rtol=0.0, atol=1e-9)

    # follow: a solution each step until the limb holds one of them
    t = 0.0
    for _ in range(MAX_STEPS):
        t = round(t + 0.001, 6)
        send_solution(t)
        command = bridge.step(t, q)
        if any(took(command, solution) for solution in sent):
            break
    else:
        raise AssertionError(f"no solution taken in {MAX_STEPS} steps")
    np.testing.assert_allclose(command.velocity, 0.1)
    assert (np.asarray(command.effort) != 0.0).any()
    # the IK dies (nothing sent from here): once the newest solution sent is taken, no other can follow it (one
    # writer: in order), and its time is the limb's clock when taken, the stamp of the state before the tick
    # that took it: `taken` - 0.001
    for _ in range(MAX_STEPS):
        if took(command, sent[-1]):
            break
        t = round(t + 0.001, 6)
        command = bridge.step(t, q)
    else:
        raise AssertionError(f"the last solution sent not taken in {MAX_STEPS} steps")
    taken = t
    # after setpoint_timeout (0.1 s) of robot time the velocity drops, not before; the position stays: the
    # velocity stays through `taken` + 0.097 (0.098 s after the solution's time: below the timeout, with a step of
    # margin for float rounding) and is 0 from `taken` + 0.101 (0.102 s after it: above it)
    velocities = {}
    for k in range(1, 151):
        command = bridge.step(round(taken + 0.001 * k, 6), q)
        velocities[k] = np.asarray(command.velocity)
        np.testing.assert_array_equal(command.position, sent[-1][index])
    for k, velocity in velocities.items():
        if k <= 97:
            np.testing.assert_allclose(velocity, 0.1, err_msg=f"qdot_d dropped {k} ms after the solution was taken")
        elif k >= 101:
            np.testing.assert_array_equal(velocity, 0.0, err_msg=f"qdot_d still set {k} ms after the solution was taken")


def test_rejects_malformed_solutions_keeps_the_setpoint_and_finite_torques(graph, ros_node):
    limb = "left_arm"
    graph.add_impedance(limb)
    bridge = Bridge(ros_node, limb)
    index = DESC.limb_index(limb)
    q = DESC.home.copy()
    first = bridge.start(q)
    names = list(DESC.joint_names)
    bad_position = DESC.home + 0.3
    nan_position = bad_position.copy()
    nan_position[index[0]] = float("nan")
    malformed = {
        "NaN": (names, nan_position, np.zeros(29)),
        "wrong size": (names, bad_position[:-1], np.zeros(29)),
        "unknown name": (names[:-1] + ["Tail"], bad_position, np.zeros(29)),
    }
    expected = {"NaN": "NaN or inf", "wrong size": "28 values for 29 names", "unknown name": "unknown joint 'Tail'"}
    t = 0.0
    for case, (bad_names, position, velocity) in malformed.items():
        def send_bad():
            bridge.publish_solution(bad_names, position, velocity)
        seen = len(bridge.warnings)
        while not any(expected[case] in w for w in bridge.warnings[seen:]):
            t += 0.001
            command = bridge.step(t, q, repeat=send_bad)
            np.testing.assert_array_equal(command.position, first.position)
            assert np.isfinite(command.effort).all()
    assert all("keeping the last setpoint" in w for w in bridge.warnings if "/cartesian/solution" in w)
    # malformed joint states get no answer, with a warning, and the next good one is answered
    bad_state = JointState()
    bad_state.header.stamp = stamp(t + 0.001)
    bad_state.name = list(DESC.joint_names)
    bad_state.position = [float("nan")] * 29
    bad_state.velocity = [0.0] * 29
    bridge.spin_until(lambda: any("/joint_states rejected" in w for w in bridge.warnings),
                      repeat=lambda: bridge.joint_states.publish(bad_state))
    assert bridge.command_for(t + 0.001) is None
    assert bridge.step(t + 0.002, q).header.stamp == stamp(t + 0.002)


def set_parameters(bridge: Bridge, client: AsyncParameterClient, params):
    future = client.set_parameters(params)
    bridge.spin_until(future.done)
    return future.result().results


def test_gain_parameters_are_range_checked_and_stability_checked(graph, ros_node, gravity):
    limb = "waist"
    graph.add_impedance(limb)
    bridge = Bridge(ros_node, limb)
    bridge.start(DESC.home)  # the node is up
    client = AsyncParameterClient(ros_node, f"/impedance/{limb}")
    bridge.spin_until(lambda: client.services_are_ready())
    out_of_range = set_parameters(bridge, client, [Parameter("stiffness.WaistSag", value=1e5)])
    assert not out_of_range[0].successful
    negative = set_parameters(bridge, client, [Parameter("damping.WaistSag", value=-1.0)])
    assert not negative[0].successful
    unstable = set_parameters(bridge, client, [Parameter("damping.WaistSag", value=0.0)])
    assert not unstable[0].successful and "unstable" in unstable[0].reason
    read_only = set_parameters(bridge, client, [Parameter("limb", value="left_arm")])
    assert not read_only[0].successful
    accepted = set_parameters(bridge, client, [Parameter("stiffness.WaistSag", value=800.0),
                                               Parameter("damping.WaistSag", value=8.0)])
    assert all(r.successful for r in accepted)
    # the new stiffness acts once ramped in (gain_ramp_s, 0.5 s of robot time from the next state): 0.01 rad below
    # the setpoint gives 800 * 0.01 N m more (plus the gravity change)
    sag = DESC.index(["WaistSag"])[0]
    q = DESC.home.copy()
    bridge.step(0.001, q)
    bridge.step(0.3, q)  # robot time in jumps the wall time allows: the limb's clock takes none beyond 0.5 s at once
    before = bridge.step(0.6, q)
    gravity_before = gravity.compute(q, (False, False))[sag]
    q[sag] -= 0.01
    after = bridge.step(0.601, q)
    gravity_change = gravity.compute(q, (False, False))[sag] - gravity_before
    joint = list(DESC.limbs[limb]).index("WaistSag")
    assert after.effort[joint] - before.effort[joint] == pytest.approx(8.0 + gravity_change, abs=1e-6)

"""sim_bridge_node as a real process, driven over DDS by a test playing the five limbs.

The player answers every /joint_states on /impedance/command, stamped like the state, with a PD holding torque
it records: one message per answering limb from a publisher of its own (as a process per limb does), or one for
the limbs in `together` (as the process of several limbs does); so each published effort can be checked against
the command it must come from.
Nothing sleeps for a fixed time: every wait is for a message or for the process to end.
"""
from __future__ import annotations

import time

import numpy as np
import pytest
from rcl_interfaces.msg import Log
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from coman_description import LIMBS, load_description
from coman_ros.limb_command import COMMAND_TOPIC

DESC = load_description()
DAMPING = DESC.effort_limit / DESC.velocity_limit  # the watchdog's D (coman_sim_bridge.watchdog)
NS = 1_000_000_000
STEP_NS = 1_000_000
TIMEOUT_S = 30.0  # start-up of a Python process with rclpy and MuJoCo on a loaded 2-core machine
STRONG = DESC.effort_limit > 10.0
KP, KD = np.where(STRONG, 300.0, 10.0), np.where(STRONG, 5.0, 0.2)


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * NS + msg.header.stamp.nanosec


class LimbPlayer:
    """Plays the impedance nodes: answers each joint state for the limbs in `answering`."""

    def __init__(self, node):
        self.node = node
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        self.answering = set(LIMBS)
        self.together: set[str] = set()  # limbs answered in one message (the others: one message each)
        self.states: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []  # stamp, q, qdot, effort
        self.sent: dict[int, np.ndarray] = {}  # state stamp -> torque sent for it (NaN: limb silent)
        self.warnings: list[str] = []
        self.infos: list[str] = []
        self.bad_commands: list[tuple[str, JointState]] = []  # each replaces its limb's answer to one state
        self.publishers = {limb: node.create_publisher(JointState, COMMAND_TOPIC, QoSProfile(depth=1))
                           for limb in LIMBS}
        self.together_publisher = node.create_publisher(JointState, COMMAND_TOPIC, QoSProfile(depth=1))
        node.create_subscription(JointState, "/joint_states", self._on_state, QoSProfile(depth=100))
        node.create_subscription(Log, "/rosout", self._on_log, QoSProfile(depth=100))

    def _on_log(self, msg: Log) -> None:
        if msg.name == "sim_bridge":
            (self.warnings if msg.level >= Log.WARN else self.infos).append(msg.msg)

    def _on_state(self, msg: JointState) -> None:
        assert list(msg.name) == list(DESC.joint_names)
        q, qdot, effort = (np.array(v) for v in (msg.position, msg.velocity, msg.effort))
        t = stamp_ns(msg)
        self.states.append((t, q, qdot, effort))
        tau = KP * (DESC.home - q) - KD * qdot
        sent = np.full(DESC.n_joints, np.nan)
        bad = self.bad_commands.pop(0) if self.bad_commands else None
        together = [limb for limb in LIMBS if limb in self.answering and limb in self.together]
        for limb in self.answering - self.together:
            if bad is not None and bad[0] == limb:  # the bad command replaces this limb's answer
                bad[1].header = msg.header
                self.publishers[limb].publish(bad[1])
                continue
            self.publishers[limb].publish(self._command(msg, [limb], tau, sent))
        if together:
            if bad is not None and bad[0] == "together":
                bad[1].header = msg.header
                self.together_publisher.publish(bad[1])
            else:
                self.together_publisher.publish(self._command(msg, together, tau, sent))
        self.sent.setdefault(t, sent)

    @staticmethod
    def _command(state: JointState, limbs, tau: np.ndarray, sent: np.ndarray) -> JointState:
        """The command of `limbs` answering `state` with `tau`, recorded in `sent`."""
        idx = np.concatenate([DESC.limb_index(limb) for limb in limbs])
        cmd = JointState()
        cmd.header = state.header
        cmd.name = [DESC.joint_names[i] for i in idx]
        cmd.position = DESC.home[idx].tolist()
        cmd.velocity = [0.0] * idx.size
        cmd.effort = tau[idx].tolist()
        sent[idx] = tau[idx]
        return cmd

    def spin_until(self, predicate, timeout: float = TIMEOUT_S) -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise TimeoutError("condition not met in time")
            self.executor.spin_once(timeout_sec=0.01)
        # a second bridge on this ROS_DOMAIN_ID (another test run on the machine) would garble every check
        assert self.node.count_publishers("/joint_states") <= 1, "another graph shares this ROS_DOMAIN_ID"

    def latest_stamp(self) -> int:
        return self.states[-1][0] if self.states else -1

    def running_states(self):
        return [s for s in self.states if s[0] > 0]


def effort_expected(player: LimbPlayer, stamp: int) -> np.ndarray:
    """Lockstep: the torque applied in the step ending at `stamp`: per limb, its latest valid answer to a state
    before `stamp` (the answer to the state one step before, unless the limb stayed silent)."""
    expected = np.full(DESC.n_joints, np.nan)
    for t in sorted((t for t in player.sent if t < stamp), reverse=True):
        missing = np.isnan(expected)
        if not missing.any():
            break
        expected[missing] = player.sent[t][missing]
    return np.clip(expected, -DESC.effort_limit, DESC.effort_limit)


def driven_by_commands(player: LimbPlayer, stamp: int, effort: np.ndarray, limbs=LIMBS) -> bool:
    """Each limb's `effort` is one of its recent answers: to the state before `stamp`, or (on a loaded machine,
    where an answer can miss its step's lockstep wait) to an earlier one."""
    recent = [np.clip(player.sent[t], -DESC.effort_limit, DESC.effort_limit)
              for t in range(stamp - STEP_NS, stamp - 30 * STEP_NS, -STEP_NS) if t in player.sent]
    return all(any(np.allclose(effort[idx], sent[idx], rtol=0, atol=1e-12) for sent in recent)
               for idx in (DESC.limb_index(limb) for limb in limbs))


@pytest.fixture
def player(ros_node):
    return LimbPlayer(ros_node)


def test_holds_at_zero_until_every_limb_answers(graph, player):
    player.answering = set(LIMBS) - {"left_arm"}
    graph.add_sim_bridge(params={"mode": "lockstep"})
    player.spin_until(lambda: len(player.states) >= 10)  # 100 Hz while held: 0.1 s
    assert all(t == 0 for t, *_ in player.states)
    for _, q, qdot, _ in player.states:
        np.testing.assert_array_equal(q, DESC.home)
        assert not qdot.any()
    player.answering.add("left_arm")
    player.spin_until(lambda: player.latest_stamp() >= 20 * STEP_NS)
    first_running = player.running_states()[0][0]
    assert first_running == STEP_NS  # stepping starts at t = 0 + one step, nothing skipped
    assert any("all limbs answered" in line for line in player.infos)


def test_parameters_are_checked_while_held(graph, player, ros_node):
    player.answering = set()
    graph.add_sim_bridge(params={"mode": "lockstep"})
    client = AsyncParameterClient(ros_node, "/sim_bridge")
    player.spin_until(client.services_are_ready)

    def set_one(name, value):
        future = client.set_parameters([Parameter(name, value=value)])
        player.spin_until(future.done)
        return future.result().results[0]

    assert not set_one("mode", "fast").successful
    assert not set_one("watchdog_timeout_s", -1.0).successful
    assert not set_one("duration_s", 5.0).successful  # read-only
    assert set_one("mode", "realtime").successful and set_one("watchdog_timeout_s", 0.05).successful
    player.spin_until(lambda: len(player.states) >= 3)
    assert all(t == 0 for t, *_ in player.states)  # still held: nobody answered


def test_robot_description_reaches_a_late_joining_subscriber(graph, player, ros_node):
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from std_msgs.msg import String

    from coman_description import urdf_path

    player.answering = set()
    graph.add_sim_bridge(params={"mode": "lockstep"})
    player.spin_until(lambda: len(player.states) >= 3)  # /joint_states flows: the bridge published it already
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    received = []
    ros_node.create_subscription(String, "/robot_description", received.append, latched)
    player.spin_until(lambda: received)
    assert received[0].data == urdf_path().read_text()  # the file MuJoCo and pinocchio load, as it is
    (info,) = ros_node.get_publishers_info_by_topic("/robot_description")
    assert info.node_name == "sim_bridge"
    assert info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    n = len(player.states)
    player.spin_until(lambda: len(player.states) >= n + 5)
    assert len(received) == 1  # published once, at start-up


def test_lockstep_applies_the_answer_to_every_state(graph, player):
    graph.add_sim_bridge(params={"mode": "lockstep", "lockstep_timeout_s": 5.0})
    player.spin_until(lambda: player.latest_stamp() >= 150 * STEP_NS)
    running = player.running_states()
    stamps = [t for t, *_ in running]
    assert stamps == list(range(STEP_NS, stamps[-1] + STEP_NS, STEP_NS))  # every step published, in order
    for t, _, _, effort in running:
        np.testing.assert_allclose(effort, effort_expected(player, t), rtol=0, atol=1e-12)
    assert not player.warnings


def test_watchdog_damps_a_silent_limb_within_its_timeout(graph, player):
    graph.add_sim_bridge(params={"mode": "lockstep", "lockstep_timeout_s": 0.05})
    silent_from = 50 * STEP_NS
    player.spin_until(lambda: player.latest_stamp() >= silent_from)
    player.answering.discard("left_arm")
    last_answered = max(t for t, sent in player.sent.items() if not np.isnan(sent[DESC.limb_index("left_arm")][0]))
    player.spin_until(lambda: player.latest_stamp() >= last_answered + 40 * STEP_NS, timeout=60.0)
    arm = DESC.limb_index("left_arm")
    others = [limb for limb in LIMBS if limb != "left_arm"]
    by_stamp = {t: (qdot, effort) for t, _, qdot, effort in player.running_states()}
    damped = []
    for t in sorted(by_stamp):
        if t <= last_answered or t - STEP_NS not in by_stamp:
            continue
        qdot_before = by_stamp[t - STEP_NS][0]
        effort = by_stamp[t][1]
        assert driven_by_commands(player, t, effort, others)
        if np.allclose(effort[arm], -DAMPING[arm] * qdot_before[arm], rtol=0, atol=1e-12):
            damped.append(t)
        else:  # until the watchdog acts the limb keeps its last torque
            assert not damped, "damping must not switch off while the limb is silent"
            np.testing.assert_allclose(effort[arm], player.sent[last_answered][arm], atol=1e-12)
    assert damped, "the silent limb never got damping"
    # a command is valid for the watchdog timeout (20 ms): damping acts from the step that starts when the last
    # answer has that age (19 ms after the first state left unanswered), and not earlier
    assert damped[0] - STEP_NS == last_answered + 20 * STEP_NS
    assert sum("left_arm" in w and "damping only" in w for w in player.warnings) == 1

    player.answering.add("left_arm")
    back = player.latest_stamp()
    player.spin_until(lambda: any("left_arm is live again" in w for w in player.warnings)
                      and player.latest_stamp() > back + 5 * STEP_NS)
    t, _, _, effort = player.running_states()[-1]
    assert driven_by_commands(player, t, effort)


def _bad_command(limb: str, **fields) -> JointState:
    idx = DESC.limb_index(limb)
    msg = JointState()
    msg.name = list(DESC.limbs[limb])
    msg.position = DESC.home[idx].tolist()
    msg.velocity = [0.0] * idx.size
    msg.effort = [3.0] * idx.size
    for key, value in fields.items():
        setattr(msg, key, value)
    return msg


def test_bad_commands_are_rejected_and_change_nothing(graph, player):
    graph.add_sim_bridge(params={"mode": "lockstep", "lockstep_timeout_s": 0.1})
    player.spin_until(lambda: player.latest_stamp() >= 10 * STEP_NS)
    waist = len(DESC.limbs["waist"])
    bad = [
        ("waist", _bad_command("waist", effort=[float("nan")] * waist), "NaN"),
        ("waist", _bad_command("waist", effort=[1.0] * (waist - 1)), "values for"),
        ("waist", _bad_command("waist", name=["WaistLat", "WaistSag", "NoSuchJoint"]), "unknown joint"),
        ("waist", _bad_command("waist", name=["WaistLat", "WaistSag", "RHipSag"]), "only part of limb waist"),
        ("right_arm", _bad_command("right_arm", position=[float("inf")] * len(DESC.limbs["right_arm"])), "NaN or inf"),
    ]
    for limb, msg, _ in bad:
        player.bad_commands.append((limb, msg))
        player.spin_until(lambda: not player.bad_commands)
    expected_reasons = [reason for *_, reason in bad]
    player.spin_until(lambda: all(any(r in w for w in player.warnings) for r in expected_reasons))
    after = player.latest_stamp()
    player.spin_until(lambda: player.latest_stamp() >= after + 20 * STEP_NS)
    assert graph.nodes["sim_bridge"].alive()
    for t, _, _, effort in player.running_states():  # every applied torque is one of the good answers
        assert driven_by_commands(player, t, effort)
    assert all("rejected" in w for w in player.warnings)


def test_one_message_commands_several_limbs_all_or_nothing(graph, player):
    """The process of several limbs answers with one message for all of them (coman_ros.limb_command): each
    limb's part applies as its own command would, and a bad part rejects the whole message."""
    player.together = {"waist", "right_arm", "left_leg"}
    graph.add_sim_bridge(params={"mode": "lockstep", "lockstep_timeout_s": 5.0})
    player.spin_until(lambda: player.latest_stamp() >= 60 * STEP_NS)
    for t, _, _, effort in player.running_states():
        np.testing.assert_allclose(effort, effort_expected(player, t), rtol=0, atol=1e-12)
    assert not player.warnings
    # NaN in the right arm's part: neither the arm nor the waist nor the leg takes anything from that message
    names = [n for limb in ("waist", "right_arm", "left_leg") for n in DESC.limbs[limb]]
    bad = JointState(name=names, position=[0.0] * len(names), velocity=[0.0] * len(names),
                     effort=[5.0] * len(names))
    bad.effort[len(DESC.limbs["waist"])] = float("nan")
    player.bad_commands.append(("together", bad))
    player.spin_until(lambda: not player.bad_commands)
    player.spin_until(lambda: any("effort contains NaN" in w for w in player.warnings))
    after = player.latest_stamp()
    player.spin_until(lambda: player.latest_stamp() >= after + 5 * STEP_NS)
    for t, _, _, effort in player.running_states():  # every applied torque is one of the good answers
        assert driven_by_commands(player, t, effort)
    assert any("of waist, left_leg, right_arm" in w for w in player.warnings)


def test_realtime_paces_to_the_wall_clock_and_exits_after_its_duration(graph, player):
    bridge = graph.add_sim_bridge(params={"mode": "realtime", "duration_s": 1.0, "rtf_log_period_s": 0.5})
    player.spin_until(lambda: player.latest_stamp() > 0)
    wall_start, sim_start = time.monotonic(), player.latest_stamp() / NS
    player.spin_until(lambda: any("real-time factor" in line for line in player.infos))
    player.spin_until(lambda: not bridge.alive())
    assert bridge.proc.returncode == 0
    stamps = [t for t, *_ in player.running_states()]
    assert stamps == sorted(stamps)
    wall = time.monotonic() - wall_start
    assert stamps[-1] / NS - sim_start <= 1.05 * wall + 0.01  # never faster than the wall clock
    assert stamps[-1] <= NS  # the last states may be lost with the exiting process; the log tells where it stopped
    assert "sim_bridge exits: t = 1.000 s sim" in graph.nodes["sim_bridge"].log_path.read_text()

"""Teleoperation: the key map, scaling and relay logic (no DDS); teleop_node over DDS (alone, and in a pty for
keyboard mode); end to end with the robot, the IK and teleop_node in lockstep; the one-shot `coman target`."""
from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from coman_bringup.background import BackgroundNode
from coman_description.quaternion import offset_pose, quat_from_rpy, rotation_angle
from coman_bringup.teleop import (TASKS, ZERO, KeyHold, KeyState, RawTerminal, Relay, check_frame, check_twist,
                                  handle_key, parse_keys, scale_twist)
from coman_description.quaternion import quat_multiply


# ============================================================================================ without DDS
def test_motion_keys_give_the_axis_and_sign_at_the_keyboard_speed():
    state = KeyState(task="r_wrist", linear_speed=0.05, angular_speed=0.2)
    expected = {"w": (0, 0.05), "s": (0, -0.05), "a": (1, 0.05), "d": (1, -0.05), "r": (2, 0.05), "f": (2, -0.05),
                "u": (3, 0.2), "j": (3, -0.2), "i": (4, 0.2), "k": (4, -0.2), "o": (5, 0.2), "l": (5, -0.2),
                "up": (0, 0.05), "down": (0, -0.05), "left": (1, 0.05), "right": (1, -0.05)}
    for key, (axis, value) in expected.items():
        new, action = handle_key(key, state)
        assert new == state
        twist = [0.0] * 6
        twist[axis] = value
        assert action.twist == tuple(twist), key


def test_task_keys_tab_space_speed_quit():
    state = KeyState(task="r_wrist")
    for k, task in enumerate(TASKS):
        new, action = handle_key(str(k + 1), state)
        assert new.task == task and action.select == task and action.twist is None
    new, action = handle_key("tab", KeyState(task="com"))
    assert new.task == "l_wrist" and action.select == "l_wrist"  # wraps
    new, action = handle_key("backtab", KeyState(task="l_wrist"))
    assert new.task == "com"
    assert handle_key("space", state)[1].stop
    faster, action = handle_key("+", state)
    assert action.speed_changed and faster.linear_speed == pytest.approx(1.25 * state.linear_speed)
    slower, _ = handle_key("-", state)
    assert slower.angular_speed == pytest.approx(state.angular_speed / 1.25)
    capped = KeyState(linear_speed=0.19, angular_speed=0.9)
    for _ in range(5):
        capped, _ = handle_key("+", capped)
    assert capped.linear_speed == 0.2 and capped.angular_speed == 1.0  # the IK filter's limits
    assert handle_key("q", state)[1].quit and handle_key("quit", state)[1].quit
    assert handle_key("h", state)[1].help
    assert handle_key("x", state) == (state, handle_key("x", state)[1]) and handle_key("x", state)[1].twist is None


def test_parse_keys_from_terminal_bytes():
    assert parse_keys(b"wW s") == ["w", "w", "space", "s"]
    assert parse_keys(b"\x1b[A\x1b[D\t\x1b[Z3") == ["up", "left", "tab", "backtab", "3"]
    assert parse_keys(b"\x03") == ["quit"]
    assert parse_keys(b"\x1b[15~a") == ["a"]  # F5 dropped
    assert parse_keys(b"\x1b") == ["escape"]
    assert parse_keys(b"") == []


def test_key_hold_publishes_at_the_rate_while_repeated_and_zero_once_on_release():
    hold = KeyHold(rate_hz=25.0, first_timeout_s=0.6, repeat_timeout_s=0.15)
    twist = (0.05, 0, 0, 0, 0, 0)
    rng = np.random.default_rng(0)
    assert hold.tick(0.0) is None
    hold.press(twist, 0.0)
    sent = []
    t = 0.0
    # terminal key repeat: first press, 0.5 s initial delay, then a repeat every 33 ms until t = 2 s
    presses = [0.0] + list(np.arange(0.5, 2.0, 0.033))
    k = 1
    while t < 3.0:
        while k < len(presses) and presses[k] <= t:
            hold.press(twist, presses[k])
            k += 1
        out = hold.tick(t)
        if out is not None:
            sent.append((t, out))
        t += 0.04 + rng.uniform(-0.004, 0.004)  # the node's timer at the hold's rate, with jitter
    moving = [s for s, v in sent if v == twist]
    zeros = [s for s, v in sent if v == ZERO]
    assert len(zeros) == 1 and 2.0 < zeros[0] <= 2.0 + 0.15 + 0.045  # released 0.15 s after the last repeat
    assert moving[0] == 0.0 and moving[-1] < zeros[0]
    gaps = np.diff(moving)
    assert gaps.max() < 0.05 and 24 < (len(moving) - 1) / (moving[-1] - moving[0]) < 26  # none skipped


def test_key_hold_single_press_times_out_and_release_is_silent():
    hold = KeyHold(rate_hz=30.0, first_timeout_s=0.6)
    hold.press((0, 0, 0.05, 0, 0, 0), 10.0)
    assert hold.tick(10.0) is not None
    assert hold.tick(10.5) is not None
    assert hold.tick(10.61) == ZERO and hold.tick(10.7) is None
    hold.press((0.05, 0, 0, 0, 0, 0), 11.0)
    hold.release()
    assert hold.tick(11.01) is None and not hold.held


def test_twist_checks_scaling_and_frames():
    assert check_twist((0, 0, 0, 0, 0, 0)) is None
    assert "NaN" in check_twist((math.nan, 0, 0, 0, 0, 0))
    assert "NaN or inf" in check_twist((0, 0, 0, 0, math.inf, 0))
    assert check_twist((0, 0)) is not None
    assert scale_twist((1, 2, 3, 4, 5, 6), 0.1, 0.5) == pytest.approx((0.1, 0.2, 0.3, 2.0, 2.5, 3.0))
    assert check_frame("world") is None and check_frame("Waist") is None and check_frame("r_wrist") is None
    assert "unknown frame" in check_frame("base_footprint")


def test_relay_scales_forwards_zero_once_and_stops_the_old_task_on_switch():
    relay = Relay("r_wrist", linear_scale=0.5, angular_scale=2.0)
    assert relay.twist((0.1, 0, 0, 0, 0, 0.1)) == [("r_wrist", pytest.approx((0.05, 0, 0, 0, 0, 0.2)))]
    assert relay.moving("r_wrist")
    assert relay.select("r_wrist") == []  # same task: nothing
    assert relay.select("l_wrist") == [("r_wrist", ZERO)]  # moving: one zero twist to the old task
    assert not relay.moving("r_wrist") and relay.task == "l_wrist"
    assert relay.select("com") == []  # l_wrist never moved
    assert relay.twist(ZERO) == [("com", ZERO)]  # the first zero is forwarded ...
    assert relay.twist(ZERO) == [] and relay.twist(ZERO) == []  # ... repeats are not
    assert relay.twist((0, 0, 0.01, 0, 0, 0)) == [("com", pytest.approx((0, 0, 0.005, 0, 0, 0)))]
    assert relay.stop() == [("com", ZERO)] and relay.stop() == []
    with pytest.raises(ValueError, match="NaN"):
        relay.twist((0, math.nan, 0, 0, 0, 0))
    with pytest.raises(ValueError, match="unknown task"):
        relay.select("head")
    assert relay.task == "com"
    with pytest.raises(ValueError):
        Relay("left_hand")


def test_offset_pose_translates_in_world_and_rotates_about_world_axes():
    q0 = quat_from_rpy(0.3, -0.2, 1.0)
    p, q = offset_pose([0.1, 0.2, 0.3], q0, [0.05, 0, -0.01, 0, 0, 0])
    assert p == pytest.approx([0.15, 0.2, 0.29]) and q == pytest.approx(q0)
    _, q = offset_pose([0, 0, 0], q0, [0, 0, 0, 0, 0, 0.1])
    assert rotation_angle(q, q0) == pytest.approx(0.1)
    assert q == pytest.approx(np.array(quat_multiply(quat_from_rpy(0, 0, 0.1), q0)))
    # roll-pitch-yaw is Rz(yaw) Ry(pitch) Rx(roll)
    rpy = quat_from_rpy(0.1, 0.2, 0.3)
    composed = quat_multiply(quat_from_rpy(0, 0, 0.3),
                             quat_multiply(quat_from_rpy(0, 0.2, 0), quat_from_rpy(0.1, 0, 0)))
    assert rpy == pytest.approx(np.array(composed))


def test_raw_terminal_is_restored_even_on_an_exception():
    import pty
    import termios

    master, slave = pty.openpty()
    try:
        before = termios.tcgetattr(slave)
        with pytest.raises(RuntimeError):
            with RawTerminal(slave) as term:
                assert term.active
                assert not termios.tcgetattr(slave)[3] & termios.ECHO  # no echo, no line buffering
                assert not termios.tcgetattr(slave)[3] & termios.ICANON
                os.write(master, b"w")
                assert term.read(1.0) == b"w"
                raise RuntimeError("boom")
        assert termios.tcgetattr(slave) == before
        r, w = os.pipe()
        with RawTerminal(r) as term:  # not a terminal: left alone
            assert not term.active
        os.close(r), os.close(w)
    finally:
        os.close(master), os.close(slave)


# ============================================================================================ teleop_node alone
class Listener(BackgroundNode):
    """The test's node: publishes /cmd_vel and /teleop/select, records every velocity_reference per task."""

    def __init__(self, domain_id: int):
        from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String

        from coman_ros.qos import sensor_qos

        super().__init__(domain_id, "test_listener")
        node = self.node
        self.got = {t: [] for t in TASKS}
        self.refs = {t: [] for t in ("l_wrist", "r_wrist")}
        self._lock = threading.Lock()
        qos = QoSProfile(depth=100)
        for t in TASKS:
            node.create_subscription(TwistStamped, f"/cartesian/{t}/velocity_reference",
                                     lambda m, t=t: self._on(t, m), qos)
        for t in self.refs:  # the IK's current_reference of the wrists, when an IK runs
            node.create_subscription(PoseStamped, f"/cartesian/{t}/current_reference",
                                     lambda m, t=t: self._on_ref(t, m), qos)
        # when the robot runs: its clock, and what frame_positions needs (no more: this process shares 2 cores)
        self.sim_time = -1.0
        self.joints, self.odom = [], []
        node.create_subscription(Clock, "/clock", self._on_clock, QoSProfile(depth=1))
        node.create_subscription(JointState, "/joint_states", self._on_joints, QoSProfile(depth=10))
        node.create_subscription(Odometry, "/ground_truth/odom", self._on_odom, sensor_qos(depth=10))
        self.cmd = node.create_publisher(Twist, "/cmd_vel", QoSProfile(depth=10))
        self.sel = node.create_publisher(String, "/teleop/select", QoSProfile(depth=10))
        self._Twist, self._String = Twist, String
        self.start_spinning()

    def _on(self, task, msg):
        t, a = msg.twist.linear, msg.twist.angular
        with self._lock:
            self.got[task].append((time.monotonic(), msg.header.frame_id, (t.x, t.y, t.z, a.x, a.y, a.z)))

    def _on_ref(self, task, msg):
        p, o = msg.pose.position, msg.pose.orientation
        with self._lock:
            self.refs[task].append((msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                                    np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w])))

    def _on_clock(self, msg):
        self.sim_time = msg.clock.sec + 1e-9 * msg.clock.nanosec

    def _on_joints(self, msg):
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        with self._lock:
            self.joints.append(np.concatenate(([t], msg.position)))

    def _on_odom(self, msg):
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        with self._lock:
            self.odom.append(np.array([msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                                       p.x, p.y, p.z, o.x, o.y, o.z, o.w]))

    def wait_sim(self, graph, t, timeout_s=120.0):
        """Wait until the robot's clock reaches t (False if a process died or on timeout)."""
        return self.wait(lambda: self.sim_time >= t or not all(graph.status().values()), timeout_s) \
            and self.sim_time >= t

    def wrist_travel(self, task, t_from, t_to):
        """Displacement of the simulated frame `task` (forward kinematics of /joint_states + ground truth)."""
        from coman_bringup.report import frame_positions

        with self._lock:
            js, odom = np.array(self.joints), np.array(self.odom)
        odom = odom[(odom[:, 0] >= t_from) & (odom[:, 0] <= t_to)][[0, -1]]
        pos = frame_positions(js, odom, frames=(task,))[task]
        return pos[-1] - pos[0]

    def series(self, task, t_from=-1.0, t_to=1e9):
        """(stamps, positions) of the task's current_reference within [t_from, t_to] of robot time."""
        with self._lock:
            rows = [(t, p) for t, p, _ in self.refs[task] if t_from <= t <= t_to]
        return np.array([t for t, _ in rows]), np.array([p for _, p in rows])

    def at(self, task, t):
        """Position of the last current_reference stamped <= t."""
        return self.series(task, t_to=t)[1][-1]

    def count(self, task):
        with self._lock:
            return len(self.got[task])

    def last(self, task):
        with self._lock:
            return self.got[task][-1]

    def wait(self, predicate, timeout_s=10.0):
        return self.wait_for(predicate, timeout_s, poll_s=0.01)

    def matched(self, timeout_s=20.0):
        """teleop_node is up: it subscribes our inputs and publishes to us on every task's topic."""
        return self.wait(lambda: self.cmd.get_subscription_count() > 0 and self.sel.get_subscription_count() > 0
                         and all(self.node.count_publishers(f"/cartesian/{t}/velocity_reference") > 0
                                 for t in TASKS), timeout_s)

    def send(self, *twist):
        msg = self._Twist()
        msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y, msg.angular.z = map(float, twist)
        self.cmd.publish(msg)

    def select(self, task):
        self.sel.publish(self._String(data=task))



@pytest.fixture
def listener(graph):
    lis = Listener(graph.domain_id)
    yield lis
    lis.close()


def _set_params(node, target, **values):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(node, target)
    assert client.wait_for_services(timeout_sec=10.0)
    future = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
    deadline = time.monotonic() + 10.0
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    return [r.successful for r in future.result().results]


def test_node_relays_scaled_twists_in_its_frame_switches_tasks_and_rejects_bad_input(graph, listener):
    graph.add("teleop", "teleop_node", (), {"linear_scale": 0.5, "frame": "Waist"})
    assert listener.matched(), "teleop_node did not come up"
    listener.send(0.1, 0, 0, 0, 0, 0.4)
    assert listener.wait(lambda: listener.count("r_wrist") == 1)
    _, frame, twist = listener.last("r_wrist")
    assert frame == "Waist" and twist == pytest.approx((0.05, 0, 0, 0, 0, 0.4))
    # switching mid-motion: exactly one zero twist to the old task, then /cmd_vel drives the new one
    listener.select("l_wrist")
    assert listener.wait(lambda: listener.count("r_wrist") == 2)
    assert listener.last("r_wrist")[2] == ZERO
    listener.send(0, 0.02, 0, 0, 0, 0)
    assert listener.wait(lambda: listener.count("l_wrist") == 1)
    assert listener.last("l_wrist")[2] == pytest.approx((0, 0.01, 0, 0, 0, 0))
    # bad input changes nothing; the good message after it is the next thing the listener sees
    listener.send(math.nan, 0, 0, 0, 0, 0)
    listener.send(0, 0, math.inf, 0, 0, 0)
    listener.select("left_hand")
    assert _set_params(listener.node, "/teleop", task="head") == [False]
    assert _set_params(listener.node, "/teleop", frame="no_such_frame") == [False]
    assert _set_params(listener.node, "/teleop", linear_scale=50.0) == [False]
    assert _set_params(listener.node, "/teleop", task="com", linear_scale=2.0) == [True, True]
    listener.send(0, 0, 0.01, 0, 0, 0)
    assert listener.wait(lambda: listener.count("com") == 1)
    assert listener.last("com")[2] == pytest.approx((0, 0, 0.02, 0, 0, 0))
    assert listener.last("l_wrist")[2] == ZERO and listener.count("l_wrist") == 2  # stopped on the switch
    # a stream of zeros is forwarded once
    for _ in range(5):
        listener.send(0, 0, 0, 0, 0, 0)
    listener.send(0, 0, 0.005, 0, 0, 0)
    assert listener.wait(lambda: listener.count("com") == 3)
    assert [v[2] for _, _, v in listener.got["com"]] == pytest.approx([0.02, 0.0, 0.01])
    assert listener.count("r_wrist") == 2
    assert graph.status() == {"teleop": True}
    log = graph.nodes["teleop"].log_path
    assert listener.wait(lambda: "left_hand" in log.read_text(), 5.0)
    text = log.read_text()
    assert "/cmd_vel rejected: twist contains NaN or inf" in text
    assert "no_such_frame" in text and "'head'" in text


def test_keyboard_mode_in_a_terminal(graph, listener):
    """teleop_node --keyboard on a pty: held keys publish at the rate, space stops, 2 selects, q quits and the
    terminal is as before."""
    import pty
    import termios

    from coman_bringup.processes import node_argv

    master, slave = pty.openpty()
    before = termios.tcgetattr(slave)
    argv = node_argv("teleop_node", (), {"task": "l_wrist"}, name="teleop")
    argv.insert(3, "--keyboard")  # python -m coman_bringup.teleop_node --keyboard --ros-args ...
    proc = subprocess.Popen(argv, env=graph.env, stdin=slave, stdout=slave, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    out = []
    reader = threading.Thread(target=lambda: _drain(master, out), daemon=True)
    reader.start()
    try:
        assert listener.matched(), "teleop_node --keyboard did not come up"
        assert listener.wait(lambda: "task l_wrist" in "".join(out), 10.0), "".join(out)
        # hold 'w' for ~1 s with a 30 Hz key repeat
        start = time.monotonic()
        while time.monotonic() - start < 1.0:
            os.write(master, b"w")
            time.sleep(1.0 / 30)
        os.write(master, b" ")
        assert listener.wait(lambda: listener.count("l_wrist") > 0 and listener.last("l_wrist")[2] == ZERO, 5.0)
        got = listener.got["l_wrist"]
        moving = [t for t, _, v in got if v == pytest.approx((0.05, 0, 0, 0, 0, 0))]
        assert got[-1][2] == ZERO and all(v == ZERO for _, _, v in got if v != pytest.approx((0.05, 0, 0, 0, 0, 0)))
        # held: published again and again, not once (the rate itself is KeyHold's, tested on a clock of its own
        # above: here both processes share a loaded machine's wall clock, so the rate measured here is its load's)
        assert len(moving) >= 3, len(moving)
        print(f"keyboard: {len(moving)} twists while 'w' was held ~1 s"
              + (f", {1.0 / np.median(np.diff(moving)):.0f} Hz" if len(moving) > 1 else ""))
        assert got[0][1] == "world"
        os.write(master, b"2")
        assert listener.wait(lambda: "task r_wrist" in "".join(out), 5.0)
        os.write(master, b"ddd")
        assert listener.wait(lambda: listener.count("r_wrist") > 0)
        assert listener.got["r_wrist"][0][2] == pytest.approx((0, -0.05, 0, 0, 0, 0))
        os.write(master, b"q")
        assert proc.wait(10.0) == 0
        assert listener.wait(lambda: listener.last("r_wrist")[2] == ZERO, 5.0)  # quitting stops the task
        assert termios.tcgetattr(slave) == before
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(5.0)
        os.close(master), os.close(slave)


def _drain(fd, out):
    while True:
        try:
            data = os.read(fd, 1024)
        except OSError:
            return
        if not data:
            return
        out.append(data.decode("utf-8", "replace"))


# ============================================================================================ with the robot
MONITOR_PERIOD = 0.02  # wbc monitor_rate 50 Hz of robot time
IK_PERIOD = 0.01  # the IK at 100 Hz in these tests (see below)


TWIST_VALIDITY_S = 0.1  # wbc_node: a velocity reference is valid 0.1 s of robot time
JUDGED_S = 0.3  # robot time of usable intervals a velocity is judged on, at least


def _lapses(sends, validity=TWIST_VALIDITY_S):
    """Robot-time spans in which the IK had no valid /cmd_vel twist, or was accelerating again after one: a gap
    between two of the test's sends longer than the validity (the test process starved on a loaded machine) stops
    the task, and the next send ramps it up again (1 m/s^2, jerk-limited: ~0.1 s to 0.05 m/s)."""
    return [(a + 0.9 * validity, b + 0.15) for a, b in zip(sends[:-1], sends[1:]) if b - a > 0.9 * validity]


def _paced_velocity(ts, ps, lapses=()):
    """Velocity of the reference over the intervals in which the IK kept its rate and had a valid twist all along
    (outside `lapses`), the robot time those intervals cover and their share of the window. The IK is not part of
    the lockstep: when it starves on this shared VM it skips ticks (wbc_node: 'skip ahead rather than burst') and
    its reference filter then advances one tick per skipped stretch, so a gap in the current_reference stamps is
    IK lag, not the velocity it was given. Both depend on the machine's load, the velocity it was given does not."""
    dt = np.diff(ts)
    ok = dt <= MONITOR_PERIOD + 1.5 * IK_PERIOD  # the monitor runs on IK ticks: up to one tick late
    for a, b in lapses:
        ok &= (ts[1:] <= a) | (ts[:-1] >= b)
    dp = np.diff(ps, axis=0)
    judged = float(dt[ok].sum())
    velocity = dp[ok].sum(axis=0) / judged if judged > 0 else np.full(ps.shape[1], np.nan)
    return velocity, judged, judged / (ts[-1] - ts[0])


def _gross_velocity(ts, ps):
    """Least-squares velocity over the whole window, IK lag included."""
    A = np.vstack([ts - ts[0], np.ones_like(ts)]).T
    return np.linalg.lstsq(A, ps, rcond=None)[0][0]


def _drive(listener, graph, twist, until_sim, rate_hz=50.0, on_tick=None):
    """Publish /cmd_vel at `rate_hz` of wall time until the robot's clock reaches `until_sim`; returns the robot
    time of the last message and the robot times of all of them."""
    period = 1.0 / rate_hz
    nxt = time.monotonic()
    stamps = []
    while listener.sim_time < until_sim:
        assert all(graph.status().values()), graph.status()
        if on_tick:
            on_tick(listener.sim_time)
        listener.send(*twist)
        stamps.append(listener.sim_time)
        nxt += period
        time.sleep(max(0.0, nxt - time.monotonic()))
    return stamps[-1], stamps


def _start(graph, listener, teleop=True, ik_params=None):
    from coman_bringup.graph_start import start_robot

    start_robot(graph, "lockstep", ik=True, ik_params=ik_params)
    if teleop:
        graph.add("teleop", "teleop_node", (), {"task": "r_wrist"})
        assert listener.matched(120.0), "teleop_node did not come up"
    assert listener.wait(lambda: len(listener.refs["r_wrist"]) > 0 and len(listener.refs["l_wrist"]) > 0
                         and listener.sim_time > 0.0, 120.0), "no current_reference from the IK"
    return max(listener.sim_time, listener.refs["r_wrist"][-1][0], listener.refs["l_wrist"][-1][0])


def test_cmd_vel_moves_the_wrist_at_the_commanded_speed_stops_and_switches_task(graph, listener):
    # The IK at 100 Hz (default 250): it is not part of the lockstep, and a tick it runs more than half a period
    # late costs its reference filter the lost time (wbc_node skips ahead), so on this shared 2-core VM the
    # reference ran 10-18 % slow in robot time at 250 Hz in some runs; at 100 Hz it keeps pace.
    t0 = _start(graph, listener, ik_params={"rate": 100.0})
    speed = 0.05
    # 1) r_wrist along +x at 0.05 m/s (50 Hz) for ~1 s of robot time, then /cmd_vel stops
    t_last, sends = _drive(listener, graph, (speed, 0, 0, 0, 0, 0), t0 + 1.0)
    assert listener.wait_sim(graph, t_last + 0.6)
    ts, ps = listener.series("r_wrist", t0 + 0.3, t_last)  # after the ramp-up (1 m/s^2, jerk-limited)
    # judged where the IK kept its rate and the test's own /cmd_vel kept the twist valid (the test process may
    # be starved on a loaded machine: a 0.09 s gap of robot time was seen at load 14); neither is asserted
    v, judged, share = _paced_velocity(ts, ps, _lapses(sends))
    print(f"r_wrist: {v} m/s over {judged:.2f} s ({100 * share:.0f} % of the window) in which the IK kept its rate "
          f"and the twist was valid; {_gross_velocity(ts, ps)} m/s over all of it")
    assert judged >= JUDGED_S, f"only {judged:.2f} s to judge the velocity on: the machine is overloaded"
    assert abs(v[0] - speed) < 0.1 * speed and np.abs(v[1:]).max() < 0.1 * speed, v
    ts, ps = listener.series("r_wrist", t_last + 0.3)
    assert len(ps) > 5 and np.abs(ps - ps[0]).max() < 1e-5  # stopped (0.1 s validity + deceleration), held
    travel = listener.at("r_wrist", t_last + 0.6) - listener.at("r_wrist", t0)
    assert 0.5 * speed * (t_last - t0) < travel[0] < speed * (t_last - t0) + 0.01, travel
    # the simulated wrist followed (IK + impedance tracking): the same displacement within 2 mm
    wrist = listener.wrist_travel("r_wrist", t0 - 0.01, t_last + 0.6)
    assert np.abs(wrist - travel).max() < 2e-3, (wrist, travel)

    # 2) r_wrist along +z; mid-motion /teleop/select l_wrist while /cmd_vel goes on
    t1 = listener.sim_time
    switched = {}

    def switch(now):
        if not switched and now >= t1 + 0.5:
            listener.select("l_wrist")
            switched["t"] = now

    t_last, sends = _drive(listener, graph, (0, 0, speed, 0, 0, 0), t1 + 1.5, on_tick=switch)
    assert listener.wait_sim(graph, t_last + 0.6)
    t_sw = switched["t"]
    # r_wrist moved up, then stopped at once on the zero twist (deceleration only, no 0.1 s run-on) and held
    r_at_switch = listener.at("r_wrist", t_sw)
    r_after = listener.series("r_wrist", t_sw + 0.3)[1]
    assert r_at_switch[2] - listener.at("r_wrist", t1)[2] > 0.01
    assert np.abs(r_after - r_after[0]).max() < 1e-5
    assert r_after[0][2] - r_at_switch[2] < 0.006, r_after[0][2] - r_at_switch[2]
    # l_wrist had not moved before, and moved up at the commanded speed once selected
    l_before = listener.series("l_wrist", t0, t_sw - 0.05)[1]
    assert np.abs(l_before - l_before[0]).max() < 1e-5
    ts, ps = listener.series("l_wrist", t_sw + 0.4, t_last)
    v, judged, share = _paced_velocity(ts, ps, _lapses(sends))
    print(f"l_wrist: {v} m/s over {judged:.2f} s ({100 * share:.0f} % of the window); {_gross_velocity(ts, ps)} m/s "
          "over all of it")
    assert judged >= JUDGED_S, f"only {judged:.2f} s to judge the velocity on: the machine is overloaded"
    assert abs(v[2] - speed) < 0.1 * speed and np.abs(v[:2]).max() < 0.1 * speed, v
    l_after = listener.series("l_wrist", t_last + 0.3)[1]
    assert np.abs(l_after - l_after[0]).max() < 1e-5  # and stopped when /cmd_vel stopped
    assert all(graph.status().values())


def test_coman_target_moves_the_wrist_reference_by_the_offset(graph, listener):
    domain = str(graph.domain_id)
    coman = [sys.executable, "-m", "coman_bringup.cli", "target", "r_wrist", "--domain", domain]
    # no IK: a clear error within the timeout
    res = subprocess.run(coman + ["--dx", "0.05", "--timeout", "1"], env=graph.env, capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 1 and "is the IK running" in res.stdout, res.stdout + res.stderr
    _start(graph, listener, teleop=False)
    _, p0, q0 = listener.refs["r_wrist"][-1]
    res = subprocess.run(coman + ["--dx", "0.05", "--dz", "-0.03", "--dyaw", "0.1", "--wait", "--timeout", "120"],
                         env=graph.env, capture_output=True, text=True, timeout=180)
    assert res.returncode == 0 and "arrived" in res.stdout, res.stdout + res.stderr
    assert listener.wait(lambda: np.abs(listener.refs["r_wrist"][-1][1] - p0 - [0.05, 0, -0.03]).max() < 1e-3)
    n = len(listener.refs["r_wrist"])
    assert listener.wait(lambda: len(listener.refs["r_wrist"]) > n + 10, 60.0)  # settled: the filter is done
    _, p1, q1 = listener.refs["r_wrist"][-1]
    assert p1 - p0 == pytest.approx([0.05, 0.0, -0.03], abs=1e-5)
    assert rotation_angle(q1, quat_multiply(quat_from_rpy(0, 0, 0.1), q0)) < 1e-4
    assert listener.refs["l_wrist"][-1][1] == pytest.approx(listener.refs["l_wrist"][0][1], abs=1e-6)

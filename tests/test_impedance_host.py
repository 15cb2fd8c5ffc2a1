"""coman_impedance.host: the five limbs' nodes in one process give the same commands as five processes would, and
one limb's failure stops only that limb.

In-process (rclpy initialised in its own domain, no other process): the hosts are fed serialized messages
directly, and each host's publisher (of /impedance/command) is replaced by a list of the bytes it would have
published.
"""
from __future__ import annotations

import numpy as np
import pytest
import rclpy

from coman_description import LIMBS, load_description
from coman_impedance.controller import LimbGroup
from coman_impedance.gravity import ContactConsistentGravity
from coman_impedance.host import GROUP_SAMPLER, ImpedanceHost, host_limbs, parse_limbs
from coman_impedance.impedance_node import ImpedanceNode
from coman_ros.cdr import ImuEncoder, JointStateDecoder, JointStateEncoder, WrenchStampedEncoder

DESC = load_description()


@pytest.fixture
def ros(domain_id):
    rclpy.init(args=["test", "--ros-args", "--params-file", str(_config("impedance.yaml"))], domain_id=domain_id)
    yield
    rclpy.try_shutdown()


def _config(name):
    from coman_bringup.env import config_file

    return config_file(name)


class _Sent:
    """Stands in for a node's publisher: keeps what it would have published."""

    def __init__(self):
        self.data: list[bytes] = []

    def publish(self, data) -> None:
        self.data.append(bytes(data))


def _capture(host: ImpedanceHost) -> _Sent:
    host._publisher = _Sent()
    return host._publisher


def _feed(host: ImpedanceHost, steps: int, q: np.ndarray) -> None:
    """`steps` robot steps: an IMU sample (upright), both ankles loaded, then the joint state."""
    js, imu, ft = JointStateEncoder(DESC.joint_names), ImuEncoder("imu_link"), WrenchStampedEncoder()
    imu.orientation[:] = (0.0, 0.0, 0.0, 1.0)
    ft.force[:] = (0.0, 0.0, 150.0)
    for k in range(steps):
        t_ns = 1_000_000 * (k + 1)
        for enc in (js, imu, ft):
            enc.set_stamp(t_ns)
        js.position[:] = q + 1e-3 * np.sin(0.01 * k)  # moving a little, so each step's gravity is new
        js.velocity[:] = 1e-3
        host._on_imu(imu.data())
        for foot in range(len(host._foot_inputs)):
            host._on_foot_wrench(foot, ft.data())
        host.on_joint_state_bytes(js.data())


def _commands(sent: _Sent, limb: str) -> list[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
    """(stamp, q_d, qdot_d, tau) of `limb` in each message that commands it."""
    decoder, joints, out = JointStateDecoder(), list(DESC.limbs[limb]), []
    for data in sent.data:
        msg = decoder.decode(data)
        names = list(msg.name)
        if joints[0] in names:
            k = names.index(joints[0])
            assert names[k:k + len(joints)] == joints  # a limb's joints together, in its order
            part = slice(k, k + len(joints))
            out.append((msg.stamp_ns, msg.position[part].copy(), msg.velocity[part].copy(), msg.effort[part].copy()))
    return out


def _efforts(sent: _Sent, limb: str) -> np.ndarray:
    return np.array([tau for *_, tau in _commands(sent, limb)])


def test_five_limbs_in_one_process_command_what_five_processes_would(ros):
    group = host_limbs(LIMBS)
    singles = [ImpedanceHost([ImpedanceNode(f"alone_{limb}", limb=limb, namespace="/impedance_alone",
                                            group=LimbGroup(ContactConsistentGravity()))]) for limb in LIMBS]
    try:
        assert [n.get_fully_qualified_name() for n in group.nodes] == [f"/impedance/{limb}" for limb in LIMBS]
        assert group._sampler._node.get_name() == GROUP_SAMPLER
        # one group: one gravity model and one law for the five limbs, each limb's arrays views of its arrays
        shared = group.nodes[0].controller.group
        assert all(node.controller.group is shared for node in group.nodes)
        assert all(node.controller.law.stiffness.base is shared.law.stiffness for node in group.nodes)
        grouped = _capture(group)
        alone = {limb: _capture(host) for limb, host in zip(LIMBS, singles)}
        for host in (group, *singles):
            _feed(host, 300, DESC.home)
        # one message per joint state for the five limbs, naming the robot's joints in its order
        assert len(grouped.data) == 300
        first = JointStateDecoder().decode(grouped.data[0])
        assert list(first.name) == list(DESC.joint_names) and first.stamp_ns == 1_000_000
        for limb in LIMBS:
            a, b = _efforts(grouped, limb), _efforts(alone[limb], limb)
            assert len(a) == len(b) == 300, limb
            # bit for bit: the group's gravity (with the legs' stance) and law give what each limb computes alone
            np.testing.assert_array_equal(a, b, err_msg=limb)
            assert np.abs(a).max() > 0.1, limb  # torques, not zeros
        # the legs' torques are the contact-consistent ones (both feet loaded), not the hanging robot's
        legs = [n for n in group.nodes if n.controller.uses_contacts]
        assert all(n.controller.stance.stance_feet == (True, True) for n in legs)
    finally:
        for host in (group, *singles):
            host.close()
            for node in host.nodes:
                node.destroy_node()


def test_a_limb_whose_code_raises_stops_alone_and_says_why(ros, capfd):
    group = host_limbs(LIMBS)
    try:
        sent = _capture(group)
        _feed(group, 5, DESC.home)
        broken = next(n for n in group.nodes if n.controller.limb == "right_arm")

        def raises(*_args):
            raise RuntimeError("a bug in the right arm")

        broken.finish = raises
        _feed(group, 5, DESC.home)
        assert len(sent.data) == 10  # a command for each joint state
        counts = {limb: len(_commands(sent, limb)) for limb in LIMBS}
        assert counts.pop("right_arm") == 5  # it stopped commanding: the bridge's watchdog damps it
        assert all(n == 10 for n in counts.values()), counts  # the others went on
        # the commands without it name the other limbs' joints only, with the torques they had before
        last = JointStateDecoder().decode(sent.data[-1])
        assert not set(DESC.limbs["right_arm"]) & set(last.name)
        assert len(last.name) == DESC.n_joints - len(DESC.limbs["right_arm"])
        out = capfd.readouterr()
        text = out.out + out.err
        assert "right_arm: exception in its tick" in text and "a bug in the right arm" in text
        assert text.count("exception in its tick") == 1  # logged once, then the limb is out of the loop
    finally:
        group.close()
        for node in group.nodes:
            node.destroy_node()


def test_a_withheld_torque_leaves_its_limb_out_of_that_command_only(ros):
    group = host_limbs(LIMBS)
    try:
        sent = _capture(group)
        _feed(group, 3, DESC.home)
        arm = next(n for n in group.nodes if n.controller.limb == "left_arm")
        finish = arm.controller.finish
        arm.controller.finish = lambda: np.full(len(arm.controller.joint_names), np.nan)  # once: then the real one
        _feed(group, 1, DESC.home)
        arm.controller.finish = finish
        _feed(group, 2, DESC.home)
        decoder = JointStateDecoder()
        names = [list(decoder.decode(d).name) for d in sent.data]
        without = [n for n in DESC.joint_names if n not in DESC.limbs["left_arm"]]
        assert names == [list(DESC.joint_names)] * 3 + [without] + [list(DESC.joint_names)] * 2
        assert all(np.isfinite(decoder.decode(d).effort).all() for d in sent.data)  # no NaN reaches a motor
    finally:
        group.close()
        for node in group.nodes:
            node.destroy_node()


def test_the_limbs_of_a_process_are_named_on_its_command_line():
    assert parse_limbs([]) == list(LIMBS)
    assert parse_limbs(["left_arm", "waist"]) == ["left_arm", "waist"]
    for bad in (["left_wing"], ["waist", "waist"]):
        with pytest.raises(SystemExit):
            parse_limbs(bad)


def test_two_hosted_limbs_of_one_name_are_refused(ros):
    nodes = [ImpedanceNode("same", limb=limb, namespace="/impedance") for limb in ("left_arm", "right_arm")]
    try:
        with pytest.raises(SystemExit, match="same node name"):
            ImpedanceHost(nodes)
    finally:
        for node in nodes:
            node.destroy_node()

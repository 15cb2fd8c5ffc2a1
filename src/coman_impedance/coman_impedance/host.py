"""The process of one or more impedance nodes: one loop takes /joint_states and the sampled inputs once, checks
them once, and steps every limb it hosts on them.

`impedance_node` hosts one limb (parameter `limb`); `impedance_limbs [LIMB ...]` hosts several (all five by
default), each still its own ROS node `/impedance/<limb>` with its own parameters and services. The process
answers each joint state with one /impedance/command naming the joints of all its live limbs
(coman_ros.limb_command), published by its first node.

Why several limbs in one process (the default of `coman up`, the launch file and the `coman` commands): per
process and tick, the wake-up and the takes, decoding and checks of /joint_states, the solution, the IMU and two
F/T samples cost more CPU than the law itself (docs/benchmarks.md: a limb process spent ~1.2 ms per tick, of
which ~0.45 ms is its Python law), five processes pay them five times, and in lockstep the bridge waits for five
wake-ups in a row on two cores. In one process they are paid once, and the limbs' controllers are one
controller.LimbGroup: the gravity torques and the law are computed once per tick for all of them.

The price is a shared fate. A Python exception in one limb's code is contained: logged with its traceback, that
limb stops commanding (the bridge's watchdog damps it, as for a dead process) and the others go on. A kill -9
or a crash of the process stops every limb it hosts. One process per limb (`impedance_node`, `coman up
--limb-processes`) keeps the limbs isolated from each other; the tests and fault runs that kill one limb use it.
"""
from __future__ import annotations

import argparse
import sys
import traceback

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import Imu, JointState

from coman_description.robot import LIMBS, load_description
from coman_impedance.controller import LimbGroup
from coman_impedance.gravity import FEET
from coman_impedance.impedance_node import QOS, SENSOR_QOS, ImpedanceNode
from coman_impedance.stance import FOOT_FT_SENSORS
from coman_ros.cdr import CdrError, JointStateDecoder, JointStateEncoder, decode_imu, decode_wrench_stamped
from coman_ros.joint_state import JointStateReader
from coman_ros.limb_command import COMMAND_TOPIC
from coman_ros.loop import run_on_input
from coman_ros.run import run_node
from coman_ros.sampled import InputSampler
from coman_ros.stamp import stamp_seconds
from coman_ros.throttle import ThrottledLogger

NAMESPACE = "/impedance"
GROUP_SAMPLER = "limbs_sampled"  # the helper node of a process of several limbs (one limb: <limb>_sampled)


class ImpedanceHost:
    """The loop's side of the impedance nodes of one process: the inputs, taken and checked once for all."""

    def __init__(self, nodes: list[ImpedanceNode]):
        self.nodes = list(nodes)
        names = [node.get_fully_qualified_name() for node in self.nodes]
        if len(set(names)) != len(names):
            raise SystemExit(f"two hosted limbs have the same node name ({', '.join(names)}): a process of several "
                             "limbs names each node after its limb, so give it no -r __node:= remap")
        first = self.nodes[0]
        self.context = first.context
        self._isolated = len(self.nodes) > 1  # one limb's exception must not stop the others
        self._logger = first.get_logger() if not self._isolated else rclpy.logging.get_logger("impedance.limbs")
        self._warn = ThrottledLogger(self._logger)
        # tuples, replaced (not changed) when a limb fails: a tick's loop goes on over the one it started with
        self._live = tuple(self.nodes)
        self._legs = tuple(node for node in self.nodes if node.controller.uses_contacts)
        self._controllers = tuple(node.controller for node in self._live)
        self._group = first.controller.group
        if any(node.controller.group is not self._group for node in self.nodes):
            raise ValueError("the hosted limbs must share one LimbGroup (host_limbs)")
        desc = load_description()
        self._joint_states = JointStateReader(desc.joint_names, fields=("position", "velocity", "effort"))
        self._joint_states_decoder = JointStateDecoder()
        self._solution_decoder = JointStateDecoder()
        # /joint_states drives the loop (coman_ros.loop); everything else is sampled by the control tick: no
        # callback per message, so a flood of any of them costs one take per tick (coman_ros.sampled).
        # The sensors keep two samples, read in order: the bridge publishes them every step, so with one a sample
        # from anyone else (a bad one, which must be refused and logged) would mostly be replaced before the tick.
        self._sampler = InputSampler(first, name=GROUP_SAMPLER if self._isolated else None)
        self.joint_states_input = self._sampler.subscribe(JointState, "/joint_states", QOS, raw=True)
        self._solution_input = self._sampler.subscribe(JointState, "/cartesian/solution", QOS, raw=True)
        self._imu_input = self._sampler.subscribe(Imu, "/imu/data", SENSOR_QOS, raw=True)
        # only the legs' gravity torques depend on which feet carry the robot
        self._foot_inputs = [self._sampler.subscribe(WrenchStamped, f"/ft/{FOOT_FT_SENSORS[name]}", SENSOR_QOS,
                                                     raw=True) for name in FEET] if self._legs else []
        self._publisher = first.create_publisher(JointState, COMMAND_TOPIC, QOS)
        self._commands: dict[tuple, _Command] = {}  # per set of limbs commanded (a limb failed or withheld)
        self._command = self._command_of(self._live)
        self._withheld: list[ImpedanceNode] = []  # this tick's limbs without a torque (reused)
        self._logger.info(f"{'one process for ' if self._isolated else ''}"
                          f"{', '.join(node.controller.limb for node in self.nodes)}: publishing {COMMAND_TOPIC}")

    def close(self) -> None:
        self._sampler.destroy()

    def on_joint_state_bytes(self, data: bytes) -> None:
        """One /joint_states (serialized): the sampled inputs, then every live limb's law and command."""
        try:
            msg = self._joint_states_decoder.decode(data)
        except CdrError as err:
            self._take_inputs(None)
            self._warn.warn("joint_states.malformed",
                            f"/joint_states rejected: malformed ({err}); no command for this one")
            return
        self._take_inputs(msg.stamp_ns)
        reason = self._joint_states.read(msg)
        if reason:
            self._warn.warn("joint_states", f"/joint_states rejected: {reason}; no command for this one")
            return
        values = self._joint_states.values
        stamp = msg.header.stamp
        now = stamp_seconds(stamp)
        self._each(self._live, lambda node: node.begin(now, values))
        live = self._live
        if not live:
            return
        try:
            self._group.compute(values["position"], values["velocity"], self._controllers)
        except Exception:  # noqa: BLE001 - the shared part failed: no limb of the process can command
            for node in live:
                self._fail(node)
            return
        self._publish_command(live, stamp)

    def _publish_command(self, live, stamp) -> None:
        """The command of the `live` limbs answering the joint state stamped `stamp`, stamped like it: one message
        for all of them; a limb whose torque is withheld (or whose code raised) is left out of this one."""
        command, withheld = self._command, self._withheld
        for node, views in zip(live, command.views):
            try:
                tau = node.finish()
            except Exception:  # noqa: BLE001 - contained on purpose, see the module's docstring
                self._fail(node)
                tau = None
            if tau is None:
                withheld.append(node)
            else:
                views.fill(node.controller.setpoint, tau)
        if withheld:
            command = self._without(live, command, withheld)
            withheld.clear()
            if command is None:
                return
        encoder = command.encoder
        encoder.set_stamp_parts(stamp.sec, stamp.nanosec)
        self._publisher.publish(encoder.data())

    def _without(self, live, command, withheld):
        """The command of `live` but `withheld`, its values copied from `command` (None: no limb left)."""
        nodes = tuple(node for node in live if node not in withheld)
        if not nodes:
            return None
        partial = self._command_of(nodes)
        for node, views in zip(nodes, partial.views):
            views.copy_from(command.views[live.index(node)])
        return partial

    def _command_of(self, nodes: tuple) -> "_Command":
        command = self._commands.get(nodes)
        if command is None:
            command = self._commands[nodes] = _Command(nodes)
        return command

    def _fail(self, node: ImpedanceNode) -> None:
        """`node`'s code raised: log it, stop stepping and commanding it (the bridge's watchdog damps its limb)."""
        if not self._isolated:
            raise  # (one limb: the process is that limb, its exception is the process's)
        self._live = tuple(n for n in self._live if n is not node)
        self._legs = tuple(n for n in self._legs if n is not node)
        self._controllers = tuple(n.controller for n in self._live)
        self._command = self._command_of(self._live)
        node.get_logger().error(f"{node.controller.limb}: exception in its tick, the limb stops commanding (the "
                                f"bridge's watchdog damps it; the process's other limbs go on):\n"
                                f"{traceback.format_exc()}")

    def _take_inputs(self, step_stamp_ns: int | None) -> None:
        """The sampled inputs since the last tick (the newest solution; the sensors' samples in order), in the
        order the controllers need them. A sensor's queue is read up to its sample of the step `step_stamp_ns`
        (the joint state's: the bridge publishes a step's sensors before its joint state, and nothing newer can be
        there yet), so the usual tick costs one take per sensor, not one more to find its queue empty."""
        data = self._solution_input.take()  # (depth 1: the newest)
        if data is not None:
            self._on_solution(data)
        _take_up_to(self._imu_input, self._on_imu, step_stamp_ns)
        for foot, sampled in enumerate(self._foot_inputs):
            _take_up_to(sampled, lambda d, foot=foot: self._on_foot_wrench(foot, d), step_stamp_ns)

    def _each(self, nodes, call) -> None:
        for node in nodes:
            try:
                call(node)
            except Exception:  # noqa: BLE001 - contained on purpose, see the module's docstring
                self._fail(node)

    def _on_solution(self, data: bytes) -> None:
        try:
            msg = self._solution_decoder.decode(data)
        except CdrError as err:
            self._warn.warn("solution.malformed",
                            f"/cartesian/solution rejected: malformed ({err}); keeping the last setpoint")
            return
        self._each(self._live, lambda node: node.take_solution(msg))

    def _on_imu(self, data: bytes) -> int | None:
        """An IMU sample; its stamp [ns] (None if malformed)."""
        try:
            msg = decode_imu(data)
        except CdrError as err:
            self._warn.warn("imu.malformed", f"/imu/data rejected: malformed ({err}); keeping the last orientation")
            return None
        self._each(self._live, lambda node: node.take_imu(msg))
        return msg.stamp_ns

    def _on_foot_wrench(self, foot: int, data: bytes) -> int | None:
        """A foot F/T sample; its stamp [ns] (None if malformed)."""
        try:
            msg = decode_wrench_stamped(data)
        except CdrError as err:
            self._warn.warn(f"ft{foot}.malformed", f"/ft/{FOOT_FT_SENSORS[FEET[foot]]} rejected: malformed ({err})")
            return None
        self._each(self._legs, lambda node: node.take_foot_wrench(foot, msg))
        return msg.stamp_ns


class _LimbViews:
    """One limb's part of a command: views of its position (q_d), velocity (qdot_d) and effort (the torque)."""

    __slots__ = ("position", "velocity", "effort")

    def __init__(self, encoder: JointStateEncoder, start: int, stop: int):
        self.position = encoder.position[start:stop]
        self.velocity = encoder.velocity[start:stop]
        self.effort = encoder.effort[start:stop]

    def fill(self, setpoint, tau) -> None:
        np.copyto(self.position, setpoint.q_desired)
        np.copyto(self.velocity, setpoint.qdot_desired)
        np.copyto(self.effort, tau)

    def copy_from(self, other: "_LimbViews") -> None:
        np.copyto(self.position, other.position)
        np.copyto(self.velocity, other.velocity)
        np.copyto(self.effort, other.effort)


class _Command:
    """The command of some limbs (`nodes`): one JointState naming their joints, in their order, laid out once."""

    def __init__(self, nodes):
        self.encoder = JointStateEncoder([j for node in nodes for j in node.controller.joint_names])
        self.views = []
        start = 0
        for node in nodes:
            stop = start + len(node.controller.joint_names)
            self.views.append(_LimbViews(self.encoder, start, stop))
            start = stop


def _take_up_to(sampled, handle, stamp_ns: int | None) -> None:
    """`handle(data)` (which returns the sample's stamp) for each queued sample, oldest first, until the one stamped
    `stamp_ns` or an empty queue; at most the queue's depth."""
    for _ in range(SENSOR_QOS.depth):
        data = sampled.take()
        if data is None or handle(data) == stamp_ns:
            return


def host_limbs(limbs) -> ImpedanceHost:
    """The nodes /impedance/<limb> of `limbs` in this process (rclpy initialised), on one LimbGroup: one gravity
    computation and one law for all of them per tick (coman_impedance.controller)."""
    group = LimbGroup()
    return ImpedanceHost([ImpedanceNode(limb, limb=limb, namespace=NAMESPACE, group=group) for limb in limbs])


def _run(factory, args) -> int:
    return run_node(factory, args, loop=lambda host, executor, stop: run_on_input(
        host, executor, stop, host.joint_states_input, host.on_joint_state_bytes))


def run_single(args=None) -> int:
    """impedance_node: one limb (parameter `limb`; node name and namespace from the command line)."""
    return _run(lambda: ImpedanceHost([ImpedanceNode()]), args)


def parse_limbs(argv) -> list[str]:
    """The limbs named on an `impedance_limbs` command line (its arguments outside --ros-args; none: all)."""
    parser = argparse.ArgumentParser(prog="impedance_limbs", description="The joint impedance of several limbs in "
                                     "one process, each its own node /impedance/<limb>.")
    parser.add_argument("limbs", nargs="*", metavar="LIMB",
                        help=f"limbs to host, any of {', '.join(LIMBS)} (default: all)")
    limbs = parser.parse_args(argv).limbs or list(LIMBS)
    unknown = [limb for limb in limbs if limb not in LIMBS]
    if unknown:
        parser.error(f"unknown limb {unknown[0]!r}: the limbs are {', '.join(LIMBS)}")
    if len(set(limbs)) != len(limbs):
        parser.error(f"a limb is named twice: {' '.join(limbs)}")
    return limbs


def main(args=None) -> int:
    """impedance_limbs [LIMB ...] --ros-args ...: several limbs in one process."""
    argv = sys.argv if args is None else args
    limbs = parse_limbs(remove_ros_args(argv)[1:])
    return _run(lambda: host_limbs(limbs), argv)


if __name__ == "__main__":
    raise SystemExit(main())

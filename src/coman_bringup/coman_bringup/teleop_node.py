"""teleop_node: /cmd_vel (geometry_msgs/Twist) -> /cartesian/<task>/velocity_reference of the selected task.

  sub  /cmd_vel                                   geometry_msgs/Twist (teleop_twist_keyboard, teleop_twist_joy, ...)
  sub  /teleop/select                             std_msgs/String: the task to drive from now on
  pub  /cartesian/<task>/velocity_reference       geometry_msgs/TwistStamped, frame_id = parameter `frame`,
                                                  for task in l_wrist, r_wrist, l_sole, r_sole, com
Parameters (all changeable online): task, linear_scale, angular_scale, frame.

One TwistStamped per /cmd_vel message (the IK holds a velocity reference 0.1 s, so when /cmd_vel stops the
motion stops); a repeated zero twist is forwarded once. Switching the task while it moves sends one zero twist
to the old task, which stops at once and holds. NaN/inf twists and unknown tasks or frames are rejected with a
throttled warning.

`teleop_node --keyboard [--speed V] [--turn W] [--rate HZ]`: the same node driven by the keys of this terminal
(see coman_bringup.teleop.HELP); /cmd_vel is still listened to.
"""
from __future__ import annotations

import argparse
import sys
import time

import rclpy
from geometry_msgs.msg import Twist, TwistStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from std_msgs.msg import String

from coman_bringup.teleop import (HELP, TASKS, KeyHold, KeyState, RawTerminal, Relay, check_frame, check_task,
                                  handle_key, parse_keys, status_line)
from coman_ros.params import check_choice, declare
from coman_ros.run import make_executor, run_node
from coman_ros.throttle import ThrottledLogger

SOLES = ("l_sole", "r_sole")


class TeleopNode(Node):
    def __init__(self):
        super().__init__("teleop")
        self.log = ThrottledLogger(self.get_logger())
        task = declare(self, "task", "r_wrist", "the task /cmd_vel drives", choices=TASKS)
        lin = declare(self, "linear_scale", 1.0, "/cmd_vel linear [m/s] -> task velocity [m/s]", low=0.0, high=10.0)
        ang = declare(self, "angular_scale", 1.0, "/cmd_vel angular [rad/s] -> task angular velocity [rad/s]",
                      low=0.0, high=10.0)
        self.frame = declare(self, "frame", "world", "frame_id of the published twists: world or a URDF frame")
        for reason in (check_task(task), check_frame(self.frame)):
            if reason:
                self.get_logger().error(f"teleop: {reason}")
                raise SystemExit(2)
        self.relay = Relay(task, lin, ang)
        qos = QoSProfile(depth=10)
        self.pubs = {t: self.create_publisher(TwistStamped, f"/cartesian/{t}/velocity_reference", qos)
                     for t in TASKS}
        self.create_subscription(Twist, "/cmd_vel", self._on_cmd_vel, qos)
        self.create_subscription(String, "/teleop/select", self._on_select, qos)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self.get_logger().info(f"teleop: /cmd_vel -> /cartesian/{task}/velocity_reference (frame {self.frame}, "
                               f"scales {lin:g} m/s, {ang:g} rad/s per unit)")
        self._note_sole(task)

    # ------------------------------------------------------------------ parameters
    def _validate(self, params):
        for p in params:
            reason = None
            if p.name == "task":
                reason = check_choice(p, TASKS)
            elif p.name == "frame":
                reason = check_frame(p.value)
            if reason:
                self.log.warn(f"param_{p.name}", f"teleop: {reason}; rejected")
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply(self, params):
        if not hasattr(self, "relay"):
            return
        for p in params:
            if p.name == "task":
                old = self.relay.task
                stops = self.relay.select(p.value)
                self._send(stops)
                if old != p.value:
                    stopped = f" (zero twist to {old}: it stops and holds)" if stops else ""
                    self.get_logger().info(f"task {old} -> {p.value}{stopped}")
                    self._note_sole(p.value)
            elif p.name == "linear_scale":
                self.relay.linear_scale = float(p.value)
            elif p.name == "angular_scale":
                self.relay.angular_scale = float(p.value)
            elif p.name == "frame":
                self.frame = p.value
            else:
                continue
            if p.name != "task":
                self.get_logger().info(f"{p.name} = {p.value}")

    def _note_sole(self, task):
        if task in SOLES:
            self.get_logger().info(f"{task}: the IK moves a foot only while it is the swing foot "
                                   f"(/wbc parameter swing_foot:={task})")

    # ------------------------------------------------------------------ inputs
    def _on_cmd_vel(self, msg: Twist):
        self.command((msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y, msg.angular.z))

    def command(self, twist) -> None:
        """A /cmd_vel twist (also what a key gives in keyboard mode)."""
        try:
            out = self.relay.twist(twist)
        except ValueError as exc:
            self.log.warn("twist", f"/cmd_vel rejected: {exc}")
            return
        self._send(out)

    def _on_select(self, msg: String):
        self.select(msg.data.strip())

    def select(self, task: str) -> bool:
        reason = check_task(task)
        if reason:
            self.log.warn("select", f"/teleop/select: {reason}; ignored")
            return False
        result = self.set_parameters([Parameter("task", Parameter.Type.STRING, task)])[0]
        return result.successful

    def stop(self) -> None:
        self._send(self.relay.stop())

    # ------------------------------------------------------------------ output
    def _send(self, items) -> None:
        stamp = self.get_clock().now().to_msg()
        for task, v in items:
            msg = TwistStamped()
            msg.header.stamp = stamp
            msg.header.frame_id = self.frame
            t = msg.twist
            t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = v
            self.pubs[task].publish(msg)

    def close(self) -> None:
        """On exit: stop a task we are moving (best effort, the IK's timeout stops it anyway)."""
        try:
            self.stop()
            for pub in self.pubs.values():
                pub.wait_for_all_acked(rclpy.duration.Duration(seconds=0.3))
        except Exception:  # context already shut down (SIGTERM): nothing can be sent any more
            pass


# ---------------------------------------------------------------------- keyboard mode
class Keyboard:
    """The terminal front end: keys -> node.command/select/stop, polled by a timer at `rate` Hz."""

    def __init__(self, node: TeleopNode, term: RawTerminal, speed: float, turn: float, rate: float, out=None):
        self.node, self.term = node, term
        self.out = out or sys.stdout
        self.state = KeyState(task=node.relay.task, linear_speed=speed, angular_speed=turn)
        self.hold = KeyHold(rate_hz=rate)
        self.quit = False
        self._line = ""
        self._print(HELP)
        self._status()
        node.create_timer(1.0 / rate, self._tick)

    def _print(self, text: str) -> None:
        # whole lines only: the node's log lines (stderr) interleave with them cleanly
        self.out.write(text + "\n")
        self.out.flush()

    def _status(self) -> None:
        line = status_line(self.state, self.node.frame, self.hold.twist)
        if line != self._line:
            self._line = line
            self._print(line)

    def _tick(self) -> None:
        now = time.monotonic()
        if self.node.relay.task != self.state.task:  # changed from outside (parameter, /teleop/select)
            self.hold.release()
            self.state = KeyState(self.node.relay.task, self.state.linear_speed, self.state.angular_speed)
        for key in parse_keys(self.term.read(0.0)):
            self.state, action = handle_key(key, self.state)
            if action.twist is not None:
                self.hold.press(action.twist, now)
            elif action.select is not None:
                self.hold.release()
                if not self.node.select(action.select):
                    self.state = KeyState(self.node.relay.task, self.state.linear_speed, self.state.angular_speed)
            elif action.stop:
                self.hold.release()
                self.node.stop()
            elif action.help:
                self._print(HELP)
                self._line = ""
            elif action.quit:
                self.hold.release()
                self.quit = True
        twist = self.hold.tick(now)
        if twist is not None:
            self.node.command(twist)
        self._status()


def _parse(argv):
    from rclpy.utilities import remove_ros_args

    parser = argparse.ArgumentParser(prog="teleop_node", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--keyboard", action="store_true", help="drive the task with the keys of this terminal")
    parser.add_argument("--speed", type=float, default=0.05, help="keyboard: linear speed of a key [m/s]")
    parser.add_argument("--turn", type=float, default=0.2, help="keyboard: angular speed of a key [rad/s]")
    parser.add_argument("--rate", type=float, default=30.0, help="keyboard: twists per second while a key is held")
    return parser.parse_args(remove_ros_args(argv)[1:])


def run_keyboard(argv, speed: float = 0.05, turn: float = 0.2, rate: float = 30.0) -> int:
    """The node with the terminal as its input; the terminal is restored on every way out."""
    if not (0.0 < speed <= 0.2 and 0.0 < turn <= 1.0 and 20.0 <= rate <= 50.0):
        print("teleop: --speed in (0, 0.2] m/s, --turn in (0, 1] rad/s, --rate in [20, 50] Hz", file=sys.stderr)
        return 2
    with RawTerminal(sys.stdin.fileno()) as term:
        if not term.active:
            print("teleop: --keyboard needs an interactive terminal on stdin", file=sys.stderr)
            return 2
        rclpy.init(args=argv)
        node = None
        try:
            node = TeleopNode()
            keyboard = Keyboard(node, term, speed, turn, rate)
            executor = make_executor()
            executor.add_node(node)
            while rclpy.ok() and not keyboard.quit:
                executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
            pass
        finally:
            if node is not None:
                node.close()
                node.destroy_node()
            rclpy.try_shutdown()
    return 0


def main(args=None) -> int:
    argv = list(sys.argv if args is None else args)
    opts = _parse(argv)
    if opts.keyboard:
        return run_keyboard(argv, opts.speed, opts.turn, opts.rate)
    return run_node(TeleopNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())

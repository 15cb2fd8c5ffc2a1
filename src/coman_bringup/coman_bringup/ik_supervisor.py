"""ik_supervisor: the whole-body IK as a pair, an active wbc_node and a hot standby, and the failover between them.

The supervisor starts the IK processes itself (`wbc_1`, `wbc_2`, ... in order: a name is never used twice, so no
dead node's name lingers beside a live one in `ros2 node list`), each `wbc_node` with `autostart:=false` and
`autoconfigure:=true` (it configures itself while DDS discovers it; its state is asked, and a configure sent only
if it is not configured), and drives them through their lifecycle services: the first is activated, the next
stays configured (the standby: imported, constructed, subscribed, following the robot, coman_wbc.wbc_node). When
the active IK dies it activates the standby and starts a new one.

Detection, two ways, whichever comes first:
- the active process dies (kill -9, a crash): the supervisor polls it every `poll_s` of wall time, its pidfd
  (the exit) and /proc/<pid>/stat (a SIGKILL pending or the exit begun: `dying`, which comes 15-50 ms before
  the exit here, the teardown of a ~100 MB process with a DDS participant), so that is seen within a poll;
- /cartesian/solution falls silent for `silence_s` (50 ms) of robot time (the /joint_states stamps) and
  `silence_wall_s` (2 s) of wall time: a paused (SIGSTOP), stuck or partitioned IK whose process still
  exists. Robot time, because a silence matters in the robot's time (the limbs hold the last setpoint with
  qdot_d = 0 after `setpoint_timeout` = 0.1 s of it); wall time too, because a live IK starved of CPU for a
  moment on these two cores (a new standby's start-up beside it) was measured silent for up to 99 ms of robot
  time and over 0.5 s of wall time. DDS liveliness was not used: its leases run on wall time only, and a lease short enough for a 20 ms
  gap would be lost to this VM's scheduling stalls.

Never two active IKs: before the standby is activated, the old process is sent SIGKILL (which cannot be caught
and also ends a stopped process: once it is pending the process never runs its code again), so a paused IK that
is resumed never publishes again; the limbs receive solutions from one process at a time. (If two ever published,
the limbs would take the newest solution of either, 4 ms apart, each seeded from the same held setpoints:
docs/faults.md.)

Start-up: the IK processes are forked from a zygote (coman_bringup.zygote) that imported coman_wbc.wbc_node once,
before this node initialised rclpy: a new standby skips Python's imports, most of its start-up. If the zygote is
gone, an IK is started as a new interpreter instead (`python -m coman_wbc.wbc_node`), as the parameter
`zygote:=false` does for every IK.

Parameters set online on the active IK (its /parameter_events) are kept here and given to every new standby on
its command line; a standby follows later changes itself. State on /diagnostics (one status per IK: active,
standby, starting; the failovers so far) and in this node's log.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.msg import ParameterEvent
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from coman_ros.cdr import CdrError, JointStateDecoder
from coman_ros.loop import WaitLoop
from coman_ros.params import declare
from coman_ros.run import run_node
from coman_ros.sampled import InputSampler

from coman_bringup.env import ik_transport_env
from coman_bringup.zygote import ForkedProcess, Zygote, ZygoteError

NS = 1_000_000_000
# [wall] a get_state asked again after this long without an answer: one can be lost ("failed to send response
# (timeout)": the new IK's response writer had not matched the supervisor's reader yet); asking is idempotent
STATE_ANSWER_S = 0.5
STANDBY_START_AFTER_S = 2.0  # [wall] start the next standby even if the new active IK has not published yet
STARTING, STANDBY, ACTIVATING, ACTIVE = "starting", "standby", "activating", "active"


@dataclass
class IkProcess:
    """One wbc_node process the supervisor started, and where it is in its lifecycle."""
    name: str
    proc: subprocess.Popen | ForkedProcess
    started_wall: float
    log_path: Path
    state: str = STARTING
    client: object = None
    state_client: object = None  # its get_state
    pending: object = None  # the future of a ChangeState request in flight
    asked_state: object = None  # the future of its GetState at start (False: answered)
    asked_wall: float = 0.0
    dumped: bool = False  # its stacks were asked for (a start that did not end)
    ready_wall: float | None = None
    _log: object = field(default=None, repr=False)

    def alive(self) -> bool:
        return self.proc.poll() is None


PF_EXITING = 0x4  # (linux/sched.h: the task is in do_exit)
SIGKILL_BIT = 1 << (signal.SIGKILL - 1)


def dying(pid: int) -> bool:
    """True once `pid` has a SIGKILL pending or has begun to exit: it never runs its own code again (a SIGKILL
    cannot be caught and wakes a stopped process), though its teardown (unmapping ~100 MB, closing its DDS
    participant) takes 15-20 ms more on an idle machine here, 25-50 ms under the graph's load and up to a second
    in a stall, and only then does its pidfd report the exit. One read of /proc/<pid>/stat (~40 us): its flags
    and its pending signals."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            fields = f.read().rsplit(b")", 1)[1].split()
        return bool(int(fields[6]) & PF_EXITING or int(fields[28]) & SIGKILL_BIT)
    except (OSError, ValueError, IndexError):
        return True  # (gone, or not a process any more)


def _param_arg(param: Parameter) -> str:
    value = param.value
    if isinstance(value, bool):
        value = "true" if value else "false"
    return f"{param.name}:={value}"


class IkSupervisor(Node):
    def __init__(self, zygote: Zygote | None = None):
        """`zygote`: forks the IK processes (None: each a new interpreter)."""
        super().__init__("wbc_supervisor")
        self._zygote = zygote
        self._ik_env = ik_transport_env()  # the IKs on loopback UDP, not shared memory (env.ik_transport_env)
        # A live IK starved of CPU for a moment (a new standby's start-up beside it, in a fresh clone whose
        # imports also compile) was measured silent for 13-99 ms of robot time in lockstep and over 0.5 s of wall
        # time: a silence counts only once it lasts both `silence_s` of robot time and `silence_wall_s` of wall
        # time. A paused IK is then replaced within ~2 s; the limbs hold its last q_d meanwhile.
        self.silence_s = declare(self, "silence_s", 0.05, "robot time without /cartesian/solution after which a "
                                 "live active IK (paused, stuck) is declared dead, if silence_wall_s has passed too "
                                 "[s]", low=0.004, high=1.0)
        self.silence_wall_s = declare(self, "silence_wall_s", 2.0, "wall time the silence must last too [s]",
                                      low=0.0, high=10.0)
        self.poll_s = declare(self, "poll_s", 0.002, "how often the active IK's process and the solutions are "
                              "checked [s, wall]", low=0.0005, high=0.1, read_only=True)
        self.params_file = declare(self, "params_file", "", "the IKs' parameters file ('' = the installed "
                                   "config/wbc.yaml)", read_only=True)
        self.log_dir = Path(declare(self, "log_dir", "", "where each IK's output goes ('' = $ROS_LOG_DIR or the "
                                    "current folder)", read_only=True) or os.environ.get("ROS_LOG_DIR", "."))
        self.start_timeout_s = declare(self, "start_timeout_s", 30.0, "a standby not configured this long after "
                                       "its start is replaced [s, wall]", low=5.0, high=600.0)
        self.standby_enabled = declare(self, "standby", True, "keep a hot standby (false: restart the IK instead)",
                                       read_only=True)
        self.ik_parameters = declare(self, "ik_parameters", "", "parameters given to every IK, as "
                                     "'name:=value name:=value'", read_only=True).split()
        if not declare(self, "zygote", True, "fork the IK processes from a process that imported them once (false: "
                       "a new interpreter each)", read_only=True) and zygote is not None:
            zygote.close()
            self._zygote = None
        if not self.params_file:
            from coman_ros.config import config_file

            self.params_file = str(config_file("wbc.yaml"))
        self._sampler = InputSampler(self)
        qos = QoSProfile(depth=1)
        self.joint_states_input = self._sampler.subscribe(JointState, "/joint_states", qos, raw=True)
        self._solutions = self._sampler.subscribe(JointState, "/cartesian/solution", qos, raw=True)
        self._states_decoder, self._solution_decoder = JointStateDecoder(), JointStateDecoder()
        self.create_subscription(ParameterEvent, "/parameter_events", self._on_parameter_event, QoSProfile(depth=100))
        self._diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", QoSProfile(depth=10))
        self.create_timer(1.0, self._publish_diagnostics)
        self.online: dict[str, Parameter] = {}  # parameters set online on the active IK
        self.generation = 0
        self.active: IkProcess | None = None
        self.standby: IkProcess | None = None
        self.robot_ns = 0  # the newest /joint_states stamp
        self.last_solution_ns: int | None = None  # the newest solution stamp of the active IK
        self._since_ns = -1  # solutions stamped at or before this are not the active IK's (the last failover)
        self._last_solution_wall = time.monotonic()  # when the newest solution of the active IK was taken
        self.failovers: list[dict] = []
        self._standby_due: float | None = None  # wall time of the failover after which a standby is to start
        self.active = self._spawn()
        if self.standby_enabled:
            self.standby = self._spawn()
        self.get_logger().info(f"supervising the IK: {self.active.name} to be active"
                               + (f", {self.standby.name} the standby" if self.standby else "")
                               + f"; a silence of {1e3 * self.silence_s:g} ms of robot time or an exit is a death")

    # ------------------------------------------------------------------ processes
    def _spawn(self) -> IkProcess:
        self.generation += 1
        name = f"wbc_{self.generation}"
        # it configures itself at its start, while DDS discovers it: its state is asked once its services are seen
        ros_args = ["--ros-args", "-r", f"__node:={name}", "--params-file", self.params_file, "-p", "autostart:=false",
                    "-p", "autoconfigure:=true"]
        for override in self.ik_parameters:
            ros_args += ["-p", override]
        for param in self.online.values():
            ros_args += ["-p", _param_arg(param)]
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log_path = self.log_dir / f"{name}.log"
        log = open(log_path, "ab")
        started = time.monotonic()
        how = "forked from the zygote"
        try:
            if self._zygote is None:
                raise ZygoteError("no zygote")
            proc = self._zygote.spawn([name, *ros_args], log_path, name, env=self._ik_env)
        except ZygoteError as err:
            if self._zygote is not None:
                self.get_logger().warning(f"{err}: starting {name} as a new interpreter")
                self._zygote = None
            proc = subprocess.Popen([sys.executable, "-m", "coman_wbc.wbc_node", *ros_args], stdout=log,
                                    stderr=subprocess.STDOUT, start_new_session=True,
                                    env={**os.environ, **self._ik_env})
            how = "a new interpreter"
        ik = IkProcess(name, proc, started, log_path, _log=log)
        ik.client = self.create_client(ChangeState, f"/{name}/change_state")
        ik.state_client = self.create_client(GetState, f"/{name}/get_state")
        self.get_logger().info(f"{name}: started (pid {proc.pid}, {how})")
        return ik

    def _kill(self, ik: IkProcess) -> None:
        self._end(ik)
        self._forget(ik)

    @staticmethod
    def _end(ik: IkProcess) -> None:
        """SIGKILL (which also ends a stopped process): once sent it is pending, and the process never publishes
        again; its exit is waited for in `_forget`, after a takeover's activation."""
        if ik.alive():
            ik.proc.send_signal(signal.SIGKILL)

    def _forget(self, ik: IkProcess) -> None:
        """Wait for its exit, close its log, delete its clients (DDS entities: a few ms; a takeover calls this only
        after the activation request is out)."""
        ik.proc.wait()
        ik._log.close()
        self.destroy_client(ik.client)
        self.destroy_client(ik.state_client)

    def _transition(self, ik: IkProcess, transition_id: int) -> None:
        ik.pending = ik.client.call_async(ChangeState.Request(transition=Transition(id=transition_id)))

    def close(self) -> None:
        """End the IK processes (SIGTERM: a clean exit, SIGKILL after 3 s)."""
        for ik in (self.active, self.standby):
            if ik is None:
                continue
            if ik.alive():
                ik.proc.send_signal(signal.SIGTERM)
                try:
                    ik.proc.wait(3.0)
                except subprocess.TimeoutExpired:
                    ik.proc.kill()
                    ik.proc.wait()
            ik._log.close()
        self.get_logger().info(f"supervisor: {len(self.failovers)} failovers")
        if self._zygote is not None:
            self._zygote.close()
        self._sampler.destroy()

    # ------------------------------------------------------------------ the loop
    def run(self, executor, stop) -> None:
        # the executor at every poll: the lifecycle answers (and the IKs' start-up parameter events) come through it
        loop = WaitLoop(self, executor, [], poll_period_s=self.poll_s)
        while not stop.requested and self.context.ok():
            if self.standby is not None and not self.standby.alive():
                self.get_logger().warning(f"{self.standby.name} (standby) exited with "
                                          f"{self.standby.proc.returncode}; starting another")
                self._kill(self.standby)
                self.standby = self._spawn()
            elif self.standby is not None and self._stuck(self.standby):
                self._kill(self.standby)
                self.standby = self._spawn()
            self._take_inputs()
            if self._standby_due is not None and (self.last_solution_ns is not None
                                                  or time.monotonic() - self._standby_due > STANDBY_START_AFTER_S):
                self._standby_due = None
                self.standby = self._spawn()
            self._advance(self.active, activate=True)
            self._advance(self.standby, activate=False)
            reason = self._death()
            if reason:
                self._failover(reason)
            loop.sleep(self.poll_s)

    def _take_inputs(self) -> None:
        data = self.joint_states_input.take()
        if data is not None:
            try:
                self.robot_ns = self._states_decoder.decode(data).stamp_ns
            except CdrError:
                pass  # (the limbs and the IK log a malformed joint state; here it only delays the clock)
        data = self._solutions.take()
        if data is not None and self.active is not None and self.active.state in (ACTIVATING, ACTIVE):
            try:
                stamp = self._solution_decoder.decode(data).stamp_ns
            except CdrError:
                return
            if stamp > self._since_ns:  # (not a solution the killed IK left in the queue)
                self.last_solution_ns = stamp
                self._last_solution_wall = time.monotonic()

    def _advance(self, ik: IkProcess | None, activate: bool) -> None:
        """Move a starting IK through configure (and activate, for the active one) as its services answer."""
        if ik is None or ik.state in (ACTIVE, STANDBY) or not ik.alive():
            return
        if ik.state == STARTING and ik.pending is None and ik.asked_state is not False:
            # configured at its start (autoconfigure): once its state says so, no configure request is needed
            now = time.monotonic()
            if ik.asked_state is None or (not ik.asked_state.done() and now - ik.asked_wall > STATE_ANSWER_S):
                if ik.state_client.service_is_ready() and ik.client.service_is_ready():
                    ik.asked_state, ik.asked_wall = ik.state_client.call_async(GetState.Request()), now
                return
            if not ik.asked_state.done():
                return
            answer = ik.asked_state.result()
            ik.asked_state = False  # (answered: asked once)
            if answer is not None and answer.current_state.label == "inactive":
                self._configured(ik, activate)
                return
            # not configured (its configure at start failed, or it has no autoconfigure): ask for it
        if ik.pending is None:
            if ik.client.service_is_ready():
                self._transition(ik, Transition.TRANSITION_CONFIGURE if ik.state == STARTING
                                 else Transition.TRANSITION_ACTIVATE)
            return
        if not ik.pending.done():
            return
        success = ik.pending.result() is not None and ik.pending.result().success
        ik.pending = None
        if not success:
            self.get_logger().error(f"{ik.name}: lifecycle transition from {ik.state} failed; ending it")
            self._kill(ik)
            return
        if ik.state == STARTING:
            self._configured(ik, activate)
        elif ik.state == ACTIVATING:
            ik.state = ACTIVE
            self.get_logger().info(f"{ik.name}: active")

    def _configured(self, ik: IkProcess, activate: bool) -> None:
        ik.ready_wall = time.monotonic()
        ik.state = ACTIVATING if activate else STANDBY
        if ik.state == STANDBY:
            self.get_logger().info(f"{ik.name}: standby (configured, inactive) "
                                   f"{ik.ready_wall - ik.started_wall:.2f} s after its start")
            self._note_standby_ready()

    def _stuck(self, ik: IkProcess) -> bool:
        """A standby still not configured `start_timeout_s` after its start: its Python stacks go to its log
        (faulthandler, SIGUSR1), and a second later it is to be replaced. (Once in ~100 forked starts here, a
        standby's services never answered, the supervisor's or anyone's; a service's answer can also be lost
        to discovery. Whatever the cause, this keeps the pair whole. Not a retry of the request: an answer can
        come seconds late on these loaded cores, and a second configure would then be refused.)"""
        if ik.state != STARTING:
            return False
        age = time.monotonic() - ik.started_wall
        if age < self.start_timeout_s:
            return False
        if not ik.dumped:
            self.get_logger().error(f"{ik.name}: not configured {self.start_timeout_s:g} s after its start; its "
                                    f"stacks are in {ik.log_path}; replacing it")
            ik.proc.send_signal(signal.SIGUSR1)
            ik.dumped = True
            return False
        return age > self.start_timeout_s + 1.0

    def _death(self) -> str | None:
        ik = self.active
        if ik is None:
            return None
        if not ik.alive():
            code = ik.proc.returncode
            return "exited" + ("" if code == -1 and isinstance(ik.proc, ForkedProcess) else f" with {code}")
        if dying(ik.proc.pid):  # (its pidfd says so only once its teardown is done: tens of ms later here)
            return "killed (a SIGKILL pending, or exiting)"
        if ik.state == ACTIVE and self.last_solution_ns is not None:
            silent = (self.robot_ns - self.last_solution_ns) / NS
            silent_wall = time.monotonic() - self._last_solution_wall
            if silent > self.silence_s and silent_wall > self.silence_wall_s:
                return (f"no /cartesian/solution for {1e3 * silent:.1f} ms of robot time ({silent_wall:.2f} s of "
                        "wall time)")
        return None

    def _failover(self, reason: str) -> None:
        old, new = self.active, self.standby
        self._end(old)  # first: a paused or stuck IK must never publish again
        event = {"from": old.name, "reason": reason, "detected_robot_s": self.robot_ns / NS,
                 "last_solution_s": None if self.last_solution_ns is None else self.last_solution_ns / NS,
                 "detected_wall": time.monotonic()}
        if new is not None and new.alive() and new.state == STANDBY:
            self._transition(new, Transition.TRANSITION_ACTIVATE)
            new.state = ACTIVATING
            event["to"] = new.name
            self.get_logger().warning(f"{old.name} {reason}: killed; {new.name} activated")
        else:  # no standby ready: a new IK from scratch (seeded from the limbs, as a restart)
            if new is not None:
                self._kill(new)
            new = self._spawn()
            new.state = STARTING
            event["to"] = new.name
            self.get_logger().warning(f"{old.name} {reason}: killed; no standby was ready, {new.name} started")
        self._forget(old)
        self.failovers.append(event)
        self.active, self.last_solution_ns, self._since_ns = new, None, self.robot_ns
        # the next standby once the new active IK has published (a Python start-up beside the takeover slowed it)
        self.standby = None
        self._standby_due = time.monotonic() if self.standby_enabled else None

    def _note_standby_ready(self) -> None:
        if self.failovers and "standby_ready_wall" not in self.failovers[-1] and self._standby_due is None:
            last = self.failovers[-1]
            last["standby_ready_wall"] = time.monotonic()
            self.get_logger().info(f"new standby ready {last['standby_ready_wall'] - last['detected_wall']:.2f} s "
                                   f"after the failover from {last['from']}")

    # ------------------------------------------------------------------ parameters and state
    def _on_parameter_event(self, event: ParameterEvent) -> None:
        """Parameters set on the active IK, kept for the next standby's command line."""
        if self.active is None or event.node != f"/{self.active.name}" or self.active.state != ACTIVE:
            return
        for msg in list(event.new_parameters) + list(event.changed_parameters):
            if msg.name in ("autostart", "use_sim_time", "start_type_description_service"):
                continue
            self.online[msg.name] = Parameter.from_parameter_msg(msg)

    def _publish_diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp.sec, arr.header.stamp.nanosec = divmod(self.robot_ns, NS)
        for role, ik in (("active", self.active), ("standby", self.standby)):
            if ik is None:
                continue
            status = DiagnosticStatus(name=f"wbc_supervisor: {ik.name}", hardware_id="coman",
                                      level=DiagnosticStatus.OK if ik.state in (ACTIVE, STANDBY) else DiagnosticStatus.WARN,
                                      message=ik.state)
            status.values = [KeyValue(key="role", value=role), KeyValue(key="pid", value=str(ik.proc.pid)),
                             KeyValue(key="failovers", value=str(len(self.failovers)))]
            arr.status.append(status)
        self._diagnostics.publish(arr)


def main(args=None) -> int:
    # the zygote first: it must be forked before this process initialises rclpy (and starts DDS threads)
    zygote = Zygote("coman_wbc.wbc_node")
    return run_node(lambda: IkSupervisor(zygote), args, loop=lambda node, executor, stop: node.run(executor, stop))


if __name__ == "__main__":
    raise SystemExit(main())

"""`coman fault-test`: the faults the paper's decentralised impedance must survive, measured (docs/faults.md).

  ik        kill -9 of the IK during teleoperated wrist motion and a restart, `--cycles` times: falls, pelvis drop,
            jump of the desired joints across the restart (against the setpoints the limbs held), the restarted
            process's time to its first desired joints (and where it goes), tracking after the resume
  limb      kill -9 of the right arm's impedance node: the bridge's watchdog damping delay (robot time), the rest
            standing; the restart's largest torque step; once with the robot alone, once with the IK running
  bridge    kill -9 of the bridge (the robot's hardware stand-in) for a while, and a new one from t = 0: the
            impedance nodes and the IK notice, wait, and start again from the robot's measured posture
  offboard  the IK on another host (a network namespace on a veth link, unicast discovery), the link cut for
            `--cuts` seconds; then the allow-list: a third host on the same link publishing desired joints and
            references reaches no robot node (needs root and `ip netns`; otherwise skipped, and said so)
All scenarios run the real graph in lockstep mode (deterministic on a loaded machine; the bridge waits for the
limbs only, never for the IK). Prints one table, writes out/<run>/fault_summary.json and plots.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coman_bringup.background import BackgroundNode
from coman_bringup.demo import REF_TIMEOUT_S, Demo, DemoError, Timing
from coman_wbc.integrator import tick_span

FAULTS = ("ik", "failover", "limb", "bridge", "offboard")
# the IK's reference filter as the demo runs it (slow CoM), and the robot's limits the table checks against
IK_PARAMS = {"max_com_velocity": 0.05, "max_com_acceleration": 0.1}


@dataclass
class Limits:
    pelvis_drop_mm: float = 10.0
    restart_jump_rad: float = 1e-3
    ik_startup_s: float = 1.5
    damping_delay_s: float = 0.020
    link_resume_s: float = 1.0
    failover_gap_s: float = 0.020  # robot time from the killed IK's last solution to the standby's first
    failover_jump_rad: float = 1e-4
    failover_error_mm: float = 2.0  # the wrist's task error after the switch, against before
    standby_ready_s: float = 5.0


@dataclass
class IkCycle:
    """One kill/restart cycle of the IK [robot time s unless said]."""
    motion_s: float = 0.4  # teleop motion before the kill
    dead_s: float = 1.0  # the IK stays dead this long (the robot on its impedance nodes alone)
    resume_s: float = 1.0  # teleop motion after the first new solution; tracking measured in its second half
    wrist_speed: float = 0.04  # [m/s] on /cartesian/r_wrist/velocity_reference, alternating direction per cycle


def steps_per_tick(t: np.ndarray, values: np.ndarray, dt: float = 0.001) -> np.ndarray:
    """|values[k+1] - values[k]| where the two samples are one tick apart, else 0: the recorder, like any
    subscriber, may miss messages, and a difference across such a gap is no step (a 0.2 s torque ramp seen over
    a 75 ms gap looks like a 0.6 N m step)."""
    steps = np.abs(np.diff(values, axis=0))
    steps[np.abs(np.diff(t) - dt) >= 1e-6] = 0.0
    return steps


def last_applied_command(t, tau, consecutive, on_damping, first_damped: float, last_recorded: float) -> float:
    """The stamp of the state a limb's last applied command answered (a command's stamp), before its watchdog
    damped it: the state before the last step where the limb's torque changed other than by the damping law
    (that step applied the command answering it; the dying node's last commands may never reach the recorder,
    they die with it), or the last recorded command if later."""
    changed = (np.any(np.abs(np.diff(tau, axis=0)) > 1e-12, axis=1) & (t[:-1] < first_damped) & consecutive
               & ~on_damping)
    return max(last_recorded, float(t[:-1][changed].max())) if changed.any() else last_recorded


def damping_delay(first_damped: float, last_command: float, dt: float = 0.001) -> float:
    """Robot time from a limb's last command (the stamp of the state it answered) to the start of the first step
    whose torques are the damping law (the state stamped `first_damped` reports the step that ends there). The
    watchdog's rule makes it exactly its timeout: a limb whose last answer was to t_a gets damping from the step
    that starts at t_a + timeout (coman_sim_bridge.watchdog)."""
    return first_damped - dt - last_command


class FaultRun(Demo):
    """The demo's waits and commands (robot-time waits, events, references), plus the wrist teleop twist."""

    def __init__(self, graph, rec, run_dir: Path, stop: dict, out=print):
        from geometry_msgs.msg import PoseStamped, TwistStamped
        from rclpy.qos import QoSProfile

        super().__init__(graph, rec, Timing(), run_dir, stop, out)
        qos = QoSProfile(depth=10)
        self._TwistStamped = TwistStamped
        self.wrist_velocity = rec.node.create_publisher(TwistStamped, "/cartesian/r_wrist/velocity_reference", qos)
        self.refs["r_wrist"] = rec.node.create_publisher(PoseStamped, "/cartesian/r_wrist/reference", qos)

    def wrist_twist(self, vx: float) -> None:
        msg = self._TwistStamped()
        msg.header.frame_id = "world"
        msg.twist.linear.x = float(vx)
        self.wrist_velocity.publish(msg)

    def teleop(self, vx: float):
        """An `every` callback: the operator's twist at 50 Hz of robot time."""
        state = {"next": -1.0}

        def push(now):
            if now >= state["next"] or now < state["next"] - 1.0:  # (a new robot session restarts the clock)
                state["next"] = now + 0.02
                self.wrist_twist(vx)
        return push

    def wait_ik_running(self, after: float = -1.0) -> None:
        self.wait(cond=lambda: self.latest_ref("r_wrist", after) is not None and "solution" in self.rec.latest,
                  timeout_s=60.0, what="the IK's first outputs")

    def held_setpoints(self) -> np.ndarray:
        """The desired joints the limbs hold now (their latest commands), in the project's joint order."""
        from coman_description import LIMBS

        q = np.zeros(self.rec.desc.n_joints)
        for limb in LIMBS:
            idx = self.rec.desc.limb_index(limb)
            q[idx] = self.rec.array(f"limb_{limb}")[-1, 1:1 + len(idx)]
        return q

    def pelvis_z(self) -> float:
        return float(self.rec.array("odom")[-1, 3])


def start_graph(graph, rec, ik: bool = True, limb_processes: bool = False, standby: bool = False,
                mode: str = "lockstep"):
    """The robot (bridge in `mode` + five impedance nodes; with `limb_processes` a process per limb) and the IK
    (with `standby`: the pair of ik_supervisor), running."""
    from coman_bringup.graph_start import start_robot

    start_robot(graph, mode, ik=ik, ik_params=IK_PARAMS, limb_processes=limb_processes, standby=standby)
    if not rec.wait_for(lambda: rec.latest_joint_stamp > 0.0 or not all(graph.status().values()), 120.0) \
            or rec.latest_joint_stamp <= 0.0:
        raise DemoError(f"the simulation did not start; see {graph.run_dir / 'logs'}")


# ---------------------------------------------------------------------------------------------- the IK restarts
LOG_LINE = re.compile(r"\[(?:INFO|WARN|ERROR)\] \[(\d+\.\d+)\] \[wbc\]: (.*)")


def startup_phases(log_path: Path, since_epoch: float, process_epoch: float, first_epoch: float) -> dict:
    """Where a restarted IK's start-up went, from its log lines' wall stamps: process start -> node constructed
    (Python, imports, model, rclpy, node), -> seeded (discovery, the limbs' setpoints), -> first solution received."""
    constructed = seeded = None
    for line in log_path.read_text(errors="replace").splitlines():
        m = LOG_LINE.search(line)
        if not m or float(m.group(1)) < since_epoch:
            continue
        t, text = float(m.group(1)), m.group(2)
        if constructed is None and text.startswith("wbc: stack"):
            constructed = t
        elif seeded is None and text.startswith("seeded q_d"):
            seeded = t
    if constructed is None or seeded is None:
        return {}
    return {"start_to_node_s": constructed - process_epoch, "node_to_seeded_s": seeded - constructed,
            "seeded_to_first_solution_s": first_epoch - seeded}


def ik_restart_cycle(run: FaultRun, k: int, cfg: IkCycle) -> dict:
    rec, graph = run.rec, run.graph
    desc = rec.desc
    arm = desc.limb_index("right_arm")
    push = run.teleop(cfg.wrist_speed * (1.0 if k % 2 == 0 else -1.0))
    start = run.now
    run.wait(until=start + cfg.motion_s, every=push)
    z0 = run.pelvis_z()
    at_kill = rec.counts()
    run.dead_ok.add("wbc")
    killed_epoch = time.time()  # (the DDS source timestamps' clock: which solutions were written while it was down)
    graph.nodes["wbc"].kill()
    run.event(f"cycle {k + 1}: kill -9 wbc", mark=f"kill_{k}")
    t_kill = run.marks[f"kill_{k}"]  # the kill's robot time, as the event says (run.now may have moved on)
    run.wait(until=t_kill + cfg.dead_s, every=push)
    held = run.held_setpoints()
    n_before = rec.count("solution")
    epoch, mono = time.time(), time.monotonic()  # log lines carry wall (epoch) stamps

    def to_epoch(t_monotonic):
        return epoch + (t_monotonic - mono)

    restart_epoch = time.time()
    node = graph.restart("wbc")
    run.dead_ok.discard("wbc")
    run.event(f"cycle {k + 1}: restart wbc", mark=f"restart_{k}")
    run.wait(cond=lambda: rec.count("solution") > n_before, every=push, timeout_s=REF_TIMEOUT_S,
             what="a /cartesian/solution from the restarted IK")
    first = rec.array("solution")[n_before]
    startup = rec.solution_arrivals[n_before] - node.started_at
    t_first = float(first[0])
    run.wait(until=t_first + cfg.resume_s, every=push)
    run.wrist_twist(0.0)
    window = rec.since(at_kill)
    odom = window.array("odom")
    errors = rec.array("error_r_wrist")
    late = errors[(errors[:, 0] >= t_first + 0.5 * cfg.resume_s) & (errors[:, 0] <= t_first + cfg.resume_s)]
    cmd, js = rec.array("limb_right_arm"), rec.array("joint_states")
    tracking = np.nan
    sel = (cmd[:, 0] >= t_first + 0.5 * cfg.resume_s) & (cmd[:, 0] <= t_first + cfg.resume_s)
    if sel.any():
        k_js = np.clip(np.searchsorted(js[:, 0], cmd[sel, 0]), 0, len(js) - 1)
        tracking = float(np.abs(cmd[sel, 1:1 + len(arm)] - js[k_js][:, 1 + arm]).max())
    return {
        "cycle": k + 1,
        "pelvis_drop_mm": 1e3 * (z0 - float(odom[:, 3].min())) if len(odom) else np.nan,
        "restart_jump_rad": float(np.abs(first[1:] - held).max()),
        "ik_startup_s": startup,
        "ik_down_s": t_first - t_kill,
        "killed_epoch": killed_epoch, "restart_epoch": restart_epoch,
        "r_wrist_task_error_mm": 1e3 * float(np.linalg.norm(late[:, 1:4], axis=1).max()) if len(late) else np.nan,
        "r_arm_tracking_mrad": 1e3 * tracking,
        **startup_phases(node.log_path, epoch, to_epoch(node.started_at), to_epoch(rec.solution_arrivals[n_before])),
    }


# ---------------------------------------------------------------------------------------------- the IK fails over
@dataclass
class FailoverCycle:
    """One kill -9 of the active IK of the pair [robot time s unless said]."""
    motion_s: float = 0.4  # teleop motion before the kill (and the task error before it: its last 0.2 s)
    after_s: float = 0.4  # teleop motion after the standby's first solution (task error: 0.2-0.4 s after it)
    wrist_speed: float = 0.02  # [m/s], as a 2 s /cmd_vel of 0.02 m/s, alternating direction per cycle


class IkPair:
    """The IKs of the pair as the supervisor runs them: its descendant processes named like its IKs (forked from
    its zygote: /proc/<pid>/comm is the node's name; started as interpreters: `__node:=` on the command line) and
    their lifecycle states, asked through each one's /<name>/get_state service."""

    def __init__(self, run: FaultRun):
        self.run = run
        self.supervisor = run.graph.nodes["wbc_supervisor"]
        self._clients = {}

    def processes(self) -> dict[str, int]:
        """{node name: pid} of the supervisor's live wbc_node processes."""
        parent, names = {}, {}
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                stat = (entry / "stat").read_text()
                argv = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            pid = int(entry.name)
            fields = stat.rsplit(")", 1)[1].split()
            if fields[0] == "Z":  # (a zombie, dead already)
                continue
            parent[pid] = int(fields[1])
            comm = stat[stat.index("(") + 1: stat.rindex(")")]
            remapped = [a.decode()[len("__node:="):] for a in argv if a.startswith(b"__node:=")]
            if re.fullmatch(r"wbc_\d+", comm):
                names[pid] = comm
            elif remapped and b"coman_wbc.wbc_node" in argv:
                names[pid] = remapped[0]
        out = {}
        for pid, name in names.items():
            ancestor = parent.get(pid)
            while ancestor not in (None, 0, 1, self.supervisor.pid):
                ancestor = parent.get(ancestor)
            if ancestor == self.supervisor.pid:
                out[name] = pid
        return out

    def client(self, name: str):
        from lifecycle_msgs.srv import GetState

        return self._clients.get(name) or self._clients.setdefault(
            name, self.run.rec.node.create_client(GetState, f"/{name}/get_state"))

    def states(self, timeout_s: float = 5.0) -> dict[str, tuple[int, str]]:
        """{name: (pid, lifecycle state)}; a process whose service does not answer in time: 'starting'."""
        from lifecycle_msgs.srv import GetState

        out = {}
        for name, pid in self.processes().items():
            client = self.client(name)
            state = "starting"
            if client.wait_for_service(timeout_sec=0.5):
                future = client.call_async(GetState.Request())
                end = time.monotonic() + timeout_s
                while not future.done() and time.monotonic() < end:
                    time.sleep(0.005)
                if future.done() and future.result() is not None:
                    state = future.result().current_state.label
            out[name] = (pid, state)
        return out

    def wait_pair(self, timeout_s: float = 60.0, exclude=()) -> tuple[str, int, str]:
        """Until one IK is active and another (not in `exclude`) is inactive: (active name, its pid, standby name)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            states = self.states()
            active = [(n, pid) for n, (pid, st) in states.items() if st == "active"]
            standby = [n for n, (_, st) in states.items() if st == "inactive" and n not in exclude]
            if len(active) == 1 and standby:
                return active[0][0], active[0][1], standby[0]
            self.run.wait(until=self.run.now + 0.05)
        raise DemoError(f"no active IK and standby within {timeout_s:g} s: {self.states()}")


class StandbyWatch:
    """When a new standby is first seen ready, polled without blocking (the teleop motion goes on meanwhile): the
    wall time at which an IK process of the supervisor other than `known` first answers its own get_state with
    'inactive' (configured, not active). The IK's own answer, not the supervisor's word; the resolution is
    `period_s`, plus this process's discovery of the new service."""

    def __init__(self, pair: IkPair, known, period_s: float = 0.05, answer_timeout_s: float = 1.0):
        self.pair, self.known, self.period_s, self.answer_timeout_s = pair, set(known), period_s, answer_timeout_s
        self.ready_wall: float | None = None
        self._name = self._future = None
        self._next = self._asked = 0.0

    def poll(self) -> None:
        from lifecycle_msgs.srv import GetState

        now = time.monotonic()
        if self.ready_wall is not None or now < self._next:
            return
        self._next = now + self.period_s
        if self._future is not None:
            if not self._future.done():
                if now - self._asked < self.answer_timeout_s:
                    return
                self._future = None  # (an answer lost: a service's response can time out on these cores)
            else:
                result, self._future = self._future.result(), None
                if result is not None and result.current_state.label == "inactive":
                    self.ready_wall = now
                    return
                if result is not None and result.current_state.label == "active":
                    # (no standby was ready at the kill: the supervisor started this one as the active IK; the
                    # standby to time is the next one)
                    self.known.add(self._name)
                    self._name = None
        if self._name is None:
            self._name = next((n for n in self.pair.processes() if n not in self.known), None)
        if self._name is not None and self.pair.client(self._name).service_is_ready():
            self._future = self.pair.client(self._name).call_async(GetState.Request())
            self._asked = now


def publisher_switch(rec, since: int) -> int | None:
    """The index of the first solution after `since` (an index of the recorder's) that another publisher wrote:
    where the publication sequence numbers go back (None: not yet)."""
    sequences = rec.solution_sequences
    for i in range(max(since, 1), len(sequences)):
        if sequences[i] <= sequences[i - 1]:
            return i
    return None


def _error_norm_mm(errors: np.ndarray, t0: float, t1: float) -> float:
    sel = (errors[:, 0] >= t0) & (errors[:, 0] <= t1)
    return 1e3 * float(np.linalg.norm(errors[sel, 1:4], axis=1).mean()) if sel.any() else np.nan


def trajectory_jump(old: np.ndarray, first_new: np.ndarray) -> float:
    """The jump of q_d across the switch: how far the standby's first q_d is from the q_d the killed IK would have
    published at its stamp. While the wrist moves, q_d moves a tick's step per IK tick whoever computes it, so the
    plain change across the switch is that motion over the gap plus the jump; this is the jump. The killed IK's
    q_d is extrapolated from its last two solutions [t, q_d] over the span its tick would have integrated
    (coman_wbc.integrator.tick_span: the robot time since its last solution, at most MAX_TICK_STRETCH periods,
    the period being the median spacing of its solutions): on a host that stalled it, its last step covered
    fewer periods of motion than of robot time, and so would its next. NaN without two solutions of the old IK."""
    if len(old) < 2 or old[-1, 0] <= old[-2, 0]:
        return float("nan")
    period = float(np.median(np.diff(old[-50:, 0])))
    (t_prev, q_prev), (t_last, q_last) = (old[-2, 0], old[-2, 1:]), (old[-1, 0], old[-1, 1:])
    scale = tick_span(first_new[0] - t_last, period) / tick_span(t_last - t_prev, period)
    predicted = q_last + (q_last - q_prev) * scale
    return float(np.abs(first_new[1:] - predicted).max())


def failover_cycle(run: FaultRun, pair: IkPair, k: int, cfg: FailoverCycle) -> dict:
    """Teleop motion, kill -9 of the active IK, the standby's takeover measured, teleop motion after it."""
    rec = run.rec
    active, pid, standby = pair.wait_pair()
    push = run.teleop(cfg.wrist_speed * (1.0 if k % 2 == 0 else -1.0))
    run.wait(until=run.now + cfg.motion_s, every=push)
    z0 = run.pelvis_z()
    at_kill = len(rec.solution_sources)
    # the kill's time on the system clock, the DDS source timestamps' (taken just before it: after it, this
    # thread can be descheduled long enough for the standby to publish first on these cores)
    killed_system = time.time()
    killed_wall = time.monotonic()
    os.kill(pid, 9)
    run.event(f"failover {k + 1}: kill -9 {active}", mark=f"failover_{k}")
    t_kill = run.marks[f"failover_{k}"]
    # which IK published a solution: its publisher, told by the publication sequence numbers (each publisher
    # counts from 1: the standby's first solution is where they go back), not by when the recorder got to it
    run.wait(cond=lambda: publisher_switch(rec, at_kill) is not None, every=push, timeout_s=REF_TIMEOUT_S,
             what=f"a solution of the standby {standby}")
    switch = publisher_switch(rec, at_kill)
    solutions, sources = rec.array("solution"), np.array(rec.solution_sources)
    n = min(len(solutions), len(sources))
    solutions, sources = solutions[:n], sources[:n]
    old, new = solutions[:switch], solutions[switch:]
    last_old, first_new = old[-1], new[0]
    # the same split in wall time, exact: the solutions' source timestamps and the kill are this machine's clock
    source_last_old, source_first_new = float(sources[switch - 1]), float(sources[switch])
    steps_before = np.abs(np.diff(old[-20:, 1:], axis=0)).max(axis=1) if len(old) > 2 else np.array([np.nan])
    watch = StandbyWatch(pair, known=(active, standby))

    def push_and_watch(now):
        push(now)
        watch.poll()

    run.wait(until=float(first_new[0]) + cfg.after_s, every=push_and_watch)
    run.wrist_twist(0.0)
    end = time.monotonic() + 60.0
    while watch.ready_wall is None and time.monotonic() < end:
        watch.poll()
        run.wait(until=run.now + 0.01)
    _, _, new_standby = pair.wait_pair(timeout_s=60.0, exclude=(standby,))
    ready_s = (watch.ready_wall or time.monotonic()) - killed_wall
    errors = rec.array("error_r_wrist")
    odom = rec.array("odom")
    odom = odom[odom[:, 0] >= t_kill - cfg.motion_s]
    return {
        "cycle": k + 1, "killed": active, "took_over": standby, "new_standby": new_standby,
        "gap_s": float(first_new[0] - last_old[0]),
        # the gap's two parts in wall time (source timestamps and the kill: one clock, exact; the robot time of the
        # kill is the recorder's newest state, which lags by up to tens of ms here): the killed IK's silence when
        # it was killed (a tick late on a loaded machine), and the kill to the standby's first solution
        "killed_epoch": killed_system,  # (to read beside the logs' stamps)
        "silent_at_kill_wall_s": killed_system - source_last_old,
        "takeover_wall_s": source_first_new - killed_system,
        "jump_rad": trajectory_jump(old, first_new),
        "change_rad": float(np.abs(first_new[1:] - last_old[1:]).max()),
        "tick_step_before_rad": float(np.nanmax(steps_before)),
        "r_wrist_error_before_mm": _error_norm_mm(errors, t_kill - 0.2, t_kill),
        "r_wrist_error_after_mm": _error_norm_mm(errors, float(first_new[0]) + 0.2, float(first_new[0]) + 0.4),
        "standby_ready_s": ready_s,
        "pelvis_drop_mm": 1e3 * (z0 - float(odom[:, 3].min())) if len(odom) else np.nan,
    }


def run_failovers(run: FaultRun, cycles: int, cfg: FailoverCycle) -> dict:
    run.wait_ik_running()
    run.hold_for(0.5)
    pair = IkPair(run)
    rows = [failover_cycle(run, pair, k, cfg) for k in range(cycles)]
    # the solutions as recorded, for a closer look at any cycle: [t, q_d] rows and their DDS source timestamps
    solutions = run.rec.array("solution")
    np.savez_compressed(run.run_dir / "solutions.npz", solution=solutions,
                        source=np.array(run.rec.solution_sources[:len(solutions)]),
                        sequence=np.array(run.rec.solution_sequences[:len(solutions)]))
    return {"cycles": rows, "standby_cpu": standby_cpu(run, pair)}


def standby_cpu(run: FaultRun, pair: IkPair, seconds: float = 5.0) -> dict:
    """CPU (% of one core) of the standby and of the active IK over `seconds` of wall time, from /proc."""
    active, pid, standby = pair.wait_pair()
    pids = {"active": pid, "standby": pair.processes()[standby]}
    clk = os.sysconf("SC_CLK_TCK")

    def cpu(p):
        fields = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / clk

    before, wall = {k: cpu(p) for k, p in pids.items()}, time.monotonic()
    time.sleep(seconds)
    wall = time.monotonic() - wall
    return {f"{k}_cpu_pct": 100.0 * (cpu(p) - before[k]) / wall for k, p in pids.items()}


IMPORT_PROBE = """
import time
t0 = time.perf_counter()
import rclpy
t1 = time.perf_counter()
import pinocchio
t2 = time.perf_counter()
import coman_wbc.wbc_node
t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2)
"""


def import_times(env: dict) -> dict:
    """A fresh interpreter's import times [s] of the IK's heavy modules, and the bare interpreter start."""
    start = time.monotonic()
    subprocess.run([sys.executable, "-c", "pass"], env=env, check=True)
    bare = time.monotonic() - start
    out = subprocess.run([sys.executable, "-c", IMPORT_PROBE], env=env, check=True, capture_output=True, text=True)
    rclpy_s, pinocchio_s, node_s = (float(v) for v in out.stdout.split())
    return {"python_start_s": bare, "import_rclpy_s": rclpy_s, "import_pinocchio_s": pinocchio_s,
            "import_wbc_node_rest_s": node_s}


def run_ik_restarts(run: FaultRun, cycles: int, cfg: IkCycle) -> dict:
    run.wait_ik_running()
    run.hold_for(0.5)
    rows = [ik_restart_cycle(run, k, cfg) for k in range(cycles)]
    return {"cycles": rows}


# ---------------------------------------------------------------------------------------------- a limb fails
def run_limb_failure(run: FaultRun, limb: str = "right_arm", dead_s: float = 1.0, after_s: float = 1.0) -> dict:
    """kill -9 of `limb`'s impedance node, `dead_s` of robot time, a restart: the watchdog's damping delay and the
    restart's torque steps (as tests/test_graph_standing.py checks them)."""
    from coman_bringup.series import joint_series, limb_series
    from coman_sim_bridge.watchdog import damping_gains

    rec, graph, desc = run.rec, run.graph, run.rec.desc
    name = f"impedance_{limb}"
    idx = desc.limb_index(limb)
    run.hold_for(0.5)
    run.dead_ok.add(name)
    graph.nodes[name].kill()
    run.event(f"kill -9 {name}", mark="limb_kill")
    run.hold_for(dead_s)
    restart_at = run.now
    n_commands = rec.count(f"limb_{limb}")
    graph.restart(name)
    run.dead_ok.discard(name)
    run.event(f"restart {name}", mark="limb_restart")
    run.wait(cond=lambda: rec.count(f"limb_{limb}") > n_commands, timeout_s=REF_TIMEOUT_S,
             what=f"a command of the restarted {name}")
    run.hold_for(after_s)
    t, q, qdot, tau = joint_series(rec)
    cmd_t, _, cmd_tau = limb_series(rec, limb)
    last_command = cmd_t[cmd_t <= restart_at].max()
    damping = damping_gains(desc, 0.001)[idx]
    consecutive = np.abs(np.diff(t) - 0.001) < 1e-6  # tau at step k comes from the velocity of step k-1
    expected = -damping * qdot[:-1, idx]
    on_damping = np.all(np.abs(tau[1:, idx] - expected) <= 1e-6 + 1e-3 * np.abs(expected), axis=1)
    damped = t[1:][(t[1:] > last_command + 1e-9) & consecutive & on_damping]
    # The dying node's last commands may never reach the recorder (they die with it); the bridge applied the last
    # one it got from the step where the arm's torques last changed before damping to the watchdog's expiry.
    if len(damped):
        last_command = last_applied_command(t, tau[:, idx], consecutive, on_damping, damped[0], last_command)
    first_new = cmd_t[cmd_t > restart_at].min() if (cmd_t > restart_at).any() else np.nan
    window = (t >= first_new - 0.05) & (t <= first_new + 0.5)
    diffs = steps_per_tick(t[window], tau[window][:, idx])
    steps = diffs.max() if window.sum() > 1 else np.nan
    at, joint = np.unravel_index(int(np.argmax(diffs)), diffs.shape) if window.sum() > 1 else (0, 0)
    return {"limb": limb, "damping_delay_s": float(damping_delay(damped[0], last_command)) if len(damped) else np.nan,
            "restart_torque_step_Nm": float(steps), "limb_gravity_torque_Nm": float(np.abs(cmd_tau[-1]).max()),
            "restart_torque_step_at_s": float(t[window][at + 1] - first_new),
            "restart_torque_step_joint": desc.limbs[limb][int(joint)],
            "first_command_after_restart_s": float(first_new - restart_at)}


# ---------------------------------------------------------------------------------------------- the bridge restarts
def _logged(graph, names, text: str) -> dict:
    """Lines with `text` that each of `names` (a limb's node, or a process) logged."""
    return {n: graph.log_lines(n, text, f"impedance.{n}" if n in graph.limb_process else None) for n in names}


def run_bridge_restart(run: FaultRun, down_s: float = 2.0, wrist_dx: float = 0.05, after_s: float = 1.5) -> dict:
    """The wrist moved (so the held setpoints are not the homing posture), kill -9 of the bridge, `down_s` of wall
    time, a new bridge from t = 0: what the limbs and the IK command in the new robot session."""
    from coman_bringup.demo import _pose_xyz
    from coman_bringup.report import stand_summary
    from coman_description import LIMBS

    rec, graph, desc = run.rec, run.graph, run.rec.desc
    run.wait_ik_running()
    ref = run.latest_ref("r_wrist")
    target = _pose_xyz(ref) + [wrist_dx, 0.0, 0.0]
    run.send_pose("r_wrist", target, ref.pose.orientation)
    run.event(f"r_wrist +{100 * wrist_dx:.0f} cm (/cartesian/r_wrist/reference)")
    run.wait_arrived("r_wrist", target, "the wrist 5 cm forward")
    run.hold_for(0.5)
    held_before = run.held_setpoints()
    t_kill = run.now
    run.dead_ok.add("sim_bridge")
    graph.nodes["sim_bridge"].kill()
    run.event("kill -9 sim_bridge", mark="bridge_kill")
    deadline = time.monotonic() + down_s
    while time.monotonic() < deadline:
        dead = [n for n, ok in graph.status().items() if not ok and n != "sim_bridge"]
        if dead:
            raise DemoError(f"{', '.join(dead)} died while the bridge was down")
        time.sleep(0.05)
    others = [*graph.limb_process, *(n for n in graph.nodes if n != "sim_bridge" and n not in
                                     graph.limb_process.values())]  # each limb's node, the IK
    at_restart = rec.counts()
    n_solutions = rec.count("solution")
    graph.restart("sim_bridge")
    run.dead_ok.discard("sim_bridge")
    if not rec.wait_for(lambda: rec.latest_joint_stamp < t_kill - 0.5, 120.0):
        raise DemoError("the new bridge's /joint_states never came")
    run.event("new bridge: the robot's clock from 0", mark="bridge_restart")
    run.wait(cond=lambda: any(s[0] < t_kill for s in rec.array("solution")[n_solutions:]), timeout_s=30.0,
             what="the IK's first solution in the new robot session")
    new = rec.since(at_restart)
    first_solution = new.array("solution")[0]
    n_refs = at_restart.get("reference_r_wrist", 0)
    run.wait(cond=lambda: rec.count("reference_r_wrist") > n_refs, timeout_s=30.0,
             what="the IK's references in the new session")
    new_ref = run.latest_ref("r_wrist")
    target = _pose_xyz(new_ref) + [0.03, 0.0, 0.0]
    run.send_pose("r_wrist", target, new_ref.pose.orientation)
    run.event("new session: r_wrist +3 cm")
    run.wait_arrived("r_wrist", target, "the wrist 3 cm forward in the new session")
    run.hold_for(after_s)
    js = new.array("joint_states")
    # The new robot is held in the homing posture at t = 0 until every limb has answered (interfaces.md): the
    # limbs must hold that posture until the IK's first solution of the new session (stamped t1), which in turn
    # must start from what they hold. Lockstep: the bridge published the state t1 only once every limb had
    # answered the one before, so a command stamped before t1 was computed before that solution existed.
    start = desc.home
    t1 = float(first_solution[0])
    hold_error, old_vs_new, held_commands = 0.0, 0.0, 0
    for limb in LIMBS:
        idx = desc.limb_index(limb)
        cmd = new.array(f"limb_{limb}")
        before = cmd[cmd[:, 0] < t1 - 1e-9, 1:1 + len(idx)]
        held_commands += len(before)
        if len(before):
            hold_error = max(hold_error, float(np.abs(before - start[idx]).max()))
        old_vs_new = max(old_vs_new, float(np.abs(held_before[idx] - start[idx]).max()))
    effort = slice(1 + 2 * desc.n_joints, 1 + 3 * desc.n_joints)
    # held at t = 0 the effort is the zero torque of no step yet, as at any start: steps only; compared with the
    # first session's start over the same robot time (the robot settling on the floor, as after any start)
    tau = js[js[:, 0] > 0.0, effort]
    first = rec.array("joint_states")[:at_restart["joint_states"]]
    first = first[(first[:, 0] > 0.0) & (first[:, 0] <= js[-1, 0])]
    summary = stand_summary(new, wall_time_s=1.0)
    alive = graph.status()
    return {
        "all_alive": all(alive.values()),
        "silence_logged": _logged(graph, others, "no /joint_states for"),
        "restart_logged": _logged(graph, others, "the robot restarted"),
        "commands_before_first_solution": held_commands,
        "first_command_vs_measured_rad": hold_error,
        "old_setpoints_vs_new_posture_rad": old_vs_new,
        "ik_first_solution_jump_rad": float(np.abs(first_solution[1:] - start).max()),
        "max_torque_step_Nm": float(steps_per_tick(js[js[:, 0] > 0.0, 0], tau).max()),
        "first_start_max_torque_step_Nm": float(steps_per_tick(first[:, 0], first[:, effort]).max()),
        "fell": summary["fell"],
        "pelvis_drop_mm": summary["pelvis_height_drop_mm"],
        "new_session_sim_s": summary["sim_time_s"],
    }


# ---------------------------------------------------------------------------------------------- the offboard IK
class Probe(BackgroundNode):
    """A subscriber in the robot's namespace counting what the impostor sends (its own context and thread)."""

    spin_timeout_s = 0.05

    def __init__(self, domain_id: int):
        from geometry_msgs.msg import PoseStamped
        from sensor_msgs.msg import JointState

        from coman_bringup.impostor import MARK

        super().__init__(domain_id, "robot_probe")
        self.counts = {"solution": 0, "reference": 0}
        self.names_seen: set[str] = set()
        self._next_names = 0.0

        def on_solution(msg):
            if msg.header.frame_id == MARK:
                self.counts["solution"] += 1

        def on_reference(msg):  # nobody else sends wrist references while the probe listens
            self.counts["reference"] += 1

        self.node.create_subscription(JointState, "/cartesian/solution", on_solution, 10)
        self.node.create_subscription(PoseStamped, "/cartesian/r_wrist/reference", on_reference, 10)
        self.start_spinning()

    def after_spin(self):
        if time.monotonic() >= self._next_names:
            self._next_names = time.monotonic() + 0.2
            self.names_seen.update(self.node.get_node_names())

    def reset(self):
        self.counts = {"solution": 0, "reference": 0}
        self.names_seen = set()


def link_cut(run: FaultRun, link, cut_s: float, k: int, robot_time: bool = True) -> dict:
    """The IK's link down during teleoperated motion for `cut_s` of wall time (what discovery and the DDS leases
    see) and, with `robot_time`, of robot time as well (what the robot standing without its IK sees; in lockstep
    mode on a loaded machine the robot's clock is slower than the wall's), then up again."""
    rec = run.rec
    push = run.teleop(0.02 * (1.0 if k % 2 == 0 else -1.0))
    run.wait(until=run.now + 0.5, every=push)
    z0, at_cut = run.pelvis_z(), rec.counts()
    t_cut = run.now
    held = run.held_setpoints()
    link.cut("ik")
    system_cut = time.time()  # (the DDS source timestamps' clock: the IK's namespace shares this machine's)
    run.event(f"link to the IK host down for {cut_s:g} s (wall{' and robot time' if robot_time else ''})",
              mark=f"cut_{k}")
    wall_cut = time.monotonic()
    while time.monotonic() - wall_cut < cut_s or (robot_time and run.now - t_cut < cut_s):
        dead = [n for n, ok in run.graph.status().items() if not ok]
        if dead:
            raise DemoError(f"{', '.join(dead)} died during the cut")
        push(run.now)
        time.sleep(0.005)
    wall_restore = time.monotonic()  # (before `ip link set up`: solutions may arrive while that command returns)
    link.restore("ik")
    wall_up, t_up, n_up = time.monotonic(), run.now, rec.count("solution")
    run.event("link up", mark=f"up_{k}")

    def resumed():
        s = rec.array("solution")[n_up:]
        hits = np.flatnonzero(s[:, 0] > t_cut + 0.05) if len(s) else []
        return n_up + int(hits[0]) if len(hits) else None

    run.wait(cond=lambda: resumed() is not None, every=push, timeout_s=REF_TIMEOUT_S,
             what="a solution computed after the link came back")
    j = resumed()
    first = rec.array("solution")[j]
    run.wait(until=float(first[0]) + 1.0, every=push)
    run.wrist_twist(0.0)
    window = rec.since(at_cut)
    odom = window.array("odom")
    last_before = at_cut["solution"] - 1  # the last solution received before the cut, and all after it
    stamps = rec.array("solution")[last_before:, 0]
    arrivals = np.array(rec.solution_arrivals[last_before:])
    sources = np.array(rec.solution_sources[last_before:len(rec.solution_arrivals)])
    # a leak: written once the link was down and received before it was brought up again (by the time the
    # recorder's callback ran, a solution written before the cut can be handled 0.2 s or more into it on these
    # cores; one written during the cut is sent again as soon as the link is up, possibly before `ip` returns)
    n = min(len(arrivals), len(sources))
    during = arrivals[:n][(sources[:n] > system_cut) & (arrivals[:n] < wall_restore)]
    errors = rec.array("error_r_wrist")
    late = errors[(errors[:, 0] >= first[0] + 0.5) & (errors[:, 0] <= first[0] + 1.0)]
    return {"cut_s": cut_s, "cut_wall_s": wall_up - wall_cut,
            "robot_time_without_ik_s": float(np.diff(stamps).max()) if len(stamps) > 1 else np.nan,
            "cut_robot_time_s": t_up - t_cut,
            "solutions_received_during_cut": len(during),
            "longest_wall_time_without_solution_s": float(np.diff(arrivals).max()) if len(arrivals) > 1 else np.nan,
            "resume_after_link_up_s": rec.solution_arrivals[j] - wall_up,
            "resume_robot_time_s": float(first[0]) - t_up,
            "resume_jump_rad": float(np.abs(first[1:] - held).max()),
            "pelvis_drop_mm": 1e3 * (z0 - float(odom[:, 3].min())),
            "r_wrist_task_error_mm": 1e3 * float(np.linalg.norm(late[:, 1:4], axis=1).max()) if len(late) else np.nan}


def _impostor(run: FaultRun, link, probe: Probe, seconds: float, env: dict, tag: str) -> dict:
    from coman_bringup.processes import NodeProcess

    probe.reset()
    argv = link.exec_prefix("other") + [sys.executable, "-m", "coman_bringup.impostor", f"{seconds:g}"]
    node = NodeProcess(tag, argv, env, run.run_dir / "logs" / f"{tag}.log").start()
    node.proc.wait(timeout=seconds + 60.0)
    node.stop()
    matched = re.search(r"at most (\d+) subscriber", node.log_path.read_text(errors="replace"))
    return {"probe_received_solutions": probe.counts["solution"],
            "probe_received_references": probe.counts["reference"],
            "impostor_seen_by_probe": "impostor" in probe.names_seen,
            "impostor_matched_subscribers": int(matched.group(1)) if matched else None}


def allow_list_check(run: FaultRun, link, probe: Probe, env_other: dict, seconds: float = 5.0) -> dict:
    """The third host publishes desired joints and a wrist reference, naming both the robot's and the IK's
    addresses as its static peers (the worst case: it knows them). With the allow-list nothing arrives; then,
    the robot's nodes stopped, the same with the allow-list off (the probe does see an impostor that gets in)."""
    from coman_bringup.demo import _pose_xyz
    from coman_bringup.impostor import OFFSET_RAD
    from coman_description import LIMBS

    rec, desc = run.rec, run.rec.desc
    run.hold_for(0.3)
    ref_before = _pose_xyz(run.latest_ref("r_wrist"))
    at = rec.counts()
    on = _impostor(run, link, probe, seconds, env_other, "impostor")
    window = rec.since(at)
    impostor_q = desc.home + OFFSET_RAD
    closest, drift = np.inf, 0.0
    for limb in LIMBS:
        idx = desc.limb_index(limb)
        cmd = window.array(f"limb_{limb}")[:, 1:1 + len(idx)]
        closest = min(closest, float(np.abs(cmd - impostor_q[idx]).max(axis=1).min()))
        drift = max(drift, float(np.abs(cmd - cmd[0]).max()))
    on.update({"limb_setpoint_drift_rad": drift, "limb_setpoints_closest_to_impostor_rad": closest,
               "r_wrist_reference_moved_mm": 1e3 * float(np.linalg.norm(_pose_xyz(run.latest_ref("r_wrist"))
                                                                      - ref_before)),
               "all_alive": all(run.graph.status().values())})
    run.graph.stop_all()
    remove_allow_list(link)
    off = _impostor(run, link, probe, min(seconds, 4.0), env_other, "impostor_control")
    return {"allow_list_on": on, "allow_list_off_control": off}


def static_peers(link) -> dict[str, str]:
    """ROS_STATIC_PEERS of each host of the offboard run (discovery is unicast: LOCALHOST plus these): the robot
    and the IK name each other only; the third host names both (the worst case: it knows their addresses)."""
    a = link.address
    return {"robot": a["ik"], "ik": a["robot"], "other": f"{a['robot']};{a['ik']}"}


def apply_allow_list(link) -> None:
    """The network allow-list of the offboard run: the robot exchanges packets with the IK's host only, and the
    IK's host with the robot only (netns.Link.allow_only); the third host stays on the whole link."""
    link.allow_only("robot", "ik")
    link.allow_only("ik", "robot")


def remove_allow_list(link) -> None:
    link.allow_all("robot")
    link.allow_all("ik")


def offboard_child(spec: dict) -> int:
    """In the robot's namespace: the robot and a probe here, the IK on its host; the cuts; the allow-list."""
    from coman_bringup.env import apply_to_this_process, graph_env
    from coman_bringup.netns import Link
    from coman_bringup.processes import Graph, NodeProcess, node_argv
    from coman_bringup.recorder import Recorder

    run_dir, domain = Path(spec["run_dir"]), int(spec["domain"])
    link = Link(spec["hosts"], tag=spec["tag"], build=False)
    profile = spec["profile"]
    apply_to_this_process(domain, run_dir / "ros_logs", profile=profile)
    result: dict = {"cuts": [], "profile": profile}
    stop = {"flag": False}
    with Graph(domain, run_dir, profile=profile) as graph:
        rec = Recorder(domain)
        probe = Probe(domain)
        run = FaultRun(graph, rec, run_dir, stop)
        try:
            start_graph(graph, rec, ik=False)
            peers = static_peers(link)
            env_ik = graph_env(domain, run_dir / "ros_logs", profile=profile,
                               base={**graph.env, "ROS_STATIC_PEERS": peers["ik"]})
            argv = link.exec_prefix("ik") + node_argv("wbc_node", ("wbc.yaml",), IK_PARAMS, name="wbc")
            graph.nodes["wbc"] = NodeProcess("wbc", argv, env_ik, run_dir / "logs" / "wbc.log").start()
            run.wait_ik_running()
            run.event("IK on its own host, over the link")
            for k, cut in enumerate(spec["cuts"]):
                result["cuts"].append(link_cut(run, link, float(cut), k, spec.get("cut_robot_time", True)))
            if spec.get("allow_list", True):
                env_other = graph_env(domain, run_dir / "ros_logs", profile=profile, base={
                    **graph.env, "ROS_STATIC_PEERS": peers["other"]})
                result["allow_list"] = allow_list_check(run, link, probe, env_other)
        except DemoError as exc:
            result["error"] = str(exc)
            print(f"coman fault-test (offboard): {exc}", flush=True)
        finally:
            graph.stop_all()
            probe.close()
            rec.close()
    Path(spec["result"]).write_text(json.dumps(result, indent=1, default=float))
    return 0 if "error" not in result else 1


def run_offboard(run_dir: Path, domain: int, cuts, allow_list: bool = True, cut_robot_time: bool = True,
                 profile: str = "fastdds_offboard.xml", out=print) -> dict:
    """Build the link (netns), run `offboard_child` in the robot's namespace, delete the link."""
    from coman_bringup.env import graph_env
    from coman_bringup.netns import Link, unavailable

    reason = unavailable()
    if reason:
        out(f"coman fault-test: offboard IK and allow-list SKIPPED: {reason}")
        return {"skipped": reason}
    with Link() as link:
        apply_allow_list(link)
        out(f"coman fault-test: offboard: robot {link.address['robot']}, IK {link.address['ik']}, other host "
            f"{link.address['other']} on one switch (namespaces {', '.join(link.namespace.values())}, {link.switch})")
        result_path = run_dir / "offboard_result.json"
        spec = {"run_dir": str(run_dir), "domain": domain, "hosts": list(link.hosts), "tag": link.tag,
                "cuts": list(cuts), "allow_list": allow_list, "cut_robot_time": cut_robot_time, "profile": profile,
                "result": str(result_path)}
        env = graph_env(domain, run_dir / "ros_logs", profile=profile,
                        base={**os.environ, "ROS_STATIC_PEERS": static_peers(link)["robot"]})
        argv = link.exec_prefix("robot") + [sys.executable, "-m", "coman_bringup.fault_test", "--offboard-child",
                                            json.dumps(spec)]
        subprocess.run(argv, env=env, timeout=600 + 30 * sum(cuts))
        if not result_path.exists():
            return {"error": "the offboard run wrote no result; see its logs"}
        result = json.loads(result_path.read_text())
    result["addresses"] = dict(link.address)
    return result


# ---------------------------------------------------------------------------------------------- the run
def _graph_part(name: str, domain: int, run_dir: Path, stop: dict, body, ik: bool = True,
                limb_processes: bool = False, standby: bool = False, mode: str = "lockstep",
                record_limbs: bool = True) -> dict:
    """One scenario in a fresh graph (its own domain and log folder); its recorded series kept for the plots."""
    from coman_bringup.env import apply_to_this_process
    from coman_bringup.processes import Graph
    from coman_bringup.recorder import Recorder
    from coman_bringup.report import stand_summary

    part_dir = run_dir / name
    apply_to_this_process(domain, part_dir / "ros_logs")
    wall = time.monotonic()
    with Graph(domain, part_dir) as graph:
        rec = Recorder(domain, limb_commands=record_limbs)
        run = FaultRun(graph, rec, part_dir, stop)
        try:
            start_graph(graph, rec, ik=ik, limb_processes=limb_processes, standby=standby, mode=mode)
            run.wall_start = time.monotonic()
            result = body(run)
        except DemoError as exc:
            result = {"error": str(exc)}
            print(f"coman fault-test ({name}): {exc}", flush=True)
        finally:
            graph.stop_all()
            rec.close()
    if not name.startswith("bridge"):  # (two robot sessions there: it summarises its new one itself)
        result["run"] = stand_summary(rec, time.monotonic() - wall)
    result["events"] = [[round(t, 3), label] for t, label in run.events]
    result["_rec"], result["_marks"] = rec, dict(run.marks)
    return result


def _fmt(v, spec=".3g") -> str:
    return "-" if v is None or (isinstance(v, float) and np.isnan(v)) else format(v, spec)


def table(results: dict, limits: Limits) -> list[str]:
    """(figure, value, limit, ok) rows of the measured faults."""
    rows = []

    def row(what, value, limit=None, ok=None, spec=".3g"):
        verdict = "" if ok is None else ("ok" if ok else "FAIL")
        rows.append(f"  {what:58s} {_fmt(value, spec):>12s}  {limit or '':>12s}  {verdict}")

    ik = results.get("ik")
    if ik and ik.get("cycles"):
        c = ik["cycles"]
        col = {k: np.array([r.get(k, np.nan) for r in c], dtype=float) for k in c[0]}
        rows.append(f"IK kill -9 / restart during teleop motion: {len(c)} cycles")
        row("falls", int(ik["run"]["fell"]), "0", not ik["run"]["fell"])
        row("largest pelvis drop across a restart [mm]", np.nanmax(col["pelvis_drop_mm"]),
            f"< {limits.pelvis_drop_mm:g}", np.nanmax(col["pelvis_drop_mm"]) < limits.pelvis_drop_mm)
        row("largest jump of q_d across a restart [rad]", np.nanmax(col["restart_jump_rad"]),
            f"< {limits.restart_jump_rad:g}", np.nanmax(col["restart_jump_rad"]) < limits.restart_jump_rad)
        s = col["ik_startup_s"]
        row("process start -> first q_d received, median [s]", np.median(s), f"<= {limits.ik_startup_s:g}",
            np.median(s) <= limits.ik_startup_s)
        row("  ... max [s]", s.max(), f"<= {limits.ik_startup_s:g}", s.max() <= limits.ik_startup_s)
        for k, label in (("start_to_node_s", "  ... of which: start -> node constructed, median [s]"),
                         ("node_to_seeded_s", "  ... node -> seeded from the limbs, median [s]"),
                         ("seeded_to_first_solution_s", "  ... seeded -> first q_d received, median [s]")):
            if k in col:
                row(label, np.nanmedian(col[k]))
        for k, v in (ik.get("imports") or {}).items():
            row(f"  (fresh interpreter: {k})", v)
        row("robot time without IK per cycle, median [s]", np.median(col["ik_down_s"]))
        row("r_wrist IK task error 0.5-1 s after resume, max [mm]", np.nanmax(col["r_wrist_task_error_mm"]))
        row("right arm |q_d - q| 0.5-1 s after resume, max [mrad]", np.nanmax(col["r_arm_tracking_mrad"]))
    elif ik:
        rows.append(f"IK restarts: {ik.get('error', 'no cycle completed')}")
    _failover_rows(rows, row, results.get("failover"), limits)
    for key, setting in (("limb", "the robot alone"), ("limb_with_ik", "the IK running")):
        _limb_rows(rows, row, results.get(key), setting, limits)
    bridge = results.get("bridge")
    if bridge and "all_alive" in bridge:
        rows.append("bridge kill -9, a new bridge from t = 0")
        row("impedance nodes and IK alive throughout", int(bridge["all_alive"]), "1", bridge["all_alive"])
        row("nodes that logged the silence / the restart", min(sum(v > 0 for v in bridge[k].values())
                                                            for k in ("silence_logged", "restart_logged")),
            f"{len(bridge['restart_logged'])}",
            all(v > 0 for k in ("silence_logged", "restart_logged") for v in bridge[k].values()))
        row(f"limbs' commands until the IK's first q_d ({bridge['commands_before_first_solution']}) vs the new "
            "posture [rad]", bridge["first_command_vs_measured_rad"], "< 1e-06",
            bridge["commands_before_first_solution"] > 0 and bridge["first_command_vs_measured_rad"] < 1e-6)
        row("  (the old setpoints vs the new posture [rad])", bridge["old_setpoints_vs_new_posture_rad"])
        row("IK's first new q_d vs the new posture the limbs hold [rad]", bridge["ik_first_solution_jump_rad"],
            f"< {limits.restart_jump_rad:g}", bridge["ik_first_solution_jump_rad"] < limits.restart_jump_rad)
        row("falls in the new session", int(bridge["fell"]), "0", not bridge["fell"])
        row("pelvis drop in the new session [mm]", bridge["pelvis_drop_mm"], f"< {limits.pelvis_drop_mm:g}",
            bridge["pelvis_drop_mm"] < limits.pelvis_drop_mm)
        row("largest torque step per 1 ms step, new session [N m]", bridge["max_torque_step_Nm"])
        row("  (the same over the first start [N m])", bridge["first_start_max_torque_step_Nm"])
    elif bridge:
        rows.append(f"bridge restart: {bridge.get('error')}")
    off = results.get("offboard")
    if off and "skipped" in off:
        rows.append(f"offboard IK / allow-list: SKIPPED ({off['skipped']})")
    elif off:
        rows.append(f"offboard IK over a veth link (unicast discovery, {off.get('profile')}), link cut")
        for c in off.get("cuts", []):
            tag = f"cut {c['cut_wall_s']:.1f} s wall, {c['cut_robot_time_s']:.1f} s robot"
            row(f"{tag}: q_d received while down", c["solutions_received_during_cut"], "0",
                c["solutions_received_during_cut"] == 0)
            row(f"{tag}: robot time without any q_d [s]", c["robot_time_without_ik_s"])
            row(f"{tag}: link up -> first new q_d [s, wall]", c["resume_after_link_up_s"],
                f"<= {limits.link_resume_s:g}", c["resume_after_link_up_s"] <= limits.link_resume_s)
            row(f"{tag}: pelvis drop [mm]", c["pelvis_drop_mm"], f"< {limits.pelvis_drop_mm:g}",
                c["pelvis_drop_mm"] < limits.pelvis_drop_mm)
            row(f"{tag}: q_d step at resume, wrist moving [rad]", c["resume_jump_rad"])
            row(f"{tag}: r_wrist task error 0.5-1 s after [mm]", c["r_wrist_task_error_mm"])
        al = off.get("allow_list")
        if al:
            on, control = al["allow_list_on"], al["allow_list_off_control"]
            rows.append("allow-list: a third host publishing /cartesian/solution and a wrist reference")
            received = on["probe_received_solutions"] + on["probe_received_references"]
            row("impostor messages received in the robot's namespace", received, "0", received == 0)
            row("impostor discovered by the robot's probe", int(on["impostor_seen_by_probe"]), "0",
                not on["impostor_seen_by_probe"])
            row("impostor's matched subscribers", on["impostor_matched_subscribers"], "0",
                on["impostor_matched_subscribers"] == 0)
            row("limbs' setpoints: drift over the window [rad]", on["limb_setpoint_drift_rad"])
            row("  control, allow-list off: impostor messages received", control["probe_received_solutions"]
                + control["probe_received_references"], "> 0",
                control["probe_received_solutions"] + control["probe_received_references"] > 0)
        if off.get("error"):
            rows.append(f"offboard: {off['error']}")
    return rows


def _failover_rows(rows, row, failover, limits: Limits) -> None:
    if not failover or not failover.get("cycles"):
        if failover:
            rows.append(f"IK failover: {failover.get('error', 'no cycle completed')}")
        return
    c = failover["cycles"]
    col = {k: np.array([r[k] for r in c], dtype=float) for k in c[0] if not isinstance(c[0][k], str)}
    rows.append(f"IK failover (kill -9 of the active IK, the standby takes over) during teleop motion: {len(c)} cycles")
    row("falls", int(failover["run"]["fell"]), "0", not failover["run"]["fell"])
    row("killed IK's last q_d -> standby's first, max [ms, robot time]", 1e3 * col["gap_s"].max(),
        f"<= {1e3 * limits.failover_gap_s:g}", col["gap_s"].max() <= limits.failover_gap_s)
    row("  ... median [ms, robot time]", 1e3 * np.median(col["gap_s"]))
    for key, label in (("silent_at_kill_wall_s", "of which the killed IK's silence at the kill"),
                       ("takeover_wall_s", "and the kill -> the standby's first solution")):
        row(f"  ({label}, median / max [ms, wall])",
            f"{1e3 * np.median(col[key]):.3g} / {1e3 * col[key].max():.3g}", spec="s")
    row("jump of q_d across the switch (vs the killed IK's q_d extrapolated), max [rad]", np.nanmax(col["jump_rad"]),
        f"< {limits.failover_jump_rad:g}", np.nanmax(col["jump_rad"]) < limits.failover_jump_rad)
    row("  ... median [rad]", np.nanmedian(col["jump_rad"]))
    row("  (q_d's plain change across the switch: the motion over the gap and the jump, max [rad])",
        col["change_rad"].max())
    row("  (a tick's step of q_d before the kill, max [rad])", col["tick_step_before_rad"].max())
    change = np.abs(col["r_wrist_error_after_mm"] - col["r_wrist_error_before_mm"])
    row("r_wrist task error after the switch vs before, max change [mm]", np.nanmax(change),
        f"<= {limits.failover_error_mm:g}", np.nanmax(change) <= limits.failover_error_mm)
    row("kill -> new standby ready, max [s, wall]", col["standby_ready_s"].max(), f"<= {limits.standby_ready_s:g}",
        col["standby_ready_s"].max() <= limits.standby_ready_s)
    row("largest pelvis drop across a failover [mm]", np.nanmax(col["pelvis_drop_mm"]),
        f"< {limits.pelvis_drop_mm:g}", np.nanmax(col["pelvis_drop_mm"]) < limits.pelvis_drop_mm)
    for key, value in (failover.get("standby_cpu") or {}).items():
        row(f"CPU of the {key.split('_')[0]} IK while waiting [% of a core]", value)


def _limb_rows(rows, row, limb, setting: str, limits: Limits) -> None:
    if limb and "damping_delay_s" in limb:
        rows.append(f"{limb['limb']} impedance node kill -9 and restart, {setting}")
        row("watchdog: last command -> first damped step [ms, robot time]", 1e3 * limb["damping_delay_s"],
            f"{1e3 * limits.damping_delay_s:g} (+- 0.5 step)",
            abs(limb["damping_delay_s"] - limits.damping_delay_s) < 0.0005)
        row("falls", int(limb["run"]["fell"]), "0", not limb["run"]["fell"])
        row("pelvis drop over the run [mm]", limb["run"]["pelvis_height_drop_mm"], f"< {limits.pelvis_drop_mm:g}",
            limb["run"]["pelvis_height_drop_mm"] < limits.pelvis_drop_mm)
        row(f"largest torque step of the arm after the restart [N m] (at {limb['restart_torque_step_at_s']:.3f} s, "
            f"{limb['restart_torque_step_joint']})", limb["restart_torque_step_Nm"],
            f"(g: {limb['limb_gravity_torque_Nm']:.2f})",
            limb["restart_torque_step_Nm"] < 0.1 * limb["limb_gravity_torque_Nm"])
    elif limb:
        rows.append(f"limb failure, {setting}: {limb.get('error')}")


def plot_faults(results: dict, run_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    ik = results.get("ik")
    if ik and ik.get("cycles"):
        c = ik["cycles"]
        n = [r["cycle"] for r in c]
        fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
        axes[0].bar(n, [r["ik_startup_s"] for r in c], label="start -> first q_d")
        if "start_to_node_s" in c[0]:
            axes[0].plot(n, [r.get("start_to_node_s", np.nan) for r in c], "k.", label="start -> node constructed")
        axes[0].axhline(Limits.ik_startup_s, color="r", lw=0.8)
        axes[0].set_ylabel("IK start-up [s wall]")
        axes[0].legend(fontsize=8)
        axes[1].semilogy(n, [r["restart_jump_rad"] for r in c], "o")
        axes[1].axhline(Limits.restart_jump_rad, color="r", lw=0.8)
        axes[1].set_ylabel("q_d jump [rad]")
        axes[2].plot(n, [r["pelvis_drop_mm"] for r in c], "o")
        axes[2].set_ylabel("pelvis drop [mm]")
        axes[2].set_xlabel("restart cycle")
        fig.suptitle("IK kill -9 / restart cycles")
        fig.tight_layout()
        paths.append(run_dir / "ik_restarts.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
        rec = ik["_rec"]
        odom = rec.array("odom")
        if len(odom) > 1:
            fig, ax = plt.subplots(figsize=(10, 3.5))
            ax.plot(odom[:, 0], 1e3 * (odom[:, 3] - odom[0, 3]), lw=0.8)
            for name, t in ik["_marks"].items():
                if name.startswith("kill_") or name.startswith("restart_"):
                    ax.axvline(t, color="r" if name.startswith("kill") else "g", lw=0.5)
            ax.set_xlabel("robot time [s]")
            ax.set_ylabel("pelvis height change [mm]")
            ax.set_title("pelvis height over the IK restarts (red: kill -9, green: restart)")
            fig.tight_layout()
            paths.append(run_dir / "ik_restarts_pelvis.png")
            fig.savefig(paths[-1], dpi=110)
            plt.close(fig)
    failover = results.get("failover")
    if failover and failover.get("cycles"):
        c = failover["cycles"]
        n = [r["cycle"] for r in c]
        fig, axes = plt.subplots(4, 1, figsize=(9, 8.5), sharex=True)
        axes[0].plot(n, [1e3 * r["gap_s"] for r in c], "o")
        axes[0].axhline(1e3 * Limits.failover_gap_s, color="r", lw=0.8)
        axes[0].set_ylabel("last -> first q_d\n[ms robot]")
        axes[1].semilogy(n, [r["jump_rad"] for r in c], "o", label="jump (vs the killed IK's, extrapolated)")
        axes[1].semilogy(n, [r["change_rad"] for r in c], "x", label="plain change across the switch")
        axes[1].semilogy(n, [r["tick_step_before_rad"] for r in c], "k.", label="a tick's step before")
        axes[1].axhline(Limits.failover_jump_rad, color="r", lw=0.8)
        axes[1].set_ylabel("q_d jump [rad]")
        axes[1].legend(fontsize=8)
        axes[2].plot(n, [r["r_wrist_error_before_mm"] for r in c], "o", label="before the kill")
        axes[2].plot(n, [r["r_wrist_error_after_mm"] for r in c], "x", label="after the switch")
        axes[2].set_ylabel("r_wrist task\nerror [mm]")
        axes[2].legend(fontsize=8)
        axes[3].plot(n, [r["standby_ready_s"] for r in c], "o")
        axes[3].axhline(Limits.standby_ready_s, color="r", lw=0.8)
        axes[3].set_ylabel("new standby\nready [s wall]")
        axes[3].set_xlabel("failover cycle")
        fig.suptitle("IK failover: kill -9 of the active IK, the standby takes over")
        fig.tight_layout()
        paths.append(run_dir / "ik_failovers.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    parser.add_argument("--faults", default=",".join(FAULTS), help=f"comma-separated subset of {','.join(FAULTS)}")
    parser.add_argument("--cycles", type=int, default=20, help="IK kill/restart cycles")
    parser.add_argument("--failover-cycles", type=int, default=50, help="kill -9 cycles of the active IK of the "
                        "pair (failover: the standby takes over)")
    parser.add_argument("--failover-mode", choices=("lockstep", "paced"), default="lockstep",
                        help="the bridge's mode in the failover part")
    parser.add_argument("--dead", type=float, default=IkCycle.dead_s, help="the IK stays dead this long [s robot]")
    parser.add_argument("--cuts", default="2,10", help="link cuts of the offboard IK, comma-separated: each lasts "
                        "this long in wall time and in robot time, whichever ends later [s]")
    parser.add_argument("--cuts-wall-only", action="store_true", help="the cuts in wall time only (faster when "
                        "the lockstep robot runs slower than real time)")
    parser.add_argument("--offboard-profile", default="fastdds_offboard.xml",
                        help="Fast DDS profile (config/) of the offboard part: fastdds_offboard.xml (15 s lease) or "
                        "fastdds_localhost.xml (5 s)")
    parser.add_argument("--domain", type=int, default=None,
                        help="first ROS_DOMAIN_ID D; the parts take D..D+5 (default: random)")
    parser.add_argument("--out", default=None, help="where run folders go (default ./out)")
    return parser


def run_fault_test(args) -> int:
    from coman_bringup.env import graph_env
    from coman_bringup.graph_start import new_run_dir, stop_on_signals

    faults = [f.strip() for f in args.faults.split(",") if f.strip()]
    unknown = [f for f in faults if f not in FAULTS]
    if unknown:
        raise SystemExit(f"coman fault-test: unknown fault(s) {', '.join(unknown)} (of {', '.join(FAULTS)})")
    domain = args.domain if args.domain is not None else random.randint(30, 90)
    run_dir = new_run_dir(args.out, "faults")
    stop = stop_on_signals()
    cfg = IkCycle(dead_s=float(args.dead))
    print(f"coman fault-test: {', '.join(faults)}; domains {domain}..{domain + 5}; output {run_dir}",
          flush=True)
    results: dict = {}
    wall = time.monotonic()
    faults = [f for f in FAULTS if f in faults]

    def wanted(fault: str) -> bool:  # after Ctrl-C / SIGTERM the parts not started yet are left out
        return fault in faults and not stop["flag"]

    if wanted("ik"):
        results["ik"] = _graph_part("ik", domain, run_dir, stop, lambda run: run_ik_restarts(run, args.cycles, cfg))
        results["ik"]["imports"] = import_times(graph_env(domain, run_dir / "ros_logs"))
    if wanted("failover"):
        results["failover"] = _graph_part("failover", domain + 5, run_dir, stop, lambda run: run_failovers(
            run, args.failover_cycles, FailoverCycle()), standby=True, mode=args.failover_mode,
            record_limbs=False)  # (none of its figures needs the limbs' commands)
    if wanted("limb"):
        # a limb killed alone: each limb in a process of its own
        results["limb"] = _graph_part("limb", domain + 1, run_dir, stop, run_limb_failure, ik=False,
                                      limb_processes=True)
        results["limb_with_ik"] = _graph_part("limb_with_ik", domain + 2, run_dir, stop, run_limb_failure,
                                              limb_processes=True)
    if wanted("bridge"):
        results["bridge"] = _graph_part("bridge", domain + 3, run_dir, stop, run_bridge_restart)
    if wanted("offboard"):
        cuts = [float(c) for c in args.cuts.split(",") if c.strip()]
        results["offboard"] = run_offboard(run_dir / "offboard", domain + 4, cuts, profile=args.offboard_profile,
                                           cut_robot_time=not args.cuts_wall_only)
    plots = plot_faults(results, run_dir)
    rows = table(results, Limits())
    summary = {k: {kk: vv for kk, vv in v.items() if not kk.startswith("_")} for k, v in results.items()}
    summary["wall_time_s"] = round(time.monotonic() - wall, 1)
    summary["table"] = rows
    (run_dir / "fault_summary.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    print("coman fault-test: results")
    print("\n".join(rows))
    print(f"  summary: {run_dir / 'fault_summary.json'}; plots: {', '.join(p.name for p in plots)}")
    # a target missed, or a part that failed or measured nothing (not a row that merely names a task error)
    failed = ([r for r in rows if r.rstrip().endswith(("FAIL", "no cycle completed"))]
              + [k for k, v in results.items() if isinstance(v, dict) and v.get("error")])
    return 1 if failed else 0


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--offboard-child"]:
        return offboard_child(json.loads(argv[1]))
    parser = add_arguments(argparse.ArgumentParser(prog="python -m coman_bringup.fault_test", description=__doc__,
                                                   formatter_class=argparse.RawDescriptionHelpFormatter))
    return run_fault_test(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())

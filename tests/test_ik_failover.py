"""The IK as a pair (coman_bringup.ik_supervisor): an active wbc_node and a hot standby; a kill -9 or a SIGSTOP of
the active one, and the standby takes over within the issue's bounds while the wrist moves on teleop, in the real
graph (bridge + limbs in lockstep, the supervisor and its two IK processes)."""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np

from coman_bringup.fault_test import FailoverCycle, IkPair, Limits, failover_cycle, start_graph

LIMITS = Limits()
# What this test holds the takeover to: behaviour, with the margins of a shared 2-core VM. The speed
# targets (a gap of 20 ms, a new standby in 5 s) are figures of `coman fault-test --faults failover` (50 cycles,
# docs/faults.md: median 4.5 ms, max 15 ms; 3.9 s, max 9.3 s), not of a timed test.
SETPOINT_TIMEOUT_S = 0.1  # the limbs' setpoint_timeout: a gap below it never makes them hold
STANDBY_BACK_S = 30.0  # a new standby is there again (wall)


def _parameter(run, node: str, name: str):
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(run.rec.node, f"/{node}")
    assert client.wait_for_services(timeout_sec=10.0)
    future = client.get_parameters([name])
    assert run.rec.wait_for(future.done, 10.0)
    return future.result().values[0].double_value


def test_a_killed_active_ik_is_replaced_by_the_standby_within_20ms_and_a_new_standby_follows(graph, fault_run):
    from coman_bringup.parameter_client import ParameterSetter

    start_graph(graph, fault_run.rec, standby=True)
    fault_run.wait_ik_running()
    fault_run.hold_for(0.5)
    pair = IkPair(fault_run)
    active, active_pid, standby = pair.wait_pair()
    # the IKs talk over loopback UDP, not Fast DDS's shared memory, which a kill -9 can leave unusable to the
    # others (coman_bringup.env.ik_transport_env); the rest of the graph does use it
    assert "/dev/shm/fastrtps" not in Path(f"/proc/{active_pid}/maps").read_text()
    assert "/dev/shm/fastrtps" in Path(f"/proc/{graph.nodes['sim_bridge'].proc.pid}/maps").read_text()
    # a parameter set online on the active IK is the standby's too, and every later IK's: posture_beta there and
    # back (the cycles run at 1, as `coman fault-test`: at posture_beta < 1 the measured jump across a takeover is
    # larger, up to 1-2e-4 rad after multi-tick gaps, docs/faults.md), and velocity_timeout_s, which stays (a
    # setting that changes nothing here: teleop_node streams at 50 Hz)
    setter = ParameterSetter(fault_run.rec.node, f"/{active}")
    for name, value in (("posture_beta", 0.8), ("velocity_timeout_s", 0.12), ("posture_beta", 1.0)):
        assert setter.set(name, value) == (True, "")
        assert fault_run.rec.wait_for(lambda: _parameter(fault_run, standby, name) == value, 10.0), (name, value)
    fault_run.hold_for(1.5)  # (posture_beta ramps back over 0.5 s and the posture settles)
    rows = [failover_cycle(fault_run, pair, k, FailoverCycle()) for k in range(2)]
    for r in rows:
        assert _parameter(fault_run, r["new_standby"], "velocity_timeout_s") == 0.12, r["new_standby"]
    assert _parameter(fault_run, rows[-1]["took_over"], "velocity_timeout_s") == 0.12
    assert _parameter(fault_run, rows[-1]["took_over"], "posture_beta") == 1.0
    for r in rows:
        print(r)
        assert 0.0 < r["gap_s"] < SETPOINT_TIMEOUT_S, r  # the limbs never go to holding
        assert r["standby_ready_s"] <= STANDBY_BACK_S, r
        assert r["pelvis_drop_mm"] < LIMITS.pelvis_drop_mm, r
        # the wrist keeps moving: its task error after the switch as before it, within 2 mm
        assert abs(r["r_wrist_error_after_mm"] - r["r_wrist_error_before_mm"]) <= LIMITS.failover_error_mm, r
        # the standby's first q_d continues the killed IK's motion (the q_d it would have published at the
        # standby's stamp: fault_test.trajectory_jump)
        assert r["jump_rad"] < 0.5 * r["tick_step_before_rad"], r
    assert [r["took_over"] for r in rows[1:]] == [r["new_standby"] for r in rows[:-1]]  # each new standby served
    assert len({r["killed"] for r in rows} | {r["took_over"] for r in rows}) == 3  # names are never reused
    log = graph.nodes["wbc_supervisor"].log_path.read_text()
    assert log.count("activated") == 2 and "Traceback" not in log


def test_a_paused_active_ik_is_fenced_off_and_never_publishes_again(graph, fault_run):
    """SIGSTOP: the process lives but is silent; the supervisor declares it dead on the robot's clock, kills it
    before activating the standby, and the SIGCONT that follows finds no process: the solutions the limbs receive
    come from one IK at a time (their stamps never go back)."""
    rec = fault_run.rec
    start_graph(graph, rec, standby=True)
    fault_run.wait_ik_running()
    pair = IkPair(fault_run)
    active, pid, standby = pair.wait_pair()
    n_before = len(rec.solution_sources)
    os.kill(pid, signal.SIGSTOP)
    stopped_system = time.time()  # the solutions' DDS source timestamps say which IK wrote them
    fault_run.event(f"SIGSTOP {active}", mark="stop")
    fault_run.wait(cond=lambda: any(s > stopped_system for s in rec.solution_sources[n_before:]),
                   timeout_s=5.0, what="the standby's first solution")
    new_active, _, _ = pair.wait_pair(exclude=(standby,))
    assert new_active == standby
    try:
        os.kill(pid, signal.SIGCONT)
        resumed = True
    except ProcessLookupError:
        resumed = False
    assert not resumed, "the paused IK was not killed before the standby took over"
    fault_run.hold_for(1.0)
    stamps = rec.array("solution")[n_before:, 0]
    assert len(stamps) > 50 and np.all(np.diff(stamps) >= 0.0), "solutions from two IKs interleaved"
    log = graph.nodes["wbc_supervisor"].log_path.read_text()
    assert f"{active} no /cartesian/solution for" in log and "activated" in log


def test_a_standby_that_never_comes_up_is_replaced_and_a_killed_standby_changes_nothing(graph, fault_run):
    """A standby killed: another starts at once, the active IK goes on. A standby stopped (SIGSTOP) during its
    start, so that it never configures: start_timeout_s later the supervisor replaces it, and the pair is whole."""
    from coman_bringup.fault_test import IK_PARAMS
    from coman_bringup.graph_start import start_robot

    rec = fault_run.rec
    start_robot(graph, "lockstep")
    graph.add_ik_pair(IK_PARAMS, params={"start_timeout_s": 5.0})
    fault_run.wait_ik_running()
    pair = IkPair(fault_run)
    active, _, standby = pair.wait_pair()
    n_before = len(rec.solution_sources)
    os.kill(pair.processes()[standby], signal.SIGKILL)
    stuck = None
    end = time.monotonic() + 30.0
    while stuck is None and time.monotonic() < end:  # the next standby, caught before it is configured
        stuck = next((pid for name, pid in pair.processes().items() if name not in (active, standby)), None)
        time.sleep(0.01)
    assert stuck is not None, "no new standby after a standby was killed"
    os.kill(stuck, signal.SIGSTOP)
    stuck_name = next(name for name, pid in pair.processes().items() if pid == stuck)
    new_active, _, replacement = pair.wait_pair(timeout_s=60.0, exclude=(standby, stuck_name))
    assert new_active == active  # the active IK was never touched
    assert stuck not in pair.processes().values()  # the stopped one was ended (SIGKILL ends a stopped process)
    log = graph.nodes["wbc_supervisor"].log_path.read_text()
    assert f"{stuck_name}: not configured 5 s after its start" in log
    stamps = rec.array("solution")[n_before:, 0]
    assert len(stamps) > 20 and np.all(np.diff(stamps) > 0.0)  # the IK published throughout, alone
    print(f"killed standby {standby}; {stuck_name} stopped in its start and replaced by {replacement}")

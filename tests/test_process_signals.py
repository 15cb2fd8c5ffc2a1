"""The graph as `ros2 launch coman_bringup coman.launch.py` starts it, stopped as a terminal stops it.

A Ctrl-C in the terminal of `ros2 launch` sends SIGINT to the whole process group at once (launch and every
node); launch then escalates to SIGTERM after 5 s. CI has no launch (not on PyPI), so the test starts the
launch file's processes itself, with the same command lines (executables, remaps, parameter files) in one
process group, checks the node names in the graph, and sends the group the signal.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from coman_bringup.env import graph_env
from coman_bringup.processes import node_argv
from coman_description import LIMBS

STOP_WITHIN_S = 2.0
BAD_OUTPUT = ("Traceback", "Aborted", "terminate called", "leaked", "Fatal Python error", "[FATAL]")


def launch_command_lines(limb_processes: bool) -> dict[str, list[str]]:
    """What coman.launch.py starts (its Node actions: package executables, names, namespaces, parameters,
    arguments), with its argument limb_processes."""
    lines = {"sim_bridge": node_argv("sim_bridge_node", ["sim_bridge.yaml"], {"mode": "paced"}, name="sim_bridge")}
    if limb_processes:
        for limb in LIMBS:
            lines[limb] = node_argv("impedance_node", ["impedance.yaml"], {"limb": limb}, name=limb,
                                    namespace="/impedance")
    else:
        lines["limbs"] = node_argv("impedance_limbs", ["impedance.yaml"], namespace="/impedance", args=LIMBS)
    lines["wbc"] = node_argv("wbc_node", ["wbc.yaml"], name="wbc")
    return lines


@pytest.fixture
def process_group(domain_id, tmp_path, request):
    env = graph_env(domain_id, tmp_path / "ros_logs")
    procs: dict[str, subprocess.Popen] = {}
    logs = {}
    leader = None
    for name, argv in launch_command_lines(request.param).items():
        logs[name] = open(tmp_path / f"{name}.log", "wb")
        proc = subprocess.Popen(argv, env=env, stdout=logs[name], stderr=subprocess.STDOUT,
                                process_group=0 if leader is None else leader)
        leader = leader or proc.pid
        procs[name] = proc
    yield procs, leader, tmp_path
    for proc in procs.values():
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    for f in logs.values():
        f.close()


def _wait_running(procs, log_dir, timeout_s=90.0):
    """Until the bridge steps and the IK runs (every process then has its loop going)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        bridge = (log_dir / "sim_bridge.log").read_text(errors="replace")
        wbc = (log_dir / "wbc.log").read_text(errors="replace")
        if "stepping starts" in bridge and "running" in wbc:
            return
        dead = [n for n, p in procs.items() if p.poll() is not None]
        assert not dead, f"exited before the graph ran: {dead}"
        time.sleep(0.1)
    raise AssertionError("the graph did not start")


def _node_names(domain_id) -> list[tuple[str, str]]:
    import rclpy

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = rclpy.create_node("names_probe", context=context)
        expected = {("sim_bridge", "/"), ("wbc", "/")} | {(limb, "/impedance") for limb in LIMBS}
        deadline = time.monotonic() + 15.0
        while time.monotonic() < deadline:
            names = node.get_node_names_and_namespaces()
            if expected <= set(names):
                break
            time.sleep(0.1)
        time.sleep(0.5)  # a duplicate would be announced with its twin
        names = [n for n in node.get_node_names_and_namespaces() if n != ("names_probe", "/")]
        node.destroy_node()
        return names
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize("process_group, signum", [(False, signal.SIGINT), (False, signal.SIGTERM),
                                                    (True, signal.SIGINT)],
                         ids=["limbs-in-one-SIGINT", "limbs-in-one-SIGTERM", "limb-processes-SIGINT"],
                         indirect=["process_group"])
def test_the_launch_graph_has_unique_names_and_stops_cleanly_on_a_signal_to_its_group(process_group, domain_id,
                                                                                      signum, request):
    procs, group, log_dir = process_group
    limb_processes = "limb-processes" in request.node.callspec.id
    _wait_running(procs, log_dir)
    if signum == signal.SIGINT:  # the names once per layout is enough
        names = _node_names(domain_id)
        assert len(names) == len(set(names)), f"duplicate node names: {sorted(names)}"
        helper = ("left_arm_sampled" if limb_processes else "limbs_sampled", "/impedance")
        assert ("wbc_sampled", "/") in names and helper in names, sorted(names)
    sent = time.monotonic()
    os.killpg(group, signum)
    for name, proc in procs.items():
        remaining = STOP_WITHIN_S - (time.monotonic() - sent)
        try:
            proc.wait(timeout=max(0.0, remaining))
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGUSR1)  # coman_ros.run: faulthandler prints every thread's stack to its log
            time.sleep(1.0)
            stacks = (log_dir / f"{name}.log").read_text(errors="replace")[-6000:]
            pytest.fail(f"{name} still running {STOP_WITHIN_S} s after {signal.Signals(signum).name}; its log and "
                        f"stacks:\n{stacks}")
    for name, proc in procs.items():
        output = (log_dir / f"{name}.log").read_text(errors="replace")
        assert proc.returncode == 0, f"{name} exited {proc.returncode}:\n{output[-3000:]}"
        bad = [line for line in output.splitlines() if any(b in line for b in BAD_OUTPUT)]
        assert not bad, f"{name}: {bad[:5]}\n{output[-3000:]}"


STUCK_NODE = """
import time
from rclpy.node import Node
from coman_ros.run import run_node

class Stuck(Node):
    def __init__(self):
        super().__init__("stuck_teardown")
        print("ready", flush=True)

    def destroy_node(self):
        time.sleep(30.0)  # as rcl's node finalisation once stayed (coman_ros.run)

run_node(Stuck)
"""


def test_a_teardown_stuck_in_destroy_node_still_ends_the_process_in_time_with_status_0(domain_id, tmp_path):
    """coman_ros.run bounds the DDS part of the teardown: past TEARDOWN_LIMIT_S it says where it was and ends."""
    from coman_ros.run import TEARDOWN_LIMIT_S

    env = graph_env(domain_id, tmp_path / "ros_logs")
    proc = subprocess.Popen([sys.executable, "-c", STUCK_NODE], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        output, _ = proc.communicate(timeout=15.0)
        took = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, output
    assert TEARDOWN_LIMIT_S <= took < STOP_WITHIN_S + 0.5, took
    assert "still in destroy_node of /stuck_teardown" in output, output
    assert not [line for line in output.splitlines() if any(b in line for b in BAD_OUTPUT)], output

"""Every input of the live graph fuzzed with hypothesis (issue 5, part 2), one graph for the whole run.

The graph of `coman demo` (bridge in lockstep, five impedance processes, the IK, teleop) gets a flood of
malformed references, solutions and pushes (coman_bringup.fuzz.FLOOD_TOPICS), then hypothesis-drawn malformed
messages on every subscribed topic and invalid values for every parameter of every node (coman_bringup.fuzz;
`coman fuzz` is the long run). A monitor checks every solution, limb command and applied torque the nodes publish.
"""
from __future__ import annotations

import time

import pytest

from coman_bringup.fuzz import (FLOOD_PUSH_BODY, FLOOD_TOPICS, NODES, WIRE_TOPICS, Fuzzer, FuzzRun, Monitor,
                                command_of, format_table, log_lines, start_graph)
from coman_description import LIMBS
from coman_ros.limb_command import COMMAND_TOPIC

TOPIC_EXAMPLES = 300
PARAMETER_EXAMPLES = 120
FLOOD_SECONDS = 4.0
FLOOD_RATE_HZ = 10000.0
MALFORMED_PER_TOPIC = 20


@pytest.fixture
def fuzz_run(graph):
    start = time.monotonic()
    start_graph(graph)
    monitor, fuzzer = Monitor(graph.domain_id), Fuzzer(graph.domain_id)
    run = FuzzRun(graph, monitor, fuzzer)
    run.started_wall = start
    yield run
    fuzzer.close()
    monitor.close()


def test_malformed_data_on_every_input_crashes_nothing_and_no_bad_value_reaches_a_joint(graph, fuzz_run):
    run, monitor = fuzz_run, fuzz_run.monitor
    assert monitor.wait_for(lambda: monitor.checked.get("/cartesian/solution", 0) > 0, 240.0), "no IK solution"
    assert not run.fuzzer.wait_matched(), "an input topic has no subscriber"

    flood = run.run_flood(FLOOD_SECONDS, FLOOD_RATE_HZ)
    print(f"flood: {flood['rate_hz']} messages per second achieved (asked {FLOOD_RATE_HZ:g} per topic)")
    run.run_topics(TOPIC_EXAMPLES)
    assert run.wait_robot_time(0.3), "the robot's time stopped after the topic fuzz"
    # serialized bytes that are no message, on the inputs the nodes decode themselves (coman_ros.cdr)
    malformed = run.run_malformed_bytes(MALFORMED_PER_TOPIC)
    assert set(malformed) == set(WIRE_TOPICS), malformed
    assert run.wait_robot_time(0.3), "the robot's time stopped after the malformed bytes"
    run.run_parameters(PARAMETER_EXAMPLES)
    assert run.wait_robot_time(1.0), "the robot's time stopped after the parameter fuzz"
    report = run.summarize()
    print(format_table(report))

    assert report["crashed"] == [], report["crashed"]
    assert report["nonfinite"] == 0 and report["limit_violations"] == 0 and report["size_errors"] == 0, \
        report["violation_examples"]
    assert report["accepted_invalid"] == [] and report["parameters_changed"] == []
    assert set(report["sent"]) == set(run.fuzzer.strategies)  # every input topic got malformed messages
    assert sum(report["parameter_sets"].values()) == PARAMETER_EXAMPLES and len(report["parameter_sets"]) == len(NODES)
    for topic in ("/cartesian/solution", COMMAND_TOPIC):
        assert report["checked"].get(topic, 0) > 100, topic
    for limb in LIMBS:  # every limb's commands were checked (they come on one topic)
        assert len(run.monitor.stamps.get(command_of(limb), ())) > 100, limb

    # no stall through the flood: the robot's time advanced, the IK and every limb kept publishing. How much of
    # their rate they keep depends on how loaded the machine is (the IK is not part of the lockstep, a starved
    # limb times out of a step): the rates are printed above and measured by `coman fuzz`, the benchmark of them
    # (docs/guarantees.md: IK 248 -> 233, limbs 1 000 -> 944 per robot second, with the sampled inputs)
    during = flood["during"]
    assert during["robot_s"] > 0.05, f"the robot's time hardly advanced during the flood: {flood}"
    assert during["ik_solutions_per_s"] > 0.0 and during["limb_commands_per_s_min"] > 0.0, flood

    # each rejection is logged, naming the input, and throttled (at most 5 lines per input per 2 s)
    # (which reasons of one input show depends on the throttle's windows: the reasons themselves are checked in
    # tests/test_fuzz_libraries.py and by the bridge test below)
    expected = {"sim_bridge": [f"rejected {COMMAND_TOPIC}",
                               "rejected /sim/external_wrench",
                               f"rejected /sim/external_wrench on '{FLOOD_PUSH_BODY}'"],  # the flood's push
                "right_leg": ["/cartesian/solution rejected", "/imu/data rejected",
                                        "/joint_states rejected", "/ft/r_ankle rejected"],
                "wbc": ["/cartesian/r_wrist/reference", "/cartesian/com/velocity_reference", "from the pelvis",
                        "/joint_states rejected"],
                "teleop": ["/cmd_vel rejected", "/teleop/select"]}
    for process, texts in expected.items():
        for text in texts:
            assert log_lines(graph, process, text) > 0, f"{process} logged no rejection of {text}"
    for topic, processes in WIRE_TOPICS.items():  # each names the topic and says malformed
        for process in processes:
            assert log_lines(graph, process, f"{topic}") > 0 and log_lines(graph, process, "malformed") > 0, \
                f"{process} logged no malformed {topic}"
    wall = time.monotonic() - run.started_wall
    bound = 5 * (wall / 2.0 + 1.0)
    flood_rejections = {"/cartesian/r_wrist/reference": ("wbc", "/cartesian/r_wrist/reference contains NaN"),
                        "/cartesian/solution": ("waist", "/cartesian/solution rejected"),
                        "/sim/external_wrench": ("sim_bridge", "rejected /sim/external_wrench")}
    assert set(flood_rejections) == set(FLOOD_TOPICS)
    for topic in FLOOD_TOPICS:
        process, text = flood_rejections[topic]
        logger = f"impedance.{process}" if process in LIMBS else None  # one node's lines, where a process hosts five
        assert log_lines(graph, process, text, logger) <= bound, f"{process}: {topic} not throttled"


def test_the_bridge_rejects_future_and_stale_commands_and_takes_back_limbs_that_all_went_silent(graph, ros_node):
    """Lockstep with every limb silent used to stop the bridge from spinning: no limb could ever come back."""
    import numpy as np
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import JointState

    from test_sim_bridge_node import STEP_NS, LimbPlayer

    from coman_description import load_description

    desc = load_description()
    player = LimbPlayer(ros_node)
    graph.add_sim_bridge(params={"mode": "lockstep", "lockstep_timeout_s": 0.05})
    player.spin_until(lambda: player.latest_stamp() >= 20 * STEP_NS)
    waist = desc.limb_index("waist")
    for sec, reason in ((1000, "after the simulation's time"), (0, "older than the last command of waist")):
        forged = JointState()  # from the future (another clock), then older than the limb's last command
        forged.header.stamp = Time(sec=sec, nanosec=0)
        forged.name = list(desc.limbs["waist"])
        forged.effort = [1e6] * waist.size  # would be clamped to the effort limit if applied
        deadline = time.monotonic() + 30.0
        while not any(reason in w for w in player.warnings):  # sent again: the limb's answers may displace it
            assert time.monotonic() < deadline, f"no rejection: {reason}"
            player.publishers["waist"].publish(forged)
            player.spin_until(lambda: True)
            player.executor.spin_once(timeout_sec=0.02)

    player.answering = set()
    silent_at = player.latest_stamp()
    player.spin_until(lambda: sum("damping only" in w for w in player.warnings) == len(LIMBS)
                      and player.latest_stamp() >= silent_at + 40 * STEP_NS, timeout=60.0)
    player.answering = set(LIMBS)
    player.spin_until(lambda: sum("is live again" in w for w in player.warnings) == len(LIMBS), timeout=60.0)
    assert graph.nodes["sim_bridge"].alive()
    applied = np.array([effort[waist] for _, _, _, effort in player.running_states()])
    assert (np.abs(applied) < desc.effort_limit[waist]).all()  # the forged torque was never applied

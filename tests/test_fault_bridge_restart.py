"""The bridge (the robot's hardware stand-in) killed and started again from t = 0: the impedance nodes and the IK
notice the silence, wait, and start again from the robot's measured posture (docs/faults.md)."""
from __future__ import annotations

import pytest

from coman_bringup.fault_test import run_bridge_restart, start_graph
from coman_description import LIMBS
from coman_ros.robot_clock import RobotClock


def test_robot_clock_reports_a_silence_once_and_a_restart_only_after_a_silence():
    clock = RobotClock(restart_silence_s=1.0)
    assert clock.observe(5.0, wall_s=100.0) == (False, 0.0)
    assert clock.observe(5.001, wall_s=100.001)[0] is False
    # an older stamp in a running stream (out of order, forged) is not a restart
    assert clock.observe(1.0, wall_s=100.002)[0] is False
    clock.observe(5.002, wall_s=100.003)
    assert not clock.went_silent(100.5)
    assert clock.went_silent(101.2) and not clock.went_silent(101.5)  # once per silence
    restarted, gap = clock.observe(0.0, wall_s=103.0)
    assert restarted and gap == pytest.approx(2.997)
    assert clock.silent is False
    # a silence with the clock going on (a cut link) is no restart
    restarted, gap = clock.observe(0.5, wall_s=110.0)
    assert not restarted and gap == pytest.approx(7.0)


def test_bridge_restart_impedance_nodes_and_ik_wait_and_start_again_from_the_measured_posture(graph, fault_run):
    start_graph(graph, fault_run.rec)
    result = run_bridge_restart(fault_run, down_s=2.0, after_s=0.5)
    assert result["all_alive"], graph.status()
    nodes = {*LIMBS, "wbc"}  # each limb's node (five in one process), the IK
    assert set(result["silence_logged"]) == nodes
    assert all(n > 0 for n in result["silence_logged"].values()), result["silence_logged"]
    assert all(n > 0 for n in result["restart_logged"].values()), result["restart_logged"]
    # the setpoints held before would have been a jump for the new robot (the wrist was 5 cm forward) ...
    assert result["old_setpoints_vs_new_posture_rad"] > 0.02
    # ... the limbs hold what they measure in the new session instead, and the IK seeds from that
    assert result["commands_before_first_solution"] > 0 and result["first_command_vs_measured_rad"] < 1e-6
    assert result["ik_first_solution_jump_rad"] < 1e-3
    assert result["fell"] is False
    assert result["pelvis_drop_mm"] < 10.0

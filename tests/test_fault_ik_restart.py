"""The IK killed (kill -9) and restarted during teleoperated wrist motion, a few cycles (coman fault-test's
scenario at a small size; the full-size figures come from `coman fault-test`, docs/faults.md)."""
from __future__ import annotations

import numpy as np
import pytest

from coman_bringup.fault_test import IkCycle, run_ik_restarts, start_graph
from coman_bringup.report import stand_summary


def test_ik_kill_and_restart_cycles_keep_the_robot_standing_and_resume_without_a_jump(graph, fault_run):
    start_graph(graph, fault_run.rec)
    cycle = IkCycle(dead_s=0.5, resume_s=0.6)
    result = run_ik_restarts(fault_run, 2, cycle)
    rows = result["cycles"]
    assert len(rows) == 2
    summary = stand_summary(fault_run.rec, wall_time_s=1.0)
    assert summary["fell"] is False
    stamps = fault_run.rec.array("solution")[:, 0]
    marks = fault_run.marks
    for k, row in enumerate(rows):
        kill, restart = marks[f"kill_{k}"], marks[f"restart_{k}"]
        assert row["pelvis_drop_mm"] < 10.0
        # the restarted IK seeds from the setpoints the limbs held and ramps its last level in
        assert row["restart_jump_rad"] < 1e-3
        # it really was down: no solution written between the kill and the restart (held at least dead_s)
        assert restart - kill >= cycle.dead_s
        # (by the DDS source timestamps, one clock with the kill's: a solution the killed IK wrote before its kill
        # can carry a stamp past the kill's robot time, which is the recorder's newest state and lags)
        written = np.array(fault_run.rec.solution_sources[:len(stamps)])
        assert not np.any((written > row["killed_epoch"]) & (written < row["restart_epoch"]))
        # the down time runs to the restarted IK's first solution, measured here from the recorded stamps: not
        # its newest one when the fault test's wait returned, and no earlier than the new process was started
        first_new = stamps[stamps > restart].min()
        assert row["ik_down_s"] == pytest.approx(first_new - kill, abs=1e-9), (row["ik_down_s"], first_new - kill)
        assert row["ik_down_s"] > restart - kill
        assert np.isfinite(row["ik_startup_s"]) and row["ik_startup_s"] > 0.0
        assert {"start_to_node_s", "node_to_seeded_s", "seeded_to_first_solution_s"} <= set(row)
        # the restarted IK tracks the operator's twist again
        assert row["r_wrist_task_error_mm"] < 5.0
        assert row["r_arm_tracking_mrad"] < 50.0

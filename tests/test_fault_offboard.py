"""The IK on another host (a network namespace on a veth link, unicast discovery): a 2 s link cut, and the
allow-list against a third host on the same link (docs/faults.md). Needs root and `ip netns`: skipped, with the
reason, where namespaces cannot be made."""
from __future__ import annotations

import os
import shutil

import pytest

from coman_bringup.fault_test import run_offboard
from coman_bringup.netns import unavailable


_RUN: dict = {}  # one offboard run serves the tests of this file


@pytest.fixture
def offboard(domain_id, tmp_path):
    reason = unavailable()
    if reason:
        pytest.skip(f"network namespaces unavailable: {reason}")
    if "result" not in _RUN:
        result = run_offboard(tmp_path, domain_id, cuts=[2.0], cut_robot_time=False)
        if "error" in result:
            for log in sorted((tmp_path / "logs").glob("*.log")):
                print(f"----- {log.name} -----\n{log.read_text()[-3000:]}")
        _RUN["result"] = result
    return _RUN["result"]


def test_link_cut_2s_the_robot_stands_and_the_offboard_ik_resumes(offboard):
    assert "error" not in offboard, offboard.get("error")
    cut = offboard["cuts"][0]
    # the cut was real: nothing came through while the link was down, in wall time and in robot time
    assert cut["solutions_received_during_cut"] == 0
    assert cut["longest_wall_time_without_solution_s"] >= cut["cut_wall_s"] - 0.2
    assert cut["robot_time_without_ik_s"] >= cut["cut_robot_time_s"] - 0.02
    assert cut["pelvis_drop_mm"] < 10.0
    # the IK continues from the q_d the limbs held: no jump; and it resumes (the 1 s figure: coman fault-test)
    assert cut["resume_jump_rad"] < 0.01  # (the operator moves the wrist at 2 cm/s meanwhile)
    assert cut["resume_after_link_up_s"] < 10.0
    assert cut["r_wrist_task_error_mm"] < 5.0


def test_allow_list_a_third_host_reaches_no_robot_node(offboard):
    assert "error" not in offboard, offboard.get("error")
    on, control = offboard["allow_list"]["allow_list_on"], offboard["allow_list"]["allow_list_off_control"]
    assert on["all_alive"]
    assert on["probe_received_solutions"] == 0 and on["probe_received_references"] == 0
    assert not on["impostor_seen_by_probe"]
    assert on["impostor_matched_subscribers"] == 0
    assert on["limb_setpoints_closest_to_impostor_rad"] > 0.2  # no limb ever held the impostor's joints
    assert on["r_wrist_reference_moved_mm"] < 1.0
    # the same probe without the allow-list does receive the impostor: the check above can fail
    assert control["probe_received_solutions"] > 0
    assert control["impostor_seen_by_probe"]


def test_without_namespaces_the_offboard_part_says_it_is_skipped_and_why(monkeypatch, tmp_path, capsys):
    import coman_bringup.netns as netns

    monkeypatch.setattr(netns.shutil, "which", lambda name: None)
    result = run_offboard(tmp_path, 0, cuts=[2.0])
    assert result == {"skipped": "iproute2's `ip` is not installed"}
    assert "SKIPPED: iproute2's `ip` is not installed" in capsys.readouterr().out
    monkeypatch.undo()
    if os.geteuid() != 0 and shutil.which("ip"):
        assert "need root" in netns.unavailable()

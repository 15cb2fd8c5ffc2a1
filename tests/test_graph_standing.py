"""The standing robot in a real ROS 2 graph: bridge + five impedance processes over DDS, no IK.

Lockstep mode: results do not depend on how loaded the machine is.
"""
from __future__ import annotations

import numpy as np
import pytest

from coman_bringup.cli import start_robot
from coman_bringup.fault_test import last_applied_command, steps_per_tick
from coman_bringup.recorder import Recorder
from coman_bringup.report import stand_summary
from coman_bringup.scenario import graph_without, joint_series, limb_series, wait_sim_time
from coman_description import load_description
from coman_sim_bridge.watchdog import damping_gains

DESC = load_description()


@pytest.fixture
def recorder(graph):
    rec = Recorder(graph.domain_id)
    yield rec
    rec.close()


def test_stands_10s_on_impedance_only_and_holds_its_posture(graph, recorder):
    start_robot(graph, "lockstep")
    assert wait_sim_time(recorder, graph, 10.0, timeout_s=240.0), graph.status()
    summary = stand_summary(recorder, wall_time_s=1.0)
    assert summary["fell"] is False
    assert summary["pelvis_height_drop_mm"] < 10.0
    assert summary["max_foot_slip_mm"] < 2.0
    t, q, qdot, tau = joint_series(recorder)
    # with no IK ever started every limb holds the posture it measured first
    assert np.abs(q - q[0]).max() < 0.02
    assert np.abs(tau).max() <= DESC.effort_limit.max()
    for limb in DESC.limbs:
        stamps, q_desired, _ = limb_series(recorder, limb)
        assert len(stamps) > 100 and np.abs(q_desired - q_desired[0]).max() == 0.0  # no drift


def test_killed_arm_goes_on_damping_within_20ms_and_restart_resumes_without_torque_jump(graph, recorder):
    start_robot(graph, "lockstep")
    assert wait_sim_time(recorder, graph, 1.0, timeout_s=120.0)
    arm = DESC.limb_index("right_arm")
    graph.nodes["impedance_right_arm"].kill()
    kill_seen = recorder.latest_joint_stamp
    assert wait_sim_time(recorder, graph_without(graph, "impedance_right_arm"), kill_seen + 2.0, timeout_s=120.0)

    t, q, qdot, tau = joint_series(recorder)
    cmd_t, _, _ = limb_series(recorder, "right_arm")
    last_command = cmd_t.max()
    damping = damping_gains(DESC, 0.001)[arm]
    # the torque applied at step k is computed from the velocity published at k-1 (pairs of consecutive steps
    # only: the recorder, like any subscriber, may miss a message)
    consecutive = np.abs(np.diff(t) - 0.001) < 1e-6
    expected = -damping * qdot[:-1, arm]
    on_damping = np.all(np.abs(tau[1:, arm] - expected) <= 1e-6 + 1e-3 * np.abs(expected), axis=1)
    after = (t[1:] > last_command + 1e-9) & consecutive
    first_damped = t[1:][after & on_damping][0]
    # the dying node's last commands may never reach the recorder (a fresh clone under load measured 23 ms from
    # the last one it got): inferred from the applied torques, as coman fault-test does
    last_command = last_applied_command(t, tau[:, arm], consecutive, on_damping, first_damped, last_command)
    assert first_damped - last_command <= 0.020 + 0.0015
    assert np.all(on_damping[(t[1:] >= first_damped) & consecutive])  # and stays on damping while dead
    summary = stand_summary(recorder, wall_time_s=1.0)
    assert summary["fell"] is False and summary["pelvis_height_drop_mm"] < 10.0

    restart_at = recorder.latest_joint_stamp
    graph.restart("impedance_right_arm")
    assert wait_sim_time(recorder, graph, restart_at + 1.0, timeout_s=120.0)
    cmd_t, cmd_q, cmd_tau = limb_series(recorder, "right_arm")
    new = cmd_t > restart_at
    assert new.any(), "the restarted arm node never commanded"
    first = np.flatnonzero(new)[0]
    t, q, qdot, tau = joint_series(recorder)
    # bumpless: the restarted node holds the posture it measured in its first joint state, some stamp between the
    # restart and its first command we recorded (the recorder, like any subscriber of a depth-1 topic, may miss
    # messages, that first command included): the setpoint lies within the arm's measured range over that span.
    span = (t >= restart_at - 0.0015) & (t <= cmd_t[first] + 1e-9)
    assert span.sum() >= 2 and cmd_t[first] - restart_at < 1.0
    low, high = q[span][:, arm].min(axis=0), q[span][:, arm].max(axis=0)
    assert np.all((cmd_q[first] >= low - 1e-9) & (cmd_q[first] <= high + 1e-9))
    assert np.all(np.abs(cmd_q[new] - cmd_q[first]) < 1e-12)  # and keeps holding it (no IK)
    window = (t >= cmd_t[first] - 0.05) & (t <= cmd_t[first] + 0.5)
    # steps between consecutive samples only: across a gap of messages the recorder missed, the ramp's own
    # slope adds up (once, under load in a fresh clone, this measured 0.6 N m: 75 steps of the 0.2 s ramp's
    # 8 mN m each, which a recorder starved for 75 ms would see as one step)
    t_w = t[window]
    assert (np.abs(np.diff(t_w) - 0.001) < 1e-6).sum() > 100  # enough consecutive samples to judge
    torque_steps = steps_per_tick(t_w, tau[window][:, arm]).max()
    gravity_scale = np.abs(cmd_tau[-1]).max()
    assert gravity_scale > 0.5  # the arm does need torque: without a ramp the restart would step by this much
    assert torque_steps < 0.1 * gravity_scale
    summary = stand_summary(recorder, wall_time_s=1.0)
    assert summary["fell"] is False and summary["pelvis_height_drop_mm"] < 10.0


"""The standing robot in a real ROS 2 graph: bridge + five impedance processes over DDS, no IK.

Lockstep mode: results do not depend on how loaded the machine is.
"""
from __future__ import annotations

import numpy as np
import pytest

from coman_bringup.fault_test import damping_delay, last_applied_command, steps_per_tick
from coman_bringup.graph_start import start_robot
from coman_bringup.recorder import Recorder
from coman_bringup.report import stand_summary
from coman_bringup.series import graph_without, joint_series, limb_series, wait_sim_time
from coman_description import load_description
from coman_sim_bridge.watchdog import damping_gains

DESC = load_description()
STARTUP_RAMP_S = 0.2  # impedance_node's startup_ramp_s (its default; config/impedance.yaml does not set it)
WATCHDOG_TIMEOUT_S = 0.020  # the bridge's watchdog_timeout_s (config/sim_bridge.yaml)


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
    # torques saturated to the effort limits, each joint to its own: what the limbs command (their law's
    # saturation) and what the joints get (the bridge's clamp), which is what the limbs commanded
    assert (np.abs(tau) <= DESC.effort_limit).all(), (np.abs(tau) - DESC.effort_limit).max(axis=0)
    consecutive = np.flatnonzero(np.abs(np.diff(t) - 0.001) < 1e-6)
    for limb in DESC.limbs:
        idx = DESC.limb_index(limb)
        stamps, q_desired, effort = limb_series(recorder, limb)
        assert len(stamps) > 100 and np.abs(q_desired - q_desired[0]).max() == 0.0  # no drift
        assert (np.abs(effort) <= DESC.effort_limit[idx]).all(), (limb, (np.abs(effort) - DESC.effort_limit[idx]).max())
        # the joints get what the limb commanded: the state stamped t_k reports the step that applied the command
        # answering t_k-1 (lockstep; not from t = 0, whose state is re-sent, and answered, until every limb has
        # answered it once), or, when that one came after the lockstep timeout (a loaded machine: 3 of 9 338 steps
        # seen), one of the limb's earlier commands the watchdog still takes (answering the 20 ms before)
        answered = {round(s * 1e6): e for s, e in zip(stamps, effort)}
        pairs = stale = 0
        for k in consecutive:
            key = round(t[k] * 1e6)
            if t[k] <= 0.0 or key not in answered:
                continue
            pairs += 1
            if np.array_equal(tau[k + 1, idx], answered[key]):
                continue
            earlier = [answered.get(key - 1000 * m) for m in range(1, 21)]
            if any(e is None for e in earlier):
                continue  # the recorder missed one of them: which one was applied cannot be told
            assert any(np.array_equal(tau[k + 1, idx], e) for e in earlier), (limb, t[k + 1], tau[k + 1, idx])
            stale += 1
        print(f"{limb}: {pairs} steps with the command they applied recorded, {stale} of them an earlier command")
        assert pairs > 100, (limb, pairs)


def test_killed_arm_goes_on_damping_within_20ms_and_restart_resumes_without_torque_jump(graph, recorder):
    start_robot(graph, "lockstep", limb_processes=True)  # the arm in a process of its own, killed alone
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
    # both sides: not before 20 ms (a limb answering late must keep its torque), not after (a dead limb damped
    # within 20 ms): exactly the watchdog's timeout, +- half a step for the float stamps
    delay = damping_delay(first_damped, last_command)
    assert abs(delay - WATCHDOG_TIMEOUT_S) < 0.0005, delay
    assert np.all(on_damping[(t[1:] >= first_damped) & consecutive])  # and stays on damping while dead
    summary = stand_summary(recorder, wall_time_s=1.0)
    assert summary["fell"] is False and summary["pelvis_height_drop_mm"] < 10.0

    restart_at = recorder.latest_joint_stamp
    graph.restart("impedance_right_arm")
    assert wait_sim_time(recorder, graph, restart_at + 1.0, timeout_s=120.0)
    cmd_t, cmd_q, cmd_tau = limb_series(recorder, "right_arm")
    new = cmd_t > restart_at
    assert new.any(), "the restarted arm node never commanded"
    # robot time goes on while the new process starts (lockstep waits for live limbs only): the checks below
    # need 0.5 s of its commands
    assert wait_sim_time(recorder, graph, cmd_t[np.flatnonzero(new)[0]] + 0.6, timeout_s=120.0)
    cmd_t, cmd_q, cmd_tau = limb_series(recorder, "right_arm")
    new = cmd_t > restart_at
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
    # steps between consecutive samples only (one tick apart): across a gap of messages the recorder missed, the
    # ramp's own slope adds up (once, under load in a fresh clone, 0.6 N m: 75 steps of the 0.2 s ramp's 8 mN m
    # each, which a recorder starved for 75 ms would see as one step)
    t_w = t[window]
    assert (np.abs(np.diff(t_w) - 0.001) < 1e-6).sum() > 100  # enough consecutive samples to judge
    torque_steps = steps_per_tick(t_w, tau[window][:, arm]).max()
    gravity_scale = np.abs(cmd_tau[-1]).max()
    assert gravity_scale > 0.5  # the arm does need torque: without a ramp the restart would step by this much
    # The ramp's slope, from the node's own commands (consecutive ticks): the blend spreads the change from the
    # torque the arm got when the node took over (the watchdog's damping, its last sample on it) to the law's over
    # STARTUP_RAMP_S, on top of the law's own change (measured after the ramp). x1.5: the law's change grows with
    # the blend (measured 5.8 mN m per tick against 2.2 + 2.6). Without a ramp the first command would carry all
    # of it (0.44 N m measured; g of the arm 1.5 N m).
    consecutive = np.abs(np.diff(t) - 0.001) < 1e-6
    expected = -damping * qdot[:-1, arm]
    damped = np.all(np.abs(tau[1:, arm] - expected) <= 1e-6 + 1e-3 * np.abs(expected), axis=1) & consecutive
    taken_over = np.flatnonzero((t[1:] > restart_at) & consecutive & ~damped)[0]  # tau[1:] index: the first command
    tau_start = tau[1:][np.flatnonzero(damped[:taken_over])[-1], arm]  # the last sample on damping before it
    c_t, c_tau = cmd_t[new], cmd_tau[new]
    ramp = c_t <= c_t[0] + STARTUP_RAMP_S
    after = (c_t >= c_t[0] + STARTUP_RAMP_S) & (c_t <= c_t[0] + 0.5)
    slope = steps_per_tick(c_t[ramp], c_tau[ramp]).max()
    law_rate = steps_per_tick(c_t[after], c_tau[after]).max()
    excursion = np.abs(c_tau[ramp] - tau_start).max()
    ramp_ticks = STARTUP_RAMP_S / 0.001
    print(f"restart: commands change by at most {1e3 * slope:.2f} mN m per tick (the blend of {1e3 * excursion:.0f} "
          f"mN m over {ramp_ticks:.0f} ticks: {1e3 * excursion / ramp_ticks:.2f}, the law {1e3 * law_rate:.2f}); the "
          f"applied torque by {1e3 * torque_steps:.2f} mN m per sample")
    assert excursion > 0.1  # the ramp has something to spread
    assert slope <= 1.5 * (excursion / ramp_ticks + law_rate), (slope, excursion / ramp_ticks, law_rate)
    # the joints get those commands: between two samples one tick apart the applied torque moves by at most the
    # commands' slope times the ticks between the two commands applied. Which command a step applied is known
    # exactly: its torques are that command's (the bridge applies the newest it has; a limb that answered after
    # the lockstep timeout has its previous command applied once more, and the next step then spans two ticks)
    command_of = {tuple(effort): stamp for stamp, effort in zip(c_t, c_tau)}
    tau_w = tau[window][:, arm]
    applied = [command_of.get(tuple(row)) for row in tau_w]
    per_tick = []
    for k in range(len(t_w) - 1):
        a, b = applied[k], applied[k + 1]
        if a is None or b is None or abs(t_w[k + 1] - t_w[k] - 0.001) > 1e-6:
            continue
        ticks = max(1.0, round((b - a) / 0.001))
        per_tick.append(float(np.abs(tau_w[k + 1] - tau_w[k]).max()) / ticks)
    assert len(per_tick) > 100, len(per_tick)  # enough steps whose commands are known
    assert max(per_tick) <= slope + 1e-9, (max(per_tick), slope)
    summary = stand_summary(recorder, wall_time_s=1.0)
    assert summary["fell"] is False and summary["pelvis_height_drop_mm"] < 10.0


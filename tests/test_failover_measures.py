"""The failover part's own measures (coman_bringup.fault_test), without a graph: which IK wrote a solution, and
the jump of q_d across the switch."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from coman_bringup.fault_test import publisher_switch, trajectory_jump


def test_the_standby_is_where_the_publication_sequence_numbers_go_back():
    # the killed IK's solutions 118..122, the standby's from 1 (its own writer), recorded in order
    rec = SimpleNamespace(solution_sequences=[118, 119, 120, 121, 122, 1, 2, 3])
    assert publisher_switch(rec, since=2) == 5
    assert publisher_switch(rec, since=6) is None  # (the standby's only: no switch after it)
    assert publisher_switch(SimpleNamespace(solution_sequences=[118, 119, 120]), since=0) is None  # not yet
    # a solution lost on the way (a sequence number skipped) is not a new publisher
    assert publisher_switch(SimpleNamespace(solution_sequences=[118, 120, 121, 1]), since=0) == 3


def test_the_jump_is_the_distance_from_the_killed_ik_s_extrapolated_q_d():
    t = np.array([1.000, 1.004])
    q = np.array([[0.0, 1.0], [0.001, 1.0]])  # 0.25 rad/s on the first joint
    old = np.column_stack([t, q])
    on_track = np.array([1.012, 0.003, 1.0])
    assert trajectory_jump(old, on_track) < 1e-12
    assert abs(trajectory_jump(old, np.array([1.012, 0.0035, 1.0])) - 5e-4) < 1e-12
    assert np.isnan(trajectory_jump(old[:1], on_track))  # one solution of the old IK: no trajectory


def test_the_jump_counts_the_motion_a_stalled_ik_s_ticks_integrate_not_their_robot_time():
    # 4 ms ticks at 0.25 rad/s, then a host stall: ticks 31 ms apart, each integrating MAX_TICK_STRETCH = 4
    # periods (16 ms, 0.004 rad); the standby's first, 22 ms after, integrates 16 ms as well: on the trajectory
    t = np.array([1.000, 1.004, 1.008, 1.012, 1.043])
    q = np.array([0.0, 0.001, 0.002, 0.003, 0.007])
    old = np.column_stack([t, q])
    assert trajectory_jump(old, np.array([1.065, 0.011])) < 1e-12
    # (a stamp-proportional extrapolation would have put it at 0.007 + 0.004 * 22 / 31: a fake 1.2e-3 rad jump)
    assert abs(trajectory_jump(old, np.array([1.065, 0.007 + 0.004 * 22 / 31])) - 0.004 * 9 / 31) < 1e-12

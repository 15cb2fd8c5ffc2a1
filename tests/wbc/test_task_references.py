"""The references' hand-over to the IK (TaskReferences): q_d follows a moving reference at its speed, tick by tick,
however irregular the ticks (a loaded host's IK ticks late, then early)."""
from __future__ import annotations

import numpy as np

from coman_wbc import RobotModel, WholeBodyIK
from coman_wbc.reference_filter import PoseReferenceFilter, TaskReferences

DT = 0.004
SPEED = 0.02  # m/s, the wrist on teleop
# spans of a loaded host's ticks, as recorded around a takeover (ms): long ticks followed by short ones
IRREGULAR_MS = [5, 10, 8, 3, 3, 10, 2, 4, 4, 14, 3, 7, 2, 16, 1, 4, 9, 2]


def _moving_wrist(model):
    ik = WholeBodyIK.from_yaml(model=RobotModel(model.model))
    ik.set_contacts(["l_sole", "r_sole"])
    ik.set_active("swing_foot", False)
    ik.reset()
    refs = TaskReferences()
    f = PoseReferenceFilter(DT, 0.2, 1.0, 1.0, 4.0)
    f.reset(ik.pose("r_wrist"))
    refs.filters["r_wrist"] = f
    f.set_velocity(np.array([SPEED, 0.0, 0.0]), np.zeros(3))
    return ik, refs, f


def _wrist(ik):
    return ik.model.frame_placement(ik.q, "r_wrist").translation  # at q_d (ik.pose: at the last solve's q)


def _tick(ik, refs, dt):
    refs.hand_to(ik)
    ik.tick(None, dt)
    assert ik.status.ok, ik.status.message
    refs.advance(ik, dt)


def test_q_d_steps_are_the_references_motion_over_each_tick(model):
    ik, refs, f = _moving_wrist(model)
    for _ in range(50):  # up to speed (0.02 m/s at 1 m/s^2: 20 ms)
        _tick(ik, refs, DT)
    step_before = None
    for ms in IRREGULAR_MS:
        dt = 1e-3 * ms
        x_before, q_before = _wrist(ik), ik.q[7:].copy()
        _tick(ik, refs, dt)
        step = _wrist(ik) - x_before
        # the wrist moves by the reference's motion over this tick (SPEED dt), within 3 %, forward only
        assert abs(step[0] - SPEED * dt) <= 0.03 * SPEED * dt, (ms, step[0] / (SPEED * dt))
        assert np.abs(step[1:]).max() <= 0.03 * SPEED * dt
        # and the joints never turn back (the chatter damping's trigger): consecutive steps point the same way
        joint_step = ik.q[7:] - q_before
        if step_before is not None:
            cos = joint_step @ step_before / np.linalg.norm(joint_step) / np.linalg.norm(step_before)
            assert cos > 0.9, (ms, cos)
        step_before = joint_step
        # q_d realises the reference at this tick's time (the filter, stepped over the same span)
        assert np.linalg.norm(_wrist(ik) - f.pose.translation) < 1e-6
        assert ik.status.damping == 0.0


def test_a_reference_changed_outside_a_tick_is_handed_over_once(model):
    ik, refs, f = _moving_wrist(model)
    _tick(ik, refs, DT)
    f.carry(np.array([SPEED, 0.0, 0.0, 0.0, 0.0, 0.0]))  # e.g. a takeover's carried motion
    refs.moved("r_wrist")
    refs.hand_to(ik)
    assert np.allclose(ik.task("r_wrist").velocity[:3], [SPEED, 0.0, 0.0])
    ik.set_reference("r_wrist", ik.pose("r_wrist"))  # someone else's reference: not overwritten by nothing new
    refs.hand_to(ik)
    assert np.allclose(ik.task("r_wrist").velocity, 0.0)

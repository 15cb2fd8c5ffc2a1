"""The input checks of the libraries the nodes call, fuzzed with hypothesis, without DDS.

Each property is what a node guarantees on its inputs (docs/guarantees.md): a rejected input changes nothing,
what passes is finite and inside the joint limits, and a flood of bad input gives a few log lines per input.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coman_bringup.teleop import Relay
from coman_description import load_description
from coman_impedance.controller import LimbImpedance
from coman_impedance.setpoint import STAMP_TOLERANCE_S, SetpointHold
from coman_ros.throttle import ThrottledLogger

DESC = load_description()
JOINTS = list(DESC.joint_names)
FUZZ = settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
any_float = st.floats(allow_nan=True, allow_infinity=True)
values = st.one_of(any_float, st.floats(-4.0, 4.0))  # garbage and plausible joint values, mixed


class Lines:
    """A logger that keeps what it is told to log."""

    def __init__(self):
        self.lines: list[str] = []

    def warning(self, text: str) -> None:
        self.lines.append(text)


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(["/a", "/b", "/c"]), st.text(max_size=8)), max_size=300))
def test_a_flood_gives_at_most_five_lines_per_input_and_counts_the_rest(calls):
    sink = Lines()
    log = ThrottledLogger(sink, period_s=60.0)  # every call of one example falls in one period
    for key, text in calls:
        log.warn(key, f"{key}: {text}")
    for key in ("/a", "/b", "/c"):
        made = sum(1 for k, _ in calls if k == key)
        logged = [line for line in sink.lines if line.startswith(f"{key}: ")]
        assert len(logged) == min(made, 5)
        assert len(logged) + log._suppressed.get(key, 0) == made


def solutions(limb_joints):
    """(names, position, velocity, stamp, now): well-formed ones near home and every kind of malformed one."""
    names = st.one_of(st.just(JOINTS), st.permutations(JOINTS), st.lists(st.sampled_from(JOINTS + ["Tail", ""]),
                                                                          max_size=31))
    near_home = st.lists(st.floats(-0.05, 0.05), min_size=len(JOINTS), max_size=len(JOINTS)).map(
        lambda d: list(DESC.home + np.array(d)))
    arrays = st.one_of(near_home, st.lists(values, max_size=31))
    velocity = st.one_of(st.just([]), st.lists(st.floats(-0.5, 0.5), min_size=29, max_size=29),
                         st.lists(values, max_size=31))
    return st.tuples(names, arrays, velocity, st.one_of(st.none(), st.floats(0.0, 20.0)), st.floats(0.0, 20.0))


@pytest.mark.parametrize("limb", ["right_arm", "left_leg"])
@FUZZ
@given(offers=st.lists(solutions(None), min_size=1, max_size=8), measured=st.lists(
    st.floats(-4.0, 4.0), min_size=7, max_size=7))
def test_the_setpoint_stays_finite_inside_the_limits_and_a_rejected_solution_changes_nothing(limb, offers, measured):
    index = DESC.limb_index(limb)
    setpoint = SetpointHold(DESC.limbs[limb], JOINTS, 0.1, lower=DESC.lower[index], upper=DESC.upper[index],
                            velocity_limit=DESC.velocity_limit[index])
    setpoint.start_from_measured(np.array(measured[:len(index)]))  # may lie beyond the limits: clipped
    clock = -np.inf  # the setpoint's clock: the latest time it took a solution at (it never goes back)
    for names, position, velocity, stamp, now in offers:
        before = setpoint.q_desired.copy(), setpoint.qdot_desired.copy(), setpoint.state
        reason = setpoint.offer(names, position, velocity, now, stamp)
        if reason is not None:
            assert isinstance(reason, str) and reason
            np.testing.assert_array_equal(setpoint.q_desired, before[0])
            np.testing.assert_array_equal(setpoint.qdot_desired, before[1])
            assert setpoint.state == before[2]
        else:
            clock = max(clock, now)
            if stamp is not None:
                assert abs(stamp - clock) <= STAMP_TOLERANCE_S
        assert np.isfinite(setpoint.q_desired).all() and np.isfinite(setpoint.qdot_desired).all()
        assert (setpoint.q_desired >= DESC.lower[index] - 1e-6).all()
        assert (setpoint.q_desired <= DESC.upper[index] + 1e-6).all()
        assert (np.abs(setpoint.qdot_desired) <= DESC.velocity_limit[index] + 1e-6).all()


@pytest.fixture(scope="module")
def right_leg():
    gains = {j: 500.0 for j in DESC.limbs["right_leg"]}
    return LimbImpedance("right_leg", gains, {j: 5.0 for j in DESC.limbs["right_leg"]}, startup_ramp_s=0.0)


@FUZZ
@given(now=st.floats(0.0, 1e4), offset=st.floats(-1e4, 1e4), quat=st.lists(any_float, min_size=4, max_size=4),
       force=any_float)
def test_sensor_samples_far_from_the_robots_time_or_malformed_change_nothing(right_leg, now, offset, quat, force):
    controller = right_leg
    controller.restart()  # each example a new robot session: its clock starts at `now` (it never goes back)
    controller.step(DESC.home, np.zeros(DESC.n_joints), now)
    assert controller.now == now
    orientation, stance = controller.gravity.waist_orientation, controller.stance.stance_feet
    stamp = now + offset
    imu_reason = controller.set_base_orientation(quat, stamp)
    force_reason = controller.set_foot_force(1, force, stamp)
    if abs(offset) > STAMP_TOLERANCE_S:
        assert imu_reason and "stamped" in imu_reason and force_reason and "stamped" in force_reason
    if imu_reason:
        np.testing.assert_array_equal(controller.gravity.waist_orientation, orientation)
    else:
        assert abs(math.sqrt(sum(v * v for v in quat)) - 1.0) <= 0.01
    if force_reason:
        assert controller.stance.stance_feet == stance
    controller.set_base_orientation(controller.gravity.imu_in_waist, now)  # upright again for the next example
    controller.set_foot_force(1, 300.0, now)


@FUZZ
@given(q=st.lists(st.floats(-1e6, 1e6), min_size=29, max_size=29),
       qdot=st.lists(st.floats(-1e6, 1e6), min_size=29, max_size=29))
def test_any_finite_measured_state_gives_a_finite_torque_within_the_effort_limits(right_leg, q, qdot):
    tau = right_leg.step(np.array(q), np.array(qdot), 1.0)
    limit = DESC.effort_limit[DESC.limb_index("right_leg")]
    assert np.isfinite(tau).all() and (np.abs(tau) <= limit).all()


@FUZZ
@given(twist=st.lists(any_float, min_size=0, max_size=7), linear=st.floats(0.0, 10.0),
       angular=st.floats(0.0, 10.0))
def test_teleop_relays_every_finite_twist_and_rejects_exactly_the_others(twist, linear, angular):
    """A valid twist (6 finite values, finite once scaled) is relayed, scaled, never refused; an invalid one is
    refused with its own reason."""
    relay = Relay("r_wrist", linear, angular)
    scaled = [v * linear for v in twist[:3]] + [w * angular for w in twist[3:]]
    if len(twist) != 6:
        expected = f"a twist has 6 values, got {len(twist)}"
    elif not all(math.isfinite(v) for v in twist):
        expected = "twist contains NaN or inf"
    elif not all(math.isfinite(v) for v in scaled):
        expected = "twist overflows once scaled"
    else:
        expected = None
    if expected is not None:
        with pytest.raises(ValueError) as refused:
            relay.twist(twist)
        assert str(refused.value).startswith(expected), (str(refused.value), expected)
        return
    out = relay.twist(twist)  # must not raise
    if all(v == 0.0 for v in twist):
        assert out == [("r_wrist", tuple(scaled))]  # the first zero is sent (the task stops); repeats are not
        assert relay.twist(twist) == []
    else:
        assert out == [("r_wrist", tuple(scaled))]

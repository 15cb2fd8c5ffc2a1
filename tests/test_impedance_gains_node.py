"""Online gains of a real impedance_node process, through its parameter services (as `ros2 param set` does):
out-of-range changes are refused with a reason and change nothing; a profile switch ramps the torque in."""
from __future__ import annotations

import numpy as np
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from test_impedance_node import DESC, GAINS, Bridge, set_parameters

LIMB = "right_arm"
OFFSET = 0.02  # rad below the held setpoint on every arm joint


def get_values(bridge, client, names):
    future = client.get_parameters(names)
    bridge.spin_until(future.done)
    return [v.double_value for v in future.result().values]


def test_out_of_range_gains_are_refused_and_change_nothing_then_a_profile_ramps_in(graph, ros_node):
    graph.add_impedance(LIMB)
    bridge = Bridge(ros_node, LIMB)
    joints = DESC.limbs[LIMB]
    index = DESC.limb_index(LIMB)
    q = DESC.home.copy()
    bridge.start(q)  # holds home
    client = AsyncParameterClient(ros_node, f"/impedance/{LIMB}")
    bridge.spin_until(client.services_are_ready)
    names = [f"{kind}.{j}" for kind in ("stiffness", "damping") for j in joints] + ["gain_scale"]
    before = get_values(bridge, client, names)
    q_off = q.copy()
    q_off[index] -= OFFSET
    t = 0.001
    reference = np.array(bridge.step(t, q_off).effort)

    refused = {
        "descriptor range": [Parameter("stiffness.RShSag", value=1e5)],
        "scaled beyond the range": [Parameter("stiffness.RWrj1", value=300.0), Parameter("gain_scale", value=2.0)],
        "unstable pair": [Parameter("damping.RElbj", value=0.0)],
        "unknown profile": [Parameter("gain_profile", value="rubber")],
        "scale out of range": [Parameter("gain_scale", value=-1.0)],
    }
    reasons = {}
    for case, params in refused.items():
        future = client.set_parameters_atomically(params)
        bridge.spin_until(future.done)
        result = future.result().result
        assert not result.successful, case
        reasons[case] = result.reason
    assert "RWrj1" in reasons["scaled beyond the range"] and "outside" in reasons["scaled beyond the range"]
    assert "unstable" in reasons["unstable pair"]
    assert "rubber" in reasons["unknown profile"] and "stiff" in reasons["unknown profile"]
    assert get_values(bridge, client, names) == before
    # nothing ramps either: the torque for the same state stays what it was, past a whole ramp time
    for _ in range(3):
        t += 0.3
        np.testing.assert_allclose(bridge.step(t, q_off).effort, reference, atol=1e-9)

    # a valid switch: the stiff profile (x4 on the arm), reached over gain_ramp_s with bounded steps
    accepted = set_parameters(bridge, client, [Parameter("gain_profile", value="stiff")])
    assert accepted[0].successful, accepted[0].reason
    stiff = get_values(bridge, client, [f"stiffness.{j}" for j in joints])
    np.testing.assert_allclose(stiff, [4.0 * GAINS["stiffness"][j] for j in joints])
    ramp_s = 0.5
    efforts = []
    for _ in range(int(ramp_s / 0.001) + 20):
        t += 0.001
        efforts.append(bridge.step(t, q_off).effort)
    efforts = np.array(efforts)
    k_nominal = np.array([GAINS["stiffness"][j] for j in joints])
    expected_change = 3.0 * k_nominal * OFFSET
    saturated = np.abs(efforts[-1]) >= DESC.effort_limit[index] - 1e-9
    np.testing.assert_allclose((efforts[-1] - reference)[~saturated], expected_change[~saturated], rtol=1e-6)
    steps = np.abs(np.diff(np.vstack((reference, efforts)), axis=0))
    assert (steps <= expected_change * 0.001 / ramp_s * 1.01 + 1e-9).all()


def test_a_profile_from_the_start_parameters_sets_the_gains_it_names(graph, ros_node):
    graph.add_impedance("left_arm", {"gain_profile": "soft"})
    bridge = Bridge(ros_node, "left_arm")
    bridge.start(DESC.home)
    client = AsyncParameterClient(ros_node, "/impedance/left_arm")
    bridge.spin_until(client.services_are_ready)
    joints = DESC.limbs["left_arm"]
    values = get_values(bridge, client, [f"stiffness.{j}" for j in joints] + [f"damping.{j}" for j in joints])
    np.testing.assert_allclose(values, [0.2 * GAINS["stiffness"][j] for j in joints]
                               + [0.45 * GAINS["damping"][j] for j in joints])

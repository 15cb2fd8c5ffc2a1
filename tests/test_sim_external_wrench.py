"""The simulation's external wrench (the bridge's /sim/external_wrench): applied at the link's origin in world
axes, validated, removed by a zero wrench and by a reset. ROS-free."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from coman_sim_bridge.simulation import Simulation


@pytest.fixture(scope="module")
def sim():
    return Simulation()  # built once (a few seconds); each test starts with a reset


def test_a_push_acts_at_the_link_origin_in_world_axes_until_removed(sim):
    sim.reset()
    m, d = sim.model, sim.data
    body = m.body("RForearm").id
    wrench = np.array([3.0, -2.0, 5.0, 0.1, 0.0, -0.2])
    sim.set_external_wrench("RForearm", wrench)
    sim.step(np.zeros(29))  # the wrench is in the generalized forces of this step
    expected = np.zeros(m.nv)
    mujoco.mj_applyFT(m, d, wrench[:3].copy(), wrench[3:].copy(), d.xpos[body].copy(), body, expected)
    applied = np.zeros(m.nv)
    mujoco.mj_applyFT(m, d, d.xfrc_applied[body, :3].copy(), d.xfrc_applied[body, 3:].copy(),
                      d.xipos[body].copy(), body, applied)
    assert np.linalg.norm(d.xpos[body] - d.xipos[body]) > 0.01  # the centre of mass is not the origin
    # one step later the kinematics moved by a step; the moment arm is re-evaluated each step
    np.testing.assert_allclose(applied, expected, atol=1e-3)
    sim.set_external_wrench("RForearm", np.zeros(6))
    sim.step(np.zeros(29))
    assert not d.xfrc_applied.any()
    sim.set_external_wrench("r_wrist", wrench)
    sim.reset()
    sim.step(np.zeros(29))
    assert not d.xfrc_applied.any()


def test_bad_pushes_are_refused_and_change_nothing(sim):
    sim.reset()
    for body, wrench, reason in (("nowhere", np.ones(6), "unknown body"), ("world", np.ones(6), "world"),
                                 ("r_wrist", [1.0, np.nan, 0, 0, 0, 0], "6 finite"),
                                 ("r_wrist", [1.0, 2.0], "6 finite")):
        with pytest.raises(ValueError, match=reason):
            sim.set_external_wrench(body, wrench)
        sim.step(np.zeros(29))
        assert not sim.data.xfrc_applied.any()

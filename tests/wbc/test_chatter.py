"""Targets out of reach: q_d comes to rest instead of flipping between the velocity limits (chatter damping)."""
from __future__ import annotations

import numpy as np
import pytest

from coman_wbc import CoM, Cartesian, Contact, JointLimits, Postural, RobotModel, SubTask, VelocityLimits, \
    WholeBodyIK

DT = 0.004  # the node's rate


def _paper_ik(model, **solver):
    ik = WholeBodyIK.from_yaml(model=RobotModel(model.model), **solver)
    ik.set_contacts(["l_sole", "r_sole"])
    ik.set_active("swing_foot", False)
    ik.reset()
    ik.set_posture_beta(0.5)
    return ik


def _l4_ik(model, **solver):
    """OpenSoT's L4, strict levels and one DAQP call: com / l_wrist / r_wrist / postural."""
    from coman_wbc import SolverSettings

    r = SubTask(Cartesian("r_wrist", "r_wrist", gain=0.4), ["x", "y", "z"], name="r_wrist")
    post = SubTask(Postural(gain=0.04, weighting="identity"), np.arange(6, model.nv), name="postural")
    stack = (CoM(gain=0.4) / Cartesian("l_wrist", "l_wrist", gain=0.4) / r / post
             << Contact(["l_sole", "r_sole"]) << JointLimits() << VelocityLimits(alpha=1.0))
    ik = WholeBodyIK(stack, RobotModel(model.model), SolverSettings(**solver))
    ik.reset()
    return ik


def _run(ik, offset, ticks=1500, last=100):
    """q_d steps of the last `last` ticks (rad, largest joint) and the dampings seen, towards r_wrist + offset."""
    target = ik.pose("r_wrist").translation + offset
    ik.set_reference("r_wrist", target)
    steps, dampings, q_before = [], [], ik.q.copy()
    for k in range(ticks):
        ik.tick(None, DT)
        assert ik.status.ok, ik.status.message
        dampings.append(ik.status.damping)
        if k >= ticks - last:
            steps.append(np.abs(ik.q[7:] - q_before[7:]).max())
        q_before[:] = ik.q
    return np.array(steps), np.array(dampings)


OUT_OF_REACH = np.array([0.35, -0.15, 0.0])  # 35 cm forward and inwards: beyond the arm with the feet fixed


@pytest.mark.parametrize("build", [_paper_ik, _l4_ik], ids=["paper_cascade", "L4_one_call"])
def test_a_target_out_of_reach_comes_to_rest(model, build):
    chatter, _ = _run(build(model, chatter_damping=0.0), OUT_OF_REACH)
    # without the damping: q_d flips by (nearly) the velocity limit, 4 rad/s x 4 ms = 16 mrad, every tick
    assert np.median(chatter) > 5e-3, np.median(chatter)
    rest, dampings = _run(build(model), OUT_OF_REACH)
    assert rest.max() < 1e-3, rest.max()
    assert dampings.max() > 0.0


# The largest q_d step per tick allowed over the last 10 s: the paper's stack, README's "at most 0.06 mrad per
# tick" (measured 0.029); L4, whose postural level still converges meanwhile, 0.15 mrad (measured 0.147). The
# run is deterministic (no random input).
AT_REST_MAX_STEP = {"paper_cascade": 0.06e-3, "L4_one_call": 0.15e-3}


@pytest.mark.parametrize("build", [_paper_ik, _l4_ik], ids=["paper_cascade", "L4_one_call"])
def test_a_target_out_of_reach_stays_at_rest_without_bursts(model, build):
    # 20 s at the node's rate. Once the damping decays to the edge of stability, a period-2 mode grows again;
    # raising the damping only when qdot itself turned back let it reach 0.4-0.6 mrad per tick every 1.3 s
    # (measured on both stacks); the growth test stops it early
    steps, dampings = _run(build(model), OUT_OF_REACH, ticks=5000, last=2500)
    bound = AT_REST_MAX_STEP["paper_cascade" if build is _paper_ik else "L4_one_call"]
    assert steps.max() < bound, (steps.max(), bound)
    assert dampings[-2500:].min() > 0.0  # still damped all along: the target is still out of reach


def test_reachable_targets_are_never_damped(model):
    ik = _paper_ik(model)
    steps, dampings = _run(ik, np.array([0.10, 0.0, 0.0]), ticks=750)
    assert dampings.max() == 0.0
    assert np.linalg.norm(ik.task("r_wrist").error[:3]) < 1e-6


def test_settings_out_of_range_are_refused():
    from coman_wbc import SolverSettings

    for bad in ({"chatter_damping": -1.0}, {"chatter_damping": 2.0, "chatter_damping_max": 1.0},
                {"chatter_damping_decay_s": 0.0}, {"regularization": -1e-6}):
        with pytest.raises(ValueError):
            SolverSettings(**bad)

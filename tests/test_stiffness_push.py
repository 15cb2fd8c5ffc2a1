"""A Cartesian stiffness at the right wrist, requested from cartesian_stiffness_node and realised by the right
arm's impedance node, checked in the simulation: the whole robot standing (bridge in lockstep, five impedance
processes), the wrist pushed through the bridge's /sim/external_wrench (coman push, one anisotropic request)."""
from __future__ import annotations

import numpy as np
from rcl_interfaces.msg import Log

from coman_bringup.push import PushScenario, PushTiming, run_cases, start_push_graph
from coman_bringup.recorder import Recorder


def test_pushed_wrist_deflects_as_the_achieved_stiffness_and_most_along_the_soft_axis(graph, domain_id):
    rec = Recorder(domain_id, ik_topics=False)
    warnings = []
    rec.node.create_subscription(Log, "/rosout", lambda m: warnings.append(m.msg) if m.level >= Log.WARN else None,
                                 100)
    try:
        start_push_graph(graph)
        scenario = PushScenario(graph, rec)
        # bad requests are refused with the reason and nothing is sent to the arm
        for bad, reason in (([300.0, -1.0, 300.0], "positive definite"), ([1.0, 2.0], "3, 6"),
                            ([float("nan")] * 3, "NaN")):
            ok, why = scenario.params.set("stiffness", bad)
            if ok or reason not in why:  # before the first joint state the reason is that one: ask again
                rec.wait_for(lambda: rec.latest_joint_stamp > 0.0, 120.0)
                ok, why = scenario.params.set("stiffness", bad)
            assert not ok and reason in why, (bad, why)
        # nothing was sent to the arm: every request sent is announced on /cartesian_stiffness/result (transient
        # local, in order) before it goes to the limb. Checked below, once the good request's result arrived
        # (run_cases waits for it): a result of a refused request would have come before it.
        assert rec.wait_for(lambda: rec.node.count_publishers("/cartesian_stiffness/result") > 0, 60.0)
        # bad pushes are refused by the bridge with a warning
        for frame, force in (("nowhere", 5.0), ("r_wrist", float("nan")), ("r_wrist", 1e4)):
            msg = scenario._Wrench()
            msg.header.frame_id = frame
            msg.wrench.force.x = force
            scenario.wrench.publish(msg)
        assert rec.wait_for(lambda: sum("rejected /sim/external_wrench" in w for w in warnings) >= 3, 60.0), warnings
        [case] = run_cases(graph, rec, {"anisotropic": (3000.0, 300.0, 3000.0)}, ("x", "y"), PushTiming())
    finally:
        rec.close()
    stiff, soft = case.pushes
    assert case.status["applied"] == "true"
    requested = [{kv.key: kv.value for kv in r.values}["requested"] for r in scenario.results]
    assert requested and set(requested) == {case.status["requested"]}, requested  # the good request's only
    assert float(case.status["compliance_error"]) < float(case.status["naive_compliance_error"])
    for push in (stiff, soft):
        assert push.error_vs_achieved < 0.2, push.row()  # the measured deflection vector, against C_achieved f
        assert push.along_force(push.measured) > 0.0
    # the soft axis (y) yields much more than a stiff one (x) under the same force
    assert soft.along_force(soft.measured) > 3.0 * stiff.along_force(stiff.measured)
    # ... as requested, though less than requested: the arm's four position joints cannot decouple y from x, z
    assert np.linalg.norm(soft.measured) < np.linalg.norm(soft.predicted_requested)

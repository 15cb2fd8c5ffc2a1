"""wbc_node as a managed (lifecycle) node, driven through its lifecycle services as `ros2 lifecycle set` drives
them (lifecycle_msgs/srv/ChangeState, GetState), in the real graph (bridge + limbs, lockstep). A transition the
present state does not have is refused, and the node goes on.

Started with autostart:=false it stays unconfigured and publishes nothing; configure makes it inactive (still
silent); activate seeds q_d from the limbs' held setpoints and publishes; deactivate stops it; a second activate
seeds again from what the limbs hold then; cleanup and shutdown end as the ROS design says (shutdown: the
process exits 0).
"""
from __future__ import annotations

import numpy as np
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState

from coman_bringup.graph_start import start_robot
from coman_bringup.series import limb_series, wait_sim_time
from coman_description import LIMBS, load_description
from test_graph_wbc import Probe, probe, recorder  # noqa: F401 (the fixtures of the graph's IK tests)

DESC = load_description()
FIRST_SOLUTION_RAD = 5e-4  # README: a (re)started IK's first solution is within 5e-4 rad of the held setpoints


class Lifecycle:
    """The /wbc lifecycle services, called from the probe's node (spun by its thread)."""

    def __init__(self, probe: Probe):
        self.probe = probe
        self.change = probe.node.create_client(ChangeState, "/wbc/change_state")
        self.get = probe.node.create_client(GetState, "/wbc/get_state")
        assert probe.wait_for(lambda: self.change.service_is_ready() and self.get.service_is_ready(), 60.0)

    def _call(self, client, request):
        future = client.call_async(request)
        assert self.probe.wait_for(future.done, 20.0), "no answer from the lifecycle service"
        return future.result()

    def state(self) -> str:
        return self._call(self.get, GetState.Request()).current_state.label

    def set(self, transition_id: int) -> bool:
        return self._call(self.change, ChangeState.Request(transition=Transition(id=transition_id))).success


def _held(recorder) -> dict:
    return {limb: limb_series(recorder, limb)[1][-1] for limb in LIMBS}


def _jump(solution, held) -> float:
    return max(np.abs(solution[DESC.limb_index(limb)] - held[limb]).max() for limb in LIMBS)


def test_lifecycle_transitions_start_stop_and_seed_the_ik_from_the_limbs(graph, recorder, probe):
    start_robot(graph, "lockstep")
    graph.add_wbc({"autostart": False})
    lifecycle = Lifecycle(probe)
    assert lifecycle.state() == "unconfigured"
    assert wait_sim_time(recorder, graph, 0.5, timeout_s=120.0)
    assert not probe.solutions, "an unconfigured IK published"
    # a transition the state does not have (as `ros2 lifecycle set` sends it, by id): refused, nothing changes
    assert not lifecycle.set(Transition.TRANSITION_ACTIVATE) and lifecycle.state() == "unconfigured"
    assert graph.status()["wbc"], "the refused transition ended the IK"

    assert lifecycle.set(Transition.TRANSITION_CONFIGURE) and lifecycle.state() == "inactive"
    assert not lifecycle.set(Transition.TRANSITION_CONFIGURE) and lifecycle.state() == "inactive"
    t_configured = recorder.latest_joint_stamp
    assert wait_sim_time(recorder, graph, t_configured + 0.5, timeout_s=120.0)
    assert not probe.solutions, "an inactive IK published"

    held = _held(recorder)
    assert lifecycle.set(Transition.TRANSITION_ACTIVATE) and lifecycle.state() == "active"
    assert probe.wait_for(lambda: len(probe.solutions) > 10, 60.0), "the activated IK published nothing"
    first = probe.solutions[0][1]
    assert _jump(first, held) < FIRST_SOLUTION_RAD, _jump(first, held)

    # a move, so that what the limbs hold at the next activation is not where the first one started
    probe.send(_forward(probe, 0.04))
    t_move = recorder.latest_joint_stamp
    assert wait_sim_time(recorder, graph, t_move + 1.0, timeout_s=120.0)
    assert lifecycle.set(Transition.TRANSITION_DEACTIVATE) and lifecycle.state() == "inactive"
    n_off = len(probe.solutions)
    t_off = recorder.latest_joint_stamp
    assert wait_sim_time(recorder, graph, t_off + 0.5, timeout_s=120.0)
    late = [t for t, _ in probe.solutions[n_off:] if t > t_off + 0.01]
    assert not late, f"{len(late)} solutions after deactivation"

    held = _held(recorder)
    assert _jump(first, held) > 1e-3  # the wrist moved: the held setpoints are not the first seed
    n_before = len(probe.solutions)
    assert lifecycle.set(Transition.TRANSITION_ACTIVATE)
    assert probe.wait_for(lambda: len(probe.solutions) > n_before + 10, 60.0)
    again = probe.solutions[n_before][1]
    assert _jump(again, held) < FIRST_SOLUTION_RAD, _jump(again, held)

    assert lifecycle.set(Transition.TRANSITION_DEACTIVATE)
    assert lifecycle.set(Transition.TRANSITION_CLEANUP) and lifecycle.state() == "unconfigured"
    assert lifecycle.set(Transition.TRANSITION_CONFIGURE) and lifecycle.state() == "inactive"  # configures again
    assert lifecycle.set(Transition.TRANSITION_INACTIVE_SHUTDOWN)
    wbc = graph.nodes["wbc"]
    assert probe.wait_for(lambda: not wbc.alive(), 10.0), "a finalized IK's process did not end"
    assert wbc.proc.returncode == 0
    assert all(ok for name, ok in graph.status().items() if name != "wbc")
    log = wbc.log_path.read_text()
    assert "Traceback" not in log and "autostart false" in log and "shut down (finalized)" in log


def _forward(probe: Probe, dx: float):
    from test_graph_wbc import _shifted

    assert probe.wait_for(lambda: probe.current is not None, 60.0), "no current_reference from the IK"
    return _shifted(probe.current, dx=dx)

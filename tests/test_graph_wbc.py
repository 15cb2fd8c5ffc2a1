"""The whole-body IK in the real graph: bridge + five impedance processes + wbc_node, over DDS, lockstep."""
from __future__ import annotations


import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from coman_bringup.background import BackgroundNode
from coman_bringup.graph_start import start_robot
from coman_bringup.recorder import Recorder
from coman_bringup.report import frame_positions, stand_summary
from coman_bringup.series import graph_without, limb_series, wait_sim_time
from coman_description import LIMBS, load_description

DESC = load_description()
POSTURE_BETA_MOVES_RAD = 0.1  # q_d moves at least this much in 1.5 s after posture_beta 1 -> 0.5 (0.19 measured)


class Probe(BackgroundNode):
    """The test's own rclpy node: the latest r_wrist reference and IK solution, and a reference publisher."""

    def __init__(self, domain_id: int):
        super().__init__(domain_id, "test_probe")
        node = self.node
        self.current = None
        self.solutions = []
        qos = QoSProfile(depth=10)
        node.create_subscription(PoseStamped, "/cartesian/r_wrist/current_reference", self._on_ref, qos)
        node.create_subscription(JointState, "/cartesian/solution", self._on_solution, qos)
        self.reference = node.create_publisher(PoseStamped, "/cartesian/r_wrist/reference", qos)
        self.start_spinning()

    def _on_ref(self, msg):
        self.current = msg

    def _on_solution(self, msg):
        self.solutions.append((msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec, np.array(msg.position)))

    def send(self, pose: PoseStamped):
        assert self.wait_for(lambda: self.reference.get_subscription_count() > 0, 10.0)
        self.reference.publish(pose)


@pytest.fixture
def recorder(graph):
    rec = Recorder(graph.domain_id)
    yield rec
    rec.close()


@pytest.fixture
def probe(graph):
    p = Probe(graph.domain_id)
    yield p
    p.close()


def _shifted(msg: PoseStamped, dx=0.0, dy=0.0, dz=0.0) -> PoseStamped:
    out = PoseStamped()
    out.header.frame_id = "world"
    out.pose.position.x = msg.pose.position.x + dx
    out.pose.position.y = msg.pose.position.y + dy
    out.pose.position.z = msg.pose.position.z + dz
    out.pose.orientation = msg.pose.orientation
    return out


def test_right_wrist_reference_10cm_away_is_reached_within_2mm_while_standing(graph, recorder, probe):
    start_robot(graph, "lockstep", ik=True)
    assert probe.wait_for(lambda: probe.current is not None, 120.0), "no current_reference from the IK"
    t0 = recorder.latest_joint_stamp
    start = probe.current
    probe.send(_shifted(start, dx=0.10))
    assert wait_sim_time(recorder, graph, t0 + 4.0, timeout_s=240.0)
    js, odom = recorder.array("joint_states"), recorder.array("odom")
    wrist = frame_positions(js, odom[odom[:, 0] >= t0 - 0.01], frames=("r_wrist",))["r_wrist"]
    displacement = wrist[-1] - wrist[0]
    assert np.linalg.norm(displacement - [0.10, 0.0, 0.0]) < 2e-3, displacement
    summary = stand_summary(recorder, wall_time_s=1.0)
    assert summary["fell"] is False and summary["pelvis_height_drop_mm"] < 10.0
    assert summary["max_foot_slip_mm"] < 2.0


def test_bad_references_are_rejected_and_change_nothing(graph, recorder, probe):
    start_robot(graph, "lockstep", ik=True)
    assert probe.wait_for(lambda: probe.current is not None, 120.0)
    good = probe.current
    bad = []
    nan = _shifted(good, dx=float("nan"))
    bad.append(nan)
    unknown = _shifted(good, dx=0.05)
    unknown.header.frame_id = "no_such_frame"
    bad.append(unknown)
    not_unit = _shifted(good, dx=0.05)
    not_unit.pose.orientation.w = 2.0
    bad.append(not_unit)
    t0 = recorder.latest_joint_stamp
    for k, msg in enumerate(bad):  # one at a time: the IK keeps only the latest reference (depth 1)
        probe.send(msg)
        assert wait_sim_time(recorder, graph, t0 + 0.3 * (k + 1), timeout_s=120.0)
    assert wait_sim_time(recorder, graph, t0 + 1.5, timeout_s=120.0)
    assert all(graph.status().values())
    recent = np.array([q for t, q in probe.solutions if t >= t0])
    assert len(recent) > 10 and np.isfinite(recent).all()
    assert np.abs(recent - recent[0]).max() < 1e-4  # q_d did not move
    log = graph.nodes["wbc"].log_path.read_text()
    assert "NaN" in log and "no_such_frame" in log and "quaternion" in log


def test_killing_the_ik_leaves_the_robot_standing_and_a_restart_does_not_jump(graph, recorder, probe):
    start_robot(graph, "lockstep", ik=True)
    assert probe.wait_for(lambda: probe.current is not None, 120.0)
    probe.send(_shifted(probe.current, dx=0.08))
    t0 = recorder.latest_joint_stamp
    assert wait_sim_time(recorder, graph, t0 + 0.3, timeout_s=120.0)  # mid-motion
    graph.nodes["wbc"].kill()
    killed_at = recorder.latest_joint_stamp
    assert wait_sim_time(recorder, graph_without(graph, "wbc"), killed_at + 2.0, timeout_s=120.0)
    held = {limb: limb_series(recorder, limb)[1][-1] for limb in LIMBS}
    n_before = len(probe.solutions)
    graph.restart("wbc")
    assert probe.wait_for(lambda: len(probe.solutions) > n_before, 60.0), "the restarted IK published nothing"
    first = probe.solutions[n_before][1]
    jump = max(np.abs(first[DESC.limb_index(limb)] - held[limb]).max() for limb in LIMBS)
    print(f"restart: first solution {jump:.2e} rad from the held setpoints")
    assert jump < 5e-4, jump  # README: within 5e-4 rad of the held setpoints
    summary = stand_summary(recorder, wall_time_s=1.0)
    assert summary["fell"] is False and summary["pelvis_height_drop_mm"] < 10.0



def test_parameters_change_online_within_their_ranges_and_posture_beta_lowers_the_gravity_torques(graph, recorder,
                                                                                                   probe):
    """Refused values change nothing (q_d stays); posture_beta 1 -> 0.5, set online, changes the posture and
    lowers the gravity torques of the measured joints (the paper's experiment, as in coman demo: -11 %)."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from coman_bringup.report import ground_truth_series

    start_robot(graph, "lockstep", ik=True)
    assert probe.wait_for(lambda: probe.current is not None, 120.0)
    client = AsyncParameterClient(probe.node, "/wbc")
    assert client.wait_for_services(timeout_sec=10.0)

    def set_one(name, value):
        future = client.set_parameters([Parameter(name, value=value)])
        assert probe.wait_for(future.done, 10.0)
        return future.result().results[0]

    def solutions_since(t):
        return np.array([q for stamp, q in list(probe.solutions) if stamp >= t])

    t0 = recorder.latest_joint_stamp
    assert not set_one("posture_beta", 1.5).successful  # out of [0, 1]
    assert not set_one("swing_foot", "left_hand").successful
    assert not set_one("rate", 5000.0).successful
    assert wait_sim_time(recorder, graph, t0 + 0.5, timeout_s=120.0)
    held = solutions_since(t0)
    assert len(held) > 10 and np.abs(held - held[0]).max() < 1e-4  # refused: q_d did not move
    t_set = recorder.latest_joint_stamp
    assert set_one("posture_beta", 0.5).successful
    assert set_one("r_wrist.lambda", 0.5).successful
    future = client.get_parameters(["posture_beta", "r_wrist.lambda"])
    assert probe.wait_for(future.done, 10.0)
    assert [v.double_value for v in future.result().values] == [0.5, 0.5]
    assert wait_sim_time(recorder, graph, t_set + 1.5, timeout_s=120.0)
    assert all(graph.status().values())
    # the effect: the IK's posture moves, and the simulated robot's gravity torques go down
    after = solutions_since(t_set)
    moved = np.abs(after[-1] - held[-1]).max()
    print(f"posture_beta 1 -> 0.5: q_d moved {moved:.4f} rad")
    assert moved > POSTURE_BETA_MOVES_RAD, moved
    js, odom = recorder.array("joint_states"), recorder.array("odom")
    picks = odom[[np.searchsorted(odom[:, 0], t_set) - 1, len(odom) - 1]]
    tau_g = ground_truth_series(js, picks, period_s=0.0)["tau_g_norm"]
    print(f"posture_beta 1 -> 0.5: ||g(q)|| {tau_g[0]:.3f} -> {tau_g[1]:.3f} N m")
    assert tau_g[1] < 0.9 * tau_g[0], tau_g
    summary = stand_summary(recorder, wall_time_s=1.0)
    assert summary["fell"] is False

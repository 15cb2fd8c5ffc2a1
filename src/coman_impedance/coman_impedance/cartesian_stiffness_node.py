"""cartesian_stiffness_node: a Cartesian stiffness at a wrist or a sole, realised by its limb's impedance node.

A request is a parameter change of this node (`ros2 param set`, or SetParameters / SetParametersAtomically when
several move together): `frame`, `stiffness` (3 or 6 values: diagonal; 9 or 36: full, row-major; N/m and
N m/rad), `reference_frame` (the URDF frame whose axes the matrix is in), `damping_ratio`. It is computed at
the latest /joint_states by the ROS-free `coman_impedance.cartesian_stiffness` and rejected, with the reason in
the SetParameters reply, when the request is malformed, no joint state has arrived or the gains would be out of
range; otherwise (achieved stiffness and error logged) the diagonal gains go to
/impedance/<limb> in one set_parameters_atomically (stiffness.*, damping.*, gain_scale 1), which ramps them in
over its gain_ramp_s. Every outcome (computed, applied, refused by the limb) is published on
/cartesian_stiffness/result (diagnostic_msgs/DiagnosticStatus, transient local: a late subscriber gets the last).
"""
from __future__ import annotations

import json

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState

from coman_description.robot import load_description
from coman_impedance.cartesian_stiffness import FRAMES, CartesianStiffness, StiffnessSolution, stiffness_matrix
from coman_ros.joint_state import JointStateReader
from coman_ros.params import check_choice, declare
from coman_ros.run import run_node

REQUEST = ("frame", "stiffness", "reference_frame", "damping_ratio")
RESULT_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _rounded(a) -> str:
    return json.dumps(np.round(np.asarray(a, dtype=float), 6).tolist())


class CartesianStiffnessNode(Node):
    def __init__(self):
        super().__init__("cartesian_stiffness")
        declare(self, "frame", "r_wrist", "the frame whose stiffness is requested", choices=tuple(FRAMES))
        self.declare_parameter("stiffness", Parameter.Type.DOUBLE_ARRAY)  # unset: nothing requested yet
        declare(self, "reference_frame", "Waist", "URDF frame whose axes the stiffness matrix is expressed in")
        declare(self, "damping_ratio", 0.7, "joint damping d = 2 zeta sqrt(k M_ii)", low=0.05, high=2.0)
        self.solver = CartesianStiffness()
        desc = load_description()
        self._joint_states = JointStateReader(desc.joint_names, fields=("position",))
        self._latest_state: JointState | None = None  # decoded only when a request needs it (1 kHz topic)
        self._pending: StiffnessSolution | None = None
        self._limb_clients = {limb: AsyncParameterClient(self, f"/impedance/{limb}") for limb in set(FRAMES.values())}
        self._result = self.create_publisher(DiagnosticStatus, "/cartesian_stiffness/result", RESULT_QOS)
        self.create_subscription(JointState, "/joint_states", self._on_joint_state, QoSProfile(depth=1))
        self.add_on_set_parameters_callback(self._check_request)
        self.add_post_set_parameters_callback(self._apply_request)
        self.get_logger().info("cartesian_stiffness ready: set frame / stiffness / reference_frame / damping_ratio")

    def _on_joint_state(self, msg: JointState) -> None:
        self._latest_state = msg

    def _value(self, new: dict, name: str):
        return new[name] if name in new else self.get_parameter(name).value

    def _check_request(self, params) -> SetParametersResult:
        new = {p.name: p.value for p in params}
        if not any(name in new for name in REQUEST):
            return SetParametersResult(successful=True)
        for p in params:
            if p.name == "frame":
                reason = check_choice(p, tuple(FRAMES))
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
        stiffness = self._value(new, "stiffness")
        if stiffness is None or len(stiffness) == 0:
            return SetParametersResult(successful=True)  # no stiffness requested yet
        try:  # a malformed request is refused for what it is, whether or not a configuration is known yet
            stiffness_matrix(stiffness)
        except ValueError as err:
            return SetParametersResult(successful=False, reason=str(err))
        if self._latest_state is None:
            return SetParametersResult(successful=False, reason="no /joint_states yet: the configuration is unknown")
        reason = self._joint_states.read(self._latest_state)
        if reason:
            return SetParametersResult(successful=False, reason=f"the latest /joint_states is unusable: {reason}")
        try:
            solution = self.solver.solve(self._joint_states.values["position"], self._value(new, "frame"),
                                         list(stiffness),
                                         reference_frame=self._value(new, "reference_frame"),
                                         damping_ratio=float(self._value(new, "damping_ratio")))
        except ValueError as err:
            return SetParametersResult(successful=False, reason=str(err))
        self._pending = solution
        return SetParametersResult(successful=True)

    @staticmethod
    def _summary(s: StiffnessSolution) -> str:
        return (f"{s.frame} via {s.limb}: achieved diag {np.round(np.diag(s.achieved), 1).tolist()} (requested "
                f"{np.round(np.diag(s.requested), 1).tolist()}), compliance error {s.error:.3f} (diagonal of "
                f"J^T K J: {s.naive_error:.3f}); joint stiffness {np.round(s.stiffness, 1).tolist()}")

    def _apply_request(self, params) -> None:
        solution, self._pending = self._pending, None
        if solution is None:
            return
        self.get_logger().info(f"request: {self._summary(solution)}; sending to /impedance/{solution.limb}")
        self._publish(solution, "pending", "sent to the limb")
        gains = [Parameter(f"{kind}.{j}", value=float(v)) for kind, values in
                 (("stiffness", solution.stiffness), ("damping", solution.damping))
                 for j, v in zip(solution.joints, values)] + [Parameter("gain_scale", value=1.0)]
        client = self._limb_clients[solution.limb]
        if not client.services_are_ready():
            self._publish(solution, "false", f"/impedance/{solution.limb}'s parameter services are not available")
            return
        client.set_parameters_atomically(gains).add_done_callback(lambda f: self._on_applied(solution, f))

    def _on_applied(self, solution: StiffnessSolution, future) -> None:
        result = future.result().result if future.result() is not None else None
        if result is not None and result.successful:
            self.get_logger().info(f"/impedance/{solution.limb} took the gains (ramped in)")
            self._publish(solution, "true", "applied")
        else:
            reason = result.reason if result is not None else "no answer"
            self.get_logger().warning(f"/impedance/{solution.limb} refused the gains: {reason}")
            self._publish(solution, "false", f"refused by /impedance/{solution.limb}: {reason}")

    def _publish(self, s: StiffnessSolution, applied: str, message: str) -> None:
        status = DiagnosticStatus(name=f"cartesian_stiffness: {s.frame}", hardware_id=s.limb, message=message,
                                  level=DiagnosticStatus.ERROR if applied == "false" else DiagnosticStatus.OK)
        values = {"frame": s.frame, "limb": s.limb, "reference_frame": s.reference_frame, "applied": applied,
                  "requested": _rounded(s.requested), "achieved": _rounded(s.achieved),
                  "compliance_error": f"{s.error:.6g}", "naive_compliance_error": f"{s.naive_error:.6g}",
                  "relative_stiffness_error": f"{s.relative_stiffness_error:.6g}", "joints": json.dumps(s.joints),
                  "joint_stiffness": _rounded(s.stiffness), "joint_damping": _rounded(s.damping),
                  "jacobian": _rounded(s.jacobian)}
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        self._result.publish(status)


def main(args=None) -> int:
    return run_node(CartesianStiffnessNode, args)


if __name__ == "__main__":
    raise SystemExit(main())

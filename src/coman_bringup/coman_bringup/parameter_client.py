"""Setting a node's parameters through its parameter services, as `ros2 param set` does."""
from __future__ import annotations


class ParameterSetter:
    """Sets a node's parameters through its parameter services (rcl_interfaces/srv/SetParameters), as
    `ros2 param set` does. Spun by the executor of `node` (e.g. the Recorder's thread)."""

    def __init__(self, node, target: str = "/wbc"):
        from rclpy.parameter_client import AsyncParameterClient

        self.target = target
        self.client = AsyncParameterClient(node, target)

    def set(self, name: str, value, timeout_s: float = 20.0, attempt_s: float = 2.0) -> tuple[bool, str]:
        """(successful, reason) of one parameter change, within `timeout_s` of wall time.

        A request is sent again after `attempt_s` without an answer: just after a restart of the target node the
        service may still be matched to the dead process (until its lease ends) and not yet to the new one."""
        import time

        from rclpy.parameter import Parameter

        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if not self.client.wait_for_services(timeout_sec=max(0.1, deadline - time.monotonic())):
                break
            future = self.client.set_parameters([Parameter(name, value=value)])
            attempt_end = min(deadline, time.monotonic() + attempt_s)
            while not future.done() and time.monotonic() < attempt_end:
                time.sleep(0.01)
            if future.done():
                result = future.result().results[0]
                return bool(result.successful), result.reason
        return False, f"no answer from {self.target}'s parameter services within {timeout_s:g} s"

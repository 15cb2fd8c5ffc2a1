"""A node of a test or scenario process (recorder, probes, fuzzer): its own rclpy context in a given domain,
spun by a daemon thread, so several can live in one process beside the code that drives the graph."""
from __future__ import annotations

import threading
import time


class BackgroundNode:
    spin_timeout_s = 0.1

    def __init__(self, domain_id: int, name: str):
        import rclpy

        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self._running = False
        self._thread: threading.Thread | None = None

    def start_spinning(self, executor=None) -> None:
        """Spin the node from now on (call once its subscriptions exist); `executor`: default make_executor's."""
        from coman_ros.run import make_executor

        self.executor = executor if executor is not None else make_executor(self.context)
        self.executor.add_node(self.node)
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        import rclpy

        # spin_once in a loop, not executor.spin(): see coman_ros.run (EventsExecutor.spin() in rclpy 7.1.6)
        try:
            while self._running and rclpy.ok(context=self.context):
                self.executor.spin_once(timeout_sec=self.spin_timeout_s)
                self.after_spin()
        except rclpy.executors.ExternalShutdownException:
            pass

    def after_spin(self) -> None:
        """Called by the spinning thread after every spin_once (default: nothing)."""

    def wait_for(self, predicate, timeout_s: float, poll_s: float = 0.02) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(poll_s)
        return predicate()

    def close(self) -> None:
        import rclpy

        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self.executor.shutdown()
        self.before_destroy()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def before_destroy(self) -> None:
        """Called once the spinning stopped, before the node is destroyed (default: nothing)."""

"""The wake-up and dispatch path of the control-rate nodes: one thread, rclpy's WaitSet on raw inputs.

A node's loop waits here on the inputs that drive it (the limbs and the IK on /joint_states, the bridge on the
limbs' commands), takes their serialized bytes (coman_ros.cdr decodes them) and runs its tick; between waits it
lets the node's executor serve everything else (parameter services, timers, low-rate subscriptions), at most
every `poll_period_s`. Why not the executor for the control inputs too (measured in bench/dispatch.py and
docs/benchmarks.md): an EventsExecutor callback costs more per message than a wait on a WaitSet of one or a
few entities plus a raw take, and a SingleThreadedExecutor several times more; and an executor cannot leave the
sampled inputs (coman_ros.sampled) out of its wait. The loop allocates nothing per wake-up but the taken bytes.

Everything runs on the node's one thread: a tick and a parameter callback never run at the same time, so no
state needs a lock. Waits are bounded by the poll period, so a stop request (coman_ros.run.StopRequest, set by
SIGINT/SIGTERM) is seen within it.
"""
from __future__ import annotations

import time

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from coman_ros.sampled import SampledInput

POLL_PERIOD_S = 0.02  # the executor (parameter services, timers) is served at least this often while waiting
NS = 1_000_000_000


class WaitLoop:
    """Waits on raw `inputs` (SampledInput, raw=True) and serves `executor` between waits."""

    def __init__(self, node, executor, inputs: list[SampledInput], poll_period_s: float = POLL_PERIOD_S):
        self.node = node
        self.executor = executor
        self.inputs = list(inputs)
        self.poll_period_s = float(poll_period_s)
        self._wait_set = _rclpy.WaitSet(len(self.inputs), 0, 0, 0, 0, 0, node.context.handle)
        self._handles = [sampled.handle for sampled in self.inputs]
        self._ready = [False] * len(self.inputs)
        self._next_poll = 0.0

    def wait(self, timeout_s: float) -> list[bool]:
        """Block until an input has data or `timeout_s` (wall) has passed, serving the executor when its poll is
        due; returns which inputs are ready (a list reused by every call: read it before the next wait)."""
        now = time.monotonic()
        if now >= self._next_poll:
            self.serve()
            now = time.monotonic()
        timeout_s = min(timeout_s, self._next_poll - now)
        wait_set = self._wait_set
        wait_set.clear_entities()
        for handle in self._handles:
            wait_set.add_subscription(handle)
        wait_set.wait(max(0, int(timeout_s * NS)))
        ready = self._ready
        for k in range(len(ready)):
            ready[k] = wait_set.is_ready("subscription", k)
        return ready

    def sleep(self, seconds: float) -> None:
        """Wait `seconds` (wall) without waking for the inputs (their queues keep the newest), serving the executor
        when its poll is due."""
        end = time.monotonic() + seconds
        while True:
            now = time.monotonic()
            if now >= self._next_poll:
                self.serve()
                now = time.monotonic()
            if now >= end:
                return
            time.sleep(min(end, self._next_poll) - now)

    def serve(self) -> None:
        """Let the executor handle what is pending for the node (one event: a parameter request, a timer)."""
        self.executor.spin_once(timeout_sec=0.0)
        self._next_poll = time.monotonic() + self.poll_period_s


def run_on_input(node, executor, stop, sampled: SampledInput, on_bytes, idle_timeout_s: float = 0.05) -> None:
    """The loop of a node driven by one raw input: `on_bytes(data)` for each message, oldest first, until `stop`.

    One take per wake-up (a second message queued makes the next wait return at once): no empty take, which
    costs as much as a full one."""
    loop = WaitLoop(node, executor, [sampled])
    context = node.context
    while not stop.requested and context.ok():
        if loop.wait(idle_timeout_s)[0]:
            data = sampled.take()
            if data is not None:
                on_bytes(data)

"""Inputs a control loop samples when it runs, instead of the executor calling back on every message.

Why: a node's executor takes and deserialises every message of every subscription as soon as it arrives, so a
topic flooded at 10 kHz costs the node 10 000 Python callbacks a second (each a take, a deserialisation and a
rejection), whatever the depth of its queue, and its control loop starves. An input that only matters at the
control tick (the IK's references, a limb's /cartesian/solution, the IMU, the foot F/T) is subscribed here
instead: its queue lives in DDS (a newer message replaces the oldest there, in C++, once the QoS depth is
full), nothing runs in Python when a message arrives, and the loop reads what is queued, in order, at its own
rate: depth 1 for the newest only, a little more where each message must be checked (the IK's references, the
limbs' sensors, which the bridge also publishes every step). A flood then costs the node at most the depth in
takes per tick.

The subscriptions belong to a second node of the same process (`<node>_sampled`, same namespace, no parameter
services, no rosout) that no executor spins: an executor waits on every subscription of the nodes it spins, so
a subscription of the main node could not stay out of it. Its name is given as a remap of its own (node-local
arguments win over the process's): `-r __node:=X` on the command line renames every node of the process, and the
helper would otherwise carry the main node's name (two nodes of one name in `ros2 node list`). Topic remaps of
the command line still apply to its subscriptions.

The control-rate inputs are taken raw (`raw=True`): the serialized CDR bytes, decoded by coman_ros.cdr (a typed
take costs ~128 us for a 29-joint JointState, a raw one ~20 us). rclpy has no public "take" on a subscription;
the one used here is the one rclpy's own executors call (`Subscription.handle.take_message`).
"""
from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import QoSProfile


class SampledInput:
    """One topic read by the loop: `queued()` yields the messages since the last read, oldest first (at most the
    QoS depth: what a burst between two reads can leave; with depth 1, the newest alone); typed messages, or the
    serialized bytes for a raw input."""

    def __init__(self, subscription, raw: bool):
        self._subscription = subscription
        self.handle = subscription.handle
        self._type = subscription.msg_type
        self._raw = raw
        self.topic = subscription.topic_name

    def take(self):
        """The oldest queued message (or its bytes), None if there is none."""
        with self.handle:
            taken = self.handle.take_message(self._type, self._raw)
        return None if taken is None else taken[0]

    def take_with_info(self):
        """(the oldest queued message or its bytes, its rmw message info: a dict with `source_timestamp`, the
        publisher's system time in ns), or None. (rclpy's EventsExecutor cannot give a callback the info.)"""
        with self.handle:
            return self.handle.take_message(self._type, self._raw)

    def queued(self):
        while True:
            message = self.take()
            if message is None:
                return
            yield message


class InputSampler:
    """The sampled inputs of one node (see the module's docstring)."""

    def __init__(self, owner: Node, name: str | None = None):
        """The helper node is `name` (default `<owner's name>_sampled`) in the owner's namespace."""
        name, namespace = name or f"{owner.get_name()}_sampled", owner.get_namespace()
        self._node = Node(name, namespace=namespace, context=owner.context,
                          cli_args=["--ros-args", "-r", f"__node:={name}", "-r", f"__ns:={namespace}"],
                          start_parameter_services=False, enable_rosout=False)

    def subscribe(self, msg_type, topic: str, qos: QoSProfile | int = 1, *, raw: bool = False) -> SampledInput:
        return SampledInput(self._node.create_subscription(msg_type, topic, _never_called, qos, raw=raw), raw)

    def unsubscribe(self, sampled: SampledInput) -> None:
        self._node.destroy_subscription(sampled._subscription)

    def destroy(self) -> None:
        self._node.destroy_node()


def _never_called(_msg) -> None:  # pragma: no cover - no executor spins the sampler's node
    raise AssertionError("a sampled input was dispatched by an executor")

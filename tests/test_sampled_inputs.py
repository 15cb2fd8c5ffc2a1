"""coman_ros.sampled over real DDS: a sampled input is never dispatched by the executor, a depth-1 input gives
the newest message only, a deeper one at most its depth in order, and a flood costs the spinning node no
callback."""
from __future__ import annotations

import time

import pytest
from rclpy.qos import QoSProfile
from std_msgs.msg import Int64

from coman_ros.run import make_executor
from coman_ros.sampled import InputSampler


@pytest.fixture
def nodes(domain_id):
    import rclpy

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id)
    owner = rclpy.create_node("sampled_owner", context=context)
    sender = rclpy.create_node("sampled_sender", context=context)
    sampler = InputSampler(owner)
    executor = make_executor(context)
    executor.add_node(owner)
    yield owner, sender, sampler, executor
    sampler.destroy()
    executor.shutdown()
    sender.destroy_node()
    owner.destroy_node()
    rclpy.try_shutdown(context=context)


def _publish(publisher, values, timeout_s=10.0):
    """Publish `values`, then wait until every matched (reliable) reader acknowledged all of them: they are in
    the reader's queue in DDS (what its depth kept of them), nothing is still on its way."""
    from rclpy.duration import Duration

    for v in values:
        publisher.publish(Int64(data=v))
    assert publisher.wait_for_all_acked(Duration(seconds=timeout_s)), "the readers did not acknowledge in time"


def _wait_matched(publisher, count=1, timeout_s=10.0):
    deadline = time.monotonic() + timeout_s
    while publisher.get_subscription_count() < count and time.monotonic() < deadline:
        time.sleep(0.02)
    assert publisher.get_subscription_count() >= count


def test_depth_one_gives_the_newest_and_the_executor_never_runs_a_sampled_input(nodes):
    owner, sender, sampler, executor = nodes
    newest = sampler.subscribe(Int64, "/sampled/newest", QoSProfile(depth=1))
    in_order = sampler.subscribe(Int64, "/sampled/in_order", QoSProfile(depth=4))
    dispatched = []
    owner.create_subscription(Int64, "/sampled/newest", lambda m: dispatched.append(m.data), QoSProfile(depth=1))
    pub_newest = sender.create_publisher(Int64, "/sampled/newest", QoSProfile(depth=10))
    pub_order = sender.create_publisher(Int64, "/sampled/in_order", QoSProfile(depth=10))
    _wait_matched(pub_newest, 2)
    _wait_matched(pub_order)
    assert list(newest.queued()) == []

    _publish(pub_newest, range(50))
    _publish(pub_order, range(10))
    assert [m.data for m in newest.queued()] == [49]
    assert list(newest.queued()) == []  # taken once
    assert [m.data for m in in_order.queued()] == [6, 7, 8, 9]  # the depth's newest, oldest first
    assert list(in_order.queued()) == []

    # the owner's executor still serves its own subscription and never calls a sampled one (it would raise)
    deadline = time.monotonic() + 2.0
    while not dispatched and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    assert dispatched, "the owner's own subscription was not served"


def test_a_flood_on_a_sampled_input_wakes_no_callback(nodes):
    owner, sender, sampler, executor = nodes
    flooded = sampler.subscribe(Int64, "/sampled/flood", QoSProfile(depth=1))
    ticks = []
    owner.create_timer(0.01, lambda: ticks.append([m.data for m in flooded.queued()]))
    pub = sender.create_publisher(Int64, "/sampled/flood", QoSProfile(depth=10))
    _wait_matched(pub)
    start = time.monotonic()
    sent = 0
    while time.monotonic() - start < 1.0:  # as fast as this process can publish, the owner spinning meanwhile
        for _ in range(50):
            pub.publish(Int64(data=sent))
            sent += 1
        executor.spin_once(timeout_sec=0.0)
    assert all(len(t) <= 1 for t in ticks)  # one message at most per tick
    taken = [data for t in ticks for data in t]
    # in increasing order: the rest were replaced inside DDS, never handed to Python
    assert sent > 1000 and 0 < len(taken) <= len(ticks) < sent / 10
    assert taken == sorted(taken)

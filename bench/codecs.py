"""Time per encode and per decode of the control-rate messages, by codec: a printed table, not a test.

    .venv/bin/python bench/codecs.py [--rounds 100] [--batch 50]

Messages: sensor_msgs/JointState (COMAN's 29 joints, position/velocity/effort), sensor_msgs/Imu,
geometry_msgs/WrenchStamped, nav_msgs/Odometry, rosgraph_msgs/Clock. Codecs:
- rclpy: `rclpy.serialization.serialize_message` of a filled message / `deserialize_message` to a message;
- rosbags: `Typestore.serialize_cdr` of a filled message / `deserialize_cdr` (ROS2_JAZZY typestore);
- mcap_ros2: its dynamic (de)serializer (mcap-ros2-support, not a project requirement: "not installed" unless it
  is importable), with the message definitions rosbags generates;
- coman_ros.cdr: the encode also copies the numbers into the message (np.copyto per field) and sets the stamp,
  then `data()`; the decode is a decoder's view. The JointState row "names changed" decodes with a fresh
  JointStateDecoder each time (the names are parsed; otherwise they come from the decoder's cache).
Each figure is the median over `rounds` of the mean over `batch` calls, in microseconds of this process's CPU
time (not wall time: the machine is shared, and a wait for a core is not the codec's cost), with the GC off;
each round times every codec in turn, so that they all see the same load. The bytes of every codec are checked
to decode to the same message first. The last line, an empty Python call timed in the same rounds, tells how
loaded the machine was (contention slows even CPU time).
"""
from __future__ import annotations

import argparse
import gc
import statistics
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from coman_description import load_description
from coman_ros import cdr

STAMP_NS = 1_734_700_000_123_456_789


def per_call_us(fns, rounds: int, batch: int) -> list[float]:
    """Median CPU time per call of each of `fns`, timed in turn within each round (so all see the same load)."""
    samples = [[] for _ in fns]
    gc.disable()
    try:
        for _ in range(rounds):
            for fn, fn_samples in zip(fns, samples):
                t0 = time.process_time_ns()
                for _ in range(batch):
                    fn()
                fn_samples.append((time.process_time_ns() - t0) / batch / 1e3)
    finally:
        gc.enable()
    return [statistics.median(x) for x in samples]


class Case:
    """One message type: a filled rclpy message, the cdr encoder filled the same, and a cdr encode/decode."""

    def __init__(self, title, typename, msg, encoder, fill, decode):
        self.title, self.typename, self.msg, self.encoder = title, typename, msg, encoder
        self.fill = fill  # writes the numbers and stamp into the encoder (what a tick does)
        self.decode = decode

    def cdr_encode(self) -> bytes:
        self.fill()
        return self.encoder.data()


def cases(rng) -> list[Case]:
    sec, nanosec = divmod(STAMP_NS, 1_000_000_000)
    stamp = Time(sec=sec, nanosec=nanosec)
    out = []

    names = load_description().joint_names
    q, dq, tau = rng.normal(size=(3, len(names)))
    js = JointState(name=list(names), position=q.tolist(), velocity=dq.tolist(), effort=tau.tolist())
    js.header.stamp, js.header.frame_id = stamp, "base_link"
    enc = cdr.JointStateEncoder(names, "base_link")

    def fill_js():
        np.copyto(enc.position, q)
        np.copyto(enc.velocity, dq)
        np.copyto(enc.effort, tau)
        enc.set_stamp(STAMP_NS)
    out.append(Case(f"JointState ({len(names)} joints)", "sensor_msgs/msg/JointState", js, enc, fill_js,
                    cdr.JointStateDecoder().decode))

    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    w, a = rng.normal(size=(2, 3))
    imu = Imu()
    imu.header.stamp, imu.header.frame_id = stamp, "imu_link"
    (imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w) = quat.tolist()
    (imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z) = w.tolist()
    (imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z) = a.tolist()
    imu_enc = cdr.ImuEncoder("imu_link")

    def fill_imu():
        np.copyto(imu_enc.orientation, quat)
        np.copyto(imu_enc.angular_velocity, w)
        np.copyto(imu_enc.linear_acceleration, a)
        imu_enc.set_stamp(STAMP_NS)
    out.append(Case("Imu", "sensor_msgs/msg/Imu", imu, imu_enc, fill_imu, cdr.decode_imu))

    f, t = rng.normal(size=(2, 3))
    wr = WrenchStamped()
    wr.header.stamp, wr.header.frame_id = stamp, "l_sole"
    (wr.wrench.force.x, wr.wrench.force.y, wr.wrench.force.z) = f.tolist()
    (wr.wrench.torque.x, wr.wrench.torque.y, wr.wrench.torque.z) = t.tolist()
    wr_enc = cdr.WrenchStampedEncoder("l_sole")

    def fill_wrench():
        np.copyto(wr_enc.force, f)
        np.copyto(wr_enc.torque, t)
        wr_enc.set_stamp(STAMP_NS)
    out.append(Case("WrenchStamped", "geometry_msgs/msg/WrenchStamped", wr, wr_enc, fill_wrench,
                    cdr.decode_wrench_stamped))

    p, v, om = rng.normal(size=(3, 3))
    od = Odometry()
    od.header.stamp, od.header.frame_id, od.child_frame_id = stamp, "odom", "base_link"
    pose, twist = od.pose.pose, od.twist.twist
    (pose.position.x, pose.position.y, pose.position.z) = p.tolist()
    (pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w) = quat.tolist()
    (twist.linear.x, twist.linear.y, twist.linear.z) = v.tolist()
    (twist.angular.x, twist.angular.y, twist.angular.z) = om.tolist()
    od_enc = cdr.OdometryEncoder("odom", "base_link")

    def fill_odometry():
        np.copyto(od_enc.position, p)
        np.copyto(od_enc.orientation, quat)
        np.copyto(od_enc.linear, v)
        np.copyto(od_enc.angular, om)
        od_enc.set_stamp(STAMP_NS)
    out.append(Case("Odometry", "nav_msgs/msg/Odometry", od, od_enc, fill_odometry, cdr.decode_odometry))

    clock_enc = cdr.ClockEncoder()
    out.append(Case("Clock", "rosgraph_msgs/msg/Clock", Clock(clock=stamp), clock_enc,
                    lambda: clock_enc.set_stamp(STAMP_NS), cdr.decode_clock))
    return out


def mcap_ros2_codec(typestore):
    """(encode(msg_dict_or_obj, typename), decode(bytes, typename)) of mcap_ros2, or None if not importable."""
    try:
        from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic
    except ImportError:
        return None
    encoders, decoders = {}, {}

    def schema(typename):
        return typename.replace("/msg/", "/"), typestore.generate_msgdef(typename, ros_version=2)[0]

    def encode(msg, typename):
        if typename not in encoders:
            encoders[typename] = serialize_dynamic(*schema(typename))[typename.replace("/msg/", "/")]
        return encoders[typename](msg)

    def decode(data, typename):
        if typename not in decoders:
            decoders[typename] = generate_dynamic(*schema(typename))[typename.replace("/msg/", "/")]
        return decoders[typename](data)
    return encode, decode


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=100)
    ap.add_argument("--batch", type=int, default=50)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    mcap = mcap_ros2_codec(typestore)

    rows = []  # (message, codec, encode (a function, or the cell's text), decode (same), bytes)
    for case in cases(rng):
        msg_type, typename = type(case.msg), case.typename
        ours = case.cdr_encode()
        # Same message from every codec before timing anything (rclpy's bytes carry uninitialized padding and
        # a few spare bytes at the end, so they are compared through its own decoder).
        assert deserialize_message(ours, msg_type) == case.msg, case.title
        assert deserialize_message(serialize_message(case.msg), msg_type) == case.msg, case.title
        bag_msg = typestore.deserialize_cdr(ours, typename)
        assert typestore.serialize_cdr(bag_msg, typename) == ours, case.title
        rclpy_bytes = serialize_message(case.msg)

        rows.append((case.title, "rclpy.serialization", lambda m=case.msg: serialize_message(m),
                     lambda b=rclpy_bytes, t=msg_type: deserialize_message(b, t), len(rclpy_bytes)))
        rows.append((case.title, "rosbags", lambda m=bag_msg, t=typename: typestore.serialize_cdr(m, t),
                     lambda b=ours, t=typename: typestore.deserialize_cdr(b, t), len(ours)))
        if mcap is None:
            rows.append((case.title, "mcap_ros2", "not installed", "not installed", ""))
        else:
            mcap_encode, mcap_decode = mcap
            mcap_msg = mcap_decode(ours, typename)
            assert bytes(mcap_encode(mcap_msg, typename)) == ours, case.title
            rows.append((case.title, "mcap_ros2", lambda m=mcap_msg, t=typename: mcap_encode(m, t),
                         lambda b=ours, t=typename: mcap_decode(b, t), len(ours)))
        rows.append((case.title, "coman_ros.cdr", case.cdr_encode, lambda b=ours, d=case.decode: d(b), len(ours)))
        if isinstance(case.encoder, cdr.JointStateEncoder):
            rows.append((case.title, "coman_ros.cdr (names changed)", "",
                         lambda b=ours: cdr.JointStateDecoder().decode(b), len(ours)))

    # The machine is shared: an empty call timed in the same rounds says how fast Python ran meanwhile.
    reference = lambda: None  # noqa: E731
    fns = [cell for row in rows for cell in row[2:4] if callable(cell)] + [reference]
    us = dict(zip(fns, per_call_us(fns, args.rounds, args.batch)))
    print("| message | codec | encode us | decode us | bytes |")
    print("|---|---|---:|---:|---:|")
    for title, codec, encode, decode, size in rows:
        cells = [f"{us[cell]:.2f}" if callable(cell) else cell for cell in (encode, decode)]
        print(f"| {title} | {codec} | {cells[0]} | {cells[1]} | {size} |")
    print(f"\nreference: an empty Python function call took {us[reference]:.3f} us in the same rounds")


if __name__ == "__main__":
    main()

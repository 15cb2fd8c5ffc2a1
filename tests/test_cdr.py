"""coman_ros.cdr against rclpy.serialization (and rosbags), without DDS.

Encoders: their bytes are the message rclpy serializes, as rosbags writes it (zero padding, no spare bytes at the
end; rclpy's own output has uninitialized padding and a few spare bytes, so it is compared through rosbags and
through its deserializer). Decoders: the same values as `deserialize_message` for any bytes both accept; for bytes
it rejects, a CdrError; for bytes only it accepts, a CdrError whose reason is one of the documented stricter
checks; for any bytes at all, never another exception.
"""
from __future__ import annotations

import struct

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from coman_ros import cdr

FUZZ = settings(max_examples=45, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
INT32_MAX, UINT32_MAX = 2**31 - 1, 2**32 - 1
MAX_STAMP_NS = INT32_MAX * 1_000_000_000 + 999_999_999

# Reasons the codec rejects bytes that deserialize_message reads (the module docstring's stricter checks).
STRICTER_THAN_RCLPY = {
    "encapsulation is not CDR little-endian (00 01), the only one accepted",
    "string is not NUL-terminated",
    "string contains NUL",
    "string is not valid UTF-8",
}

texts = st.text(st.characters(exclude_categories=("Cs",), exclude_characters="\0"), max_size=40)
floats = st.floats(width=64)  # NaN and inf included
stamps_ns = st.one_of(st.sampled_from([0, 999_999_999, 1_000_000_000, MAX_STAMP_NS]),
                      st.integers(0, MAX_STAMP_NS))


def float_lists(n):
    return st.lists(floats, min_size=n, max_size=n)


def bits(values) -> bytes:
    """The float64 bit patterns of `values` (so NaN equals NaN, and -0.0 differs from 0.0)."""
    return np.asarray(values, dtype="<f8").tobytes()


def as_rosbags(msg):
    """The rosbags message equal to the rclpy message `msg`."""
    rosbags_type = TYPESTORE.types[f"{type(msg).__module__.split('.')[0]}/msg/{type(msg).__name__}"]
    fields = {}
    for field, field_type in msg.get_fields_and_field_types().items():
        value = getattr(msg, field)
        if hasattr(value, "get_fields_and_field_types"):
            value = as_rosbags(value)
        elif field_type.startswith(("sequence<double", "double[")):
            value = np.array(value, dtype=np.float64)
        fields[field] = value
    return rosbags_type(**fields)


def assert_wire(ours: bytes, msg) -> None:
    """`ours` is `msg` serialized: rosbags' bytes exactly, and rclpy's up to its padding and spare bytes."""
    rosbags_msg = as_rosbags(msg)
    assert ours == TYPESTORE.serialize_cdr(rosbags_msg, rosbags_msg.__msgtype__)
    theirs = serialize_message(msg)
    assert len(theirs) >= len(ours)
    assert all(ours[i] == 0 for i in range(len(ours)) if ours[i] != theirs[i])  # only padding differs
    assert bits_of_message(deserialize_message(ours, type(msg))) == bits_of_message(msg)


def bits_of_message(msg):
    """A comparable image of `msg` (float fields by bit pattern)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return tuple(bits_of_message(getattr(msg, f)) for f in msg.get_fields_and_field_types())
    if isinstance(msg, float) or (hasattr(msg, "typecode") and msg.typecode == "d") or isinstance(msg, np.ndarray):
        return bits(msg)
    return msg


def assert_header(view_header, header) -> None:
    assert (view_header.stamp.sec, view_header.stamp.nanosec) == (header.stamp.sec, header.stamp.nanosec)
    assert view_header.frame_id == header.frame_id


def stamp(t_ns: int) -> Time:
    sec, nanosec = divmod(t_ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


# ------------------------------------------------------------------------------------------------ JointState

def joint_state(names, frame_id, t_ns, position, velocity, effort) -> JointState:
    msg = JointState(name=list(names), position=position, velocity=velocity, effort=effort)
    msg.header.stamp, msg.header.frame_id = stamp(t_ns), frame_id
    return msg


@FUZZ
@given(st.data(), st.lists(texts, max_size=40), texts, stamps_ns, st.booleans(), st.booleans())
def test_joint_state_encoder_is_rclpys_message(data, names, frame_id, t_ns, with_velocity, with_effort):
    n = len(names)
    q = data.draw(float_lists(n))
    dq = data.draw(float_lists(n)) if with_velocity else []
    tau = data.draw(float_lists(n)) if with_effort else []
    enc = cdr.JointStateEncoder(names, frame_id, velocity=with_velocity, effort=with_effort)
    assert enc.velocity.shape == (len(dq),) and enc.effort.shape == (len(tau),)
    enc.position[:] = q
    np.copyto(enc.velocity, dq)
    enc.effort[...] = tau
    enc.set_stamp(t_ns)
    assert_wire(enc.data(), joint_state(names, frame_id, t_ns, q, dq, tau))


@FUZZ
@given(st.lists(texts, max_size=40), texts, st.lists(floats, max_size=40), st.lists(floats, max_size=40),
       st.lists(floats, max_size=40), st.integers(-2**31, INT32_MAX), st.integers(0, UINT32_MAX))
def test_joint_state_decoder_reads_what_rclpy_reads(names, frame_id, q, dq, tau, sec, nanosec):
    msg = joint_state(names, frame_id, 0, q, dq, tau)  # lengths that disagree are the node's business
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    data = serialize_message(msg)  # uninitialized padding and spare bytes at the end included
    view = cdr.JointStateDecoder().decode(data)
    assert_header(view.header, msg.header)
    assert view.stamp_ns == sec * 1_000_000_000 + nanosec
    assert view.name == names
    for ours, theirs in ((view.position, q), (view.velocity, dq), (view.effort, tau)):
        assert ours.dtype == np.float64 and not ours.flags.writeable
        assert bits(ours) == bits(theirs)


def test_joint_state_stamp_parts_are_echoed_exactly_and_bad_stamps_are_refused():
    enc = cdr.JointStateEncoder(["LHipSag"], "base_link")
    for sec, nanosec in ((0, 0), (-2**31, UINT32_MAX), (INT32_MAX, 999_999_999)):
        enc.set_stamp_parts(sec, nanosec)
        header = cdr.JointStateDecoder().decode(enc.data()).header
        assert (header.stamp.sec, header.stamp.nanosec) == (sec, nanosec)
    for t_ns in (-1, MAX_STAMP_NS + 1, 1.5e9):
        with pytest.raises(ValueError):
            enc.set_stamp(t_ns)
    for sec, nanosec in ((2**31, 0), (0, -1), (0, 2**32)):
        with pytest.raises(ValueError):
            enc.set_stamp_parts(sec, nanosec)
    with pytest.raises(ValueError):
        cdr.JointStateEncoder(["a\0b"])


def test_the_name_list_is_parsed_once_while_its_bytes_stay_the_same():
    decoder = cdr.JointStateDecoder()
    enc = cdr.JointStateEncoder(["LHipSag", "LKneeSag", "Wä"], "base_link")
    enc.position[:] = [1.0, 2.0, 3.0]
    first = decoder.decode(enc.data())
    enc.position[:] = [4.0, 5.0, 6.0]
    enc.set_stamp(123)
    second = decoder.decode(enc.data())
    assert second.name is first.name and second.name == ["LHipSag", "LKneeSag", "Wä"]
    assert list(second.position) == [4.0, 5.0, 6.0]
    # same names after a frame_id of another length: the block sits elsewhere, still the same list
    moved = decoder.decode(cdr.JointStateEncoder(["LHipSag", "LKneeSag", "Wä"], "odom_frame").data())
    assert moved.name is first.name
    renamed = decoder.decode(cdr.JointStateEncoder(["LHipSag", "LKneeSag", "Wb"], "base_link").data())
    assert renamed.name == ["LHipSag", "LKneeSag", "Wb"] and renamed.name is not first.name
    fewer = decoder.decode(cdr.JointStateEncoder(["LHipSag", "LKneeSag"], "base_link").data())
    assert fewer.name == ["LHipSag", "LKneeSag"]
    assert decoder.decode(cdr.JointStateEncoder([], "base_link").data()).name == []


def test_decoders_take_any_buffer():
    data = cdr.JointStateEncoder(["a"]).data()
    for buf in (bytearray(data), memoryview(data)):
        assert cdr.JointStateDecoder().decode(buf).name == ["a"]
        assert cdr.decode_clock(buf[:12]) == 0


# ------------------------------------------------------------------------------- Imu, WrenchStamped, Odometry, Clock

def imu_message(frame_id, t_ns, values) -> Imu:
    msg = Imu()
    msg.header.stamp, msg.header.frame_id = stamp(t_ns), frame_id
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    (o.x, o.y, o.z, o.w), (w.x, w.y, w.z), (a.x, a.y, a.z) = values[0:4], values[4:7], values[7:10]
    return msg


def wrench_message(frame_id, t_ns, values) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp, msg.header.frame_id = stamp(t_ns), frame_id
    f, t = msg.wrench.force, msg.wrench.torque
    (f.x, f.y, f.z), (t.x, t.y, t.z) = values[0:3], values[3:6]
    return msg


def odometry_message(frame_id, child_frame_id, t_ns, values) -> Odometry:
    msg = Odometry()
    msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp(t_ns), frame_id, child_frame_id
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    (p.x, p.y, p.z), (o.x, o.y, o.z, o.w), (v.x, v.y, v.z), (w.x, w.y, w.z) = (
        values[0:3], values[3:7], values[7:10], values[10:13])
    return msg


@FUZZ
@given(texts, texts, stamps_ns, float_lists(13))
def test_fixed_layout_encoders_are_rclpys_messages(frame_id, child_frame_id, t_ns, values):
    imu = cdr.ImuEncoder(frame_id)
    assert list(imu.orientation) == [0.0, 0.0, 0.0, 1.0]  # as a default Imu()
    imu.orientation[:], imu.angular_velocity[:], imu.linear_acceleration[:] = values[0:4], values[4:7], values[7:10]
    imu.set_stamp(t_ns)
    assert_wire(imu.data(), imu_message(frame_id, t_ns, values))

    wrench = cdr.WrenchStampedEncoder(frame_id)
    wrench.force[:], wrench.torque[:] = values[0:3], values[3:6]
    wrench.set_stamp(t_ns)
    assert_wire(wrench.data(), wrench_message(frame_id, t_ns, values))

    odometry = cdr.OdometryEncoder(frame_id, child_frame_id)
    assert list(odometry.orientation) == [0.0, 0.0, 0.0, 1.0]
    odometry.position[:], odometry.orientation[:] = values[0:3], values[3:7]
    odometry.linear[:], odometry.angular[:] = values[7:10], values[10:13]
    odometry.set_stamp(t_ns)
    assert_wire(odometry.data(), odometry_message(frame_id, child_frame_id, t_ns, values))

    clock = cdr.ClockEncoder()
    clock.set_stamp(t_ns)
    assert_wire(clock.data(), Clock(clock=stamp(t_ns)))


@FUZZ
@given(texts, texts, stamps_ns, float_lists(13), float_lists(36), float_lists(36))
def test_fixed_layout_decoders_read_what_rclpy_reads(frame_id, child_frame_id, t_ns, values, cov_a, cov_b):
    imu = imu_message(frame_id, t_ns, values)
    imu.orientation_covariance, imu.linear_acceleration_covariance = cov_a[:9], cov_b[:9]
    view = cdr.decode_imu(serialize_message(imu))
    assert_header(view.header, imu.header)
    assert view.stamp_ns == t_ns
    assert bits(view.orientation) == bits(values[0:4])
    assert bits(view.angular_velocity) == bits(values[4:7])
    assert bits(view.linear_acceleration) == bits(values[7:10])

    view = cdr.decode_wrench_stamped(serialize_message(wrench_message(frame_id, t_ns, values)))
    assert view.header.frame_id == frame_id and view.stamp_ns == t_ns
    assert bits(view.force) == bits(values[0:3]) and bits(view.torque) == bits(values[3:6])

    odometry = odometry_message(frame_id, child_frame_id, t_ns, values)
    odometry.pose.covariance, odometry.twist.covariance = cov_a, cov_b
    view = cdr.decode_odometry(serialize_message(odometry))
    assert_header(view.header, odometry.header)
    assert view.child_frame_id == child_frame_id and view.stamp_ns == t_ns
    assert bits(view.position) == bits(values[0:3]) and bits(view.orientation) == bits(values[3:7])
    assert bits(view.linear) == bits(values[7:10]) and bits(view.angular) == bits(values[10:13])
    for v in (view.position, view.orientation, view.linear, view.angular):
        assert not v.flags.writeable

    assert cdr.decode_clock(serialize_message(Clock(clock=stamp(t_ns)))) == t_ns


# ------------------------------------------------------------------------------------------------ malformed bytes

def same_joint_state(view, msg):
    assert_header(view.header, msg.header)
    assert view.name == list(msg.name)
    for field in ("position", "velocity", "effort"):
        assert bits(getattr(view, field)) == bits(getattr(msg, field))


def same_imu(view, msg):
    assert_header(view.header, msg.header)
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    assert bits(view.orientation) == bits([o.x, o.y, o.z, o.w])
    assert bits(view.angular_velocity) == bits([w.x, w.y, w.z])
    assert bits(view.linear_acceleration) == bits([a.x, a.y, a.z])


def same_wrench(view, msg):
    assert_header(view.header, msg.header)
    f, t = msg.wrench.force, msg.wrench.torque
    assert bits(view.force) == bits([f.x, f.y, f.z]) and bits(view.torque) == bits([t.x, t.y, t.z])


def same_odometry(view, msg):
    assert_header(view.header, msg.header)
    assert view.child_frame_id == msg.child_frame_id
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    assert bits(view.position) == bits([p.x, p.y, p.z]) and bits(view.orientation) == bits([o.x, o.y, o.z, o.w])
    assert bits(view.linear) == bits([v.x, v.y, v.z]) and bits(view.angular) == bits([w.x, w.y, w.z])


def same_clock(t_ns, msg):
    assert t_ns == msg.clock.sec * 1_000_000_000 + msg.clock.nanosec


def warm_joint_state_decode(buf):
    """A decoder whose name cache holds VALID[JointState]'s names decodes `buf` (the cached path)."""
    decoder = cdr.JointStateDecoder()
    decoder.decode(VALID[JointState])
    return decoder.decode(buf)


def valid_joint_state() -> bytes:
    enc = cdr.JointStateEncoder(["LHipSag", "Wä", ""], "base", effort=False)
    enc.position[:] = [1.0, -2.0, np.nan]
    enc.set_stamp(1_700_000_000_000_000_001)
    return enc.data()


def valid_imu() -> bytes:
    enc = cdr.ImuEncoder("imu")
    enc.angular_velocity[:] = [0.1, 0.2, 0.3]
    return enc.data()


VALID = {JointState: valid_joint_state(), Imu: valid_imu(), WrenchStamped: cdr.WrenchStampedEncoder("ft").data(),
         Odometry: cdr.OdometryEncoder("odom", "base_link").data(), Clock: cdr.ClockEncoder().data()}
DECODERS = [(JointState, lambda buf: cdr.JointStateDecoder().decode(buf), same_joint_state),
            (JointState, warm_joint_state_decode, same_joint_state),
            (Imu, cdr.decode_imu, same_imu),
            (WrenchStamped, cdr.decode_wrench_stamped, same_wrench),
            (Odometry, cdr.decode_odometry, same_odometry),
            (Clock, cdr.decode_clock, same_clock)]


def agree_with_rclpy(buf: bytes, msg_type, decode, same) -> bool:
    """Decode `buf` both ways and check the verdicts agree (see the module docstring); True if accepted."""
    try:
        theirs = deserialize_message(buf, msg_type)
    except Exception:  # noqa: BLE001 - rclpy's rejection (RMWError, or whatever rclpy raises)
        theirs = None
    try:
        ours = decode(buf)
    except cdr.CdrError as err:
        assert theirs is None or str(err) in STRICTER_THAN_RCLPY, (str(err), buf.hex())
        return False
    assert theirs is not None, ("accepted what rclpy rejects", buf.hex())
    same(ours, theirs)
    return True


@pytest.mark.parametrize("msg_type, decode, same", DECODERS)
def test_every_truncation_is_rejected(msg_type, decode, same):
    buf = VALID[msg_type]
    assert agree_with_rclpy(buf, msg_type, decode, same)
    assert agree_with_rclpy(buf + b"\x07" * 9, msg_type, decode, same)  # bytes after the message: accepted
    for end in range(len(buf)):
        with pytest.raises(cdr.CdrError):
            decode(buf[:end])
        agree_with_rclpy(buf[:end], msg_type, decode, same)


@pytest.mark.parametrize("msg_type, decode, same", DECODERS)
def test_every_word_patched_to_an_extreme(msg_type, decode, same):
    """Each aligned 32-bit word (counts, lengths, stamp, halves of floats) set to values a count should not have."""
    buf = VALID[msg_type]
    for offset in range(0, len(buf) - 3, 4):
        for value in (0, 1, 2, 3, len(buf) - offset, len(buf), 0x7FFFFFFF, 0x80000000, UINT32_MAX):
            patched = buf[:offset] + struct.pack("<I", value) + buf[offset + 4:]
            agree_with_rclpy(patched, msg_type, decode, same)


def test_encapsulations_other_than_cdr_little_endian_are_rejected():
    buf = VALID[WrenchStamped]
    for kind in (b"\x00\x00", b"\x00\x02", b"\x00\x03", b"\x01\x01", b"\xff\xff"):
        with pytest.raises(cdr.CdrError, match="CDR little-endian"):
            cdr.decode_wrench_stamped(kind + buf[2:])
    assert cdr.decode_wrench_stamped(buf[:2] + b"\x12\x34" + buf[4:]).header.frame_id == "ft"  # option bytes
    for short in (b"", b"\x00", b"\x00\x01\x00"):
        with pytest.raises(cdr.CdrError, match="shorter than"):
            cdr.decode_clock(short)


def test_strings_are_checked():
    header = cdr.ENCAPSULATION + struct.pack("<iI", 0, 0)

    def wrench(frame_field: bytes) -> bytes:
        return header + frame_field + bytes(-(len(header) + len(frame_field) - 4) % 8) + bytes(48)

    assert agree_with_rclpy(wrench(struct.pack("<I", 0)), WrenchStamped, cdr.decode_wrench_stamped, same_wrench)
    assert cdr.decode_wrench_stamped(wrench(struct.pack("<I", 0))).header.frame_id == ""  # as rclpy reads it
    for frame_field, reason in ((struct.pack("<I", 3) + b"abc", "not NUL-terminated"),
                                (struct.pack("<I", 4) + b"a\0c\0", "contains NUL"),
                                (struct.pack("<I", 4) + b"a\xffc\0", "not valid UTF-8")):
        assert agree_with_rclpy(wrench(frame_field), WrenchStamped, cdr.decode_wrench_stamped, same_wrench) is False
        with pytest.raises(cdr.CdrError, match=reason):
            cdr.decode_wrench_stamped(wrench(frame_field))


@pytest.mark.parametrize("msg_type, decode, same", DECODERS)
@FUZZ
@given(data=st.data())
def test_mutated_messages(msg_type, decode, same, data):
    buf = bytearray(VALID[msg_type])
    for index, value in data.draw(st.lists(st.tuples(st.integers(0, len(buf) - 1), st.integers(0, 255)),
                                           min_size=1, max_size=4)):
        buf[index] = value
    end = data.draw(st.integers(0, len(buf) + 8))
    agree_with_rclpy(bytes(buf[:end]) + bytes(max(0, end - len(buf))), msg_type, decode, same)


@pytest.mark.parametrize("msg_type, decode, same", DECODERS)
@FUZZ
@given(garbage=st.binary(max_size=400), with_header=st.booleans())
def test_garbage(msg_type, decode, same, garbage, with_header):
    agree_with_rclpy((cdr.ENCAPSULATION if with_header else b"") + garbage, msg_type, decode, same)

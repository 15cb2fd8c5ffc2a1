"""Serialized CDR for the control-rate messages, without message objects: numpy views into preallocated bytes.

What: encoders that lay a message out once in a bytearray and expose its float64 fields as writable numpy views
into it (a tick writes the numbers and the stamp, then publishes `data()`), and decoders that read raw bytes
into read-only numpy views (`np.frombuffer`, no copy). The wire stays the standard ROS 2 types:
sensor_msgs/JointState, sensor_msgs/Imu, geometry_msgs/WrenchStamped, nav_msgs/Odometry, rosgraph_msgs/Clock.
Only numpy and struct are needed (no rclpy).

Why: at 1 kHz rclpy's message objects cost more than DDS does: filling and publishing a 29-joint JointState
takes ~53 us and a typed take ~128 us, against ~19 / ~20 us for the serialized bytes (`publisher.publish(data)`,
`subscription.handle.take_message(T, True)` or `create_subscription(..., raw=True)`). The existing codecs do
not close that gap. `.venv/bin/python bench/codecs.py` (CPU time, medians, on the shared 2-core VM while it was
loaded: an empty Python call took 0.19 us), encode / decode in us:
- JointState (29 joints): rclpy.serialization 44 / 93, rosbags 94 / 121; here 8.3 / 6.7, where the encode
  includes copying the 87 values in (3 np.copyto; set_stamp + data() alone: 2.3) and the decode is of a message
  laid out like the previous one (80 when the names change and are parsed).
- Imu, WrenchStamped, Odometry, Clock: rclpy 21-67 / 33-260, rosbags 6-30 / 7-52; here 3-10 / 2-15.

Layout (each fact checked against rclpy 7.1.6 / Fast CDR on this machine, and by tests/test_cdr.py):
- A 4-byte encapsulation header `00 01 00 00` (CDR, little-endian), then the fields in declaration order.
  Alignment is relative to the byte after the header: int32/uint32 align to 4, float64 to 8.
- A string is a uint32 length that counts the terminating NUL, the UTF-8 bytes, the NUL.
- A sequence is a uint32 count then its elements; a float64 sequence aligns to 8 after the count only when it
  is not empty (an empty one is the bare count). Fixed arrays (the covariances) have no count.
- std_msgs/Header is builtin_interfaces/Time (int32 sec, uint32 nanosec) then the frame_id string, so the stamp
  is always at bytes 4..11.
- Padding here is zero and the buffer ends at the last field, which is what a typed rclpy publisher puts on the
  wire (checked with a raw subscription) and what rosbags writes. `rclpy.serialization.serialize_message` gives
  the same bytes but leaves its padding uninitialized, and for a JointState returns a few more bytes than the
  message (its size estimate aligns even empty float64 sequences); deserializers ignore both.

Decoding accepts what `deserialize_message` accepts: bytes after the message (ignored), any value in the two
option bytes of the encapsulation header, a string of length 0 (read as ""), position/velocity/effort of
lengths that disagree with the names (the node checks that, not the codec). It rejects with CdrError (never
another exception, whatever the bytes) what `deserialize_message` rejects: a buffer shorter than the header, a
non-zero first byte, a count or length that points past the end. It also rejects, where `deserialize_message`
is lenient, because no standard writer produces these and reading them would change the text silently:
- an encapsulation other than CDR little-endian (`deserialize_message` also takes PL_CDR_LE and big-endian);
- a string whose last byte is not NUL (Fast CDR then keeps every byte), a string with a NUL inside it
  (rclpy truncates it there), a string that is not valid UTF-8 (rclpy replaces the bad bytes with U+FFFD).
"""
from __future__ import annotations

import struct

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR little-endian, no options
_ORIGIN = len(ENCAPSULATION)  # alignment is counted from here
_STAMP_OFFSET = _ORIGIN  # every message here starts with a Time (header.stamp or Clock.clock)

_UINT32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_TIME_AND_LENGTH = struct.Struct("<iII")  # header.stamp, then the length of header.frame_id
_F8 = np.dtype("<f8")


class CdrError(ValueError):
    """Bytes that are not a well-formed serialized message of the expected type."""


def _align(offset: int, alignment: int) -> int:
    """`offset` (absolute) moved up to the next multiple of `alignment` counted from the encapsulation's end."""
    return offset + (-(offset - _ORIGIN)) % alignment


# ----------------------------------------------------------------------------------------------------- encoding

class _Layout:
    """Builds a message's bytes field by field, with zero padding."""

    def __init__(self):
        self.buf = bytearray(ENCAPSULATION)

    def _pad_to(self, alignment: int) -> None:
        self.buf += bytes(_align(len(self.buf), alignment) - len(self.buf))

    def uint32(self, value: int) -> None:
        self._pad_to(4)
        self.buf += _UINT32.pack(value)

    def time(self) -> None:
        self._pad_to(4)
        self.buf += _TIME.pack(0, 0)

    def string(self, text: str) -> None:
        raw = text.encode("utf-8")
        if b"\0" in raw:
            raise ValueError("a string in a CDR message cannot contain NUL")
        self.uint32(len(raw) + 1)
        self.buf += raw + b"\0"

    def header(self, frame_id: str) -> None:
        self.time()
        self.string(frame_id)

    def float64s(self, values) -> int:
        """A fixed float64 array (no count) holding `values`; returns its offset."""
        self._pad_to(8)
        offset = len(self.buf)
        self.buf += np.asarray(values, dtype=_F8).tobytes()
        return offset

    def float64_sequence(self, count: int) -> int:
        """A zeroed float64 sequence of `count` elements; returns the offset of its first element."""
        self.uint32(count)
        return self.float64s(np.zeros(count)) if count else len(self.buf)


class _StampedEncoder:
    """A message laid out once in `_buf` whose first field is a builtin_interfaces/Time."""

    _buf: bytearray

    def _view(self, offset: int, count: int) -> np.ndarray:
        return np.frombuffer(self._buf, _F8, count, offset) if count else np.zeros(0)

    def set_stamp(self, t_ns: int) -> None:
        """The stamp (header.stamp, or Clock.clock) = `t_ns` nanoseconds, 0 <= t_ns < 2**31 s."""
        if t_ns < 0:
            raise ValueError("stamp must not be negative")
        sec, nanosec = divmod(t_ns, 1_000_000_000)
        self.set_stamp_parts(sec, nanosec)

    def set_stamp_parts(self, sec: int, nanosec: int) -> None:
        """The stamp as its two fields (int32 sec, uint32 nanosec), e.g. to echo a received stamp exactly."""
        try:
            _TIME.pack_into(self._buf, _STAMP_OFFSET, sec, nanosec)
        except struct.error:
            raise ValueError("stamp must be an int32 sec and a uint32 nanosec") from None

    def data(self) -> bytes:
        """The serialized message as it is now (a copy), for `publisher.publish`."""
        return bytes(self._buf)


class JointStateEncoder(_StampedEncoder):
    """sensor_msgs/JointState with fixed names; `position`, `velocity`, `effort` are views into the bytes.

    velocity=False / effort=False send that field as an empty sequence (its view has shape (0,)).
    """

    def __init__(self, names, frame_id: str = "", *, velocity: bool = True, effort: bool = True):
        self.names = tuple(names)
        n = len(self.names)
        layout = _Layout()
        layout.header(frame_id)
        layout.uint32(n)
        for name in self.names:
            layout.string(name)
        counts = (n, n if velocity else 0, n if effort else 0)
        offsets = [layout.float64_sequence(count) for count in counts]
        self._buf = layout.buf
        self.position, self.velocity, self.effort = (
            self._view(offset, count) for offset, count in zip(offsets, counts))


class ImuEncoder(_StampedEncoder):
    """sensor_msgs/Imu: `orientation` (x, y, z, w), `angular_velocity`, `linear_acceleration`; covariances 0."""

    def __init__(self, frame_id: str = ""):
        layout = _Layout()
        layout.header(frame_id)
        orientation = layout.float64s([0.0, 0.0, 0.0, 1.0])
        layout.float64s(np.zeros(9))
        angular_velocity = layout.float64s(np.zeros(3))
        layout.float64s(np.zeros(9))
        linear_acceleration = layout.float64s(np.zeros(3))
        layout.float64s(np.zeros(9))
        self._buf = layout.buf
        self.orientation = self._view(orientation, 4)
        self.angular_velocity = self._view(angular_velocity, 3)
        self.linear_acceleration = self._view(linear_acceleration, 3)


class WrenchStampedEncoder(_StampedEncoder):
    """geometry_msgs/WrenchStamped: `force`, `torque`."""

    def __init__(self, frame_id: str = ""):
        layout = _Layout()
        layout.header(frame_id)
        force = layout.float64s(np.zeros(3))
        torque = layout.float64s(np.zeros(3))
        self._buf = layout.buf
        self.force = self._view(force, 3)
        self.torque = self._view(torque, 3)


class OdometryEncoder(_StampedEncoder):
    """nav_msgs/Odometry: pose `position`, `orientation` (x, y, z, w); twist `linear`, `angular`; covariances 0."""

    def __init__(self, frame_id: str = "", child_frame_id: str = ""):
        layout = _Layout()
        layout.header(frame_id)
        layout.string(child_frame_id)
        position = layout.float64s(np.zeros(3))
        orientation = layout.float64s([0.0, 0.0, 0.0, 1.0])
        layout.float64s(np.zeros(36))
        linear = layout.float64s(np.zeros(3))
        angular = layout.float64s(np.zeros(3))
        layout.float64s(np.zeros(36))
        self._buf = layout.buf
        self.position = self._view(position, 3)
        self.orientation = self._view(orientation, 4)
        self.linear = self._view(linear, 3)
        self.angular = self._view(angular, 3)


class ClockEncoder(_StampedEncoder):
    """rosgraph_msgs/Clock."""

    def __init__(self):
        layout = _Layout()
        layout.time()
        self._buf = layout.buf


# ----------------------------------------------------------------------------------------------------- decoding
# The decoders run per message at 1 kHz, so they inline the alignment arithmetic and make one np.frombuffer per
# message (float64 elements all sit on the same 8-byte grid, so one array spans them and fields are its slices).
# Absolute offsets throughout: the origin (4) is a multiple of 4, so aligning to 4 is `(o + 3) & ~3`; aligning
# to 8 relative to it is `((o + 3) & ~7) + 4`.

_STAMP_END = _ORIGIN + _TIME.size  # where header.frame_id's length is
_HEADER_END = _ORIGIN + _TIME_AND_LENGTH.size  # where header.frame_id's bytes start
_BAD_ENCAPSULATION = "encapsulation is not CDR little-endian (00 01), the only one accepted"


class TimeView:
    """builtin_interfaces/Time as read: `sec`, `nanosec`."""

    __slots__ = ("sec", "nanosec")

    def __init__(self, sec: int, nanosec: int):
        self.sec = sec
        self.nanosec = nanosec


class HeaderView:
    """std_msgs/Header as read: `stamp` (a TimeView), `frame_id`."""

    __slots__ = ("stamp", "frame_id")

    def __init__(self, stamp: TimeView, frame_id: str):
        self.stamp = stamp
        self.frame_id = frame_id


class _StampedView:
    """A decoded message with a std_msgs/Header; `header` is built when asked for (most callers want stamp_ns)."""

    __slots__ = ("_sec", "_nanosec", "_frame_id")

    @property
    def header(self) -> HeaderView:
        return HeaderView(TimeView(self._sec, self._nanosec), self._frame_id)

    @property
    def stamp_ns(self) -> int:
        return self._sec * 1_000_000_000 + self._nanosec


class JointStateView(_StampedView):
    """A decoded sensor_msgs/JointState: `header`, `name` (list[str], do not modify), `position`, `velocity`,
    `effort` (read-only float64 arrays viewing the bytes)."""

    __slots__ = ("name", "position", "velocity", "effort")


class ImuView(_StampedView):
    """A decoded sensor_msgs/Imu: `header`, `orientation` (x, y, z, w), `angular_velocity`, `linear_acceleration`."""

    __slots__ = ("orientation", "angular_velocity", "linear_acceleration")


class WrenchView(_StampedView):
    """A decoded geometry_msgs/WrenchStamped: `header`, `force`, `torque`."""

    __slots__ = ("force", "torque")


class OdometryView(_StampedView):
    """A decoded nav_msgs/Odometry: `header`, `child_frame_id`, pose `position`, `orientation` (x, y, z, w),
    twist `linear`, `angular`."""

    __slots__ = ("child_frame_id", "position", "orientation", "linear", "angular")


def _as_bytes(buf) -> bytes:
    """Any buffer (bytes, bytearray, memoryview) as bytes: what the readers below slice and unpack."""
    return buf if type(buf) is bytes else bytes(memoryview(buf))


def _check_encapsulation(buf: bytes) -> None:
    if len(buf) < _ORIGIN:
        raise CdrError("shorter than the 4-byte encapsulation header")
    if not buf.startswith(b"\x00\x01"):
        raise CdrError(_BAD_ENCAPSULATION)


def _string_at(buf: bytes, offset: int, length: int) -> str:
    """The string whose `length` bytes (NUL included) start at `offset`; the caller checked they are in `buf`."""
    if length == 0:  # Fast CDR reads a zero length as the empty string
        return ""
    stop = offset + length - 1
    if buf[stop] != 0:
        raise CdrError("string is not NUL-terminated")
    raw = buf[offset:stop]
    if b"\0" in raw:
        raise CdrError("string contains NUL")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise CdrError("string is not valid UTF-8") from None


def _read_string(buf: bytes, offset: int, what: str) -> tuple[str, int]:
    """The string whose length field is at `offset` (aligned to 4 here), and the offset after it."""
    offset = (offset + 3) & ~3
    if offset + 4 > len(buf):
        raise CdrError(f"{what} past the end")
    (length,) = _UINT32.unpack_from(buf, offset)
    offset += 4
    if length > len(buf) - offset:
        raise CdrError(f"{what} past the end")
    return _string_at(buf, offset, length), offset + length


def _read_header(buf: bytes, view: _StampedView) -> int:
    """Reads the std_msgs/Header at the start of `buf` into `view`; returns the offset after it."""
    if len(buf) < _HEADER_END or not buf.startswith(b"\x00\x01"):
        _check_encapsulation(buf)
        raise CdrError("header past the end")
    view._sec, view._nanosec, length = _TIME_AND_LENGTH.unpack_from(buf, _ORIGIN)
    if length > len(buf) - _HEADER_END:
        raise CdrError("header.frame_id past the end")
    view._frame_id = _string_at(buf, _HEADER_END, length)
    return _HEADER_END + length


def _read_float64s(buf: bytes, offset: int, count: int, what: str) -> np.ndarray:
    """The `count` float64 values from `offset` (aligned to 8 here) as a read-only view of `buf`."""
    offset = ((offset + 3) & ~7) + 4
    if offset + 8 * count > len(buf):
        raise CdrError(f"{what} past the end")
    return np.frombuffer(buf, _F8, count, offset)


class _JointStateLayout:
    """Where the fields of a JointState parsed in full were. A message whose bytes from header.frame_id's
    length to the end of the names are the same (`skeleton`) and whose three counts are the same has this
    layout: only the stamp and the float64 values can differ."""

    __slots__ = ("skeleton", "frame_id", "names", "name_block", "stamp_and_counts", "counts", "end", "grid",
                 "grid_count", "slices")


class JointStateDecoder:
    """Decodes sensor_msgs/JointState bytes; parses the names only when their bytes change.

    While the bytes of the name sequence equal the last ones, `view.name` is the same list object each time
    (so a caller's `names is cached` / `names == cached` is O(1)). A message laid out like the last one (same
    frame_id, names and lengths: the steady state of a topic) is read with one struct.unpack_from and one
    np.frombuffer. `layouts`: how many layouts (and name lists) to remember, for a topic with several
    publishers of different names (/impedance/command with a process per limb); the newest is tried first.
    """

    def __init__(self, layouts: int = 1):
        self._capacity = max(1, int(layouts))
        self._layouts: list[_JointStateLayout] = []  # newest first

    def decode(self, buf) -> JointStateView:
        """JointState bytes (any buffer) -> JointStateView; raises CdrError."""
        buf = _as_bytes(buf)
        if buf.startswith(b"\x00\x01"):
            size = len(buf)
            for layout in self._layouts:
                if size >= layout.end and buf.startswith(layout.skeleton, _STAMP_END):
                    sec, nanosec, n_position, n_velocity, n_effort = layout.stamp_and_counts.unpack_from(buf, _ORIGIN)
                    if (n_position, n_velocity, n_effort) != layout.counts:
                        break
                    view = JointStateView()
                    view._sec, view._nanosec, view._frame_id, view.name = sec, nanosec, layout.frame_id, layout.names
                    values = np.frombuffer(buf, _F8, layout.grid_count, layout.grid)  # read-only, no copy
                    position, velocity, effort = layout.slices
                    view.position, view.velocity, view.effort = values[position], values[velocity], values[effort]
                    return view
        return self._decode_in_full(buf)

    def _decode_in_full(self, buf: bytes) -> JointStateView:
        """decode() of any bytes; remembers the names and the layout for the next messages."""
        view = JointStateView()
        offset = (_read_header(buf, view) + 3) & ~3
        known = next((layout for layout in self._layouts if buf.startswith(layout.name_block, offset)), None)
        if known is not None:
            view.name, name_block = known.names, known.name_block
            offset += len(name_block)
        else:
            view.name, end = self._read_names(buf, offset)
            name_block = buf[offset:end]
            offset = end
        skeleton = buf[_STAMP_END:offset]
        # position, velocity, effort: a uint32 count each, then (if not 0) the values aligned to 8
        grid = ((offset + 3) & ~7) + 4  # every float64 of the message sits at grid + 8 k
        grid_end = grid  # the end of the last value
        count_offsets, counts, slices = [], [], []
        size = len(buf)
        for what in ("position", "velocity", "effort"):
            offset = (offset + 3) & ~3
            if offset + 4 > size:
                raise CdrError(f"{what} past the end")
            (count,) = _UINT32.unpack_from(buf, offset)
            count_offsets.append(offset)
            counts.append(count)
            offset += 4
            if count:
                offset = ((offset + 3) & ~7) + 4
                if count > (size - offset) >> 3:
                    raise CdrError(f"{what} past the end")
                first = (offset - grid) >> 3
                slices.append(slice(first, first + count))
                offset += count << 3
                grid_end = offset
            else:
                slices.append(slice(0, 0))
        values = np.frombuffer(buf, _F8, (grid_end - grid) >> 3, grid)  # read-only, no copy
        view.position, view.velocity, view.effort = values[slices[0]], values[slices[1]], values[slices[2]]

        layout = _JointStateLayout()
        layout.skeleton, layout.frame_id, layout.names, layout.name_block = (skeleton, view._frame_id, view.name,
                                                                             name_block)
        # header.stamp, then the three counts with the bytes between them skipped
        gaps = (count_offsets[0] - _STAMP_END, count_offsets[1] - count_offsets[0] - 4,
                count_offsets[2] - count_offsets[1] - 4)
        layout.stamp_and_counts = struct.Struct("<iI{}xI{}xI{}xI".format(*gaps))
        layout.counts, layout.end = tuple(counts), offset
        layout.grid, layout.grid_count, layout.slices = grid, (grid_end - grid) >> 3, tuple(slices)
        layouts = self._layouts
        layouts[:] = [layout] + [known for known in layouts if known.names is not view.name][:self._capacity - 1]
        return view

    @staticmethod
    def _read_names(buf: bytes, offset: int) -> tuple[list[str], int]:
        """The name sequence whose count is at `offset`, and the offset after its last string."""
        size = len(buf)
        if offset + 4 > size:
            raise CdrError("name past the end")
        (count,) = _UINT32.unpack_from(buf, offset)
        offset += 4
        if count > (size - offset) >> 2:  # each string takes at least its 4-byte length
            raise CdrError("name past the end")
        raw_names = []
        for _ in range(count):
            offset = (offset + 3) & ~3
            if offset + 4 > size:
                raise CdrError("name past the end")
            (length,) = _UINT32.unpack_from(buf, offset)
            start = offset + 4
            offset = start + length
            if offset > size:
                raise CdrError("name past the end")
            if length == 0:  # Fast CDR reads a zero length as the empty string
                raw_names.append(b"")
            elif buf[offset - 1]:
                raise CdrError("string is not NUL-terminated")
            else:
                raw_names.append(buf[start:offset - 1])
        if not raw_names:
            return [], offset
        # One check and one decode for all the names: joined by NUL, they hold count - 1 NULs unless a name
        # has one inside it, and UTF-8 is valid as a whole exactly when it is valid in each piece between NULs.
        joined = b"\0".join(raw_names)
        if joined.count(0) != count - 1:
            raise CdrError("string contains NUL")
        try:
            return joined.decode("utf-8").split("\0"), offset
        except UnicodeDecodeError:
            raise CdrError("string is not valid UTF-8") from None


def decode_imu(buf) -> ImuView:
    """sensor_msgs/Imu bytes (any buffer) -> ImuView; raises CdrError."""
    buf = _as_bytes(buf)
    view = ImuView()
    # orientation, its covariance (9), angular_velocity, its covariance, linear_acceleration, its covariance
    values = _read_float64s(buf, _read_header(buf, view), 4 + 9 + 3 + 9 + 3 + 9, "imu")
    view.orientation = values[0:4]
    view.angular_velocity = values[13:16]
    view.linear_acceleration = values[25:28]
    return view


def decode_wrench_stamped(buf) -> WrenchView:
    """geometry_msgs/WrenchStamped bytes (any buffer) -> WrenchView; raises CdrError."""
    buf = _as_bytes(buf)
    view = WrenchView()
    values = _read_float64s(buf, _read_header(buf, view), 6, "wrench")
    view.force = values[0:3]
    view.torque = values[3:6]
    return view


def decode_odometry(buf) -> OdometryView:
    """nav_msgs/Odometry bytes (any buffer) -> OdometryView; raises CdrError."""
    buf = _as_bytes(buf)
    view = OdometryView()
    view.child_frame_id, offset = _read_string(buf, _read_header(buf, view), "child_frame_id")
    # pose: position, orientation, covariance (36); twist: linear, angular, covariance
    values = _read_float64s(buf, offset, 3 + 4 + 36 + 3 + 3 + 36, "odometry")
    view.position = values[0:3]
    view.orientation = values[3:7]
    view.linear = values[43:46]
    view.angular = values[46:49]
    return view


def decode_clock(buf) -> int:
    """rosgraph_msgs/Clock bytes (any buffer) -> the clock in nanoseconds; raises CdrError."""
    buf = _as_bytes(buf)
    _check_encapsulation(buf)
    if len(buf) < _ORIGIN + _TIME.size:
        raise CdrError("clock past the end")
    sec, nanosec = _TIME.unpack_from(buf, _ORIGIN)
    return sec * 1_000_000_000 + nanosec

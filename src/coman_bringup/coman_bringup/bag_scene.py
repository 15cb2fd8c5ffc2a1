"""What a 3D viewer (Foxglove's 3D panel, RViz) needs to show COMAN from a bag, computed while recording.

The bag recorder (`python -m coman_bringup.bag record DIR --tf`, which `coman demo --bag` runs) hands every
message it records to `RobotScene.on_message`, which writes into the same bag:
- /tf_static (tf2_msgs/TFMessage, offered transient local depth 1): parent -> child of every fixed URDF joint,
  and world -> ik_world once the IK's first reference is recorded. Every /tf_static message is the whole set
  (a late subscriber of `ros2 bag play` gets only the last one).
- /tf (tf2_msgs/TFMessage): world -> Waist from /ground_truth/odom and parent -> child of every movable URDF
  joint, by pinocchio's forward kinematics of coman_description's model (RobotTF), for a /joint_states message
  and the /ground_truth/odom of the same stamp. Every 10 ms of robot time (100 Hz, the rate of /clock): the
  first state (with its odometry) at or after each multiple of 10 ms, so a lost message delays one tick only;
  the states wait for their odometry, which may come steps later on a loaded machine.
  A viewer draws at most ~60 frames/s and the demo's fastest motion (the swing foot's reference, 0.2 m/s)
  moves 2 mm in 10 ms, while a TF per state (1 kHz) would add ~2.9 kB per step of robot time, more than all
  of /joint_states, and ten times the recorder's work.
- /task_targets (visualization_msgs/MarkerArray): the IK's task targets (/cartesian/<task>/current_reference,
  the filtered references it tracks) at the same ticks, whenever one changed since the last message: at a
  tick's stamp each task shows its newest reference stamped at or before it (a tick may be written late, when
  its state waited for its odometry: references of later stamps wait for their tick); a sphere
  for the CoM, a box for the wrists and soles (oriented as the target), in frame `ik_world`; a task without a
  reference for 0.2 s of robot time (the swing foot in double support, every task while the IK is down) is
  deleted.
- /robot_description itself is not written here: the bridge publishes it (transient local), the recorder
  records it like any topic.

`ik_world` is the IK's world frame as the simulation sees it: the IK puts its origin at the midpoint of the
soles in contact, axes those of the IMU's orientation (coman_wbc.base_estimation), i.e. the simulation's
axes. It is taken once, as the ground-truth midpoint of the soles at the tick of the first recorded reference
(an IK restarted in double support finds the same frame); the IK's seed is its own joints' setpoints, so the
two can differ by the compliant stance's deflection (a few mm).

The messages are laid out once as CDR bytes and patched in place with numpy (the rosbags serializer takes
~2.5 ms per 30-transform TFMessage on these machines, the recorder cannot spend that 100 times a second);
tests/test_bag_scene.py checks the bytes against rosbags' serializer.
"""
from __future__ import annotations

import struct
import xml.etree.ElementTree as ET

import numpy as np

from coman_ros.cdr import ENCAPSULATION, CdrError, JointStateDecoder, decode_odometry

TF_PERIOD_NS = 10_000_000  # a /tf every 10 ms of robot time (100 Hz)
# how many steps /joint_states and /ground_truth/odom may arrive apart and still be paired: at the start of a
# recording, as its subscriptions are matched one by one, a fresh clone's demo bag had them >8 steps apart
REORDER_STEPS = 64
MAX_WAITING_TARGETS = 512  # references waiting for their tick (the IK publishes five at 50 Hz: 2 s of them)
TARGET_STALE_NS = 200_000_000  # a task target not refreshed for this long is deleted (IK: 50 Hz)
WORLD, IK_WORLD, BASE = "world", "ik_world", "Waist"
TF_TOPIC, TF_STATIC_TOPIC, TARGETS_TOPIC = "/tf", "/tf_static", "/task_targets"
TFMESSAGE, MARKERARRAY = "tf2_msgs/msg/TFMessage", "visualization_msgs/msg/MarkerArray"
TASKS = ("com", "l_wrist", "r_wrist", "l_sole", "r_sole")
REFERENCE_TOPICS = {f"/cartesian/{task}/current_reference": task for task in TASKS}
_ODOM, _JOINT_STATES = "/ground_truth/odom", "/joint_states"

# marker of each task: (type, scale xyz, colour rgba)
_SPHERE, _CUBE = 2, 1
_ADD, _DELETE = 0, 2
MARKER_STYLE = {
    "com": (_SPHERE, (0.04, 0.04, 0.04), (1.0, 0.85, 0.0, 0.8)),
    "l_wrist": (_CUBE, (0.05, 0.03, 0.015), (0.1, 0.5, 1.0, 0.7)),
    "r_wrist": (_CUBE, (0.05, 0.03, 0.015), (0.1, 0.9, 0.3, 0.7)),
    "l_sole": (_CUBE, (0.08, 0.05, 0.005), (1.0, 0.3, 0.2, 0.7)),
    "r_sole": (_CUBE, (0.08, 0.05, 0.005), (1.0, 0.3, 0.8, 0.7)),
}
MARKER_NS = "task_targets"

_STAMP = struct.Struct("<iI")
_UINT32 = struct.Struct("<I")


# ---------------------------------------------------------------------------------------------- CDR layouts
class _Cdr:
    """A message's bytes built field by field (little-endian CDR, zero padding), remembering offsets."""

    def __init__(self):
        self.buf = bytearray(ENCAPSULATION)

    def _pad(self, alignment: int) -> int:
        self.buf += bytes((-(len(self.buf) - len(ENCAPSULATION))) % alignment)
        return len(self.buf)

    def put(self, fmt: str, *values) -> int:
        """Primitive(s) of one struct format char (aligned to its size); returns the offset of the first."""
        size = struct.calcsize("<" + fmt)
        offset = self._pad(size)
        self.buf += struct.pack("<" + fmt * len(values), *values)
        return offset

    def time(self, sec: int = 0, nanosec: int = 0) -> int:
        offset = self.put("i", sec)
        self.put("I", nanosec)
        return offset

    def string(self, text: str) -> None:
        raw = text.encode()
        self.put("I", len(raw) + 1)
        self.buf += raw + b"\0"

    def float64s(self, values) -> int:
        return self.put("d", *(float(v) for v in values))


class TFMessageEncoder:
    """tf2_msgs/TFMessage of fixed (parent, child) pairs, one stamp for all: `encode(t_ns, values)` with
    `values` (n, 7) = translation xyz, rotation quaternion xyzw per pair."""

    def __init__(self, pairs):
        self.pairs = list(pairs)
        cdr = _Cdr()
        cdr.put("I", len(self.pairs))
        stamps, values = [], []
        for parent, child in self.pairs:
            stamps.append(cdr.time())
            cdr.string(parent)
            cdr.string(child)
            values.append(cdr.float64s((0, 0, 0, 0, 0, 0, 1)))
        self._buf = cdr.buf
        self._i32 = np.frombuffer(self._buf, "<i4")  # every offset here is a multiple of 4 from byte 0
        self._u32 = np.frombuffer(self._buf, "<u4")
        self._f8 = np.frombuffer(self._buf, "<f8", offset=len(ENCAPSULATION))  # doubles sit at 4 + 8 k
        self._sec = np.array(stamps) // 4
        self._values = ((np.array(values) - len(ENCAPSULATION)) // 8)[:, None] + np.arange(7)

    def encode(self, t_ns: int, values: np.ndarray) -> bytes:
        sec, nanosec = divmod(int(t_ns), 1_000_000_000)
        self._i32[self._sec] = sec
        self._u32[self._sec + 1] = nanosec
        self._f8[self._values] = values
        return bytes(self._buf)


class MarkerArrayEncoder:
    """visualization_msgs/MarkerArray with one marker per task (ns MARKER_NS, id = its index in `tasks`),
    frame `frame_id`; `encode(t_ns, poses, active)`: poses (n, 7) xyz + quaternion xyzw, an inactive task's
    marker is a DELETE."""

    def __init__(self, tasks, frame_id: str):
        self.tasks = list(tasks)
        cdr = _Cdr()
        cdr.put("I", len(self.tasks))
        stamps, actions, poses = [], [], []
        for k, task in enumerate(self.tasks):
            kind, scale, rgba = MARKER_STYLE[task]
            stamps.append(cdr.time())  # header
            cdr.string(frame_id)
            cdr.string(MARKER_NS)
            cdr.put("i", k)  # id
            cdr.put("i", kind)  # type
            actions.append(cdr.put("i", _ADD))  # action
            poses.append(cdr.float64s((0, 0, 0, 0, 0, 0, 1)))  # pose
            cdr.float64s(scale)
            cdr.put("f", *rgba)  # color
            cdr.time()  # lifetime 0: until replaced or deleted
            cdr.put("B", 0)  # frame_locked
            cdr.put("I", 0)  # points
            cdr.put("I", 0)  # colors
            cdr.string("")  # texture_resource
            cdr.time()  # texture: sensor_msgs/CompressedImage (header, format, data)
            cdr.string("")
            cdr.string("")
            cdr.put("I", 0)
            cdr.put("I", 0)  # uv_coordinates
            cdr.string(task)  # text (unused by boxes and spheres: names the task for a reader)
            cdr.string("")  # mesh_resource
            cdr.string("")  # mesh_file: filename, data
            cdr.put("I", 0)
            cdr.put("B", 0)  # mesh_use_embedded_materials
        self._buf = cdr.buf
        self._padded = self._buf + bytes((4 - len(self._buf)) % 8)  # the views need 4 + 8 k bytes
        self._i32 = np.frombuffer(self._padded, "<i4")
        self._u32 = np.frombuffer(self._padded, "<u4")
        self._f8 = np.frombuffer(self._padded, "<f8", offset=len(ENCAPSULATION))
        self._size = len(self._buf)
        self._sec = np.array(stamps) // 4
        self._action = np.array(actions) // 4
        self._pose = ((np.array(poses) - len(ENCAPSULATION)) // 8)[:, None] + np.arange(7)

    def encode(self, t_ns: int, poses: np.ndarray, active: np.ndarray) -> bytes:
        sec, nanosec = divmod(int(t_ns), 1_000_000_000)
        self._i32[self._sec] = sec
        self._u32[self._sec + 1] = nanosec
        self._i32[self._action] = np.where(active, _ADD, _DELETE)
        self._f8[self._pose] = poses
        return bytes(self._padded[:self._size])


def decode_pose_stamped(buf) -> tuple[int, str, np.ndarray]:
    """geometry_msgs/PoseStamped bytes -> (stamp [ns], frame_id, [x y z qx qy qz qw]); raises CdrError."""
    buf = bytes(buf)
    if len(buf) < 16 or not buf.startswith(b"\x00\x01"):
        raise CdrError("not a little-endian CDR PoseStamped")
    sec, nanosec = _STAMP.unpack_from(buf, 4)
    (length,) = _UINT32.unpack_from(buf, 12)
    end = 16 + length
    offset = end + (-(end - 4)) % 8
    if length == 0 or offset + 56 > len(buf) or buf[end - 1]:
        raise CdrError("PoseStamped past the end")
    return sec * 1_000_000_000 + nanosec, buf[16:end - 1].decode(), np.frombuffer(buf, "<f8", 7, offset).copy()


# ---------------------------------------------------------------------------------------------- kinematics
def urdf_joints(urdf_path) -> list[tuple[str, str, str, str]]:
    """(name, type, parent link, child link) of every URDF joint, in file order."""
    root = ET.parse(urdf_path).getroot()
    return [(j.get("name"), j.get("type"), j.find("parent").get("link"), j.find("child").get("link"))
            for j in root.findall("joint")]


def _quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a * b of quaternions [x y z w] (n, 4)."""
    va, wa, vb, wb = a[:, :3], a[:, 3:], b[:, :3], b[:, 3:]
    return np.hstack([wa * vb + wb * va + np.cross(va, vb), wa * wb - np.sum(va * vb, axis=1, keepdims=True)])


class RobotTF:
    """parent -> child transforms of the URDF joints, from pinocchio's model of the URDF (coman_description).

    A joint's transform is where pinocchio's forward kinematics puts its child link's BODY frame in its parent
    link's: for a movable joint, a constant placement (its value at q = 0) times the rotation about the joint's
    axis by q. Both constants are read from `framesForwardKinematics` once (at q = 0 and q = 1 rad), and checked
    against it at a random configuration; then a tick is three numpy operations for all 29 joints (the
    quaternion q0 * (axis sin(q/2), cos(q/2)) is linear in sin and cos), instead of ~30 us of Python per frame
    to read and combine pinocchio's placements (`update` = `transforms_by_fk` within 1e-12, tests/test_bag_scene.py).
    """

    def __init__(self):
        import pinocchio as pin

        from coman_description import build_pinocchio_model, load_description, model_joint_index

        self._pin = pin
        self.desc = load_description()
        self.model = build_pinocchio_model()
        self.data = self.model.createData()
        self.idx_q, _ = model_joint_index(self.model)
        self.q = pin.neutral(self.model)
        joints = urdf_joints(self.desc.urdf)
        self.moving = [(p, c) for _, kind, p, c in joints if kind != "fixed"]
        self.fixed = [(p, c) for _, kind, p, c in joints if kind == "fixed"]
        self.links = list(self.desc.frames)
        self._fid = {link: self.model.getFrameId(link, pin.FrameType.BODY) for link in self.links}
        # the movable joints in the project's joint order (that of the joints' values)
        child_of = {name: c for name, kind, _, c in joints if kind != "fixed"}
        order = {c: k for k, c in enumerate(child_of[n] for n in self.desc.joint_names)}
        self._joint_of_pair = np.array([order[c] for _, c in self.moving])
        self.static_values = self.transforms_by_fk(self.fixed, np.zeros(self.desc.n_joints))
        at_zero = self.transforms_by_fk(self.moving, np.zeros(self.desc.n_joints))
        at_one = self.transforms_by_fk(self.moving, np.ones(self.desc.n_joints))
        self._t0, self._q0 = at_zero[:, :3], at_zero[:, 3:]
        # axis of each joint, in its child's frame: the rotation from q = 0 to q = 1 rad is about it by 1 rad
        axes = []
        for k in range(len(self.moving)):
            r0 = pin.Quaternion(*self._q0[k][[3, 0, 1, 2]]).toRotationMatrix()
            r1 = pin.Quaternion(*at_one[k, 3:][[3, 0, 1, 2]]).toRotationMatrix()
            axes.append(pin.log3(r0.T @ r1))
        axes = np.array(axes)
        if not (np.allclose(np.linalg.norm(axes, axis=1), 1.0, atol=1e-9)
                and np.allclose(at_one[:, :3], self._t0, atol=1e-12)):
            raise ValueError("a movable URDF joint that is not a revolute joint at its child link's origin")
        self._a = _quaternion_product(self._q0, np.hstack([axes, np.zeros((len(axes), 1))]))
        self._dynamic = np.zeros((1 + len(self.moving), 7))
        self._dynamic[1:, :3] = self._t0
        probe = np.random.default_rng(0).uniform(-1.0, 1.0, self.desc.n_joints)
        by_fk = self.transforms_by_fk(self.moving, probe)
        fast = self.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), probe)[1:]
        same_rotation = np.abs(np.sum(by_fk[:, 3:] * fast[:, 3:], axis=1))  # |cos(angle / 2)|: q and -q alike
        if not (np.allclose(by_fk[:, :3], fast[:, :3], atol=1e-12) and np.allclose(same_rotation, 1.0, atol=1e-12)):
            raise ValueError("joint transforms disagree with pinocchio's forward kinematics")

    def transforms_by_fk(self, pairs, joints, base=(0, 0, 0, 0, 0, 0, 1)) -> np.ndarray:
        """(n, 7) [x y z qx qy qz qw] of parent^-1 * child of each (parent, child) link pair, by
        pinocchio's framesForwardKinematics at `joints` (project order)."""
        pin, model, data = self._pin, self.model, self.data
        q = pin.neutral(model)
        q[:7] = base
        q[self.idx_q] = joints
        pin.framesForwardKinematics(model, data, q)
        out = np.zeros((len(pairs), 7))
        for k, (p, c) in enumerate(pairs):
            m = data.oMf[self._fid[p]].actInv(data.oMf[self._fid[c]])
            out[k, :3] = m.translation
            out[k, 3:] = pin.Quaternion(m.rotation).coeffs()
        return out

    def update(self, base_xyz, base_xyzw, joints) -> np.ndarray:
        """(1 + moving, 7): world -> Waist (the base pose, quaternion normalized), then each movable joint's
        parent -> child for `joints` (project order). The array is reused."""
        out = self._dynamic
        out[0, :3] = base_xyz
        out[0, 3:] = np.asarray(base_xyzw) / np.linalg.norm(base_xyzw)
        half = 0.5 * np.asarray(joints)[self._joint_of_pair][:, None]
        out[1:, 3:] = self._a * np.sin(half) + self._q0 * np.cos(half)
        return out

    def soles_midpoint(self, base, joints) -> np.ndarray:
        """World midpoint of l_sole and r_sole for the base [x y z qx qy qz qw] and `joints` (project order)."""
        pin, model, data = self._pin, self.model, self.data
        q = pin.neutral(model)
        q[:7] = base
        q[3:7] /= np.linalg.norm(q[3:7])
        q[self.idx_q] = joints
        pin.framesForwardKinematics(model, data, q)
        return 0.5 * (data.oMf[self._fid["l_sole"]].translation + data.oMf[self._fid["r_sole"]].translation)


# ---------------------------------------------------------------------------------------------- the scene
def _stamp_of(data) -> int | None:
    """header.stamp [ns] of little-endian CDR bytes whose first field is a Time, else None."""
    if len(data) < 12 or data[1] != 1:
        return None
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


class RobotScene:
    """Writes /tf, /tf_static and /task_targets into `bag` (a coman_bringup.bag.BagWriter) from the messages
    the recorder hands to `on_message`. `log_time()`: log time in --wall mode (None: log time = the stamp)."""

    topics = (TF_TOPIC, TF_STATIC_TOPIC, TARGETS_TOPIC)

    def __init__(self, bag, log_time=None):
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        self.bag = bag
        self._log_time = log_time  # callable () -> ns, or None for the messages' own stamps
        self.tf = RobotTF()
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        stream = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        for topic, kind, qos in ((TF_STATIC_TOPIC, TFMESSAGE, latched), (TF_TOPIC, TFMESSAGE, stream),
                                 (TARGETS_TOPIC, MARKERARRAY, stream)):
            if not bag.add_topic(topic, kind, qos):
                raise RuntimeError(f"{kind} is not in rosbags' type store")
        self._tf = TFMessageEncoder([(WORLD, BASE)] + self.tf.moving)
        self._static_pairs = list(self.tf.fixed)
        self._markers = MarkerArrayEncoder(TASKS, IK_WORLD)
        self._js = JointStateDecoder()
        self._js_index = None  # (names list, index of each project joint in it)
        self._odom: dict[int, bytes] = {}  # the latest /ground_truth/odom messages by stamp
        # /joint_states due for a TF, waiting for their odometry (stamp -> bytes, the newest REORDER_STEPS): the
        # two topics' messages of one step may arrive in either order, and many steps apart on a loaded machine
        self._pending: dict[int, bytes] = {}
        self._last_tf_ns: int | None = None
        self._last_state = None  # (base, joints) of the last TF
        self._targets = np.zeros((len(TASKS), 7))
        self._targets[:, 6] = 1.0
        self._target_ns = np.full(len(TASKS), -1, dtype=np.int64)  # stamp of each task's shown reference
        # references received and not shown yet, as received (task index, stamp, pose): each is shown from the
        # first tick at or after its stamp
        self._future_targets: list[tuple[int, int, np.ndarray]] = []
        self._new_target = False
        self._shown = np.zeros(len(TASKS), dtype=bool)
        self.ik_world: np.ndarray | None = None
        self.counts = {topic: 0 for topic in self.topics}
        self._write_static(0)

    def _time(self, stamp_ns: int) -> int:
        return stamp_ns if self._log_time is None else self._log_time()

    def _write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        self.bag.write(topic, self._time(stamp_ns), data)
        self.counts[topic] += 1

    def _write_static(self, stamp_ns: int) -> None:
        pairs, values = list(self._static_pairs), [self.tf.static_values]
        if self.ik_world is not None:
            pairs.append((WORLD, IK_WORLD))
            values.append(np.array([[*self.ik_world, 0.0, 0.0, 0.0, 1.0]]))
        self._write(TF_STATIC_TOPIC, stamp_ns, TFMessageEncoder(pairs).encode(stamp_ns, np.vstack(values)))

    def on_message(self, topic: str, data: bytes) -> None:
        if topic == _JOINT_STATES:
            stamp = _stamp_of(data)
            if stamp is None:
                return
            if self._last_tf_ns is not None and stamp < self._last_tf_ns:
                self._last_tf_ns = None  # the robot's clock went back (a restarted bridge): start again
                self._target_ns[:] = -1
                self._future_targets.clear()
                self._pending.clear()
            if self._last_tf_ns is None or stamp >= (self._last_tf_ns // TF_PERIOD_NS + 1) * TF_PERIOD_NS:
                self._pending[stamp] = bytes(data)
                if len(self._pending) > REORDER_STEPS:
                    del self._pending[min(self._pending)]
                self._try_tick()
        elif topic == _ODOM:
            stamp = _stamp_of(data)
            if stamp is None:
                return
            self._odom[stamp] = bytes(data)
            if len(self._odom) > REORDER_STEPS:
                del self._odom[min(self._odom)]
            self._try_tick()
        elif topic in REFERENCE_TOPICS:
            try:
                stamp, frame_id, pose = decode_pose_stamped(data)
            except (CdrError, UnicodeDecodeError):
                return
            if frame_id != WORLD:
                return
            k = TASKS.index(REFERENCE_TOPICS[topic])
            self._future_targets.append((k, stamp, pose))
            if len(self._future_targets) > MAX_WAITING_TARGETS:  # (no ticks: show the oldest rather than grow)
                self._show_target(*self._future_targets.pop(0))

    def _show_target(self, k: int, stamp: int, pose: np.ndarray) -> None:
        self._targets[k] = pose
        self._target_ns[k] = stamp
        self._new_target = True

    def _try_tick(self) -> None:
        ready = [t for t in self._pending if t in self._odom]
        if not ready:
            return
        stamp = min(ready)  # the first state of the tick that has its odometry
        js_bytes = self._pending[stamp]
        next_tick = (stamp // TF_PERIOD_NS + 1) * TF_PERIOD_NS
        for t in [t for t in self._pending if t < next_tick]:  # (one TF per tick; later states wait for theirs)
            del self._pending[t]
        try:
            js = self._js.decode(js_bytes)
            odom = decode_odometry(self._odom[stamp])
        except CdrError:
            return
        if len(js.position) != len(js.name):
            return
        if self._js_index is None or self._js_index[0] is not js.name:
            lookup = {n: i for i, n in enumerate(js.name)}
            if not all(n in lookup for n in self.tf.desc.joint_names):
                return
            self._js_index = (js.name, np.array([lookup[n] for n in self.tf.desc.joint_names]))
        joints = np.asarray(js.position)[self._js_index[1]]
        if not (np.isfinite(joints).all() and np.isfinite(odom.position).all() and np.isfinite(odom.orientation).all()):
            return
        values = self.tf.update(odom.position, odom.orientation, joints)
        self._last_state = (np.concatenate([odom.position, odom.orientation]), joints.copy())
        self._last_tf_ns = stamp
        self._write(TF_TOPIC, stamp, self._tf.encode(stamp, values))
        self._tick_targets(stamp)

    def _tick_targets(self, stamp: int) -> None:
        if self._future_targets:
            due = [ref for ref in self._future_targets if ref[1] <= stamp]
            if due:
                for ref in due:  # (in the order received)
                    self._show_target(*ref)
                self._future_targets = [ref for ref in self._future_targets if ref[1] > stamp]
        active = (self._target_ns >= 0) & (self._target_ns >= stamp - TARGET_STALE_NS)
        if not (self._new_target or (active != self._shown).any()):
            return
        if active.any() and self.ik_world is None:
            self.ik_world = self.tf.soles_midpoint(*self._last_state)
            self._write_static(stamp)
        self._new_target = False
        self._shown = active
        self._write(TARGETS_TOPIC, stamp, self._markers.encode(stamp, self._targets, active))

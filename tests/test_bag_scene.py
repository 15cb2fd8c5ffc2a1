"""coman_bringup.bag_scene without DDS: its CDR layouts against rosbags' serializer, and the scene it writes into a
bag (TF tree, forward kinematics, task targets) from synthetic /joint_states, /ground_truth/odom and references."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from rosbags.typesys import Stores, get_typestore

from coman_bringup.bag import BagWriter, bag_info, read_messages
from coman_bringup.bag_scene import (MARKER_NS, MARKER_STYLE, TASKS, TF_PERIOD_NS, MarkerArrayEncoder, RobotScene,
                                     RobotTF, TFMessageEncoder, decode_pose_stamped, urdf_joints)
from coman_description import build_pinocchio_model, load_description, model_joint_index
from coman_ros.cdr import JointStateEncoder, OdometryEncoder

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types
DESC = load_description()
RNG = np.random.default_rng(7)


def _time(t_ns):
    return T["builtin_interfaces/msg/Time"](sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def _header(t_ns, frame_id):
    return T["std_msgs/msg/Header"](stamp=_time(t_ns), frame_id=frame_id)


def _unit_quaternions(n):
    q = RNG.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_tf_message_bytes_are_rosbags_bytes():
    pairs = [("world", "Waist"), ("Waist", "b"), ("a_longer_parent_name", "c"), ("x", "y_z")]
    enc = TFMessageEncoder(pairs)
    for t_ns in (0, 1_234_567_891, 3_000_000_000):
        values = np.hstack([RNG.normal(size=(len(pairs), 3)), _unit_quaternions(len(pairs))])
        transforms = [T["geometry_msgs/msg/TransformStamped"](
            header=_header(t_ns, p), child_frame_id=c,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=v[0], y=v[1], z=v[2]),
                rotation=T["geometry_msgs/msg/Quaternion"](x=v[3], y=v[4], z=v[5], w=v[6])))
            for (p, c), v in zip(pairs, values)]
        expected = bytes(STORE.serialize_cdr(T["tf2_msgs/msg/TFMessage"](transforms=transforms),
                                             "tf2_msgs/msg/TFMessage"))
        assert enc.encode(t_ns, values) == expected


def test_marker_array_bytes_are_rosbags_bytes():
    enc = MarkerArrayEncoder(TASKS, "ik_world")
    for t_ns, active in ((5_000_000, np.array([1, 1, 1, 0, 0], bool)),
                         (7_010_000_000, np.array([0, 1, 0, 1, 0], bool))):
        poses = np.hstack([RNG.normal(size=(len(TASKS), 3)), _unit_quaternions(len(TASKS))])
        markers = []
        for k, task in enumerate(TASKS):
            kind, scale, rgba = MARKER_STYLE[task]
            p = poses[k]
            markers.append(T["visualization_msgs/msg/Marker"](
                header=_header(t_ns, "ik_world"), ns=MARKER_NS, id=k, type=kind, action=0 if active[k] else 2,
                pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
                                                 orientation=T["geometry_msgs/msg/Quaternion"](x=p[3], y=p[4], z=p[5],
                                                                                               w=p[6])),
                scale=T["geometry_msgs/msg/Vector3"](x=scale[0], y=scale[1], z=scale[2]),
                color=T["std_msgs/msg/ColorRGBA"](r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]),
                lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False,
                points=[], colors=[], texture_resource="",
                texture=T["sensor_msgs/msg/CompressedImage"](header=_header(0, ""), format="",
                                                             data=np.zeros(0, np.uint8)),
                uv_coordinates=[], text=task, mesh_resource="",
                mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
                mesh_use_embedded_materials=False))
        expected = bytes(STORE.serialize_cdr(T["visualization_msgs/msg/MarkerArray"](markers=markers),
                                             "visualization_msgs/msg/MarkerArray"))
        assert enc.encode(t_ns, poses, active) == expected


def test_pose_stamped_decodes_as_rosbags_wrote_it():
    for frame in ("world", "", "r_wrist"):
        msg = T["geometry_msgs/msg/PoseStamped"](
            header=_header(2_500_000_001, frame),
            pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=0.1, y=-0.2, z=0.3),
                                             orientation=T["geometry_msgs/msg/Quaternion"](x=0, y=0, z=0.6, w=0.8)))
        raw = bytes(STORE.serialize_cdr(msg, "geometry_msgs/msg/PoseStamped"))
        stamp, frame_id, pose = decode_pose_stamped(raw)
        assert (stamp, frame_id) == (2_500_000_001, frame) and pose.tolist() == [0.1, -0.2, 0.3, 0, 0, 0.6, 0.8]
        with pytest.raises(ValueError):
            decode_pose_stamped(raw[:-8])


def test_every_urdf_joint_is_in_the_tf_and_every_link_hangs_from_world():
    tf = RobotTF()
    joints = urdf_joints(DESC.urdf)
    assert len(tf.moving) == DESC.n_joints == 29 and len(tf.moving) + len(tf.fixed) == len(joints)
    parents = {c: p for p, c in [("world", "Waist")] + tf.moving + tf.fixed}
    assert len(parents) == 1 + len(joints) and set(parents) | {"world"} == set(DESC.frames) | {"world"}


def test_joint_transforms_equal_pinocchio_forward_kinematics_over_the_joint_ranges():
    tf = RobotTF()
    for _ in range(50):
        q = RNG.uniform(DESC.lower, DESC.upper)
        by_fk = tf.transforms_by_fk(tf.moving, q)
        fast = tf.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), q)[1:]
        np.testing.assert_allclose(fast[:, :3], by_fk[:, :3], rtol=0, atol=1e-12)
        # the same rotation: q and -q alike
        np.testing.assert_allclose(np.abs(np.sum(fast[:, 3:] * by_fk[:, 3:], axis=1)), 1.0, rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------------------------- the scene
def _pose_stamped(t_ns, xyz):
    msg = T["geometry_msgs/msg/PoseStamped"](
        header=_header(t_ns, "world"),
        pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=xyz[0], y=xyz[1], z=xyz[2]),
                                         orientation=T["geometry_msgs/msg/Quaternion"](x=0, y=0, z=0, w=1)))
    return bytes(STORE.serialize_cdr(msg, "geometry_msgs/msg/PoseStamped"))


def world_poses(static, dynamic):
    """{link: pin.SE3 in world} from (parent, child, [x y z qx qy qz qw]) triples, walking down from world."""
    children = {}
    for parent, child, v in list(static) + list(dynamic):
        children.setdefault(parent, []).append((child, v))
    poses, todo = {"world": pin.SE3.Identity()}, ["world"]
    while todo:
        parent = todo.pop()
        for child, v in children.get(parent, []):
            assert child not in poses, f"{child} has two parents"
            poses[child] = poses[parent] * pin.XYZQUATToSE3(np.asarray(v, float))
            todo.append(child)
    return poses


def _triples(msg):
    return [(t.header.frame_id, t.child_frame_id,
             [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z,
              t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w])
            for t in msg.transforms]


def test_scene_writes_tf_at_100_hz_equal_to_forward_kinematics_and_the_targets(tmp_path):
    bag = BagWriter(tmp_path / "b")
    scene = RobotScene(bag)
    js = JointStateEncoder(DESC.joint_names)
    odom = OdometryEncoder("world", "Waist")
    states = {}
    for step in range(0, 451):
        t_ns = step * 1_000_000
        q = DESC.home + 0.05 * np.sin(0.01 * step + np.arange(DESC.n_joints))
        base = np.array([0.01 * step * 1e-3, 0.002, 0.5, *(_unit_quaternions(1)[0] * [0.05, 0.05, 0.05, 1])])
        base[3:] /= np.linalg.norm(base[3:])
        states[t_ns] = (q, base)
        js.set_stamp(t_ns)
        np.copyto(js.position, q)
        odom.set_stamp(t_ns)
        np.copyto(odom.position, base[:3])
        np.copyto(odom.orientation, base[3:])
        order = [("/joint_states", js.data()), ("/ground_truth/odom", odom.data())]
        if step % 3 == 0:
            order.reverse()  # either may reach the recorder first
        for topic, data in order:
            scene.on_message(topic, data)
        if 100 <= step <= 250 and step % 20 == 0:  # the IK's r_wrist target at 50 Hz for 150 ms, then none
            target = _pose_stamped(t_ns, [0.3, -0.2, 0.1 + step * 1e-4])
            scene.on_message("/cartesian/r_wrist/current_reference", target)
    bag.close()
    info = bag_info(tmp_path / "b")
    assert info["topics"]["/tf"]["count"] == 46  # t = 0, 10, ..., 450 ms
    model = build_pinocchio_model()
    data = model.createData()
    idx_q, _ = model_joint_index(model)
    static = None
    tf_stamps = []
    for topic, t_log, msg in read_messages(tmp_path / "b", topics={"/tf", "/tf_static"}):
        if topic == "/tf_static":
            static = _triples(msg)
            continue
        stamps = {(t.header.stamp.sec, t.header.stamp.nanosec) for t in msg.transforms}
        t_ns = msg.transforms[0].header.stamp.sec * 1_000_000_000 + msg.transforms[0].header.stamp.nanosec
        assert len(stamps) == 1 and t_log == t_ns
        tf_stamps.append(t_ns)
        poses = world_poses(static, _triples(msg))
        assert set(DESC.frames) <= set(poses)
        q_joints, base = states[t_ns]
        qp = pin.neutral(model)
        qp[:7] = base
        qp[idx_q] = q_joints
        pin.framesForwardKinematics(model, data, qp)
        for link in DESC.frames:
            expected = data.oMf[model.getFrameId(link, pin.FrameType.BODY)]
            assert np.linalg.norm(poses[link].translation - expected.translation) < 1e-9, link
            assert np.linalg.norm(pin.log3(poses[link].rotation.T @ expected.rotation)) < 1e-9, link
    assert tf_stamps == [k * TF_PERIOD_NS for k in range(46)]
    markers = [(t, msg) for _, t, msg in read_messages(tmp_path / "b", topics={"/task_targets"})]
    k = TASKS.index("r_wrist")
    shown = [(t, m.markers[k]) for t, m in markers]
    assert all(m.ns == MARKER_NS and m.header.frame_id == "ik_world" for _, m in shown)
    added = [t for t, m in shown if m.action == 0]
    # a target goes out at the first TF tick after it arrived (here the next one: it came after the tick's state)
    assert added == [110_000_000 + k * 20_000_000 for k in range(8)]
    deleted = [t for t, m in shown if m.action == 2]
    assert deleted == [450_000_000]  # the first tick more than 0.2 s after the last target (240 ms)
    assert all(m.markers[j].action == 2 for _, m in markers for j in range(len(TASKS)) if j != k)
    last_added = [m for t, m in shown if t == 250_000_000][0]
    assert [last_added.pose.position.x, last_added.pose.position.y, last_added.pose.position.z] == [0.3, -0.2, 0.124]
    # world -> ik_world: the soles' midpoint at the first target's tick, in a /tf_static holding every fixed joint
    statics = [msg for _, _, msg in read_messages(tmp_path / "b", topics={"/tf_static"})]
    assert len(statics) == 2 and len(statics[1].transforms) == len(statics[0].transforms) + 1
    ik = [t for t in statics[1].transforms if t.child_frame_id == "ik_world"][0]
    q_joints, base = states[110_000_000]
    qp[:7], qp[idx_q] = base, q_joints
    pin.framesForwardKinematics(model, data, qp)
    mid = 0.5 * (data.oMf[model.getFrameId("l_sole")].translation + data.oMf[model.getFrameId("r_sole")].translation)
    v = ik.transform.translation
    np.testing.assert_allclose([v.x, v.y, v.z], mid, atol=1e-12)
    assert ik.header.frame_id == "world"


def _feed_with_late_odometry(path, steps: int, late_steps: int, each_step=None) -> None:
    """A bag of `steps` 1 kHz joint states of the home posture whose odometry reaches the scene `late_steps` steps
    late; `each_step(scene, step)` may add messages after each step's joint state."""
    bag = BagWriter(path)
    scene = RobotScene(bag)
    js = JointStateEncoder(DESC.joint_names)
    np.copyto(js.position, DESC.home)
    odom = OdometryEncoder("world", "Waist")
    odom.orientation[3] = 1.0
    late = []
    for step in range(steps):
        t_ns = step * 1_000_000
        js.set_stamp(t_ns)
        scene.on_message("/joint_states", js.data())
        odom.set_stamp(t_ns)
        late.append(odom.data())
        if len(late) > late_steps:
            scene.on_message("/ground_truth/odom", late.pop(0))
        if each_step is not None:
            each_step(scene, step)
    for data in late:
        scene.on_message("/ground_truth/odom", data)
    bag.close()


def test_scene_ticks_every_10ms_when_the_odometry_comes_steps_after_the_joint_states(tmp_path):
    """On a loaded machine a step's /ground_truth/odom can reach the recorder after the next steps' joint states:
    each TF still comes from the state at its tick (the states wait for their odometry), one per 10 ms."""
    _feed_with_late_odometry(tmp_path / "b", steps=101, late_steps=3)
    stamps = [msg.transforms[0].header.stamp.sec * 1_000_000_000 + msg.transforms[0].header.stamp.nanosec
              for _, _, msg in read_messages(tmp_path / "b", topics={"/tf"})]
    assert stamps == [k * TF_PERIOD_NS for k in range(11)]


def test_a_late_tick_shows_the_target_of_its_stamp_not_a_newer_one(tmp_path):
    """The states wait for their odometry: on a loaded recorder a tick may be written after references of later
    stamps arrived (a demo bag showed at 13.58 s a CoM target stamped 13.656 s). Each tick shows, per task, the
    newest reference stamped at or before it."""
    def com_target(scene, step):  # the IK's CoM target at 250 Hz, its x = its stamp [s], on time
        if step % 4 == 0:
            scene.on_message("/cartesian/com/current_reference", _pose_stamped(step * 1_000_000, [step * 1e-3, 0, 0.5]))

    _feed_with_late_odometry(tmp_path / "b", steps=201, late_steps=30, each_step=com_target)
    k = TASKS.index("com")
    shown = [(t, m.markers[k]) for _, t, m in read_messages(tmp_path / "b", topics={"/task_targets"})]
    assert len(shown) >= 15  # (a tick writes its markers when a target changed: most of the 21)
    for t, marker in shown:
        assert marker.action == 0
        stamp_s = marker.pose.position.x
        # at or before the tick, and the newest such (the targets come every 4 ms)
        assert t * 1e-9 - 0.004 - 1e-9 < stamp_s <= t * 1e-9 + 1e-9, (t, stamp_s)

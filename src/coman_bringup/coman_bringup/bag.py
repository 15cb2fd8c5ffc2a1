"""Record every topic of the graph as a ROS 2 bag (rosbag2 directory: metadata.yaml + one MCAP file).

Written with `rosbags` (PyPI, maintained; no rosbag2 needed), so `ros2 bag info/play DIR` on a machine with
ROS 2 and Foxglove (the .mcap file) read it. The recorder is its own process (`python -m coman_bringup.bag
record DIR`), a plain subscriber like any other: it discovers topics as they appear (every 0.2 s of wall time),
subscribes to each with `raw=True` (the serialized CDR bytes go to the file as they came, nothing is decoded)
and a QoS compatible with its publishers, and writes them as they arrive.

Log time of a message: by default the robot's clock (sim time: the latest stamp of /clock or /joint_states it
has seen; 0 before the first), as `ros2 bag record --use-sim-time` does, so that the bag's timeline is the
simulation's and `ros2 bag play` replays it at the simulated rate; `--wall` for the receive wall time.

`--tf` (what `coman demo --bag` passes): the recorder also writes /tf, /tf_static and /task_targets markers,
computed from the /joint_states, /ground_truth/odom and /cartesian/<task>/current_reference it records
(coman_bringup.bag_scene), so that Foxglove's 3D panel or RViz shows COMAN moving with its targets (the URDF:
/robot_description, which the bridge publishes and the bag records). Those three topics of the graph, if any
node published them, are then not recorded.

  python -m coman_bringup.bag record DIR [--wall] [--tf] [--ros-args ...]  (SIGTERM/SIGINT: close the bag, exit)
  python -m coman_bringup.bag info DIR                                 (what `ros2 bag info` shows)
"""
from __future__ import annotations

import argparse
import importlib
import signal
import struct
import sys
import time
import traceback
from pathlib import Path

# topics whose header stamp (first field, after the 4-byte CDR encapsulation) is the robot's clock
CLOCK_TOPICS = ("/clock", "/joint_states")
DISCOVERY_PERIOD_S = 0.2
DEPTH = 1000


def message_class(type_name: str):
    """'sensor_msgs/msg/JointState' -> the rclpy message class."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def _qos_for(publishers):
    """A subscriber QoS that matches every publisher: reliable unless one is best effort, transient local only
    if all are (late-joining recorders still get e.g. /rosout's history), deep enough to absorb bursts."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
    latched = bool(publishers) and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                       for p in publishers)
    return QoSProfile(depth=DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _rosbags_qos(profile):
    """rclpy QoSProfile -> rosbags Qos (the offered_qos_profiles of metadata.yaml, used by `ros2 bag play`)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    return Qos(history=QosHistory(int(profile.history)), depth=int(profile.depth),
               reliability=QosReliability(int(profile.reliability)),
               durability=QosDurability(int(profile.durability)),
               deadline=QosTime(0, 0), lifespan=QosTime(0, 0), liveliness=QosLiveliness(int(profile.liveliness)),
               liveliness_lease_duration=QosTime(0, 0), avoid_ros_namespace_conventions=False)


class BagWriter:
    """A rosbag2 (MCAP storage) being written: connections added as topics appear, raw CDR messages."""

    def __init__(self, path: Path):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        self.path = Path(path)
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(self.path, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self.closed = False

    def add_topic(self, topic: str, type_name: str, qos_profile=None) -> bool:
        """False (and nothing added) if the message type is not known to the type store."""
        if type_name not in self.typestore.fielddefs:
            return False
        offered = [_rosbags_qos(qos_profile)] if qos_profile is not None else []
        self.connections[topic] = self.writer.add_connection(topic, type_name, typestore=self.typestore,
                                                             offered_qos_profiles=offered)
        self.counts[topic] = 0
        return True

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        self.writer.write(self.connections[topic], log_time_ns, data)
        self.counts[topic] += 1

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.writer.close()


def run_recorder(path: Path, wall_time: bool = False, args=None, tf: bool = False) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from coman_ros.run import make_executor

    rclpy.init(args=args)
    node = rclpy.create_node("bag_recorder")
    bag = BagWriter(path)
    clock = {"ns": 0}
    subscriptions = {}
    skipped = set()
    scene = None
    if tf:
        from coman_bringup.bag_scene import RobotScene

        scene = RobotScene(bag, log_time=time.time_ns if wall_time else None)

    def on_message(topic, data):
        nonlocal scene
        if topic in CLOCK_TOPICS and len(data) >= 12:
            sec, nanosec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
            clock["ns"] = max(clock["ns"], sec * 1_000_000_000 + nanosec)
        bag.write(topic, time.time_ns() if wall_time else clock["ns"], data)
        if scene is not None:
            try:
                scene.on_message(topic, data)
            except Exception:  # the recording goes on without the scene
                node.get_logger().error("bag: /tf and /task_targets stopped:\n" + traceback.format_exc())
                scene = None

    def discover():
        for topic, types in node.get_topic_names_and_types():
            if topic in subscriptions or topic in skipped:
                continue
            if scene is not None and topic in scene.topics:
                skipped.add(topic)
                node.get_logger().warning(f"{topic}: written by this recorder (--tf); the graph's not recorded")
                continue
            if len(types) != 1:
                skipped.add(topic)
                node.get_logger().warning(f"{topic}: {len(types)} types ({', '.join(types)}); not recorded")
                continue
            publishers = node.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # only subscribers so far: wait for a publisher, whose QoS we must match
            qos = _qos_for(publishers)
            try:
                cls = message_class(types[0])
            except (ImportError, AttributeError, ValueError):
                cls = None
            if cls is None or not bag.add_topic(topic, types[0], publishers[0].qos_profile):
                skipped.add(topic)
                node.get_logger().warning(f"{topic}: type {types[0]} unknown here; not recorded")
                continue
            subscriptions[topic] = node.create_subscription(cls, topic, lambda m, t=topic: on_message(t, m), qos,
                                                            raw=True)
            node.get_logger().info(f"recording {topic} [{types[0]}]")

    node.create_timer(DISCOVERY_PERIOD_S, discover)
    executor = make_executor()
    executor.add_node(node)
    stop = {"flag": False}
    # SIGTERM / SIGINT: stop spinning and close the bag (rclpy's own handler would shut the context down first,
    # which is also fine: the loop ends either way and the bag is closed in `finally`)
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.__setitem__("flag", True))
    node.get_logger().info(f"bag: recording every topic to {path} (MCAP; log time = "
                           f"{'wall clock' if wall_time else 'robot clock'})")
    try:
        while rclpy.ok() and not stop["flag"]:
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        bag.close()
        if scene is not None:
            node.get_logger().info("bag: " + ", ".join(f"{n} {t}" for t, n in scene.counts.items())
                                   + " messages computed (--tf)")
        total = sum(bag.counts.values())
        node.get_logger().info(f"bag: {total} messages on {len(bag.counts)} topics written to {path}")
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# ---------------------------------------------------------------------------------------------- reading
def bag_info(path) -> dict:
    """What `ros2 bag info` shows: storage, duration, start/end (s), and per topic its type and count."""
    from rosbags.rosbag2 import Reader

    with Reader(Path(path)) as reader:
        topics = {c.topic: {"type": c.msgtype, "count": c.msgcount} for c in reader.connections}
        import yaml

        meta = yaml.safe_load((Path(path) / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        storage = meta["storage_identifier"]
        files = sorted(p.name for p in Path(path).iterdir() if p.suffix in (".mcap", ".db3"))
        return {"storage": storage, "messages": reader.message_count, "start_s": reader.start_time * 1e-9,
                "end_s": reader.end_time * 1e-9, "duration_s": reader.duration * 1e-9, "files": files,
                "topics": topics}


def read_messages(path, topics=None, limit: int | None = None):
    """(topic, log time [ns], deserialized message) in log-time order, decoded with rosbags' type store."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(Path(path)) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for k, (conn, t, raw) in enumerate(reader.messages(connections=conns)):
            if limit is not None and k >= limit:
                return
            yield conn.topic, t, store.deserialize_cdr(raw, conn.msgtype)


def _print_info(path) -> int:
    info = bag_info(path)
    print(f"Files:             {', '.join(info['files'])}")
    print(f"Storage id:        {info['storage']}")
    print(f"Duration:          {info['duration_s']:.3f} s")
    print(f"Start:             {info['start_s']:.3f} s")
    print(f"End:               {info['end_s']:.3f} s")
    print(f"Messages:          {info['messages']}")
    print("Topic information:")
    for topic, t in sorted(info["topics"].items()):
        print(f"  {topic:40s} {t['type']:40s} {t['count']:8d}")
    return 0


def main(argv=None) -> int:
    argv = list(sys.argv if argv is None else argv)
    from rclpy.utilities import remove_ros_args

    parser = argparse.ArgumentParser(prog="python -m coman_bringup.bag", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record", help="record every topic until SIGTERM/SIGINT")
    rec.add_argument("path", help="bag directory to create (must not exist)")
    rec.add_argument("--wall", action="store_true", help="log time = receive wall time (default: robot clock)")
    rec.add_argument("--tf", action="store_true", help="also write /tf, /tf_static (from /joint_states and "
                     "/ground_truth/odom) and /task_targets markers (the IK's current references)")
    info = sub.add_parser("info", help="topics, types, counts, duration")
    info.add_argument("path")
    opts = parser.parse_args(remove_ros_args(argv)[1:])
    if opts.command == "info":
        return _print_info(opts.path)
    return run_recorder(Path(opts.path), wall_time=opts.wall, args=argv, tf=opts.tf)


if __name__ == "__main__":
    raise SystemExit(main())

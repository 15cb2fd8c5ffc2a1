"""`coman demo` end to end: one shortened run of the real graph (lockstep, every node its own process, the bag
recorder too), then its summary, recorded series and bag are checked; plus the bag writer and the support-polygon
helpers without DDS.

The run: stand 1 s, posture_beta 1 -> 0.5, the balance phase (CoM over the right foot, swing_foot:=l_sole, the
left foot 5 cm up and down, back to double support) and the IK's kill -9 / restart during a wrist motion; the
teleop wrist phase is left out for time (the restart phase drives the wrist through /cmd_vel too).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rosbags  # noqa: F401  (requirements.txt pins it: a missing one fails here, it is not skipped)

from coman_bringup.bag import BagWriter, bag_info, read_messages
from coman_bringup.report import frame_positions, ground_truth_series
from coman_bringup.support import polygon_margin, support_geometry
from coman_description import load_description
from coman_ros.limb_command import COMMAND_TOPIC

DESC = load_description()
DEMO_TIMEOUT_S = 420.0  # wall; a run takes ~2 min on the 2 shared cores


class DemoRun:
    def __init__(self, out: Path):
        self.out = out
        self.bag = out / "bag"
        self.log = out / "demo.log"
        self.returncode = None
        self.run_dir = None
        self.summary = None
        self.series = None

    def start(self, domain: int):
        argv = [sys.executable, "-m", "coman_bringup.demo", "--phases", "beta,balance,restart", "--stand", "1.0",
                "--beta", "0.5", "--beta-settle", "1.5", "--lift-hold", "0.4", "--settle", "0.3", "--out", str(self.out),
                "--domain", str(domain), "--bag", str(self.bag),
                "--mode", "lockstep"]  # as the docstring says: one state per step (the bag's counts), load-independent
        with open(self.log, "wb") as log:
            t0 = time.monotonic()
            proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                                    env=dict(os.environ, PYTHONUNBUFFERED="1"))
            try:
                self.returncode = proc.wait(DEMO_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()  # its own session: the graph's children are stopped by the demo's finally, if alive
                proc.wait()
            self.wall_s = time.monotonic() - t0
        runs = sorted(self.out.glob("*-demo"))
        if runs:
            self.run_dir = runs[-1]
            path = self.run_dir / "summary.json"
            if path.exists():
                self.summary = json.loads(path.read_text())
            npz = self.run_dir / "series.npz"
            if npz.exists():
                self.series = dict(np.load(npz))
        return self

    def explain(self) -> str:
        return self.log.read_text()[-6000:] if self.log.exists() else "no demo log"


@pytest.fixture(scope="module")
def demo(tmp_path_factory, demo_domain):
    # demo_domain (conftest) is outside the per-test domains of all xdist workers: no other graph test shares it.
    run = DemoRun(tmp_path_factory.mktemp("demo")).start(demo_domain)
    assert run.summary is not None, f"no summary.json (rc {run.returncode}):\n{run.explain()}"
    return run


def _marks(series) -> dict:
    return dict(zip(series["mark_names"].tolist(), series["mark_times"].tolist()))


def _errors_mm(series, task, t0, t1):
    a = series[f"error_{task}"]
    sel = (a[:, 0] >= t0) & (a[:, 0] <= t1)
    return 1e3 * np.linalg.norm(a[sel, 1:4], axis=1)


# ============================================================================================ the demo run
def test_demo_summary_robot_standing_and_restart_without_jump(demo):
    s = demo.summary
    assert demo.returncode == 0, demo.explain()
    assert "error" not in s, s.get("error")
    assert s["fell"] is False
    assert s["phases"] == ["stand", "beta", "balance", "restart"]
    assert s["sim_time_s"] > 8.0 and 0.0 < s["real_time_factor"] < 5.0
    assert s["pelvis_height_drop_mm"] < 20.0  # single support sinks the compliant stance leg a few mm
    assert s["max_foot_slip_mm"] < 5.0
    # README: the restarted IK's first solution within 5e-4 rad of the held setpoints (measured 2.2e-6 - 1.6e-5)
    assert s["restart_jump_rad"] < 5e-4, s["restart_jump_rad"]
    assert 1.9 < s["ik_down_s"] < 5.0  # killed for 2 s, then the new process's start-up
    assert s["ik_tick_p50_us"] > 0 and s["ik_tick_p99_us"] >= s["ik_tick_p50_us"] and s["ik_failed_cycles"] == 0
    for task in ("l_wrist", "r_wrist", "com"):
        assert s["max_task_error"][task]["position_mm"] < 2.0, (task, s["max_task_error"])
    # the swing foot's reference moves at up to 0.2 m/s (the IK's filter): level 1 lags it by ~2 mm at most
    assert s["max_task_error"]["l_sole"]["position_mm"] < 5.0, s["max_task_error"]
    labels = [label for _, label in s["events"]]
    assert any(label.startswith("kill -9 wbc") for label in labels)
    assert any(label.startswith("restart wbc") for label in labels)
    for name in ("task_errors", "support_polygon", "tau_gravity", "torques", "ik_tick_times"):
        assert (demo.run_dir / f"{name}.png").stat().st_size > 10_000, name


def test_beta_switch_lowers_gravity_torques_while_wrists_and_com_hold(demo):
    s, series = demo.summary, demo.series
    before, after = s["tau_gravity_norm_before_Nm"], s["tau_gravity_norm_after_Nm"]
    assert after <= 0.90 * before, (before, after)  # measured 6.61 -> 5.86 N m (-11 %)
    m = _marks(series)
    # README: the IK holds the wrists and the CoM within 0.005 mm through the switch, ramped over
    # posture_beta_ramp_s = 0.5 s (measured 0.0006 mm in this shortened run; a step left 0.02-0.037 mm, with the
    # joints at their velocity limits: docs/wbc.md)
    for task in ("l_wrist", "r_wrist", "com"):
        err = _errors_mm(series, task, m["beta"], m["beta_settled"])
        assert len(err) > 20 and err.max() < 0.005, (task, err.max())
    # in the simulation (ground truth) too: the posture changes, the wrists and the CoM stay, within 0.25 mm here
    # (measured 0.06 mm with the ramp; a step shook the compliant robot by 0.27-0.50 mm in this shortened scenario,
    # whose 1 s stand leaves it still settling)
    js, odom = series["joint_states"], series["odom"]
    picks = odom[[np.searchsorted(odom[:, 0], m["beta"] - 0.05), np.searchsorted(odom[:, 0], m["beta_settled"]) - 1]]
    frames = frame_positions(js, picks, frames=("l_wrist", "r_wrist"))
    truth = ground_truth_series(js, picks, period_s=0.0)
    for name, p in list(frames.items()) + [("com", truth["com"])]:
        assert np.linalg.norm(p[1] - p[0]) < 0.25e-3, (name, p[1] - p[0])
    assert truth["tau_g_norm"][1] < 0.9 * truth["tau_g_norm"][0]


def test_swing_foot_rises_5cm_and_comes_back_down_with_the_robot_standing(demo):
    s, series = demo.summary, demo.series
    m = _marks(series)
    truth = ground_truth_series(series["joint_states"], series["odom"], period_s=0.01)
    t, z = truth["t"], truth["l_sole"][:, 2]
    z0 = z[np.searchsorted(t, m["lift"])]
    up = (t >= m["lifted"]) & (t <= m["down"])
    assert up.any() and np.abs(z[up] - z0 - 0.05).max() < 0.005, (z[up] - z0).min()  # 5 cm +- 5 mm, held
    after = (t >= m["touchdown"] + 0.2) & (t <= m["swing_end"])
    assert np.abs(z[after] - z0).max() < 0.002  # back on the floor
    assert s["swing_foot_touchdown_offset_mm"] < 5.0
    # the left foot carried (nearly) nothing while up, and both feet carry the robot again at the end
    fl, fr = series["ft_l_ankle"], series["ft_r_ankle"]
    air_l = (fl[:, 0] >= m["lifted"]) & (fl[:, 0] <= m["down"])
    air_r = (fr[:, 0] >= m["lifted"]) & (fr[:, 0] <= m["down"])
    assert fl[air_l, 3].max() < 5.0 and fr[air_r, 3].min() > 250.0
    assert fl[-1, 3] > 80.0 and fr[-1, 3] > 80.0
    assert s["single_support_com_margin_mm"] > 20.0  # CoM inside the right sole all the while
    assert s["fell"] is False


def test_demo_bag_reads_back_with_every_topic_and_its_messages(demo):
    s = demo.summary
    info = bag_info(demo.bag)
    assert info["storage"] == "mcap" and info["files"] == ["bag.mcap"]
    topics = info["topics"]
    expected = {"/joint_states": "sensor_msgs/msg/JointState", "/clock": "rosgraph_msgs/msg/Clock",
                "/imu/data": "sensor_msgs/msg/Imu", "/ground_truth/odom": "nav_msgs/msg/Odometry",
                "/cartesian/solution": "sensor_msgs/msg/JointState", "/cmd_vel": "geometry_msgs/msg/Twist",
                "/cartesian/r_wrist/velocity_reference": "geometry_msgs/msg/TwistStamped",
                "/cartesian/l_sole/reference": "geometry_msgs/msg/PoseStamped",
                "/cartesian/com/task_error": "std_msgs/msg/Float64MultiArray",
                "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
                "/parameter_events": "rcl_interfaces/msg/ParameterEvent", "/rosout": "rcl_interfaces/msg/Log"}
    expected[COMMAND_TOPIC] = "sensor_msgs/msg/JointState"
    for ft in ("l_ankle", "r_ankle", "l_arm", "r_arm"):
        expected[f"/ft/{ft}"] = "geometry_msgs/msg/WrenchStamped"
    for topic, kind in expected.items():
        assert topics.get(topic, {}).get("type") == kind, (topic, topics.get(topic))
    # log time = the robot's clock: the bag spans the run, and the 1 kHz topics have one message per step
    sim = s["sim_time_s"]
    assert abs(info["end_s"] - sim) < 0.5
    steps = sim * 1000.0
    # (the five limbs in one process: one /impedance/command per step) from the recorder's first message of the
    # topic: it subscribes as it discovers them, and the lockstep robot may have taken its first few hundred steps
    # by then (a fresh clone's bag began at 0.414 s)
    for topic in ["/joint_states", "/ground_truth/odom", "/imu/data", COMMAND_TOPIC]:
        first_s = next(iter(read_messages(demo.bag, topics={topic})))[1] * 1e-9
        recorded = (sim - first_s) * 1000.0
        assert first_s < 1.0 and 0.97 * recorded <= topics[topic]["count"] <= steps + 200, \
            (topic, topics[topic]["count"], first_s, steps)
    # /clock: every 10 steps, and at 100 Hz of wall time while the bridge holds t = 0 for the limbs to answer
    assert 0.97 * sim * 100 <= topics["/clock"]["count"] <= sim * 100 + 1000
    # the IK's solutions: as many as the IK processes say they published (their /diagnostics tick counts, summed
    # over the two processes; each process's last second is not reported yet: at most 250 more each), with the
    # 1 kHz topics' tolerance for a starved recorder. Not a rate: how many ticks the IK gets through depends on
    # the machine's load, what it published does not depend on the bag.
    reported = s["ik_ticks_reported"]
    assert s["ik_processes"] == 2 and reported > 0
    assert 0.97 * reported <= topics["/cartesian/solution"]["count"] <= reported + 250 * s["ik_processes"], \
        (topics["/cartesian/solution"]["count"], reported)
    assert topics["/cartesian/l_sole/reference"]["count"] == 2  # up and down
    assert topics["/cmd_vel"]["count"] > 10
    # messages decode; the last joint state names the 29 joints at the end of the run
    last = None
    for topic, t_ns, msg in read_messages(demo.bag, topics={"/joint_states"}):
        last = (t_ns, msg)
    assert list(last[1].name) == list(DESC.joint_names) and len(last[1].position) == 29
    stamp = last[1].header.stamp.sec + 1e-9 * last[1].header.stamp.nanosec
    assert abs(stamp - t_ns * 1e-9) < 0.01


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _xyzquat(t) -> np.ndarray:
    v, r = t.transform.translation, t.transform.rotation
    return np.array([v.x, v.y, v.z, r.x, r.y, r.z, r.w])


def test_demo_bag_shows_the_robot_in_3d_one_tf_tree_its_forward_kinematics_and_the_targets(demo):
    """What Foxglove's 3D panel needs (coman_bringup.bag_scene): /robot_description, /tf + /tf_static (one tree
    of every URDF link under world at every /tf, poses = pinocchio's forward kinematics of the recorded state),
    /task_targets at the IK's references, in ik_world where the robot's frames are."""
    import pinocchio as pin

    from coman_bringup.bag_scene import TARGET_STALE_NS, TASKS, TF_PERIOD_NS
    from coman_description import build_pinocchio_model, model_joint_index, urdf_path

    topics = bag_info(demo.bag)["topics"]
    assert topics["/robot_description"] == {"type": "std_msgs/msg/String", "count": 1}
    for topic, kind in (("/tf", "tf2_msgs/msg/TFMessage"), ("/tf_static", "tf2_msgs/msg/TFMessage"),
                        ("/task_targets", "visualization_msgs/msg/MarkerArray")):
        assert topics.get(topic, {}).get("type") == kind, (topic, topics.get(topic))
    references = {f"/cartesian/{task}/current_reference": task for task in TASKS}
    states, bases, tfs, statics, markers = {}, {}, [], [], []
    refs = {task: [] for task in TASKS}
    description = None
    for topic, _, msg in read_messages(demo.bag, topics={"/robot_description", "/joint_states", "/ground_truth/odom",
                                                         "/tf", "/tf_static", "/task_targets", *references}):
        if topic == "/joint_states":
            states[_ns(msg.header.stamp)] = msg
        elif topic == "/ground_truth/odom":
            p, o = msg.pose.pose.position, msg.pose.pose.orientation
            bases[_ns(msg.header.stamp)] = np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w])
        elif topic == "/tf":
            tfs.append((msg, statics[-1] if statics else None))
        elif topic == "/tf_static":
            statics.append(msg)
        elif topic == "/task_targets":
            markers.append(msg)
        elif topic == "/robot_description":
            description = msg.data
        else:
            refs[references[topic]].append((_ns(msg.header.stamp), msg.pose))
    assert description == urdf_path().read_text()  # the bridge's, the file pinocchio and MuJoCo load

    # one tree rooted at world holding every URDF link, at every /tf (with the /tf_static in effect then)
    links, checked, stamps = set(DESC.frames), set(), []
    for msg, static in tfs:
        assert static is not None, "a /tf before any /tf_static"
        stamp = {_ns(t.header.stamp) for t in msg.transforms}
        assert len(stamp) == 1 and len(msg.transforms) == 1 + DESC.n_joints
        stamps.append(stamp.pop())
        pairs = tuple((t.header.frame_id, t.child_frame_id) for t in list(static.transforms) + list(msg.transforms))
        if pairs in checked:
            continue
        parent = dict((child, par) for par, child in pairs)
        assert len(parent) == len(pairs), "a frame with two parents"
        assert links <= set(parent), links - set(parent)
        for link in parent:
            frame, hops = link, 0
            while frame != "world":
                frame, hops = parent[frame], hops + 1
                assert hops <= len(parent), f"{link}: a cycle"
        checked.add(pairs)
    # every 10 ms of robot time from the first recorded state with its ground-truth pose (the recorder subscribes
    # as it discovers the topics: the robot may have taken its first steps by then) to the end, each from a
    # recorded state and pose of its stamp
    start, end = min(set(states) & set(bases)), max(states)
    assert stamps == sorted(set(stamps)) and stamps[0] <= start + TF_PERIOD_NS and stamps[-1] >= end - 5 * TF_PERIOD_NS
    assert len(stamps) >= 0.95 * (end - start) / TF_PERIOD_NS, (len(stamps), start, end)
    assert all(t in states and t in bases for t in stamps)

    # every link's pose from /tf + /tf_static = pinocchio's forward kinematics of the recorded state (every 5th)
    model = build_pinocchio_model()
    data = model.createData()
    idx_q, _ = model_joint_index(model)
    fids = {link: model.getFrameId(link, pin.FrameType.BODY) for link in DESC.frames}

    def truth(t):
        msg = states[t]
        assert list(msg.name) == list(DESC.joint_names)
        q = pin.neutral(model)
        q[:7] = bases[t]
        q[idx_q] = msg.position
        pin.framesForwardKinematics(model, data, q)
        return q

    worst = [0.0, 0.0]
    for k, (msg, static) in enumerate(tfs):
        if k % 5 and k != len(tfs) - 1:
            continue
        truth(stamps[k])
        children = {}
        for t in list(static.transforms) + list(msg.transforms):
            children.setdefault(t.header.frame_id, []).append((t.child_frame_id, pin.XYZQUATToSE3(_xyzquat(t))))
        poses, todo = {"world": pin.SE3.Identity()}, ["world"]
        while todo:
            frame = todo.pop()
            for child, m in children.get(frame, []):
                poses[child] = poses[frame] * m
                todo.append(child)
        for link, fid in fids.items():
            expected = data.oMf[fid]
            worst[0] = max(worst[0], float(np.linalg.norm(poses[link].translation - expected.translation)))
            worst[1] = max(worst[1], float(np.linalg.norm(pin.log3(poses[link].rotation.T @ expected.rotation))))
    assert worst[0] < 1e-4 and worst[1] < 1e-4, worst  # 0.1 mm, 0.1 mrad (computed from the same model: ~1e-15)

    # ik_world: the ground-truth midpoint of the soles at the first targets, in the last (complete) /tf_static
    (ik,) = [t for t in statics[-1].transforms if t.child_frame_id == "ik_world"]
    assert ik.header.frame_id == "world" and len(statics[-1].transforms) == len(statics[0].transforms) + 1
    first = min(_ns(m.markers[0].header.stamp) for m in markers)
    truth(first)
    mid = 0.5 * (data.oMf[fids["l_sole"]].translation + data.oMf[fids["r_sole"]].translation)
    np.testing.assert_allclose(_xyzquat(ik), [*mid, 0.0, 0.0, 0.0, 1.0], rtol=0, atol=1e-9)
    ik_world = _xyzquat(ik)[:3]

    # the targets: each shown marker is one of its task's recorded references (at most 0.25 s old); none while the
    # IK is dead; the swing foot's only around the swing; where the robot's frames are: median within 3 mm (the
    # compliant robot's own offsets, measured 0.95-1.13 mm in two of these runs, 0.15-0.21 mm in one without the
    # balance phase; the IK's world is 10.8 mm away from the simulation's in x, ik_world takes that out)
    m = _marks(demo.series)
    by_task = {task: {} for task in TASKS}  # position -> the stamps of the references there
    for task in TASKS:
        for t, p in refs[task]:
            by_task[task].setdefault((p.position.x, p.position.y, p.position.z), []).append(t)
    shown = {task: [] for task in TASKS}
    offsets = {"r_wrist": [], "l_wrist": [], "com": []}
    for k, msg in enumerate(markers):
        assert [mk.id for mk in msg.markers] == list(range(len(TASKS)))
        t = _ns(msg.markers[0].header.stamp)
        for task, mk in zip(TASKS, msg.markers):
            assert mk.ns == "task_targets" and mk.header.frame_id == "ik_world" and mk.action in (0, 2)
            if mk.action != 0:
                continue
            p = mk.pose.position
            seen = by_task[task].get((p.x, p.y, p.z), [])
            assert any(t - 250_000_000 <= r <= t + 50_000_000 for r in seen), (task, t, seen[:3])
            shown[task].append(t * 1e-9)
        if k % 5 == 0 and t in states and t in bases:
            q = truth(t)
            frame = {"r_wrist": data.oMf[fids["r_wrist"]].translation, "l_wrist": data.oMf[fids["l_wrist"]].translation,
                     "com": pin.centerOfMass(model, data, q)}
            for task in offsets:
                mk = msg.markers[TASKS.index(task)]
                if mk.action == 0:
                    target = ik_world + [mk.pose.position.x, mk.pose.position.y, mk.pose.position.z]
                    offsets[task].append(float(np.linalg.norm(target - frame[task])))
    for task in ("com", "l_wrist", "r_wrist"):
        assert shown[task], task
        # the IK is down: its marker goes TARGET_STALE_NS after the killed IK's last reference (stamped up to ~0.1 s
        # after the kill's mark, which is the recorder's newest state and lags) and stays away until the restart
        last = max(r for r, _ in refs[task] if r * 1e-9 < m["restart"]) * 1e-9
        assert last < m["kill"] + 0.25, (task, last, m["kill"])
        gone = last + (TARGET_STALE_NS + 2 * TF_PERIOD_NS) * 1e-9
        assert not [t for t in shown[task] if gone < t < m["restart"]], (task, last)
        assert len(offsets[task]) > 20 and np.median(offsets[task]) < 3e-3, (task, np.median(offsets[task]))
    assert any(m["lifted"] <= t <= m["down"] for t in shown["l_sole"])
    # the swing foot's marker only around the swing: the IK publishes its reference while it is the swing foot
    # (until the parameter change that ends the swing took effect: some ms of robot time after the scenario
    # asked, more on a loaded machine), and a marker goes TARGET_STALE_NS after its task's last reference, at a
    # /tf tick
    sole_refs = [r * 1e-9 for r, _ in refs["l_sole"]]
    assert sole_refs and m["swing"] - 0.05 <= min(sole_refs) and max(sole_refs) <= m["swing_end"] + 0.25, \
        (m["swing"], m["swing_end"], min(sole_refs), max(sole_refs))
    last_shown = max(sole_refs) + (TARGET_STALE_NS + 2 * TF_PERIOD_NS) * 1e-9
    assert all(m["swing"] - 0.05 <= t <= last_shown for t in shown["l_sole"]), (max(shown["l_sole"]), last_shown)
    assert not shown["r_sole"]  # the right foot stays the stance foot


# ============================================================================================ without DDS
def test_bag_writer_round_trip_of_raw_cdr(tmp_path):
    bag = BagWriter(tmp_path / "b")
    assert bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    assert bag.add_topic("/note", "std_msgs/msg/String")
    assert not bag.add_topic("/mystery", "no_pkg/msg/Nothing")
    store = bag.typestore
    T = store.types
    for k in range(5):
        header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=k, nanosec=0), frame_id="")
        msg = T["sensor_msgs/msg/JointState"](header=header, name=["a", "b"], position=np.array([float(k), -k]),
                                              velocity=np.zeros(2), effort=np.zeros(2))
        bag.write("/joint_states", k * 1_000_000_000, bytes(store.serialize_cdr(msg, "sensor_msgs/msg/JointState")))
    note = store.serialize_cdr(T["std_msgs/msg/String"](data="hello"), "std_msgs/msg/String")
    bag.write("/note", 2_500_000_000, bytes(note))
    bag.close()
    info = bag_info(tmp_path / "b")
    assert info["topics"] == {"/joint_states": {"type": "sensor_msgs/msg/JointState", "count": 5},
                              "/note": {"type": "std_msgs/msg/String", "count": 1}}
    assert (tmp_path / "b" / "metadata.yaml").exists() and info["storage"] == "mcap"
    got = [(topic, t, msg) for topic, t, msg in read_messages(tmp_path / "b")]
    assert [topic for topic, _, _ in got] == ["/joint_states"] * 3 + ["/note"] + ["/joint_states"] * 2
    assert got[3][2].data == "hello" and list(got[-1][2].position) == [4.0, -4.0]


def test_support_geometry_soles_are_20_by_10_cm_and_the_margin_is_signed():
    g = support_geometry(DESC.home)
    for sole in ("l_sole", "r_sole"):
        c = g[sole]["corners"]
        assert np.linalg.norm(c[0] - c[1]) == pytest.approx(0.10, abs=1e-6)  # width
        assert np.linalg.norm(c[1] - c[2]) == pytest.approx(0.20, abs=1e-6)  # length
        assert np.abs(c[:, 2]).max() < 1e-3  # on the floor of the IK's world
    assert g["l_sole"]["centre"][1] == pytest.approx(-g["r_sole"]["centre"][1], abs=1e-6)  # about the midpoint
    r = g["r_sole"]
    assert polygon_margin(r["centre"], r["corners"]) == pytest.approx(0.05, abs=1e-6)
    assert polygon_margin(g["com"], r["corners"]) < 0  # at home the CoM is between the feet, not over one


class Series:
    """A recorder's `array` over series given as arrays (a recorded run without DDS)."""

    def __init__(self, **arrays):
        self.arrays = arrays

    def array(self, key):
        return self.arrays.get(key, np.zeros((0, 1)))


def test_ik_down_time_runs_to_the_first_solution_of_the_restarted_ik_not_the_newest():
    from coman_bringup.demo import ik_down_time

    q = np.zeros(DESC.n_joints)
    old = [np.concatenate(([t], q)) for t in np.arange(9.0, 10.185, 0.004)]  # killed at 10.185
    new = [np.concatenate(([t], q + 1e-6)) for t in 12.449 + 0.004 * np.arange(60)]  # first at 12.449
    solutions = np.array(old + new)
    # the demo's wait for the first new solution returned with 60 of them recorded (the newest at 12.685)
    assert ik_down_time(solutions, len(old), 10.185) == pytest.approx(12.449 - 10.185, abs=1e-9)
    with pytest.raises(ValueError):
        ik_down_time(solutions[:len(old)], len(old), 10.185)


def diagnostics_rows(*lifetimes):
    """/diagnostics 'wbc: cycle' rows [t, ticks, failures, p50, p99, model, qp], one per second of each IK
    process; each lifetime a list of (ticks, failures), its counters from zero as an IK process reports them."""
    rows, t = [], 0.0
    for life in lifetimes:
        for ticks, failures in life:
            t += 1.0
            rows.append([t, ticks, failures, 3000.0, 30000.0, 100.0, 2000.0])
    return np.array(rows)


def test_ik_failed_cycles_and_ticks_are_summed_over_the_ik_processes():
    from coman_bringup.report import ik_lifetimes, ik_tick_times

    # 3 failures in the first process, 2 in the restarted one (its counters start from 0 again), 1 in the third,
    # whose first report (no tick) was lost: its counters are lower than the second one's last
    d = diagnostics_rows([(0, 0), (250, 1), (500, 3), (612, 3)], [(0, 0), (250, 2), (500, 2)], [(250, 1), (400, 1)])
    assert [len(life) for life in ik_lifetimes(d)] == [4, 3, 2]
    summary = ik_tick_times(Series(diagnostics=d))
    assert summary["ik_failed_cycles"] == 3 + 2 + 1  # the max of the counters said 3
    assert summary["ik_ticks_reported"] == 612 + 500 + 400 and summary["ik_processes"] == 3
    assert summary["ik_diagnostics"] == 7  # the reports that cover ticks
    one = ik_tick_times(Series(diagnostics=diagnostics_rows([(0, 0), (250, 0), (500, 4)])))
    assert one["ik_failed_cycles"] == 4 and one["ik_processes"] == 1

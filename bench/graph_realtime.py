"""Benchmark: the whole robot graph (bridge + the five limbs' impedance nodes [+ the IK at 250 Hz]) on this machine.

The limbs run in one process (coman_impedance.host), or with `--limb-processes` (and always for a baseline
that predates the host) one process each.

For each run it prints the real-time factor, CPU per process (user+system from /proc over the window), the
watchdog trips and paced waits the bridge logged, whether COMAN fell, and the latency from /joint_states to
each limb's command. The CPU window comes first, with only `--echo`'s passive typed subscriber of /joint_states
and /ground_truth/odom attached (what `ros2 topic echo` costs; its CPU is printed apart from the graph's); the
latency window follows, with this process subscribed to /joint_states and the limbs' commands (raw), so that its
own load does not count in the CPU figures.

    .venv/bin/python bench/graph_realtime.py [--mode paced|realtime|lockstep] [--ik] [--echo] [--seconds 20]
    .venv/bin/python bench/graph_realtime.py --mode realtime --ik --echo --baseline af825e9 --rounds 2

`--baseline REF` runs the graph of git commit REF (a temporary worktree; its nodes and config files) and of this
checkout alternately, `--rounds` times each, in one run: the ratios hold while the machine's speed drifts. A
baseline that has no `--mode` of this checkout (paced) runs in realtime mode. Figures: docs/benchmarks.md.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from coman_bringup.env import apply_to_this_process
from coman_bringup.processes import Graph
from coman_description import LIMBS, load_description

CLK = os.sysconf("SC_CLK_TCK")
ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("coman_description", "coman_ros", "coman_sim_bridge", "coman_impedance", "coman_wbc", "coman_bringup")
from coman_bringup.report import FALL_HEIGHT_DROP_M  # noqa: E402  (the demo's rule: a pelvis this much lower is down)
ECHO = """
import rclpy, sys
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node("bench_echo")
node.create_subscription(JointState, "/joint_states", lambda m: None, 10)
# (best effort: it matches the sensor streams whether their writers are reliable, before 2026-12-20, or not)
node.create_subscription(Odometry, "/ground_truth/odom", lambda m: None, qos_profile_sensor_data)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK


class Probe:
    """This process's view of the graph: /clock and /ground_truth/odom sampled (newest, no callbacks) for the
    real-time factor and the pelvis; later, /joint_states and the limbs' commands for the latency."""

    def __init__(self, domain: int):
        import rclpy
        from nav_msgs.msg import Odometry
        from rclpy.qos import qos_profile_sensor_data
        from rosgraph_msgs.msg import Clock

        from coman_ros.sampled import InputSampler

        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("bench_probe", context=self.context)
        self.sampler = InputSampler(self.node)
        self.clock = self.sampler.subscribe(Clock, "/clock", 1, raw=True)
        self.odom = self.sampler.subscribe(Odometry, "/ground_truth/odom", qos_profile_sensor_data, raw=True)
        self.robot_time = -1.0
        self.start_pelvis_z = None
        self.lowest_pelvis_z = float("inf")

    def sample(self) -> None:
        from coman_ros.cdr import decode_clock, decode_odometry

        data = self.clock.take()
        if data is not None:
            self.robot_time = decode_clock(data) * 1e-9
        data = self.odom.take()
        if data is not None:
            pelvis_z = float(decode_odometry(data).position[2])
            if self.start_pelvis_z is None:
                self.start_pelvis_z = pelvis_z
            self.lowest_pelvis_z = min(self.lowest_pelvis_z, pelvis_z)

    def watch(self, seconds: float) -> tuple[float, float]:
        """Sample at 20 Hz for `seconds`; (robot time, wall time) elapsed."""
        self.sample()
        t0, w0 = self.robot_time, time.perf_counter()
        end = w0 + seconds
        while time.perf_counter() < end:
            time.sleep(0.05)
            self.sample()
        return self.robot_time - t0, time.perf_counter() - w0

    def latencies(self, seconds: float) -> dict[str, np.ndarray]:
        """/joint_states -> each limb's command [s], both received here (raw, EventsExecutor). The commands come on
        /impedance/command (one message per impedance process, coman_ros.limb_command), or on one topic per limb
        in trees before it (a --baseline): both are read."""
        from sensor_msgs.msg import JointState

        from coman_ros.cdr import JointStateDecoder
        from coman_ros.limb_command import COMMAND_TOPIC, CommandLayouts
        from coman_ros.run import make_executor

        arrivals: dict[int, float] = {}
        result = {limb: [] for limb in LIMBS}
        decoders = {topic: JointStateDecoder(len(LIMBS)) for topic in ("js", "command") + LIMBS}
        layouts = CommandLayouts(load_description())

        def on_js(data):
            arrivals[decoders["js"].decode(data).stamp_ns] = time.perf_counter()

        def on_cmd(limb, data):
            t0 = arrivals.get(decoders[limb].decode(data).stamp_ns)
            if t0 is not None:
                result[limb].append(time.perf_counter() - t0)

        def on_command(data):
            msg = decoders["command"].decode(data)
            t0, layout = arrivals.get(msg.stamp_ns), layouts.of(msg.name)
            if t0 is not None and not isinstance(layout, str):
                for limb in layout[0]:
                    result[limb].append(time.perf_counter() - t0)

        subs = [self.node.create_subscription(JointState, "/joint_states", on_js, 10, raw=True),
                self.node.create_subscription(JointState, COMMAND_TOPIC, on_command, 10, raw=True)]
        subs += [self.node.create_subscription(JointState, f"/impedance/{limb}/command",
                                               lambda d, k=limb: on_cmd(k, d), 10, raw=True) for limb in LIMBS]
        executor = make_executor(self.context)
        executor.add_node(self.node)
        end = time.perf_counter() + seconds
        while time.perf_counter() < end:
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown()
        for sub in subs:
            self.node.destroy_subscription(sub)
        return {limb: np.array(v) for limb, v in result.items()}

    def close(self) -> None:
        import rclpy

        self.sampler.destroy()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _watchdog_trips(log: str) -> int:
    """The bridge's 'damping only' lines and the ones they say were suppressed (its warnings are throttled)."""
    trips = 0
    for line in log.splitlines():
        if "damping only" in line:
            suppressed = re.search(r"\((\d+) more like this suppressed\)", line)
            trips += 1 + (int(suppressed.group(1)) if suppressed else 0)
    return trips


def tree_env(graph: Graph, tree: Path) -> None:
    """The graph's processes import the packages of `tree` (a checkout or worktree)."""
    paths = [str(tree / "src" / p) for p in PACKAGES]
    graph.env["PYTHONPATH"] = os.pathsep.join(paths + [p for p in [graph.env.get("PYTHONPATH")] if p])


def has_limb_host(tree: Path) -> bool:
    """Whether `tree` can run the five limbs in one process (coman_impedance.host)."""
    return (tree / "src/coman_impedance/coman_impedance/host.py").exists()


def start(graph: Graph, tree: Path, mode: str, ik: bool, limb_processes: bool) -> None:
    config = tree / "config"
    graph.add("sim_bridge", "sim_bridge_node", [config / "sim_bridge.yaml"], {"mode": mode})
    if limb_processes or not has_limb_host(tree):
        for limb in LIMBS:
            graph.add(f"impedance_{limb}", "impedance_node", [config / "impedance.yaml"], {"limb": limb},
                      namespace="/impedance", node_name=limb)
    else:
        graph.add("impedance_limbs", "impedance_limbs", [config / "impedance.yaml"], namespace="/impedance",
                  node_name=False, args=LIMBS)
    if ik:
        graph.add("wbc", "wbc_node", [config / "wbc.yaml"])


def run_once(label: str, tree: Path, args, domain: int) -> dict:
    run_dir = Path(tempfile.mkdtemp(prefix="coman-bench-"))
    apply_to_this_process(domain, run_dir / "ros_logs")
    probe = Probe(domain)
    echo = None
    result = {"label": label}
    with Graph(domain, run_dir) as graph:
        tree_env(graph, tree)
        start(graph, tree, args.mode_of[label], args.ik, args.limb_processes)
        if args.echo:
            echo = subprocess.Popen([sys.executable, "-c", ECHO], env=graph.env, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 90
        while probe.robot_time < args.warmup:
            if time.monotonic() > deadline or not all(graph.status().values()):
                raise SystemExit(f"{label}: the graph did not start; logs in {run_dir}")
            time.sleep(0.1)
            probe.sample()
        log = graph.nodes["sim_bridge"].log_path
        log_mark = log.stat().st_size
        pids = {n: p.pid for n, p in graph.nodes.items()}
        if echo is not None:
            pids["echo (typed)"] = echo.pid
        cpu0 = {n: cpu_seconds(pid) for n, pid in pids.items()}
        robot, wall = probe.watch(args.seconds)
        cpu1 = {n: cpu_seconds(pid) for n, pid in pids.items()}
        with open(log, "rb") as f:
            f.seek(log_mark)
            window_log = f.read().decode(errors="replace")
        result.update(
            mode=args.mode_of[label], rtf=robot / wall, robot_s=robot, wall_s=wall,
            cpu={n: 100 * (cpu1[n] - cpu0[n]) / wall for n in pids},
            watchdog_trips=_watchdog_trips(window_log),
            paced_dead=window_log.count("robot time goes on without it"),
            lowest_pelvis_z=probe.lowest_pelvis_z)
        result["fell"] = bool(probe.lowest_pelvis_z < probe.start_pelvis_z - FALL_HEIGHT_DROP_M)
        result["latency"] = probe.latencies(args.latency_seconds) if args.latency_seconds > 0 else {}
        if echo is not None:
            echo.terminate()
            echo.wait()
    probe.close()
    shutil.rmtree(run_dir, ignore_errors=True)
    return result


def report(r: dict) -> None:
    graph_cpu = sum(v for n, v in r["cpu"].items() if not n.startswith("echo"))
    print(f"[{r['label']}] mode {r['mode']}: real-time factor {r['rtf']:.3f} (robot {r['robot_s']:.2f} s over wall "
          f"{r['wall_s']:.2f} s); watchdog trips {r['watchdog_trips']}; paced limbs declared dead {r['paced_dead']}; "
          f"{'FELL' if r['fell'] else 'standing'} (lowest pelvis z {r['lowest_pelvis_z']:.3f} m)")
    print(f"  CPU (% of one core): graph {graph_cpu:.0f} = " + ", ".join(
        f"{n.replace('impedance_', '')} {v:.1f}" for n, v in r["cpu"].items() if not n.startswith("echo"))
        + "".join(f"; {n} {v:.1f}" for n, v in r["cpu"].items() if n.startswith("echo")))
    if r["latency"]:
        cells = []
        for limb, v in r["latency"].items():
            if len(v):
                a = 1e3 * v
                cells.append(f"{limb} {np.median(a):.3f}/{np.percentile(a, 99):.3f}")
        all_ms = 1e3 * np.concatenate([v for v in r["latency"].values() if len(v)] or [np.zeros(0)])
        if len(all_ms):
            print(f"  /joint_states -> command latency [ms] median/p99: all {np.median(all_ms):.3f}/"
                  f"{np.percentile(all_ms, 99):.3f} (n={len(all_ms)}); " + ", ".join(cells))


def make_worktree(ref: str) -> Path:
    path = Path(tempfile.mkdtemp(prefix="coman-baseline-")) / "tree"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), ref], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return path


def baseline_modes(tree: Path) -> tuple[str, ...]:
    source = (tree / "src/coman_sim_bridge/coman_sim_bridge/sim_bridge_node.py").read_text()
    return ("paced", "realtime", "lockstep") if '"paced"' in source else ("realtime", "lockstep")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=20.0, help="CPU and real-time factor window [s]")
    ap.add_argument("--latency-seconds", type=float, default=5.0, help="latency window after it [s] (0: none)")
    ap.add_argument("--warmup", type=float, default=1.0, help="robot time before the window [s]")
    ap.add_argument("--mode", choices=("paced", "realtime", "lockstep"), default="realtime")
    ap.add_argument("--ik", action="store_true", help="with the whole-body IK (250 Hz)")
    ap.add_argument("--echo", action="store_true", help="a passive typed subscriber of /joint_states and "
                    "/ground_truth/odom attached (ros2 topic echo's cost)")
    ap.add_argument("--baseline", default=None, metavar="REF", help="also run git commit REF, alternately")
    ap.add_argument("--rounds", type=int, default=1, help="runs of each (with --baseline: A B A B ...)")
    ap.add_argument("--limb-processes", action="store_true", help="one process per limb (the layout before "
                    "coman_impedance.host, which a baseline without it always runs) instead of one for all five")
    ap.add_argument("--domain", type=int, default=97)
    args = ap.parse_args()
    trees = {"this checkout": ROOT}
    args.mode_of = {"this checkout": args.mode}
    worktree = None
    if args.baseline:
        worktree = make_worktree(args.baseline)
        label = f"baseline {args.baseline}"
        trees[label] = worktree
        args.mode_of[label] = args.mode if args.mode in baseline_modes(worktree) else "realtime"
    print(f"COMAN graph on {os.cpu_count()} cores, load before {os.getloadavg()[0]:.2f}; {args.seconds:g} s windows; "
          f"IK {'on' if args.ik else 'off'}; echo subscriber {'on' if args.echo else 'off'}")
    results = []
    try:
        for k in range(args.rounds):
            for label, tree in trees.items():
                r = run_once(label, tree, args, args.domain)
                report(r)
                results.append(r)
    finally:
        if worktree is not None:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(worktree)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    if len(trees) > 1:
        print("summary (medians over rounds):")
        for label in trees:
            rs = [r for r in results if r["label"] == label]
            cpu = np.median([sum(v for n, v in r["cpu"].items() if not n.startswith("echo")) for r in rs])
            rtf = np.median([r["rtf"] for r in rs])
            trips = int(np.median([r["watchdog_trips"] for r in rs]))
            print(f"  {label:28s} RTF {rtf:.3f}  graph CPU {cpu:.0f} % of a core  watchdog trips {trips}  "
                  f"falls {sum(r['fell'] for r in rs)}/{len(rs)}")


if __name__ == "__main__":
    main()

"""Start the graph's nodes as separate processes, watch them, stop them by PID (SIGTERM, then SIGKILL)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from coman_bringup.env import LOCALHOST_PROFILE, config_file, graph_env, ik_transport_env
from coman_description import LIMBS

# executable name -> module run with `python -m` (the same entry points as the console scripts)
EXECUTABLES = {
    "sim_bridge_node": "coman_sim_bridge.sim_bridge_node",
    "impedance_node": "coman_impedance.impedance_node",
    "impedance_limbs": "coman_impedance.host",
    "cartesian_stiffness_node": "coman_impedance.cartesian_stiffness_node",
    "wbc_node": "coman_wbc.wbc_node",
    "teleop_node": "coman_bringup.teleop_node",
    "ik_supervisor": "coman_bringup.ik_supervisor",
}


def node_argv(executable: str, params_files=(), params: dict | None = None, name: str | None = None,
              namespace: str | None = None, args=()) -> list[str]:
    """The command line of `executable` (`args`: its own arguments, before --ros-args)."""
    argv = [sys.executable, "-m", EXECUTABLES[executable], *args, "--ros-args"]
    if namespace:
        argv += ["-r", f"__ns:={namespace}"]
    if name:
        argv += ["-r", f"__node:={name}"]
    for f in params_files:
        argv += ["--params-file", str(config_file(f) if not os.path.isabs(str(f)) else f)]
    for k, v in (params or {}).items():
        argv += ["-p", f"{k}:={_arg(v)}"]
    return argv


def _arg(value) -> str:
    """A parameter value as a command line's `-p name:=value` writes it."""
    return ("true" if value else "false") if isinstance(value, bool) else str(value)


@dataclass
class NodeProcess:
    name: str
    argv: list[str]
    env: dict
    log_path: Path
    proc: subprocess.Popen | None = None
    started_at: float = 0.0
    _log: object = field(default=None, repr=False)

    def start(self) -> "NodeProcess":
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(self.log_path, "ab")
        self.started_at = time.monotonic()
        # own session: a Ctrl-C in the terminal reaches the coman command, which then stops each child itself
        self.proc = subprocess.Popen(self.argv, env=self.env, stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        return self

    @property
    def pid(self) -> int | None:
        return self.proc.pid if self.proc else None

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def kill(self) -> None:
        """SIGKILL: the fault the graph must survive."""
        if self.alive():
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait()

    def stop(self, timeout: float = 5.0) -> int | None:
        if self.proc is None:
            return None
        if self.alive():
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self._log:
            self._log.close()
            self._log = None
        return self.proc.returncode


class Graph:
    """A set of node processes sharing one ROS_DOMAIN_ID and log directory."""

    def __init__(self, domain_id: int, run_dir: Path, profile: str = LOCALHOST_PROFILE):
        self.domain_id = domain_id
        self.run_dir = Path(run_dir)
        self.env = graph_env(domain_id, self.run_dir / "ros_logs", profile=profile)
        self.nodes: dict[str, NodeProcess] = {}
        self.limb_process: dict[str, str] = {}  # limb -> the name of the process that hosts it


    def add(self, name: str, executable: str, params_files=(), params=None, namespace=None,
            node_name=None, args=(), env=None) -> NodeProcess:
        """Start `executable` as process `name` (node name `node_name` or `name`, in `namespace`; `node_name`
        False: the executable names its nodes; `env`: variables of its own over the graph's)."""
        argv = node_argv(executable, params_files, params, name=None if node_name is False else node_name or name,
                         namespace=namespace, args=args)
        node = NodeProcess(name, argv, {**self.env, **(env or {})}, self.run_dir / "logs" / f"{name}.log")
        self.nodes[name] = node
        return node.start()

    def add_sim_bridge(self, params=None, params_files=("sim_bridge.yaml",)) -> NodeProcess:
        return self.add("sim_bridge", "sim_bridge_node", params_files, params)

    def add_impedance(self, limb: str, params=None, params_files=("impedance.yaml",)) -> NodeProcess:
        """`limb` in a process of its own (impedance_node), named impedance_<limb>."""
        self.limb_process[limb] = f"impedance_{limb}"
        return self.add(f"impedance_{limb}", "impedance_node", params_files, {"limb": limb, **(params or {})},
                        namespace="/impedance", node_name=limb)

    def add_limbs(self, limbs=LIMBS, params_files=("impedance.yaml",)) -> NodeProcess:
        """`limbs` in one process (impedance_limbs, coman_impedance.host), named impedance_limbs."""
        for limb in limbs:
            self.limb_process[limb] = "impedance_limbs"
        return self.add("impedance_limbs", "impedance_limbs", params_files, namespace="/impedance", node_name=False,
                        args=tuple(limbs))

    def add_cartesian_stiffness(self, params=None) -> NodeProcess:
        return self.add("cartesian_stiffness", "cartesian_stiffness_node", (), params)

    def add_wbc(self, params=None, params_files=("wbc.yaml",)) -> NodeProcess:
        return self.add("wbc", "wbc_node", params_files, params, env=ik_transport_env(self.env))

    def add_ik_pair(self, ik_params=None, params=None) -> NodeProcess:
        """The IK as an active wbc_node and a hot standby, started and failed over by ik_supervisor (`params` its
        own, `ik_params` given to every IK it starts; their logs beside the others, logs/wbc_<k>.log)."""
        own = {"log_dir": str(self.run_dir / "logs"), **(params or {})}
        if ik_params:  # (an empty `-p name:=` does not parse)
            own["ik_parameters"] = " ".join(f"{k}:={_arg(v)}" for k, v in ik_params.items())
        return self.add("wbc_supervisor", "ik_supervisor", (), own)

    def process_of(self, name: str) -> str:
        """The process that runs `name`: a limb's host process (its own or the one of all the limbs), or the
        process `name` itself."""
        return self.limb_process.get(name, name)

    def log_lines(self, name: str, text: str, logger: str | None = None) -> int:
        """Lines of the log of `name`'s process that contain `text` (and, if `logger` is given, were logged by
        that logger, e.g. impedance.waist: one process may host several nodes)."""
        path = self.nodes[self.process_of(name)].log_path
        if not path.exists():
            return 0
        tag = f"[{logger}]" if logger else ""
        return sum(text in line and tag in line for line in path.read_text(errors="replace").splitlines())

    def restart(self, name: str) -> NodeProcess:
        old = self.nodes[name]
        old.stop()
        node = NodeProcess(name, old.argv, old.env, old.log_path)
        self.nodes[name] = node
        return node.start()

    def status(self) -> dict[str, bool]:
        return {n: p.alive() for n, p in self.nodes.items()}

    def stop_all(self) -> None:
        for node in reversed(list(self.nodes.values())):
            node.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop_all()

"""The process environment of the COMAN graph (the ROS note's settings), set here, never by the user.

Every process the `coman` command or a test starts gets `graph_env()`: localhost-only discovery, Fast DDS with
the project's discovery profile, an ament prefix for the pip install, its own ROS_DOMAIN_ID and log directory.
The variables that are the graph's and not the process's (`graph_settings`) are also what launch/coman.launch.py
sets, so `ros2 launch` and `coman up` start the nodes in the same environment.
"""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

from coman_ros.config import config_dir as shared_config_dir
from coman_ros.config import config_file as shared_config_file


LOCALHOST_PROFILE = "fastdds_localhost.xml"
# the IK processes' profile: loopback UDP, no shared memory (config/fastdds_localhost_udp.xml says why)
IK_PROFILE = "fastdds_localhost_udp.xml"


def config_dir() -> Path:
    """config/ of the source checkout (development install), else the copy installed in share/coman_bringup
    (coman_ros.config: the one rule, which the nodes use too)."""
    return shared_config_dir("coman_bringup")


def config_file(name: str) -> Path:
    return shared_config_file(name, "coman_bringup")


def graph_settings(profile: str = LOCALHOST_PROFILE, base=None) -> dict:
    """The variables every process of the graph gets, whoever starts it: the `coman` command and the tests
    (through graph_env) and launch/coman.launch.py (as SetEnvironmentVariable actions). A value `base` (default
    os.environ) already has is kept where a user may choose it (discovery range, thread counts)."""
    base = os.environ if base is None else base
    return {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": base.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
        "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp",
        "FASTRTPS_DEFAULT_PROFILES_FILE": str(config_file(profile)),
        # one BLAS thread per process: the graph is many small processes on few cores
        "OMP_NUM_THREADS": base.get("OMP_NUM_THREADS", "1"),
        "OPENBLAS_NUM_THREADS": base.get("OPENBLAS_NUM_THREADS", "1"),
        "PYTHONUNBUFFERED": base.get("PYTHONUNBUFFERED", "1"),
    }


def ik_transport_env(base=None) -> dict:
    """The variables that put an IK process (wbc_node, the ones ik_supervisor starts) of a graph on one machine
    on loopback UDP instead of Fast DDS's shared memory: the IK is the process a fault run kills with kill -9, and
    a participant killed while it uses the shared-memory ports can leave them unusable to the others. {} when
    `base` (default os.environ) is not the graph's localhost set-up (an offboard IK has a profile of its own)."""
    base = os.environ if base is None else base
    if (base.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST"
            or Path(base.get("FASTRTPS_DEFAULT_PROFILES_FILE", "")).name != LOCALHOST_PROFILE):
        return {}
    return {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",  # (LOCALHOST would replace the profile's transports)
            "FASTRTPS_DEFAULT_PROFILES_FILE": str(config_file(IK_PROFILE))}


def graph_env(domain_id: int | None = None, log_dir: str | os.PathLike | None = None, base=None,
              profile: str = LOCALHOST_PROFILE) -> dict:
    """Environment for one process of the graph (a copy of `base`, default os.environ, with our settings);
    `profile`: the Fast DDS profile in config/ (fastdds_offboard.xml for an IK on another computer)."""
    env = dict(os.environ if base is None else base)
    env.update(graph_settings(profile, env))
    prefix = env.get("VIRTUAL_ENV") or sys.prefix
    paths = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if prefix not in paths:
        paths.insert(0, prefix)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(paths)
    env["ROS_LOG_DIR"] = str(log_dir or env.get("ROS_LOG_DIR") or Path(tempfile.gettempdir()) / "coman_ros_logs")
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(int(domain_id))
    return env


def apply_to_this_process(domain_id: int | None = None, log_dir=None, profile: str = LOCALHOST_PROFILE) -> None:
    """Set the graph environment in this process (before rclpy.init) for in-process ROS clients."""
    os.environ.update(graph_env(domain_id, log_dir, profile=profile))

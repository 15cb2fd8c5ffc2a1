"""The process environment of the COMAN graph (the ROS note's settings), set here, never by the user.

Every process the `coman` command or a test starts gets `graph_env()`: localhost-only discovery, Fast DDS with
the project's discovery profile, an ament prefix for the pip install, its own ROS_DOMAIN_ID and log directory.
"""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

_SOURCE_ROOT = Path(__file__).resolve().parents[3]


def config_dir() -> Path:
    """config/ of the source checkout (development install), else the copy installed in share/coman_bringup."""
    source = _SOURCE_ROOT / "config"
    if (source / "fastdds_localhost.xml").is_file():
        return source
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("coman_bringup")) / "config"


def config_file(name: str) -> Path:
    path = config_dir() / name
    if not path.is_file():
        raise FileNotFoundError(f"no config file {name} in {config_dir()}")
    return path


def graph_env(domain_id: int | None = None, log_dir: str | os.PathLike | None = None, base=None,
              profile: str = "fastdds_localhost.xml") -> dict:
    """Environment for one process of the graph (a copy of `base`, default os.environ, with our settings);
    `profile`: the Fast DDS profile in config/ (fastdds_offboard.xml for an IK on another computer)."""
    env = dict(os.environ if base is None else base)
    prefix = env.get("VIRTUAL_ENV") or sys.prefix
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    paths = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if prefix not in paths:
        paths.insert(0, prefix)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(paths)
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(config_file(profile))
    env["ROS_LOG_DIR"] = str(log_dir or env.get("ROS_LOG_DIR") or Path(tempfile.gettempdir()) / "coman_ros_logs")
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(int(domain_id))
    # one BLAS thread per process: the graph is many small processes on few cores
    env.setdefault("OMP_NUM_THREADS", "1")
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def apply_to_this_process(domain_id: int | None = None, log_dir=None, profile: str = "fastdds_localhost.xml") -> None:
    """Set the graph environment in this process (before rclpy.init) for in-process ROS clients."""
    os.environ.update(graph_env(domain_id, log_dir, profile=profile))

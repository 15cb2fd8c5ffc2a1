"""Where the COMAN config files are, the one rule every package uses (coman_bringup.env too).

A development install (pip -e, colcon --symlink-install) reads the source checkout's config/, so an edit there
takes effect at once; an installed package (colcon build) reads share/<package>/config, found through the
ament index (AMENT_PREFIX_PATH), as `ros2 run` and `ros2 launch` expect. No ROS node is needed here.
"""
from __future__ import annotations

import re
from pathlib import Path

import yaml

# <checkout>/src/coman_ros/coman_ros/config.py -> <checkout>/config (nothing there once installed)
SOURCE_CONFIG = Path(__file__).resolve().parents[3] / "config"


def config_dir(package: str = "coman_bringup") -> Path:
    """config/ of the source checkout (development install), else share/<package>/config of the installed
    `package`; ament_index_python's PackageNotFoundError if it is not installed either."""
    if (SOURCE_CONFIG / "fastdds_localhost.xml").is_file():
        return SOURCE_CONFIG
    from ament_index_python.packages import get_package_share_directory  # installed (colcon) layouts

    return Path(get_package_share_directory(package)) / "config"


def config_file(name: str, package: str = "coman_bringup") -> Path:
    path = config_dir(package) / name
    if not path.is_file():
        raise FileNotFoundError(f"no config file {name} in {path.parent}")
    return path


def _section_matches(key: str, node_fqn: str) -> bool:
    """A parameters file's node key against a node's fully qualified name, as rcl matches them: `/**` and
    `**` any number of name tokens, `*` part of one; the leading slash is optional."""
    key = "/" + str(key).lstrip("/")
    pattern = "".join(".*" if part == "**" else "[^/]*" if part == "*" else re.escape(part)
                      for part in re.split(r"(\*\*|\*)", key))
    pattern = pattern.replace("/.*", "(/.*)?")  # "/**" also matches nothing (/** matches /node)
    return re.fullmatch(pattern, node_fqn) is not None


def node_parameters(path: str | Path, node_fqn: str) -> dict:
    """{parameter name: value} a ROS 2 parameters file gives the node `node_fqn` (e.g. /impedance/left_arm):
    the `ros__parameters` of every matching section in file order, nested keys joined with '.'.
    OSError if the file cannot be read, ValueError if it is not a parameters file."""
    with open(path) as f:
        try:
            content = yaml.safe_load(f)
        except yaml.YAMLError as err:
            raise ValueError(f"{path} is not valid YAML: {err}") from None
    if not isinstance(content, dict):
        raise ValueError(f"{path} is not a ROS 2 parameters file (no node sections)")
    values = {}

    def flatten(prefix: str, tree: dict):
        for name, value in tree.items():
            if isinstance(value, dict):
                flatten(f"{prefix}{name}.", value)
            else:
                values[f"{prefix}{name}"] = value

    for key, section in content.items():
        if _section_matches(key, node_fqn):
            if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
                raise ValueError(f"{path}: section {key} has no ros__parameters")
            flatten("", section["ros__parameters"])
    return values

"""The six packages as ROS 2 tools see them, without ros2cli (which CI does not have): package.xml as ROS parses
it (catkin_pkg), a colcon build of ros2_ws (colcon from PyPI) into a temporary folder, the launch file's
environment, and impedance_node started as `ros2 run ... --ros-args -p limb:=left_arm` would start it.
"""
from __future__ import annotations

import ast
import os
import runpy
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("coman_description", "coman_ros", "coman_sim_bridge", "coman_impedance", "coman_wbc", "coman_bringup")
COLCON = Path(sys.executable).parent / "colcon"
pytestmark = pytest.mark.xdist_group("colcon")  # with --dist loadgroup: one worker, one colcon build


def console_scripts(package: str) -> list[str]:
    """The executables package's setup.py declares (entry_points' console_scripts), read without running it."""
    tree = ast.parse((ROOT / "src" / package / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    return [ast.literal_eval(item).split("=")[0].strip() for item in value.elts]
    return []


def setup_kwargs(package: str, monkeypatch) -> dict:
    """What package's setup.py passes to setuptools.setup (run in its folder, as colcon and pip run it)."""
    import setuptools

    captured = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kwargs: captured.update(kwargs))
    monkeypatch.chdir(ROOT / "src" / package)
    runpy.run_path("setup.py", run_name="__main__")
    return captured


# --- package.xml -----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("package", PACKAGES)
def test_package_xml_parses_as_ros_parses_it(package, monkeypatch):
    """An invalid package.xml (coman_ros's had a bare '<') makes colcon build the package as plain Python,
    invisible to `ros2 pkg list`."""
    from catkin_pkg.package import parse_package

    warnings = []
    pkg = parse_package(str(ROOT / "src" / package / "package.xml"), warnings=warnings)  # validates too
    assert pkg.name == package
    assert pkg.package_format == 3
    assert pkg.get_build_type() == "ament_python"
    assert warnings == []
    kwargs = setup_kwargs(package, monkeypatch)
    assert (kwargs["version"], kwargs["description"], kwargs["license"]) == (
        pkg.version, pkg.description, pkg.licenses[0])


# --- setup.py: what colcon --symlink-install links ---------------------------------------------------------------

@pytest.mark.parametrize("package", PACKAGES)
def test_data_files_come_from_inside_the_package(package, monkeypatch):
    """colcon --symlink-install links each data file from <build>/<pkg>/<source path>: a source path leaving the
    package (../../config/x) put links outside every build folder (ros2_ws/config/ in the issue)."""
    kwargs = setup_kwargs(package, monkeypatch)
    assert kwargs["name"] == package
    destinations = {dest: sources for dest, sources in kwargs["data_files"]}
    assert destinations["share/ament_index/resource_index/packages"] == [f"resource/{package}"]
    assert "package.xml" in destinations[f"share/{package}"]
    for dest, sources in kwargs["data_files"]:
        assert sources, f"{package}: no files for {dest}"
        for source in sources:
            assert not os.path.isabs(source) and ".." not in Path(source).parts, (package, source)
            assert (ROOT / "src" / package / source).is_file(), (package, source)


# --- colcon build -----------------------------------------------------------------------------------------------

def _tree(root: Path) -> dict:
    """Every path under root (links not followed) with its type, size, mtime and link target."""
    out = {}
    for path in [root, *root.rglob("*")]:
        st = path.lstat()
        out[str(path.relative_to(root))] = (st.st_mode, st.st_size, st.st_mtime_ns,
                                            os.readlink(path) if path.is_symlink() else None)
    return out


@pytest.fixture(scope="module")
def colcon_build(tmp_path_factory):
    """`colcon build` of a copy of ros2_ws (ros2_ws/src -> ../src, as in the checkout) with its build, install
    and log folders in out/; the checkout itself is never written (other work may be going on in it), and the
    copy is compared file by file before and after."""
    if not COLCON.exists():
        pytest.fail(f"{COLCON} missing: pip install -r requirements.txt (colcon is a test requirement)")
    top = tmp_path_factory.mktemp("colcon")
    ws = top / "checkout"
    ws.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", ".pytest_cache")
    for name in ("src", "config"):
        shutil.copytree(ROOT / name, ws / name, symlinks=True, ignore=ignore)
    (ws / "ros2_ws").mkdir()
    shutil.copy2(ROOT / "ros2_ws" / "README.md", ws / "ros2_ws" / "README.md")
    os.symlink(os.readlink(ROOT / "ros2_ws" / "src"), ws / "ros2_ws" / "src")
    out = top / "out"
    (top / "colcon_home").mkdir()
    before = _tree(ws)
    env = dict(os.environ, COLCON_HOME=str(top / "colcon_home"))
    start = time.monotonic()
    proc = subprocess.run(
        [str(COLCON), "--log-base", str(out / "log"), "build", "--executor", "parallel",
         "--parallel-workers", str(os.cpu_count() or 2), "--event-handlers", "console_direct-",
         "--base-paths", "src", "--build-base", str(out / "build"), "--install-base", str(out / "install")],
        cwd=ws / "ros2_ws", env=env, capture_output=True, text=True, timeout=900)
    seconds = time.monotonic() - start
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    return {"top": top, "ws": ws, "install": out / "install", "before": before, "output": proc.stdout,
            "seconds": seconds}


def sourced_env(install: Path) -> dict:
    """The environment after `export AMENT_PREFIX_PATH=$VIRTUAL_ENV; source install/setup.bash`."""
    script = f'export AMENT_PREFIX_PATH="{sys.prefix}"; source "{install}/setup.bash" && env -0'
    proc = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, VIRTUAL_ENV=sys.prefix))
    assert proc.returncode == 0, proc.stderr
    return dict(item.split("=", 1) for item in proc.stdout.split("\0") if "=" in item)


def test_colcon_build_writes_nothing_outside_its_build_folders(colcon_build):
    assert sorted(p.name for p in colcon_build["top"].iterdir()) == ["checkout", "colcon_home", "out"]
    assert sorted(p.name for p in (colcon_build["top"] / "out").iterdir()) == ["build", "install", "log"]
    assert list((colcon_build["top"] / "colcon_home").iterdir()) == []
    after = _tree(colcon_build["ws"])
    assert {k for k in after if k not in colcon_build["before"]} == set()
    assert {k for k in colcon_build["before"] if after.get(k) != colcon_build["before"][k]} == set()
    print(f"colcon build: {colcon_build['seconds']:.1f} s")


def test_colcon_install_is_an_ament_index_of_the_six_packages_with_their_executables(colcon_build):
    install = colcon_build["install"]
    assert (install / "setup.bash").is_file()
    env = sourced_env(install)
    # what `ros2 pkg list` / `ros2 pkg prefix` / `ros2 run` read: the ament index on AMENT_PREFIX_PATH
    query = ("import json; from ament_index_python.packages import get_packages_with_prefixes as g; "
             "print(json.dumps({k: v for k, v in g().items() if k.startswith('coman')}))")
    proc = subprocess.run([sys.executable, "-c", query], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    import json

    prefixes = json.loads(proc.stdout.strip().splitlines()[-1])
    assert prefixes == {p: str(install / p) for p in PACKAGES}
    for package in PACKAGES:
        prefix = install / package
        assert (prefix / "share/ament_index/resource_index/packages" / package).is_file()
        assert (prefix / "share" / package / "package.xml").is_file()
        for exe in console_scripts(package):
            path = prefix / "lib" / package / exe
            assert path.is_file() and os.access(path, os.X_OK), path
    assert {p: console_scripts(p) for p in PACKAGES if console_scripts(p)} == {
        "coman_sim_bridge": ["sim_bridge_node"], "coman_impedance": ["impedance_node", "impedance_limbs",
                                                                          "cartesian_stiffness_node"],
        "coman_wbc": ["wbc_node"], "coman_bringup": ["coman", "teleop_node", "ik_supervisor"]}
    share = install / "coman_bringup/share/coman_bringup"
    assert (share / "launch/coman.launch.py").is_file()
    assert sorted(p.name for p in (share / "config").iterdir()) == sorted(p.name for p in (ROOT / "config").iterdir())
    assert (install / "coman_impedance/share/coman_impedance/config/impedance.yaml").is_file()
    assert (install / "coman_wbc/share/coman_wbc/config/wbc_stack.yaml").is_file()


# --- impedance_node without a parameters file -------------------------------------------------------------------

LIMB = "left_arm"
FQN = f"/impedance/{LIMB}"


def start_impedance(command: list[str], env: dict, log: Path) -> subprocess.Popen:
    """As `ros2 run coman_impedance impedance_node --ros-args -r __ns:=/impedance -r __node:=left_arm
    -p limb:=left_arm`: no parameters file."""
    with open(log, "wb") as f:
        return subprocess.Popen(command + ["--ros-args", "-r", "__ns:=/impedance", "-r", f"__node:={LIMB}",
                                           "-p", f"limb:={LIMB}"], env=env, stdout=f, stderr=subprocess.STDOUT)


def read_gain_when_up(ros_node, proc, log: Path, name: str, timeout: float = 90.0) -> float:
    """The node's parameter `name` through its /impedance/left_arm/get_parameters service, once it answers."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter_client import AsyncParameterClient

    executor = SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)
    client = AsyncParameterClient(ros_node, FQN)
    try:
        deadline = time.monotonic() + timeout
        while not client.services_are_ready():
            assert proc.poll() is None, f"impedance_node exited {proc.returncode}:\n{log.read_text()[-3000:]}"
            assert time.monotonic() < deadline, f"no {FQN} parameter services:\n{log.read_text()[-3000:]}"
            executor.spin_once(timeout_sec=0.1)
        future = client.get_parameters([name])
        executor.spin_until_future_complete(future, timeout_sec=30.0)
        assert future.done(), "get_parameters did not answer"
        return future.result().values[0].double_value
    finally:
        executor.remove_node(ros_node)
        executor.shutdown()


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def test_impedance_node_starts_with_only_its_limb_from_the_checkout_config(ros_node, domain_id, tmp_path):
    """The development install (pip -e): the gains come from the checkout's config/impedance.yaml."""
    from coman_bringup.env import graph_env
    from coman_ros.config import node_parameters

    expected = node_parameters(ROOT / "config" / "impedance.yaml", FQN)["stiffness.LShSag"]
    exe = Path(sys.executable).parent / "impedance_node"
    command = [str(exe)] if exe.exists() else [sys.executable, "-m", "coman_impedance.impedance_node"]
    log = tmp_path / "impedance.log"
    proc = start_impedance(command, graph_env(domain_id, tmp_path / "ros_logs"), log)
    try:
        assert read_gain_when_up(ros_node, proc, log, "stiffness.LShSag") == expected
        assert proc.poll() is None
    finally:
        stop(proc)


def test_installed_impedance_node_starts_from_the_installed_config_and_names_it(colcon_build, ros_node,
                                                                                domain_id, tmp_path):
    """The colcon install: the gains come from share/coman_impedance/config/impedance.yaml (changed here, in the
    temporary install, to tell it from the checkout's), and a gain missing there is reported with that path."""
    install = colcon_build["install"]
    installed_yaml = install / "coman_impedance/share/coman_impedance/config/impedance.yaml"
    original = installed_yaml.read_text()
    try:
        check_installed_impedance_node(install, installed_yaml, yaml.safe_load(original), domain_id, tmp_path,
                                       ros_node)
    finally:
        installed_yaml.write_text(original)


def check_installed_impedance_node(install, installed_yaml, content, domain_id, tmp_path, ros_node):
    from coman_bringup.env import graph_env

    gains = content["/**"]["ros__parameters"]["stiffness"]
    gains["LShSag"] = float(gains["LShSag"]) - 7.0
    installed_yaml.write_text(yaml.safe_dump(content))
    env = graph_env(domain_id, tmp_path / "ros_logs", base=sourced_env(install))
    exe = [str(install / "coman_impedance/lib/coman_impedance/impedance_node")]  # what ros2 run executes
    log = tmp_path / "impedance.log"
    proc = start_impedance(exe, env, log)
    try:
        assert read_gain_when_up(ros_node, proc, log, "stiffness.LShSag") == gains["LShSag"]
        assert proc.poll() is None
    finally:
        stop(proc)

    del gains["LShSag"]
    installed_yaml.write_text(yaml.safe_dump(content))
    log = tmp_path / "impedance_missing.log"
    proc = start_impedance(exe, env, log)
    try:
        proc.wait(90)
    finally:
        stop(proc)
    text = log.read_text()
    assert proc.returncode != 0, text
    assert "stiffness.LShSag" in text and str(installed_yaml) in text, text


# --- the launch file's environment ------------------------------------------------------------------------------

LAUNCH_FILE = ROOT / "src/coman_bringup/launch/coman.launch.py"


def test_launch_file_sets_the_graph_environment_the_coman_command_sets():
    """launch/coman.launch.py cannot be imported here (launch and launch_ros are not on PyPI): its source must take
    every SetEnvironmentVariable from coman_bringup.env.graph_settings, and graph_settings must be what graph_env
    (the coman command's and the tests' processes) sets for the same variables."""
    from coman_bringup.env import graph_env, graph_settings

    settings = graph_settings()
    env = graph_env(7)
    assert settings == {name: env[name] for name in settings}
    for name, value in {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp",
                        "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}.items():
        assert graph_settings(base={})[name] == value
    assert Path(settings["FASTRTPS_DEFAULT_PROFILES_FILE"]).name == "fastdds_localhost.xml"

    tree = ast.parse(LAUNCH_FILE.read_text())
    imports = {(n.module, a.name) for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
    assert ("coman_bringup.env", "graph_settings") in imports
    assert ("coman_description.robot", "LIMBS") in imports or ("coman_description", "LIMBS") in imports
    assert not [n for n in ast.walk(tree) if isinstance(n, ast.Assign)
                and any(isinstance(t, ast.Name) and t.id == "LIMBS" for t in n.targets)], "its own LIMBS"
    set_env = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") ==
               "SetEnvironmentVariable"]
    assert set_env, "no SetEnvironmentVariable"
    comprehensions = [n for n in ast.walk(tree) if isinstance(n, ast.ListComp)
                      and isinstance(n.elt, ast.Call) and getattr(n.elt.func, "id", "") == "SetEnvironmentVariable"]
    assert len(comprehensions) == len(set_env) == 1, "SetEnvironmentVariable outside the graph_settings() loop"
    source = ast.unparse(comprehensions[0].generators[0].iter)
    assert source == "graph_settings().items()", source
    args = {kw.arg: ast.literal_eval(kw.value) for n in ast.walk(tree) if isinstance(n, ast.Call)
            and getattr(n.func, "id", "") == "DeclareLaunchArgument" and ast.literal_eval(n.args[0]) == "mode"
            for kw in n.keywords}
    assert args == {"default_value": "paced", "description": "paced|realtime|lockstep"}

"""coman_bringup's command modules depend one way: cli -> demo, fault_test, fuzz, push -> graph_start (issue 14, 5).

Read from the sources (ast), no import of the modules needed for the structure; the shared helpers are also run.
"""
from __future__ import annotations

import ast
import os
import signal
from pathlib import Path

import coman_bringup
from coman_bringup import graph_start

PACKAGE = Path(coman_bringup.__file__).parent
COMMANDS = ("demo", "fault_test", "fuzz", "push")


def _imported(module: str) -> set[str]:
    """The coman_bringup modules `module` imports, at any depth of its code (function-level imports too)."""
    tree = ast.parse((PACKAGE / f"{module}.py").read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.module == "coman_bringup":
                names.update(f"coman_bringup.{a.name}" for a in node.names)
            else:
                names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return {n for n in names if n.startswith("coman_bringup.")}


def test_no_module_but_cli_imports_cli_and_graph_start_imports_no_command():
    modules = sorted(p.stem for p in PACKAGE.glob("*.py") if p.stem not in ("__init__", "cli"))
    for module in modules:
        assert "coman_bringup.cli" not in _imported(module), module
    for module in COMMANDS:
        assert "coman_bringup.graph_start" in _imported(module), module
    assert "coman_bringup.graph_start" in _imported("cli")
    assert not _imported("graph_start") & {f"coman_bringup.{m}" for m in COMMANDS + ("cli",)}


def test_new_run_dir_and_stop_on_signals(tmp_path):
    a = graph_start.new_run_dir(str(tmp_path), "demo")
    assert a.is_dir() and a.parent == tmp_path and a.name.endswith("-demo")
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        stop = graph_start.stop_on_signals()
        assert stop == {"flag": False}
        os.kill(os.getpid(), signal.SIGTERM)  # the handler runs before the next bytecode: no sleep needed
        assert stop["flag"] is True
        stop = graph_start.stop_on_signals()
        os.kill(os.getpid(), signal.SIGINT)
        assert stop["flag"] is True
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)


class _Graph:
    def __init__(self):
        self.calls = []

    def add_sim_bridge(self, params):
        self.calls.append(("sim_bridge", params))

    def add_impedance(self, limb):
        self.calls.append(("impedance", limb))

    def add_limbs(self, limbs):
        self.calls.append(("limbs", tuple(limbs)))

    def add_wbc(self, params):
        self.calls.append(("wbc", params))


def test_start_robot_adds_the_bridge_five_limbs_and_the_ik_if_asked():
    from coman_description import LIMBS

    g = _Graph()
    graph_start.start_robot(g, "lockstep", {"video": "x.mp4"}, ik=True, ik_params={"max_com_velocity": 0.05})
    assert g.calls == ([("sim_bridge", {"mode": "lockstep", "video": "x.mp4"}), ("limbs", LIMBS),
                        ("wbc", {"max_com_velocity": 0.05})])
    g = _Graph()
    graph_start.start_robot(g, "paced", limb_processes=True)
    assert g.calls == [("sim_bridge", {"mode": "paced"})] + [("impedance", limb) for limb in LIMBS]


def test_the_ik_pair_passes_ik_parameters_only_when_there_are_some(tmp_path):
    """An empty `-p ik_parameters:=` does not parse (rcl): `coman up --standby` gives none."""
    from coman_bringup.processes import Graph, node_argv

    graph = Graph(0, tmp_path)
    calls = []
    graph.add = lambda name, executable, params_files, params: calls.append((executable, params))
    graph.add_ik_pair()
    graph.add_ik_pair({"max_com_velocity": 0.05, "swing_foot.active": False})
    assert calls[0] == ("ik_supervisor", {"log_dir": str(tmp_path / "logs")})
    assert calls[1][1]["ik_parameters"] == "max_com_velocity:=0.05 swing_foot.active:=false"
    assert not any(arg.endswith(":=") for arg in node_argv("ik_supervisor", (), calls[0][1]))

"""What every `coman` sub-command that runs the graph shares: its run folder, the robot's processes, the stop flag.

cli.py (`coman up`), demo.py, fault_test.py, fuzz.py and push.py import these; this module imports none of them
(only coman_description), so the command modules depend one way: commands -> graph_start -> processes' Graph.
"""
from __future__ import annotations

import signal
from datetime import datetime
from pathlib import Path

from coman_description import LIMBS


def new_run_dir(out: str | None, tag: str) -> Path:
    """A new folder `<out or ./out>/<YYYYmmdd-HHMMSS>-<tag>` for a run's logs, summary and plots."""
    base = Path(out) if out else Path.cwd() / "out"
    path = base / f"{datetime.now():%Y%m%d-%H%M%S}-{tag}"
    path.mkdir(parents=True, exist_ok=True)
    return path


def start_robot(graph, mode: str, bridge_params: dict | None = None, ik: bool = False, ik_params=None,
                limb_processes: bool = False, standby: bool = False):
    """The bridge and the five limbs' impedance nodes (the robot), and the whole-body IK if `ik`. The limbs run in
    one process (coman_impedance.host: a fraction of the CPU, and one wake-up per step instead of five), or with
    `limb_processes` one process each (a limb can then be killed alone). With `standby`, the IK is a pair (an
    active wbc_node and a hot standby, coman_bringup.ik_supervisor)."""
    graph.add_sim_bridge({"mode": mode, **(bridge_params or {})})
    if limb_processes:
        for limb in LIMBS:
            graph.add_impedance(limb)
    else:
        graph.add_limbs(LIMBS)
    if ik and standby:  # an active IK and a hot standby (ik_supervisor)
        graph.add_ik_pair(ik_params)
    elif ik:
        graph.add_wbc(ik_params)


def stop_on_signals() -> dict:
    """SIGINT and SIGTERM set `flag` of the returned dict (instead of raising): the command stops its graph."""
    stop = {"flag": False}

    def handler(signum, frame):
        stop["flag"] = True

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop

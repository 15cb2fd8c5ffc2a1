"""Series and waits for scenarios and tests that drive the graph like a user: wait on the robot's clock, read
recorded joint and command series, a graph view without a process that was killed on purpose."""
from __future__ import annotations

import numpy as np

from coman_description import load_description


def wait_sim_time(rec, graph, t: float, timeout_s: float) -> bool:
    """Wait until the robot's clock (stamps of /joint_states) reaches `t`; False if a process died or timeout."""
    def reached():
        return rec.latest_joint_stamp >= t or not all(graph.status().values())

    return rec.wait_for(reached, timeout_s) and rec.latest_joint_stamp >= t


def limb_series(rec, limb: str):
    """(stamps, positions, efforts) of the limb's part of /impedance/command."""
    desc = load_description()
    n = len(desc.limbs[limb])
    a = rec.array(f"limb_{limb}")
    if len(a) == 0:
        return np.zeros(0), np.zeros((0, n)), np.zeros((0, n))
    return a[:, 0], a[:, 1:1 + n], a[:, 1 + n:1 + 2 * n]


def joint_series(rec):
    """(stamps, q, qdot, tau) of /joint_states in the project's joint order."""
    n = load_description().n_joints
    a = rec.array("joint_states")
    return a[:, 0], a[:, 1:1 + n], a[:, 1 + n:1 + 2 * n], a[:, 1 + 2 * n:1 + 3 * n]


class graph_without:
    """A graph's status without a process stopped on purpose (wait_sim_time gives up when a process dies)."""

    def __init__(self, graph, name: str):
        self._graph, self._name = graph, name

    def status(self) -> dict[str, bool]:
        return {n: ok for n, ok in self._graph.status().items() if n != self._name}

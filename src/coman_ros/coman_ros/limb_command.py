"""/impedance/command: the limbs' torque commands, one sensor_msgs/JointState per impedance process and answer.

Each impedance process (one limb, or several: coman_impedance.host) answers every /joint_states with one message
naming the joints of every limb it commands, whole limbs only, stamped like the state it answers: effort is the
torque to apply, position and velocity the limb's q_d and qdot_d (what it holds: the IK's seed). The bridge
(the robot) splits each message into its limbs; each limb has its own stamp check and watchdog there.

Why one topic for every limb instead of one per limb (docs/benchmarks.md, issue 12): in the default layout (the
five limbs in one process), five commands per step cost five publishes, five takes and, in lockstep, five
wake-ups of the bridge on two cores: as much as the rest of a step's round trip. One message per process pays
them once. With a process per limb (`coman up --limb-processes`) each process publishes its own limb's
message on the same topic; readers keep a queue deep enough for one message of each of them per step
(COMMAND_DEPTH).
"""
from __future__ import annotations

import numpy as np

from coman_description import LIMBS
from coman_description.joint_index import JointIndex

COMMAND_TOPIC = "/impedance/command"
# A reader's queue: an answer of each of up to one process per limb, for two steps (a late answer and the next).
COMMAND_DEPTH = 2 * len(LIMBS)


class CommandLayouts:
    """Which limbs a command's name list covers, and where its values go in the robot's joint vector.

    A name list is checked once and remembered (the decoders of coman_ros.cdr return the same list object while
    a publisher's names do not change); at most `capacity` lists are remembered, so a flood of ever different
    names costs a check each and no memory."""

    def __init__(self, description, capacity: int = 2 * len(LIMBS)):
        self._desc = description
        self._index = JointIndex(description.joint_names)  # (the project's one name-to-slot check)
        self._limb_of = {name: limb for limb, joints in description.limbs.items() for name in joints}
        self._capacity = capacity
        self._known: dict[tuple[str, ...], tuple[tuple[str, ...], np.ndarray]] = {}
        self._last_names = None
        self._last = None

    def of(self, names) -> tuple[tuple[str, ...], np.ndarray] | str:
        """(the limbs `names` covers, in LIMBS order; for each name its joint's index in the robot's order), or
        the reason the list is refused: a name not of the robot, a name twice, a limb named only in part."""
        if names is self._last_names:
            return self._last
        key = tuple(names)
        layout = self._known.get(key)
        if layout is None:
            layout = self._check(key)
            if isinstance(layout, str):
                return layout
            if len(self._known) >= self._capacity:
                self._known.clear()
            self._known[key] = layout
        self._last_names, self._last = names, layout
        return layout

    def _check(self, names: tuple[str, ...]) -> tuple[tuple[str, ...], np.ndarray] | str:
        if not names:
            return "names no joint"
        slots = self._index.slots(names)  # (every name known: no slot is -1)
        if isinstance(slots, str):
            return slots
        seen = set(names)
        limbs = tuple(limb for limb in LIMBS if any(self._limb_of[name] == limb for name in names))
        for limb in limbs:
            missing = [j for j in self._desc.limbs[limb] if j not in seen]
            if missing:
                return (f"names only part of limb {limb} (missing {', '.join(missing[:3])}"
                        f"{' ...' if len(missing) > 3 else ''}): a command names whole limbs")
        return limbs, slots

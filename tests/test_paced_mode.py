"""The bridge's paced mode (the default of `coman up`, the launch file and `coman demo`), driven by a test playing
the five limbs: robot time follows the wall clock but never runs more than pace_lead_s ahead of the limbs'
latest commands, so a slow host slows robot time instead of tripping the watchdog; a limb silent for
limb_dead_after_s of wall time no longer holds robot time back, and the watchdog damps it.
"""
from __future__ import annotations

import re
import time

import numpy as np

from coman_description import LIMBS
from test_sim_bridge_node import DAMPING, DESC, NS, STEP_NS, LimbPlayer, driven_by_commands, player  # noqa: F401

LEAD_S = 0.003


class SlowPlayer(LimbPlayer):
    """The limbs on a host too slow for 1 kHz: each answer `delay_s` (wall) late."""

    delay_s = 0.0

    def _on_state(self, msg) -> None:
        if self.delay_s:
            time.sleep(self.delay_s)
        super()._on_state(msg)


def test_a_slow_limb_slows_robot_time_and_never_trips_the_watchdog(graph, ros_node):
    player = SlowPlayer(ros_node)
    graph.add_sim_bridge(params={"mode": "paced", "pace_lead_s": LEAD_S, "limb_dead_after_s": 2.0})
    player.spin_until(lambda: player.latest_stamp() >= 20 * STEP_NS)
    # From here the limbs answer each state 4 ms late: realtime would let their answers age past the watchdog's
    # 20 ms; paced waits for them.
    player.delay_s = 0.004
    slow_from_stamp, slow_from_wall = player.latest_stamp(), time.monotonic()
    player.spin_until(lambda: time.monotonic() - slow_from_wall >= 2.0, timeout=30.0)
    robot_s = (player.latest_stamp() - slow_from_stamp) / NS
    wall_s = time.monotonic() - slow_from_wall
    print(f"slow limbs: {robot_s:.3f} s of robot time in {wall_s:.2f} s of wall time")
    assert 0.05 < robot_s < 0.8 * wall_s  # robot time went on, slower than the wall clock
    assert not any("damping only" in w for w in player.warnings), player.warnings
    stamps = [t for t, *_ in player.running_states() if t > slow_from_stamp + 10 * STEP_NS]
    steps = np.diff(stamps)
    assert len(steps) > 20 and steps.min() >= STEP_NS
    # a state is published only when every limb has answered one at most pace_lead_s older: the limbs answer
    # each state they get, so consecutive states are at most the lead apart
    assert steps.max() <= round(LEAD_S * NS), steps.max()
    for t, _, _, effort in player.running_states()[-50:]:
        assert driven_by_commands(player, t, effort)


def test_a_silent_limb_is_declared_dead_damped_and_live_again_when_it_answers(graph, player):
    dead_after_s = 0.3
    graph.add_sim_bridge(params={"mode": "paced", "pace_lead_s": LEAD_S, "limb_dead_after_s": dead_after_s})
    player.spin_until(lambda: player.latest_stamp() >= 50 * STEP_NS)
    player.answering.discard("left_arm")
    silent_wall = time.monotonic()
    last_answered = player.latest_stamp()
    player.spin_until(lambda: any("left_arm" in w and "goes on without it" in w for w in player.warnings))
    declared_after = time.monotonic() - silent_wall
    assert declared_after >= dead_after_s - 0.02  # not before its wall-clock timeout
    # until then robot time waited: at most the lead past the arm's last answer
    held = [t for t, *_ in player.running_states() if t <= last_answered + round(LEAD_S * NS) + STEP_NS]
    assert held
    player.spin_until(lambda: any("left_arm" in w and "damping only" in w for w in player.warnings))
    player.spin_until(lambda: player.latest_stamp() >= last_answered + 200 * STEP_NS)  # robot time goes on
    trip = next(re.search(r"at t = ([0-9.]+) s: damping only", w) for w in player.warnings
                if "left_arm" in w and "damping only" in w)
    assert round(float(trip.group(1)) * NS) == last_answered + 20 * STEP_NS  # the watchdog's 20 ms of robot time
    arm = DESC.limb_index("left_arm")
    others = [limb for limb in LIMBS if limb != "left_arm"]
    after_trip = [s for s in player.running_states() if s[0] > last_answered + 21 * STEP_NS]
    assert len(after_trip) > 20
    for t, _, qdot, effort in after_trip[-20:]:
        # damping only, tau = -D qdot (of the step before, which may not have been published: the bound)
        assert not np.allclose(effort[arm], player.sent[last_answered][arm], atol=1e-9)
        assert (np.abs(effort[arm]) <= DAMPING[arm] * DESC.velocity_limit[arm] + 1e-9).all()
        assert driven_by_commands(player, t, effort, others)

    player.answering.add("left_arm")
    player.spin_until(lambda: any("left_arm answers again" in line for line in player.infos)
                      and any("left_arm is live again" in w for w in player.warnings))
    back = player.latest_stamp()
    player.spin_until(lambda: player.latest_stamp() >= back + 20 * STEP_NS)
    t, _, _, effort = player.running_states()[-1]
    assert driven_by_commands(player, t, effort)

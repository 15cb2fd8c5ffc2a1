"""Which feet carry the robot, from the ankle F/T normal forces, with a threshold and hysteresis."""
from __future__ import annotations

import math

from coman_impedance.gravity import FEET

# /ft/<sensor> of each foot (coman_description.FT_SENSORS names the sensor frames)
FOOT_FT_SENSORS = {"left": "l_ankle", "right": "r_ankle"}


class StanceDetector:
    """A foot is in stance once its normal force exceeds `threshold` and leaves stance when the force drops
    below `threshold - hysteresis` (no chatter around the threshold). Until a foot's first F/T sample arrives
    it counts as in stance: the robot starts standing on both feet."""

    def __init__(self, threshold: float, hysteresis: float):
        self.stance = [True] * len(FEET)
        self.set_threshold(threshold, hysteresis)

    def set_threshold(self, threshold: float, hysteresis: float) -> None:
        if not 0.0 <= hysteresis <= threshold:
            raise ValueError(f"need 0 <= hysteresis ({hysteresis}) <= threshold ({threshold})")
        self.threshold = float(threshold)
        self.release = float(threshold - hysteresis)

    def update(self, foot: int, normal_force: float) -> str | None:
        """Take the normal force F_z (N, sensor frame, positive when the foot pushes on the ground) of foot
        index `foot` (FEET order); returns a reason if the value is unusable (state unchanged)."""
        if not math.isfinite(normal_force):
            return f"{FEET[foot]} foot normal force is {normal_force}"
        if self.stance[foot]:
            self.stance[foot] = bool(normal_force >= self.release)
        else:
            self.stance[foot] = bool(normal_force > self.threshold)
        return None

    @property
    def stance_feet(self) -> tuple[bool, ...]:
        return tuple(self.stance)

"""Fixtures of the whole-body IK tests (plain pytest, no ROS)."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from coman_wbc import RobotModel


@pytest.fixture(scope="session")
def model() -> RobotModel:
    return RobotModel()


def random_configuration(model: RobotModel, rng: np.random.Generator, margin: float = 0.05,
                         base: bool = True) -> np.ndarray:
    """Joints uniform inside their limits (shrunk by `margin` of the range), a random base pose."""
    lo, hi = model.lower, model.upper
    span = hi - lo
    q = model.neutral()
    q[7:] = rng.uniform(lo + margin * span, hi - margin * span)
    if base:
        q[:3] = rng.uniform(-0.2, 0.2, 3) + [0, 0, 0.5]
        q[3:7] = pin.Quaternion(pin.exp3(rng.uniform(-0.5, 0.5, 3))).coeffs()
    return q


def near_home(model: RobotModel, rng: np.random.Generator, spread: float = 0.15) -> np.ndarray:
    """Home posture (feet on the ground) with the joints perturbed, clipped to the limits."""
    q = model.home_configuration()
    q[7:] = np.clip(q[7:] + rng.uniform(-spread, spread, model.n_joints), model.lower, model.upper)
    return q

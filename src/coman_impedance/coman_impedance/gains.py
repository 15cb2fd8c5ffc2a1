"""Which joint gains are stable with a 1 ms control step and one step of delay, and how that sets their ranges.

Per joint the fastest dynamics are those of the motor side: the reflected rotor inertia (armature, 0.02 kg m^2,
0.005 for forearm and wrists) is a lower bound of the joint's effective inertia whatever the links do (the link
part of the mass matrix only adds a positive semi-definite term). So the check uses the armature alone, a
unit mass-spring-damper stepped like the simulator (semi-implicit Euler, h = 1 ms) with the torque computed from
the state one step earlier (one step of delay through DDS):

    v[k+1] = v[k] + h / I * (-K x[k-d] - D v[k-d]),   x[k+1] = x[k] + h v[k+1]

The loop only depends on K h^2 / I and D h / I. With d = 1 it is stable for roughly K h < D < I / h and
K h^2 / I below ~0.2: the delay costs about K h of damping, and too much damping overshoots within one step.
"""
from __future__ import annotations

import numpy as np

CONTROL_PERIOD_S = 0.001
DELAY_STEPS = 1
# parameter ranges, as fractions of the scales I / h^2 (stiffness) and I / h (damping); inside them the loop
# is stable for the damping of a reasonably damped joint (see `check_gains` for the exact pair test)
STIFFNESS_RANGE_FRACTION = 0.1
DAMPING_RANGE_FRACTION = 0.8


def spectral_radius(stiffness: float, damping: float, inertia: float, period: float = CONTROL_PERIOD_S,
                    delay_steps: int = DELAY_STEPS) -> float:
    """Largest |eigenvalue| of the sampled joint loop above (< 1: stable; K = 0 leaves an eigenvalue 1)."""
    n = 2 * (delay_steps + 1)  # state [x_k, v_k, x_{k-1}, v_{k-1}, ...]
    a = np.zeros((n, n))
    gain = period / inertia
    a[1, 1] = 1.0
    a[1, 2 * delay_steps] -= gain * stiffness
    a[1, 2 * delay_steps + 1] -= gain * damping
    a[0, 0] = 1.0
    a[0] += period * a[1]
    for j in range(1, delay_steps + 1):
        a[2 * j, 2 * j - 2] = 1.0
        a[2 * j + 1, 2 * j - 1] = 1.0
    return float(np.abs(np.linalg.eigvals(a)).max())


def gain_ranges(inertia: float, period: float = CONTROL_PERIOD_S) -> tuple[tuple[float, float], tuple[float, float]]:
    """((0, stiffness max), (0, damping max)) for a joint whose smallest inertia is `inertia`."""
    return ((0.0, round(STIFFNESS_RANGE_FRACTION * inertia / period**2, 6)),
            (0.0, round(DAMPING_RANGE_FRACTION * inertia / period, 6)))


def check_gains(joint: str, stiffness: float, damping: float, inertia: float) -> str | None:
    """None if the pair is stable at `inertia`, else the reason (for rejecting a parameter change)."""
    radius = spectral_radius(stiffness, damping, inertia)
    if radius > 1.0 + 1e-6:
        return (f"{joint}: stiffness {stiffness:g} with damping {damping:g} is unstable at the joint's "
                f"armature {inertia:g} kg m^2 with a {CONTROL_PERIOD_S * 1e3:g} ms step and {DELAY_STEPS} step "
                f"of delay (spectral radius {radius:.4f}); damping must exceed about stiffness * step")
    return None


def scaled_gains(stiffness, damping, scale: float):
    """The gains a limb-wide `scale` gives: stiffness x scale, damping x sqrt(scale).

    sqrt keeps each joint's damping ratio D / (2 sqrt(K I)) whatever its inertia I: scaling softens or stiffens
    a limb without making it ring or crawl."""
    return np.asarray(stiffness, dtype=float) * scale, np.asarray(damping, dtype=float) * np.sqrt(scale)


def check_gain_set(joints, stiffness, damping, armature) -> str | None:
    """None if every joint's pair is inside its parameter range and stable, else the first reason."""
    for joint, k, d, inertia in zip(joints, stiffness, damping, armature):
        (_, k_max), (_, d_max) = gain_ranges(inertia)
        if not (np.isfinite(k) and np.isfinite(d)) or not (0.0 <= k <= k_max and 0.0 <= d <= d_max):
            return (f"{joint}: stiffness {k:g} / damping {d:g} outside [0, {k_max:g}] / [0, {d_max:g}] (the "
                    f"stability ranges at its armature {inertia:g} kg m^2)")
        reason = check_gains(joint, k, d, inertia)
        if reason:
            return reason
    return None


class GainRamp:
    """Moves a law's gains linearly from their present values to new targets over `duration_s` of robot time.

    Writes in place into the `stiffness` and `damping` arrays it is given (the law's own), so the law needs no
    change. A new target during a ramp starts a new ramp from wherever the gains are. With a tracking error e
    the torque then changes by at most |dK| |e| h / T per control step h (plus the same for the damping term)
    instead of |dK| |e| at once. The ramp starts at the first `update` after `set_targets` (parameter callbacks
    have no robot time); a robot clock that goes back (a new simulation) ends it at the targets.
    """

    def __init__(self, stiffness: np.ndarray, damping: np.ndarray, duration_s: float):
        self.stiffness, self.damping = stiffness, damping
        self.target_stiffness, self.target_damping = stiffness.copy(), damping.copy()
        self._from_stiffness, self._from_damping = stiffness.copy(), damping.copy()
        self.duration_s = float(duration_s)
        self.active = False
        self._start: float | None = None

    def set_targets(self, stiffness=None, damping=None) -> None:
        """New targets (full arrays, None = keep); the ramp starts at the next `update`."""
        if stiffness is not None:
            self.target_stiffness[:] = stiffness
        if damping is not None:
            self.target_damping[:] = damping
        self._from_stiffness[:] = self.stiffness
        self._from_damping[:] = self.damping
        self.active, self._start = True, None

    def update(self, now: float) -> None:
        if not self.active:
            return
        if self._start is None:
            self._start = now
        s = (now - self._start) / self.duration_s if self.duration_s > 0.0 else 1.0
        if s >= 1.0 or s < 0.0:
            self.stiffness[:] = self.target_stiffness
            self.damping[:] = self.target_damping
            self.active = False
            return
        for value, start, target in ((self.stiffness, self._from_stiffness, self.target_stiffness),
                                     (self.damping, self._from_damping, self.target_damping)):
            np.subtract(target, start, out=value)
            value *= s
            value += start

"""The ruckig reference filter: far targets are approached within the limits, and no target breaks it."""
import numpy as np
import pinocchio as pin

from coman_wbc.reference_filter import PointReferenceFilter, PoseReferenceFilter

DT = 0.004


def _run(f, limit=20000):
    speeds = []
    prev = f.pose.translation.copy()
    n = 0
    while f.moving and n < limit:
        f.step()
        speeds.append(np.linalg.norm(f.pose.translation - prev) / DT)
        prev = f.pose.translation.copy()
        n += 1
    return np.array(speeds), n


def test_far_pose_target_is_reached_within_the_velocity_limit():
    f = PoseReferenceFilter(DT, 0.2, 1.0, 1.0, 4.0)
    f.reset(pin.SE3.Identity())
    target = pin.SE3(pin.exp3(np.array([0.0, 0.3, 1.0])), np.array([1.0, -0.5, 0.2]))
    f.set_target(target)
    speeds, n = _run(f)
    assert not f.moving and speeds.max() <= 0.2 + 1e-9
    assert np.linalg.norm(pin.log6(f.pose.inverse() * target).vector) < 1e-9


def test_move_lengths_that_make_ruckig_throw_with_finite_jerk_still_arrive():
    # ruckig 0.19.4 raises "error in step 1" for a 0.02 m move at 0.2 m/s, 1 m/s^2, 10 m/s^3 from most starts
    f = PoseReferenceFilter(DT, 0.2, 1.0, 1.0, 4.0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        start = pin.SE3(np.eye(3), rng.uniform(-0.5, 0.5, 3))
        f.reset(start)
        target = pin.SE3(np.eye(3), start.translation + [0.02, 0.0, 0.0])
        f.set_target(target)
        speeds, _ = _run(f)
        assert np.linalg.norm(f.pose.translation - target.translation) < 1e-9
        assert speeds.max() <= 0.2 + 1e-9


def test_velocity_command_is_tracked_and_stops_on_zero():
    f = PointReferenceFilter(DT, 0.1, 0.5)
    f.reset(np.zeros(3))
    f.set_velocity([0.05, 0.0, 0.0])
    for _ in range(500):
        f.step()
    np.testing.assert_allclose(f.velocity, [0.05, 0.0, 0.0], atol=1e-12)
    f.set_velocity([0.0, 0.0, 0.0])
    for _ in range(500):
        f.step()
    assert not f.moving and np.abs(f.velocity).max() < 1e-12

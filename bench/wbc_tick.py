"""Time per tick of the whole-body IK (coman_wbc), per stack and back-end: model update, assembly, QPs, total.

    python bench/wbc_tick.py [--ticks 400] [--backends daqp,proxsuite,qpsolvers:proxqp]
    python bench/wbc_tick.py --robustness     # retries / failures on random stacks (the docs' table)

Each run ticks the IK at dt = 1 ms with the right wrist following a moving reference (a 5 cm circle at 0.5 Hz,
with its feedforward velocity) and the left wrist a slower one, so that the QPs change every tick; the
first 50 ticks (cold starts, structure building) are not counted. Median and 99th percentile in microseconds.
"""
from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import gc  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from coman_wbc import (Cartesian, CoM, Contact, JointLimits, MinimumEffort, Postural, RobotModel,  # noqa: E402
                       SolverSettings, WholeBodyIK)

DT = 1e-3
WARMUP = 50


def table1(support: str):
    def build(model, settings):
        ik = WholeBodyIK.from_yaml(model=model, **vars(settings))
        if support == "double":
            ik.set_contacts(["l_sole", "r_sole"])
            ik.set_active("swing_foot", False)
            ik.reset()
        ik.set_posture_beta(0.5)
        return ik
    return build


def three_levels(model, settings):
    """The notes' cascade: feet + CoM / hands + torso / M(q)-posture + minimum effort."""
    from coman_wbc import Stack, VelocityLimits
    com = CoM(gain=1.0)
    l_wrist, r_wrist = Cartesian("l_wrist", "l_wrist"), Cartesian("r_wrist", "r_wrist")
    torso = Cartesian("torso", "torso")["rx", "ry", "rz"]
    stack = (Stack([com, l_wrist + r_wrist + torso, 0.5 * Postural() + 0.5 * MinimumEffort()])
             << Contact(["l_sole", "r_sole"]) << JointLimits() << VelocityLimits(alpha=0.5))
    return WholeBodyIK(stack, model, settings)


STACKS = {
    "table1_single_support": table1("single"),
    "table1_double_support": table1("double"),
    "three_levels_double_support": three_levels,
}


def run(build, backend: str, ticks: int):
    model = RobotModel()
    ik = build(model, SolverSettings(backend=backend))
    r0 = ik.pose("r_wrist").translation.copy()
    l0 = ik.pose("l_wrist").translation.copy()
    w = 2 * np.pi * 0.5
    rec = np.zeros((ticks, 4))
    retries = failures = 0
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        for k in range(ticks + WARMUP):
            t = k * DT
            ik.set_reference("r_wrist", r0 + 0.05 * np.array([np.cos(w * t) - 1, np.sin(w * t), 0.0]),
                             np.r_[0.05 * w * np.array([-np.sin(w * t), np.cos(w * t), 0.0]), np.zeros(3)])
            ik.set_reference("l_wrist", l0 + 0.03 * np.array([0.0, 0.0, np.sin(0.5 * w * t)]))
            t0 = time.perf_counter()
            ik.tick(None, DT)
            t1 = time.perf_counter()
            st = ik.status
            if k >= WARMUP:
                rec[k - WARMUP] = (st.t_model, st.t_assembly, st.t_qp, t1 - t0)
                retries += any(lv.retried for lv in st.levels)
                failures += not st.ok
    finally:
        gc.enable()
        gc.unfreeze()
    return rec * 1e6, retries, failures, len(ik.status.levels)


def robustness(backends):
    """Random stacks of tests/wbc (1-4 levels, random tasks, weights, gains, alpha, contacts), 4 seeds x 60
    stacks x 10 ticks, near and far-out-of-reach targets: level solves that needed a retry, failed cycles."""
    import collections
    import sys
    from pathlib import Path

    import pinocchio as pin

    from coman_wbc import HierarchicalSolver

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "wbc"))
    from test_hierarchy import _random_stack, near_home  # noqa: E402

    print(f"{'back-end':12s} {'band':>6s} {'targets':8s} {'cycles':>6s} {'failed':>6s} {'level solves':>12s}  retried")
    for backend in backends:
        for tol in (1e-6, 1e-5):
            for far in (True, False):
                cycles = failed = solves = 0
                kinds = collections.Counter()
                for seed in (11, 30, 31, 32):
                    rng = np.random.default_rng(seed)
                    for _ in range(60):
                        model = RobotModel()
                        stack = _random_stack(rng, model, far=far)
                        solver = HierarchicalSolver(stack, model, SolverSettings(backend=backend,
                                                                                 hierarchy_tolerance=tol))
                        q = near_home(model, rng, 0.3)
                        for _ in range(10):
                            qdot = solver.solve(model.update(q), DT)
                            cycles += 1
                            failed += not solver.status.ok
                            for lv in solver.status.levels:
                                if lv.status in ("skipped", "determined"):
                                    continue
                                solves += 1
                                if lv.retried:
                                    kinds["relaxed" if "relaxed" in lv.status else
                                          ("recovered" if lv.ok else "failed")] += 1
                            q = pin.integrate(model.model, q, qdot * DT)
                print(f"{backend:12s} {tol:6.0e} {'far' if far else 'near':8s} {cycles:6d} {failed:6d} "
                      f"{solves:12d}  {dict(kinds)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=400)
    ap.add_argument("--backends", default="daqp,proxsuite,qpsolvers:proxqp,qpsolvers:daqp")
    ap.add_argument("--stacks", default=",".join(STACKS))
    ap.add_argument("--robustness", action="store_true", help="retry/failure counts on random stacks instead")
    args = ap.parse_args()
    if args.robustness:
        robustness([b for b in args.backends.split(",") if not b.startswith("qpsolvers")])
        return
    print(f"{args.ticks} ticks per run after {WARMUP} warm-up ticks, dt = 1 ms; microseconds, median / p99")
    header = f"{'stack':30s} {'back-end':18s} {'lv':>2s} {'model':>13s} {'assembly':>13s} {'QPs':>13s} " \
             f"{'tick':>13s} {'retried':>7s} {'failed':>6s}"
    print(header)
    print("-" * len(header))
    for name in args.stacks.split(","):
        for backend in args.backends.split(","):
            rec, retries, failures, n_levels = run(STACKS[name], backend, args.ticks)
            med = np.median(rec, axis=0)
            p99 = np.percentile(rec, 99, axis=0)
            cells = " ".join(f"{m:6.0f}/{p:6.0f}" for m, p in zip(med, p99))
            print(f"{name:30s} {backend:18s} {n_levels:2d} {cells} {retries:7d} {failures:6d}")


if __name__ == "__main__":
    main()

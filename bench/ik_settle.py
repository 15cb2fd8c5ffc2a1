"""How one IK settles on one goal of OpenSoT's protocol: the chatter damping, the motion and the error over time.

    .venv/bin/python bench/ik_settle.py [--stack L4] [--goal 3 | --offset X,Y,Z] [--seed 0] [--dt 0.01]
                                        [--inactive TASK,...] [--steps 3000] [--windows 20] [--plot F.png]

The protocol's stacks, goals and dt (bench/ik_opensot_protocol.py); `--offset` instead sets the goal at the
homing pose's r_wrist position + offset (m), `--dt` another tick (the node's is 0.004), `--inactive` switches
tasks off (e.g. postural,min_effort: the paper's level 1 alone), `--plot` draws the error, the largest joint step
and the damping of every step over time. Prints the ticks where the chatter damping
was raised (coman_wbc.solver: a step that the next one undoes), then per window of steps the r_wrist error at
its start, the largest joint step within it and the largest damping. For a goal out of reach it shows whether
q_d comes to rest, creeps (a lower level still converging) or cycles (the damping decays, the chatter returns
for a few ticks and raises it again).
"""
from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402

import numpy as np  # noqa: E402

from coman_wbc import RobotModel  # noqa: E402

from ik.ours import STACKS, OursRunner  # noqa: E402
from ik.protocol import DT, N_GOALS, Evaluator, make_goals  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stack", default="L4", choices=[*STACKS, "paper"])
    ap.add_argument("--goal", type=int, default=3, help=f"goal index, 0-{N_GOALS - 1}")
    ap.add_argument("--offset", default="", help="goal = home r_wrist + this (m), e.g. 0.35,-0.15,0")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--dt", type=float, default=DT)
    ap.add_argument("--inactive", default="", help="comma list of tasks to switch off")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--windows", type=int, default=20)
    ap.add_argument("--plot", default="", help="PNG of the error, joint step and damping over time")
    args = ap.parse_args()
    if not 0 <= args.goal < N_GOALS or args.steps < args.windows or args.windows < 1 or not 0 < args.dt <= 0.1:
        ap.error(f"--goal in 0-{N_GOALS - 1}, --steps >= --windows >= 1, 0 < --dt <= 0.1")
    rm = RobotModel()
    q0 = rm.home_configuration()
    ev = Evaluator(rm, q0)
    if args.offset:
        offset = np.array([float(x) for x in args.offset.split(",")])
        if offset.shape != (3,) or not np.isfinite(offset).all():
            ap.error("--offset is three finite numbers X,Y,Z")
        goal, what = ev.p_r0 + offset, f"goal home + {args.offset} m"
    else:
        goal, what = make_goals(ev.p_r0, args.seed, N_GOALS)[args.goal], f"goal #{args.goal} (seed {args.seed})"
    runner = OursRunner(args.stack, paper=args.stack == "paper", dt=args.dt)
    for task in filter(None, args.inactive.split(",")):
        try:
            runner.ik.set_active(task, False)
        except (KeyError, ValueError) as exc:
            ap.error(f"--inactive: {exc}")
    runner.start(q0, goal)
    error, step, damping = np.zeros(args.steps), np.zeros(args.steps), np.zeros(args.steps)
    q_before = np.array(runner.q())
    for k in range(args.steps):
        runner.step()
        q = np.array(runner.q())
        step[k] = np.abs(q[7:] - q_before[7:]).max()
        q_before = q
        error[k] = ev.r_wrist_error(q, goal)
        damping[k] = runner.ik.status.damping
    raised = [k + 1 for k in range(args.steps) if damping[k] > 0 and damping[k] > 1.5 * (damping[k - 1] if k else 0)]
    print(f"{args.stack}, {what}, {args.steps} steps of dt {args.dt:g} s: damping raised on "
          f"{len(raised)} ticks" + (f", at steps {raised}" if raised else ""))
    print(f"{'steps':>11s} {'t s':>7s} {'error mm':>9s} {'max step mrad':>14s} {'max damping':>12s}")
    size = args.steps // args.windows
    for a in range(0, size * args.windows, size):
        w = slice(a, a + size)
        print(f"{a + 1:5d}-{a + size:<5d} {a * args.dt:7.2f} {error[a] * 1e3:9.3f} {step[w].max() * 1e3:14.3f} {damping[w].max():12.2e}")
    print(f"end: error {error[-1] * 1e3:.3f} mm, last step {step[-1] * 1e3:.4f} mrad, damping {damping[-1]:.2e}")
    if args.plot:
        plot(args.plot, f"{args.stack}, {what}, dt {args.dt:g} s", args.dt, error, step, damping)
        print(f"plot: {args.plot}")
    return 0


def plot(path: str, title: str, dt: float, error, step, damping) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = dt * np.arange(1, len(error) + 1)
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 6.5))
    axes[0].plot(t, error * 1e3)
    axes[0].set_ylabel("r_wrist error (mm)")
    axes[0].set_ylim(np.percentile(error * 1e3, 5) - 0.5, np.percentile(error * 1e3, 5) + 1.5)
    axes[1].semilogy(t, np.maximum(step * 1e3, 1e-4))
    axes[1].set_ylabel("largest joint step (mrad)")
    axes[2].semilogy(t, np.maximum(damping, 1e-7))
    axes[2].set_ylabel("chatter damping")
    axes[2].set_xlabel("time (s)")
    axes[0].set_title(title)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())

"""How often each stack ends every goal at its best, over several seeds of OpenSoT's protocol (issue 3).

    .venv/bin/python bench/ik_seeds.py [--seeds 0-4] [--only L1,L2,L3,L4,paper,L3/mu,L4/mu] [--steps 1000]

The same protocol, IKs and references as bench/ik_opensot_protocol.py (its doc string), without the timing:
per seed, 30 goals; "at best" against the independent constrained minimum (SLSQP, several starts), "local"
against the minimum SLSQP reaches from the IK's own final posture. A goal at local but not at best ended in
another basin of the same objective (the IK is a local method: which basin it ends in depends on the path);
one at neither did not converge. Prints one row per IK: the at-best count per seed, the totals, and the
misses of each seed with their classification.
"""
from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["MKL_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from coman_wbc import RobotModel  # noqa: E402

from ik.best import constrained_minima, local_minima  # noqa: E402
from ik.protocol import AT_BEST_MARGIN, SUCCESS, Evaluator, make_goals  # noqa: E402
from ik_opensot_protocol import held_ok, machine, make_runners, run_all  # noqa: E402


def seeds(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0-4", help="e.g. 0-4 or 0,3,7 (default 0-4)")
    ap.add_argument("--only", default="L1,L2,L3,L4,paper,L3/mu,L4/mu", help="rows (as ik_opensot_protocol.py's)")
    ap.add_argument("--goals", type=int, default=30)
    ap.add_argument("--steps", type=int, default=1000)
    args = ap.parse_args()
    t_all = time.perf_counter()
    print(machine())
    rm = RobotModel()
    q0 = rm.home_configuration()
    ev = Evaluator(rm, q0)
    names = [n for n in args.only.split(",") if n]
    runners, skipped = make_runners(rm, names, print)
    stacks = tuple(sorted({r.name for r in runners}))
    table = {id(r): {} for r in runners}
    for seed in seeds(args.seeds):
        goals = make_goals(ev.p_r0, seed, args.goals)
        rec = run_all(runners, q0, goals, args.steps, ev, lambda *_: None)
        best = constrained_minima(rm, q0, goals, sets=(), seed=0, stacks=stacks)
        for r in runners:
            d = rec[id(r)]
            err, ref = d["err"], best[f"stack:{r.name}"]["error"]
            held = np.array([held_ok(r, x) for x in d["drift"]])
            at_best = np.where(ref < SUCCESS, err <= SUCCESS, err <= ref + AT_BEST_MARGIN) & held
            missed = np.flatnonzero(~at_best)
            local = local_minima(rm, q0, goals[missed], r.name, [d["q"][i] for i in missed])
            at_local = np.where(local < SUCCESS, err[missed] <= SUCCESS, err[missed] <= local + AT_BEST_MARGIN)
            table[id(r)][seed] = (int(at_best.sum()), int(np.sum(d["hit"] > 0)),
                                  [(int(i), err[i], ref[i], bool(k)) for i, k in zip(missed, at_local & held[missed])])
        print(f"seed {seed} done ({time.perf_counter() - t_all:.0f} s)", flush=True)
    n = args.goals
    done = seeds(args.seeds)
    print(f"\nat best per seed ({n} goals each, {args.steps} steps), total, raw success total, misses: "
          "#goal error / best (mm), B = at the bottom of another basin, N = not converged")
    print("| IK | " + " | ".join(f"seed {s}" for s in done) + " | at best | success | misses |")
    print("|---|" + "---|" * (len(done) + 3))
    for r in runners:
        row = table[id(r)]
        label = r.name + (f" [{r.tag}]" if getattr(r, "tag", "") else "")
        misses = "; ".join(f"s{s} #{i} {e * 1e3:.2f}/{b * 1e3:.2f} {'B' if k else 'N'}"
                           for s in done for i, e, b, k in row[s][2]) or "-"
        print(f"| {label} | " + " | ".join(f"{row[s][0]}" for s in done)
              + f" | {sum(row[s][0] for s in done)}/{n * len(done)} | {sum(row[s][1] for s in done)}/{n * len(done)}"
              + f" | {misses} |")
    for s in skipped:
        print("SKIPPED " + s)
    print(f"total {time.perf_counter() - t_all:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

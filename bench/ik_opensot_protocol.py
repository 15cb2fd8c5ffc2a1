"""OpenSoT's IK benchmark protocol on our COMAN (issue 3): our stacks L1-L4 and the paper's, pink and mink on L1.

    .venv/bin/python bench/ik_opensot_protocol.py [--seed 0] [--goals 30] [--steps 1000] [--quick] [--markdown]

Protocol (OpenSoT's published one, on this robot): 30 right-wrist goals = the homing pose's r_wrist position +
U(-0.2, 0.2) m per axis (fixed seed), position only (orientation free); dt = 0.01 s; lambda 0.1 (wrists, CoM),
0.01 (postural); both feet as contact constraints; joint and velocity limits; the stacks
    L1 = (0.1 l_wrist + r_wrist + com + 1e-4 postural)
    L2 = (com + 0.1 l_wrist + r_wrist) / postural
    L3 = com / (0.1 l_wrist + r_wrist) / postural
    L4 = com / l_wrist / r_wrist / postural
with l_wrist and com holding their initial values; the paper's stack (config/wbc_stack.yaml, Table I) in double
support (swing_foot off, both soles in contact, its r_wrist a full pose task: goal position, start orientation);
pink and mink on L1 (bench/ik/peers.py says how), each with daqp and proxqp through qpsolvers. Kinematic loop:
q_d integrated open loop from the homing pose, 1000 steps per goal for everyone (no early stop), success =
r_wrist position error <= 1 mm within the 1000 steps (OpenSoT's metric).
"At best": the r_wrist error at an independent constrained minimum of the objective of r_wrist's own level
(bench/ik/best.py: SLSQP, several starts, feet fixed, joint limits, the levels above r_wrist held: L3 com, L4
com and l_wrist; where r_wrist shares its level with weighted tasks - L1, L2, L3, the paper's, pink's and
mink's L1 - that objective is the level's weighted sum, whose compromise no solver of the stack can beat; L4's
r_wrist is alone: its own error); a goal is "at best" if the final error is <= 1 mm where that minimum's error is
< 1 mm, else within 0.5 mm of it, and the IK held its constraints. "Local": the same test against the minimum
SLSQP reaches when it starts from the IK's own final posture, i.e. the bottom of the basin the IK ended in; a goal
at local but not at best ended at another local minimum of the same objective (the IK is a local method), one
at neither did not converge. The lines "reachable with ..." are r_wrist alone with feet, CoM, left wrist held:
what a stack without soft partners could reach.
Timing: perf_counter around one step: "tick" = model update + assembly + all QPs + integration (ours: one
WholeBodyIK.tick; pink/mink: build_ik + solve_problem + integrate_inplace, which runs their next forward
kinematics), "QP" = the QP solves alone (ours: status.t_qp, all levels; pink/mink: qpsolvers.solve_problem).
Goals outer, solvers inner, so that the load of the shared machine falls on every solver alike; GC frozen and
disabled during the loops; OMP/OPENBLAS threads 1.
"""
from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["MKL_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import gc  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from coman_wbc import RobotModel  # noqa: E402

from ik.best import CONSTRAINT_SETS, STACK_REFERENCES, constrained_minima, local_minima  # noqa: E402
from ik.ours import STACKS, OursRunner  # noqa: E402
from ik.peers import MinkRunner, PinkRunner, version  # noqa: E402
from ik.protocol import AT_BEST_MARGIN, DT, N_GOALS, STEPS, SUCCESS, Evaluator, make_goals  # noqa: E402

MOVING = 100   # the first steps of every goal (the arm moving): their median is printed too
HELD = 1e-3, 1e-2   # m, rad: a constraint or held level counts as held at the end within these
AT_REST = 1e-4      # rad: a goal ends at rest if no joint moved more than this in its last step (no chatter)
VARIANTS = {  # extra rows: the cascade of QPs (one per level) instead of DAQP's one-call hierarchy (the
    # default), and the strict hierarchies with a larger regularisation (mu 1e-2: every L4 goal at best)
    "L2/cascade": dict(name="L2", hierarchy="cascade", tag="cascade"),
    "L3/cascade": dict(name="L3", hierarchy="cascade", tag="cascade"),
    "L4/cascade": dict(name="L4", hierarchy="cascade", tag="cascade"),
    "L1/mu": dict(name="L1", mu=1e-2, tag="mu 1e-2"),
    "L2/mu": dict(name="L2", mu=1e-2, tag="mu 1e-2"),
    "L3/mu": dict(name="L3", mu=1e-2, tag="mu 1e-2"),
    "L4/mu": dict(name="L4", mu=1e-2, tag="mu 1e-2"),
}
OPENSOT_QP_L4 = 245.0  # us, OpenSoT (C++) QPs alone on L4, as published


def machine() -> str:
    cpu = "?"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    load = os.getloadavg()
    return (f"machine: {platform.machine()} {cpu}, nproc {os.cpu_count()} (2 cores SHARED with other processes: "
            f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}), Python {platform.python_version()}")


def make_runners(rm, names, log):
    runners, skipped = [], []
    for name in names:
        if name in STACKS:
            runners.append(OursRunner(name))
        elif name in VARIANTS:
            runners.append(OursRunner(**VARIANTS[name]))
        elif name == "paper":
            runners.append(OursRunner("paper", paper=True))
        else:
            lib, solver = name.split(":")
            try:
                runners.append(PinkRunner(solver) if lib == "pink" else MinkRunner(solver, rm))
            except Exception as exc:  # a peer that cannot run here is reported, not faked
                skipped.append(f"{name}: cannot run ({type(exc).__name__}: {exc})")
                log(f"  SKIPPED {skipped[-1]}")
    return runners, skipped


def run_all(runners, q0, goals, steps, ev, log):
    n = len(goals)
    rec = {id(r): {"tick": np.zeros((n, steps)), "qp": np.zeros((n, steps)), "err": np.zeros(n),
                   "hit": np.full(n, -1), "q": [], "drift": [], "last_step": np.zeros(n)} for r in runners}
    gc.collect()
    gc.freeze()
    gc.disable()
    t_start = time.perf_counter()
    try:
        for i, goal in enumerate(goals):
            for r in runners:
                d = rec[id(r)]
                r.start(q0, goal)
                tick, qp = d["tick"][i], d["qp"][i]
                hit = -1
                for k in range(steps):
                    tick[k], qp[k] = r.step()
                    if hit < 0 and ev.r_wrist_error(r.q(), goal) <= SUCCESS:
                        hit = k + 1
                    if k == steps - 2:
                        q_before = np.array(r.q())
                q = np.array(r.q())
                d["last_step"][i] = np.abs(q[7:] - q_before[7:]).max()
                d["err"][i] = ev.r_wrist_error(q, goal)
                d["hit"][i] = hit
                d["q"].append(q)
                d["drift"].append(ev.drifts(q))
            if (i + 1) % 5 == 0 or i + 1 == n:
                log(f"  goal {i + 1}/{n} done ({time.perf_counter() - t_start:.0f} s)")
    finally:
        gc.enable()
        gc.unfreeze()
    return rec


def held_ok(r, drift) -> bool:
    """The feet, and for L3 / L4 the levels above r_wrist, still where they started (within HELD)."""
    ok = drift["feet_pos"] <= HELD[0] and drift["feet_rot"] <= HELD[1]
    if r.label == "ours" and r.name in ("L3", "L4"):
        ok = ok and drift["com"] <= HELD[0]
    if r.label == "ours" and r.name == "L4":
        ok = ok and drift["l_wrist_pos"] <= HELD[0] and drift["l_wrist_rot"] <= HELD[1]
    return bool(ok)


def us(x, p=None):
    return float(np.percentile(x, p) * 1e6) if p is not None else float(np.median(x) * 1e6)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0, help="seed of the goals (numpy default_rng; default 0)")
    ap.add_argument("--goals", type=int, default=N_GOALS)
    ap.add_argument("--steps", type=int, default=STEPS)
    ap.add_argument("--quick", action="store_true", help="5 goals, 300 steps (a smoke run, not the protocol)")
    ap.add_argument("--markdown", action="store_true", help="print the table in Markdown too (docs/benchmarks.md)")
    ap.add_argument("--only", default="", help="comma list of rows, e.g. L1,pink:daqp (default: all)")
    args = ap.parse_args()
    if args.quick:
        args.goals, args.steps = 5, 300
    log = print
    t_all = time.perf_counter()
    log(machine())
    log("versions: " + ", ".join(f"{d} {version(d)}" for d in
                                 ("pin", "mujoco", "numpy", "scipy", "daqp", "proxsuite", "qpsolvers", "pin-pink",
                                  "mink")))
    log(f"protocol: {args.goals} goals (seed {args.seed}), {args.steps} steps of dt = {DT} s per goal, success = "
        f"r_wrist error <= {SUCCESS * 1e3:g} mm within the steps")

    rm = RobotModel()
    q0 = rm.home_configuration()
    ev = Evaluator(rm, q0)
    goals = make_goals(ev.p_r0, args.seed, args.goals)
    names = ["L1", "L2", "L3", "L4", "paper", "L2/cascade", "L3/cascade", "L4/cascade", "L2/mu", "L3/mu", "L4/mu",
             "pink:daqp", "pink:proxqp", "mink:daqp", "mink:proxqp"]
    if args.only:
        names = [n for n in args.only.split(",") if n]
    runners, skipped = make_runners(rm, names, log)
    log(f"running {len(runners)} IKs x {args.goals} goals x {args.steps} steps ...")
    rec = run_all(runners, q0, goals, args.steps, ev, log)

    log("constrained minima (SLSQP, independent of the IKs) ...")
    t0 = time.perf_counter()
    best = constrained_minima(rm, q0, goals)
    log(f"  done in {time.perf_counter() - t0:.1f} s")
    for name, held in CONSTRAINT_SETS.items():
        e = best[name]["error"]
        bad = np.flatnonzero(~(e < SUCCESS))
        what = "feet + joint limits" + "".join(f" + {h} held" for h in held)
        extra = (": " + ", ".join(f"#{i} {e[i] * 1e3:.1f} mm" for i in bad)) if len(bad) else ""
        log(f"  reachable with {what}: {len(e) - len(bad)}/{len(e)}{extra}")
    for name in STACK_REFERENCES:
        e = best[f"stack:{name}"]["error"]
        bad = np.flatnonzero(~(e < SUCCESS))
        extra = (": " + ", ".join(f"#{i} {e[i] * 1e3:.2f} mm" for i in bad)) if len(bad) else ""
        log(f"  {name}: r_wrist within 1 mm at its level's constrained optimum on {len(e) - len(bad)}/{len(e)}{extra}")

    # ------------------------------------------------------------------ the table
    ours_l1 = next((r for r in runners if r.label == "ours" and r.name == "L1" and not r.tag), None)
    base_tick = us(rec[id(ours_l1)]["tick"]) if ours_l1 else None
    base_qp = us(rec[id(ours_l1)]["qp"]) if ours_l1 else None
    n = args.goals
    print()
    print(f"r_wrist goals: {n}, {args.steps} steps each; errors in mm; times in us per step, median / p99 over all "
          f"{n * args.steps} steps, and the median over the first {MOVING} steps of every goal (moving)")
    head = (f"{'stack':6s} {'IK':27s} {'lv':>2s} {'success':>8s} {'at best':>8s} {'err med':>8s} {'err max':>8s} "
            f"{'local':>6s} {'steps':>5s} {'QP med/p99':>13s} {'tick med/p99':>13s} {'moving':>7s} {'tick/ours L1':>12s} "
            f"{'QP/ours L1':>10s} {'fail':>4s} {'retry':>5s} {'held':>5s} {'rest':>5s} {'feet':>6s}")
    print(head)
    print("-" * len(head))
    notes = []
    md = ["| stack | IK | levels | success | at best | err median | err max | at local min | steps to 1 mm | QP median / p99 | "
          "tick median / p99 | tick moving | tick / ours L1 | QP / ours L1 | failed steps | retried steps | held | "
          "at rest | feet drift max |", "|" + "---|" * 19]
    for r in runners:
        d = rec[id(r)]
        ref = best[f"stack:{r.name}"]["error"]  # pink and mink run L1
        err = d["err"]
        raw = int(np.sum(d["hit"] > 0))
        held = np.array([held_ok(r, x) for x in d["drift"]])
        rest = int(np.sum(d["last_step"] < AT_REST))
        at_best = np.where(ref < SUCCESS, err <= SUCCESS, err <= ref + AT_BEST_MARGIN) & held
        tag = f"{r.label}:{getattr(r, 'solver', None) or r.backend} {r.name} {getattr(r, 'tag', '')}".strip()
        local = local_minima(rm, q0, goals, r.name, d["q"])
        at_local = np.where(local < SUCCESS, err <= SUCCESS, err <= local + AT_BEST_MARGIN) & held
        missed = np.flatnonzero(~at_best)
        if len(missed):
            basin = [f"#{i} {err[i] * 1e3:.2f} mm (its basin {local[i] * 1e3:.2f}, best {ref[i] * 1e3:.2f})"
                     for i in missed if at_local[i]]
            stuck = [f"#{i} {err[i] * 1e3:.2f} mm (its basin {local[i] * 1e3:.2f})"
                     for i in missed if not at_local[i]]
            if basin:
                notes.append(f"{tag}: not at best but at the bottom of its own basin (another local minimum of "
                             f"the same objective): {', '.join(basin)}")
            if stuck:
                notes.append(f"{tag}: not at best and not converged in its basin: {', '.join(stuck)}")
        beat = np.flatnonzero(err < ref - 1e-4)
        for what, idx in (("the SLSQP minimum missed a better local optimum", beat[held[beat]]),
                          ("the IK left its constraints (see held)", beat[~held[beat]])):
            if len(idx):
                notes.append(f"{tag}: final error below the constrained minimum "
                             f"by > 0.1 mm on goals {idx.tolist()}: {what}")
        hits = d["hit"][d["hit"] > 0]
        tick, qp = d["tick"], d["qp"]
        feet = max(x["feet_pos"] for x in d["drift"])
        ratio = f"{us(tick) / base_tick:12.2f}" if base_tick and r is not ours_l1 else f"{'1':>12s}"
        qratio = f"{us(qp) / base_qp:10.2f}" if base_qp and r is not ours_l1 else f"{'1':>10s}"
        ik = f"{r.label}:{getattr(r, 'solver', None) or r.backend}"
        if getattr(r, "tag", ""):
            ik += f" [{r.tag}]"
        print(f"{r.name:6s} {ik:27s} {r.levels:2d} {raw:>5d}/{n:<2d} {int(at_best.sum()):>5d}/{n:<2d} "
              f"{np.median(err) * 1e3:8.3f} {err.max() * 1e3:8.3f} "
              f"{int(at_local.sum()):>3d}/{n:<2d} {(int(np.median(hits)) if len(hits) else -1):5d} {us(qp):6.0f}/{us(qp, 99):6.0f} "
              f"{us(tick):6.0f}/{us(tick, 99):6.0f} {us(tick[:, :MOVING]):7.0f} {ratio} {qratio} "
              f"{r.failures:4d} {r.retries:5d} {int(held.sum()):5d} {rest:5d} {feet * 1e3:6.3f}")
        md.append(f"| {r.name} | {ik} | {r.levels} | {raw}/{n} | {int(at_best.sum())}/{n} | "
                  f"{np.median(err) * 1e3:.3f} | {err.max() * 1e3:.3f} | "
                  f"{int(at_local.sum())}/{n} | {(int(np.median(hits)) if len(hits) else '-')} | {us(qp):.0f} / "
                  f"{us(qp, 99):.0f} | {us(tick):.0f} / {us(tick, 99):.0f} | {us(tick[:, :MOVING]):.0f} | "
                  f"{ratio.strip()} | {qratio.strip()} | {r.failures} | {r.retries if r.label == 'ours' else '-'} | "
                  f"{int(held.sum())} | {rest} | {feet * 1e3:.3f} |")
        if r.label == "ours" and r.name in ("L3", "L4") and not r.tag:
            com = max(x["com"] for x in d["drift"])
            lw = max(x["l_wrist_pos"] for x in d["drift"])
            notes.append(f"ours {r.name}: held CoM drift max {com * 1e3:.3f} mm, l_wrist drift max {lw * 1e3:.3f} mm")
    print("-" * len(head))
    print("success: r_wrist error <= 1 mm within the steps (OpenSoT's metric); at best: see the doc string; local: "
          "the same test against the minimum SLSQP reaches from the IK's own final posture (the IK converged in its "
          "basin); steps: median steps to 1 mm;\nmoving: tick median over the first steps; fail: steps with a failed "
          "solve (ours: status not ok; pink/mink: no solution, dq = 0); retry: ours, steps where a level was re-solved "
          "(cold / fallback) after its warm solve failed;\nheld: goals whose feet (and for L3/L4 the levels above "
          "r_wrist) ended within 1 mm / 0.01 rad of the start (required for 'at best'); rest: goals whose last step "
          "moved no joint more than 0.1 mrad (no chatter); feet: max foot drift at the end (mm).\n"
          f"Reference: OpenSoT (C++) needs {OPENSOT_QP_L4:.0f} us for the QPs alone on L4 (published); on a 29-DOF "
          "humanoid elsewhere: pink 785 us (proxqp) / 197 us (daqp), mink 230 us (daqp), PlaCo (C++) 30 us per "
          "step.")
    for s in skipped:
        print("SKIPPED " + s)
    for s in notes:
        print("note: " + s)
    if ours_l1 is not None:
        peers = [r for r in runners if r.label in ("pink", "mink")]
        if peers:
            fastest = min(peers, key=lambda r: us(rec[id(r)]["tick"]))
            t_f = us(rec[id(fastest)]["tick"])
            met = "MET" if base_tick <= 0.5 * t_f else "NOT MET"
            print(f"target L1 tick <= half of the fastest peer ({fastest.label}:{fastest.solver} {t_f:.0f} us): "
                  f"ours {base_tick:.0f} us = {base_tick / t_f:.2f}x -> {met}")
    l4 = next((r for r in runners if r.label == "ours" and r.name == "L4" and not r.tag), None)
    if l4 is not None:
        t4 = us(rec[id(l4)]["tick"])
        print(f"target L4 tick median <= 250 us: {t4:.0f} us -> {'MET' if t4 <= 250 else 'NOT MET'}")
    if args.markdown:
        print("\n" + "\n".join(md))
    print(machine())
    print(f"total {time.perf_counter() - t_all:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

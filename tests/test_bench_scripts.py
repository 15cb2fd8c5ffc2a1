"""The IK benchmark scripts the docs quote still run (tiny sizes: their behaviour, never their timing).

pink and mink are not installed by `make install` (requirements-bench.txt), so only our rows run here; the
scripts must report a peer they cannot import rather than fail (ik_opensot_protocol.make_runners).
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "bench"


def _run(*args, timeout=300):
    return subprocess.run([sys.executable, *args], cwd=BENCH, capture_output=True, text=True, timeout=timeout)


def test_protocol_prints_the_table_with_the_local_column_and_both_targets():
    out = _run("ik_opensot_protocol.py", "--goals", "2", "--steps", "30", "--only", "L1,L4,paper,pink:daqp")
    assert out.returncode == 0, out.stderr[-2000:]
    rows = [line for line in out.stdout.splitlines() if line.split()[:1] in (["L1"], ["L4"], ["paper"])]
    assert len(rows) >= 3, out.stdout
    assert "local" in out.stdout and "at best" in out.stdout
    assert "target L4 tick median <= 250 us" in out.stdout


def test_seeds_table_has_a_row_per_ik_and_a_column_per_seed():
    out = _run("ik_seeds.py", "--seeds", "0-1", "--goals", "2", "--steps", "30", "--only", "L2,L3/mu")
    assert out.returncode == 0, out.stderr[-2000:]
    assert "| IK | seed 0 | seed 1 | at best | success | misses |" in out.stdout
    assert any(line.startswith("| L2 |") for line in out.stdout.splitlines())
    assert any(line.startswith("| L3 [mu 1e-2] |") for line in out.stdout.splitlines())


def test_settle_prints_its_windows_and_rejects_bad_arguments():
    out = _run("ik_settle.py", "--stack", "paper", "--offset", "0.35,-0.15,0", "--dt", "0.004", "--steps", "40",
               "--windows", "4", "--inactive", "min_effort")
    assert out.returncode == 0, out.stderr[-2000:]
    assert "max step mrad" in out.stdout and "end: error" in out.stdout
    assert len([line for line in out.stdout.splitlines() if "-" in line.split()[0]]) == 4  # one line a window
    for bad in (["--goal", "30"], ["--offset", "1,2"], ["--offset", "nan,0,0"], ["--dt", "0"],
                ["--inactive", "no_such_task"], ["--steps", "3", "--windows", "4"]):
        out = _run("ik_settle.py", *bad, "--steps", "10", "--windows", "2") if "--steps" not in bad else \
            _run("ik_settle.py", *bad)
        assert out.returncode == 2, (bad, out.stdout, out.stderr)
        assert "error:" in out.stderr

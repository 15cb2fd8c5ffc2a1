"""coman_bringup.zygote: processes forked from a process that imported their module once (the IK supervisor's
standbys), seen as subprocess.Popen would show them: output to a log, a session and a name of their own, exit
statuses, signals, and children that outlive the zygote.

Run in a fresh interpreter (a script), so that no test's rclpy threads are in the process that forks.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = r'''
import json, os, signal, sys, time
sys.path.insert(0, sys.argv[2])
from pathlib import Path
from coman_bringup.zygote import Zygote, ZygoteError
logs = Path(sys.argv[1])
out = {"owner_session": os.getsid(0)}
zygote = Zygote("zygote_child")
out["zygote_pid"] = zygote.pid
done = zygote.spawn(["first", "exit", "3"], logs / "first.log", "first", env={"COMAN_ZYGOTE_TEST": "given"})
sleeper = zygote.spawn(["second", "sleep", "30"], logs / "second.log", "second")
broken = zygote.spawn(["third", "raise"], logs / "third.log", "third")
out["sleeper_running"] = sleeper.poll() is None
time.sleep(0.5)
out["sleeper_comm"] = Path(f"/proc/{sleeper.pid}/comm").read_text().strip()
out["sleeper_session"] = os.getsid(sleeper.pid)
out["first"] = done.wait(10.0)
out["third"] = broken.wait(10.0)
for _ in range(100):  # the statuses follow the exits
    if done.poll() != -1 and broken.poll() != -1:
        break
    time.sleep(0.01)
out["first"], out["third"] = done.poll(), broken.poll()
killed = zygote.spawn(["fourth", "sleep", "30"], logs / "fourth.log", "fourth")
killed.kill()
killed.wait(10.0)
for _ in range(100):
    if killed.poll() != -1:
        break
    time.sleep(0.01)
out["fourth"] = killed.poll()
zygote.close()
try:
    zygote.spawn(["fifth", "exit", "0"], logs / "fifth.log", "fifth")
    out["spawn_after_close"] = "spawned"
except ZygoteError as err:
    out["spawn_after_close"] = str(err)
time.sleep(0.2)
out["sleeper_after_close"] = sleeper.poll()  # the zygote is gone, its child is not
sleeper.send_signal(signal.SIGTERM)
sleeper.wait(10.0)
out["sleeper_terminated"] = sleeper.poll()
print(json.dumps(out))
'''


def test_forked_processes_behave_as_started_ones_and_outlive_the_zygote(tmp_path):
    tests = Path(__file__).parent
    result = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path), str(tests)], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout.strip().splitlines()[-1])
    assert out["sleeper_running"] and out["sleeper_comm"] == "second"  # named after its node
    assert out["sleeper_session"] not in (out["owner_session"], out["zygote_pid"])  # a session of its own
    assert out["first"] == 3  # main's return value is the exit status
    assert out["third"] == 1 and "RuntimeError: a bug at start-up" in (tmp_path / "third.log").read_text()
    assert out["fourth"] == -9  # killed by SIGKILL: -9, as subprocess.Popen says
    assert "zygote" in out["spawn_after_close"]
    assert out["sleeper_after_close"] is None  # closing the zygote leaves its children running
    assert out["sleeper_terminated"] == -1  # ended (its pidfd says so); its status died with the zygote
    first = (tmp_path / "first.log").read_text()
    assert first.startswith("argv first exit 3;")  # its output in its log, its argv as given
    # the variables given to its spawn, its own (the IKs' transport: coman_bringup.env.ik_transport_env)
    assert "COMAN_ZYGOTE_TEST given" in first
    assert "COMAN_ZYGOTE_TEST None" in (tmp_path / "second.log").read_text()

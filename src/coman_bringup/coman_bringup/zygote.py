"""A process that has imported a node's module once and forks a new node process from it on request.

Why: a new IK process (a standby after a failover) spent most of its start-up in Python's imports (pinocchio,
proxsuite, numpy, rclpy and the project's modules: ~1 s of CPU, 1-2.3 s of wall time under the graph's load).
A child forked from a process that already imported them starts at `rclpy.init`: the imports are shared
copy-on-write, and only the node's own construction is left (docs/faults.md, 1b, measured).

Safe to fork because the zygote never initialises rclpy, DDS or a thread of its own (the graph's environment
sets OPENBLAS_NUM_THREADS=1, so numpy starts none either): each child creates its own context after the fork.

The zygote is forked by its owner (the supervisor) before the owner initialises rclpy. Each child:
- gets a session of its own (as `subprocess.Popen(start_new_session=True)`: a Ctrl-C in the owner's terminal is
  not the child's, and killing the owner or the zygote leaves it running),
- writes its output to a log file, is named in /proc/<pid>/comm (`ps`, `top`) after its node,
- runs `module.main(argv)` and ends with its status.
The owner sees each child as a `ForkedProcess` (the subset of subprocess.Popen the supervisor uses): liveness
from a pidfd (exact and immediate, whoever reaps the child), the exit status as the zygote reports it.
"""
from __future__ import annotations

import importlib
import json
import linecache
import os
import select
import signal
import socket
import subprocess
import sys
import time
import traceback
from pathlib import Path


class ZygoteError(RuntimeError):
    """The zygote is gone or did not answer: start the process another way."""


class Zygote:
    """The owner's side: `spawn` a child running `module`'s main; `close` ends the zygote (never its children)."""

    def __init__(self, module: str):
        self.module = module
        ours, theirs = socket.socketpair()
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:  # the zygote
            ours.close()
            _serve(theirs, module)  # never returns
        theirs.close()
        self.pid = pid
        self._sock = ours
        self._buffer = b""
        self._children: dict[int, ForkedProcess] = {}
        self._exits: dict[int, int] = {}  # pid -> status of children whose ForkedProcess is not known yet
        self.alive = True

    def spawn(self, argv: list[str], log_path: Path, name: str, timeout_s: float = 5.0,
              env: dict | None = None) -> ForkedProcess:
        """A child running `module.main(argv)` (argv[0] the program name), its output appended to `log_path`, with
        the variables `env` set over the zygote's environment."""
        if not self.alive:
            raise ZygoteError("the zygote has exited")
        self._send({"argv": list(argv), "log": str(log_path), "name": name, "env": dict(env or {})})
        end = time.monotonic() + timeout_s
        while True:
            for reply in self._receive(max(0.0, end - time.monotonic())):
                if "spawned" in reply:
                    if reply["spawned"] is None:
                        raise ZygoteError(f"the zygote could not fork: {reply.get('error')}")
                    child = ForkedProcess(self, reply["spawned"])
                    self._children[child.pid] = child
                    if child.pid in self._exits:
                        child.returncode = self._exits.pop(child.pid)
                    return child
            if time.monotonic() >= end or not self.alive:
                raise ZygoteError(f"no answer from the zygote in {timeout_s:g} s")

    def collect(self, timeout_s: float = 0.0) -> None:
        """Take the exit statuses the zygote reported (waiting up to `timeout_s` for one)."""
        self._receive(timeout_s)

    def close(self) -> None:
        """End the zygote (its children go on: they are the owner's to stop)."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None
        try:
            os.waitpid(self.pid, 0)
        except ChildProcessError:
            pass
        self.alive = False

    def _send(self, message: dict) -> None:
        try:
            self._sock.sendall(json.dumps(message).encode() + b"\n")
        except OSError as err:
            self.alive = False
            raise ZygoteError(f"the zygote is gone ({err})") from None

    def _receive(self, timeout_s: float) -> list[dict]:
        replies = []
        if self._sock is None:
            return replies
        while select.select([self._sock], [], [], timeout_s)[0]:
            timeout_s = 0.0
            try:
                data = self._sock.recv(65536)
            except OSError:
                data = b""
            if not data:
                self.alive = False
                break
            self._buffer += data
            while b"\n" in self._buffer:
                line, self._buffer = self._buffer.split(b"\n", 1)
                message = json.loads(line)
                if "exited" in message:
                    pid, status = message["exited"], message["status"]
                    child = self._children.pop(pid, None)
                    if child is None:  # (reported before its spawn's reply was read)
                        self._exits[pid] = status
                    else:
                        child.returncode = status
                else:
                    replies.append(message)
        return replies


class ForkedProcess:
    """A child of the zygote, as much of subprocess.Popen as a supervisor needs: pid, poll, wait, send_signal,
    kill, returncode (None while running; -N after signal N, as Popen's; -1 if the zygote could not say)."""

    def __init__(self, zygote: Zygote, pid: int):
        self._zygote = zygote
        self.pid = pid
        self.returncode: int | None = None
        try:
            self._pidfd = os.pidfd_open(pid)
        except ProcessLookupError:  # already gone (and reaped)
            self._pidfd = None

    def _exited(self, timeout_s: float = 0.0) -> bool:
        return self._pidfd is None or bool(select.select([self._pidfd], [], [], timeout_s)[0])

    def poll(self) -> int | None:
        """None while it runs; once it exited its status, or -1 until the zygote reports it (never waited for
        here: a supervisor polls this to detect a death within milliseconds)."""
        if self.returncode is None and self._exited():
            self._zygote.collect()
            if self.returncode is None:
                self.returncode = -1  # (replaced by the status when the zygote's report is collected)
            self._close_pidfd()
        elif self.returncode == -1:
            self._zygote.collect()
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if self.returncode is None:
            if not self._exited(None if timeout is None else timeout):
                raise subprocess.TimeoutExpired(f"pid {self.pid}", timeout)
        return self.poll()

    def send_signal(self, signum: int) -> None:
        if self.returncode is None and self._pidfd is not None:
            try:
                signal.pidfd_send_signal(self._pidfd, signum)  # (a pidfd: never another process that took the pid)
            except ProcessLookupError:
                pass

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)

    def _close_pidfd(self) -> None:
        if self._pidfd is not None:
            os.close(self._pidfd)
            self._pidfd = None


# ------------------------------------------------------------------------------------------------- the zygote
def _serve(sock: socket.socket, module_name: str) -> None:
    """The zygote's loop: fork a child per request, report each child's exit; end when the owner is gone."""
    try:
        os.setsid()  # the owner's terminal signals (Ctrl-C) are not the zygote's: it ends with its owner's socket
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        module = importlib.import_module(module_name)
        _preload(module)
        wake_r, wake_w = os.pipe()
        os.set_blocking(wake_r, False)
        os.set_blocking(wake_w, False)
        signal.set_wakeup_fd(wake_w)
        signal.signal(signal.SIGCHLD, lambda *_: None)  # (a handler, so that SIGCHLD writes the wake-up fd)
        buffer = b""
        while True:
            ready = select.select([sock, wake_r], [], [])[0]
            if wake_r in ready:
                while True:
                    try:
                        if not os.read(wake_r, 512):
                            break
                    except BlockingIOError:
                        break
            _report_exits(sock)
            if sock in ready:
                data = sock.recv(65536)
                if not data:
                    os._exit(0)  # the owner is gone; the children go on
                buffer += data
                while b"\n" in buffer:
                    line, buffer = buffer.split(b"\n", 1)
                    request = json.loads(line)
                    try:
                        pid = _fork_child(module, request, (sock, wake_r, wake_w))
                        reply = {"spawned": pid}
                    except OSError as err:
                        reply = {"spawned": None, "error": str(err)}
                    sock.sendall(json.dumps(reply).encode() + b"\n")
    except BaseException:  # noqa: BLE001 - the zygote must never run the owner's code after the fork
        traceback.print_exc()
        sys.stderr.flush()
        os._exit(1)


def _preload(module) -> None:
    """What each child would otherwise do first, done once here (measured: a forked IK's node constructed in
    ~155 ms instead of ~275, idle): the C type supports of every ROS interface imported so far (rclpy loads them
    when a node first uses a type: the lifecycle, parameter and message types), and the source lines of the
    module (rclpy's logger reads its caller's line at the first log call of each file). Neither starts a thread."""
    for name, loaded in list(sys.modules.items()):
        if not any(kind in name for kind in (".msg._", ".srv._", ".action._")):
            continue
        for value in list(vars(loaded).values()):
            meta = type(value)
            if isinstance(value, type) and getattr(meta, "_TYPE_SUPPORT", False) is None:
                meta.__import_type_support__()
    if getattr(module, "__file__", None):
        linecache.getlines(module.__file__)


def _report_exits(sock: socket.socket) -> None:
    while True:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        sock.sendall(json.dumps({"exited": pid, "status": os.waitstatus_to_exitcode(status)}).encode() + b"\n")


def _fork_child(module, request: dict, inherited) -> int:
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid:
        return pid
    # the child: nothing of the zygote's but the imported modules
    try:
        signal.set_wakeup_fd(-1)
        for signum in (signal.SIGCHLD, signal.SIGINT):
            signal.signal(signum, signal.SIG_DFL)
        sock, *fds = inherited
        sock.close()
        for fd in fds:
            os.close(fd)
        os.setsid()
        log = os.open(request["log"], os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        os.close(null)
        try:
            with open("/proc/self/comm", "w") as comm:  # what `ps` and `top` show: the node's name
                comm.write(request["name"][:15])
        except OSError:
            pass
        os.environ.update(request.get("env") or {})  # (before main: rclpy and DDS read them at their start)
        sys.argv = list(request["argv"])
        status = module.main(sys.argv)
    except SystemExit as exit_:
        status = exit_.code
        if isinstance(status, str):  # (what the interpreter would print at its exit)
            print(status, file=sys.stderr)
    except BaseException:  # noqa: BLE001 - printed to the child's log, then its status says it failed
        traceback.print_exc()
        status = 1
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status if isinstance(status, int) else (0 if status is None else 1))

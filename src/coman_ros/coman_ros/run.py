"""Run one node in its own process: its loop until SIGINT or SIGTERM, then a clean exit with status 0.

Signals: rclpy's own handlers are not installed. Python's default SIGINT handler raises KeyboardInterrupt
wherever the main thread is, including inside a Python callback that C++ is running (an executor's dispatch, a
pybind11 call), and an exception there aborts the process ("terminate called after throwing an instance of
'pybind11::error_already_set'"): that is what a Ctrl-C in the terminal of `ros2 launch` did to the limbs. Here a
signal only sets `StopRequest.requested`; every loop waits with a bounded timeout and checks it, then the node
is closed and destroyed in order. A second signal while closing is ignored the same way.

`kill -USR1 <pid>` prints every thread's Python stack to the node's stderr (faulthandler): what a stuck node was
doing, without stopping it.

Exit: once the node is destroyed and rclpy shut down (which flushes the ROS log file), the process ends with
os._exit. The teardown is bounded (TEARDOWN_LIMIT_S from the loop's end; from the end of close() for a node
whose close() has long work of its own, `long_close`): on these machines a limb's `destroy_node` once stayed in
rcl's node finalisation for over 3 s, and the bridge's in a publisher's destroy, while the rest of the graph
stopped at the same time (test_process_signals, stacks by faulthandler); past the limit a warning says
where it was and the process ends all the same, with the status it would have had (its DDS peers then drop it at
the end of their lease, as after a kill). Why os._exit at all: the interpreter's own teardown (freeing MuJoCo,
pinocchio and numpy objects one by one) took 1-2 s on these loaded machines, and it is where nanobind printed
"leaked" lines for objects the node still held. Nothing is left for it to do: the node's `close()` has released
what the node started (the video process, the viewer).
"""
from __future__ import annotations

import faulthandler
import gc
import os
import signal
import sys
import threading
import time
from typing import Callable, NoReturn

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
TEARDOWN_LIMIT_S = 1.5  # within the 2 s tests/test_process_signals.py gives a node (launch: 5 s before SIGTERM)


class StopRequest:
    """Set by SIGINT/SIGTERM (or `request()`); loops poll `requested` between bounded waits."""

    def __init__(self):
        self.requested = False
        self.signal: int | None = None

    def install(self) -> "StopRequest":
        for signum in STOP_SIGNALS:
            signal.signal(signum, self._on_signal)
        return self

    def _on_signal(self, signum, _frame) -> None:
        self.requested = True
        self.signal = self.signal or signum

    def request(self) -> None:
        self.requested = True

    def __bool__(self) -> bool:
        return self.requested


def make_executor(context=None):
    """EventsExecutor (3x cheaper per message than SingleThreaded here); COMAN_EXECUTOR=single falls back.

    `context`: the rclpy context of the nodes it will spin (default: the global one).
    """
    if os.environ.get("COMAN_EXECUTOR", "events") == "single":
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context)


def spin_until_stopped(node, executor, stop: StopRequest) -> None:
    """The loop of a node without a control loop of its own: the executor dispatches everything.

    Not executor.spin(): in rclpy 7.1.6 (pip) EventsExecutor.spin() busy-loops on a core without ever dispatching
    a callback and ignores shutdown; spin_once() with a timeout works and idles at ~0 CPU."""
    while not stop.requested and rclpy.ok(context=node.context):
        executor.spin_once(timeout_sec=0.1)


def run_node(factory: Callable[[], "rclpy.node.Node"], args=None,
             loop: Callable[["rclpy.node.Node", object, StopRequest], None] | None = None) -> NoReturn:
    """Create the node, run `loop(node, executor, stop)` (default: spin_until_stopped) until a stop signal, tear
    down in order and end the process with status 0 (an exception still ends it with its traceback and status
    1, through the interpreter's normal exit).

    `factory` may also return a host of several nodes (an object with `nodes`, `context` and `close()`, e.g.
    coman_impedance.host.ImpedanceHost): one executor serves them all, and they are destroyed together."""
    stop = StopRequest().install()
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # `kill -USR1 <pid>`: a stuck node's stacks, to stderr
    rclpy.init(args=sys.argv if args is None else args, signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    stopped = False  # the loop ended as asked (a stop request, an external shutdown): status 0
    try:
        node = factory()
        executor = make_executor()
        for member in getattr(node, "nodes", (node,)):
            executor.add_node(member)
        gc.collect()
        gc.freeze()  # start-up objects never need collecting again: shorter GC pauses in the loop
        (loop or spin_until_stopped)(node, executor, stop)
        stopped = True
    except ExternalShutdownException:
        stopped = True
    except SystemExit:
        raise
    except Exception:
        if rclpy.ok() and not stop.requested:
            raise
        # the context was shut down in the middle of a callback, whose publish then failed ("publisher's
        # context is invalid"): that is the stop it asked for, not a crash
        stopped = True
    finally:
        phase = ["close"]
        limit = _TeardownLimit(phase, status=0 if stopped else 1)
        # bounded from the loop's end (close() destroys DDS entities too), unless the node says its close() has
        # long work of its own to finish (a video's last frames, the viewer's thread): bounded after it then
        if not getattr(node, "long_close", False):
            limit.start()
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
        if not limit.is_alive():
            limit.start()
        phase[0] = "executor shutdown"
        if executor is not None:
            executor.shutdown()
        if node is not None:
            for member in getattr(node, "nodes", (node,)):
                phase[0] = f"destroy_node of {member.get_fully_qualified_name()}"
                member.destroy_node()
        phase[0] = "rclpy shutdown"
        rclpy.try_shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


class _TeardownLimit(threading.Thread):
    """Ends the process `TEARDOWN_LIMIT_S` after the teardown began, if it has not ended it by then (module doc);
    `phase[0]` names the step it is in."""

    def __init__(self, phase: list, status: int):
        super().__init__(name="teardown_limit", daemon=True)
        self.phase, self.status = phase, status

    def run(self) -> None:
        time.sleep(TEARDOWN_LIMIT_S)
        sys.stderr.write(f"[WARN] [{time.time():.9f}] [coman_ros.run]: the node's teardown is still in "
                         f"{self.phase[0]} after {TEARDOWN_LIMIT_S:g} s: ending the process without it (its DDS "
                         "peers drop it at the end of their lease)\n")
        sys.stderr.flush()
        os._exit(self.status)

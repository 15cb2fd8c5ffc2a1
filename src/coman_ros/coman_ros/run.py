"""Run one node in its own process: EventsExecutor by default, clean exit on SIGINT/SIGTERM."""
from __future__ import annotations

import gc
import os
import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


def make_executor(context=None):
    """EventsExecutor (3x cheaper per message than SingleThreaded here); COMAN_EXECUTOR=single falls back.

    `context`: the rclpy context of the nodes it will spin (default: the global one).
    """
    if os.environ.get("COMAN_EXECUTOR", "events") == "single":
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context)


def run_node(factory: Callable[[], "rclpy.node.Node"], args=None,
             loop: Callable[["rclpy.node.Node", object], None] | None = None) -> int:
    """Create the node, spin it (or run `loop(node, executor)`) until shutdown, and tear down without a traceback
    on SIGINT/SIGTERM."""
    rclpy.init(args=sys.argv if args is None else args)
    node = None
    try:
        node = factory()
        executor = make_executor()
        executor.add_node(node)
        gc.collect()
        gc.freeze()  # start-up objects never need collecting again: shorter GC pauses in the loop
        if loop is not None:
            loop(node, executor)
        else:
            # Not executor.spin(): in rclpy 7.1.6 (pip) EventsExecutor.spin() busy-loops on a core without ever
            # dispatching a callback and ignores shutdown; spin_once() with a timeout works and idles at ~0 CPU.
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # SIGTERM shut the context down in the middle of a callback, whose publish then failed ("publisher's
        # context is invalid"): that is the stop it asked for, not a crash
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0

"""Shared fixtures. Tests of the math call the libraries directly; tests of nodes start real processes.

Each graph test gets its own ROS_DOMAIN_ID (no crosstalk between tests or pytest-xdist workers) and its own
run directory with the node logs, which are printed when a test fails.
"""
from __future__ import annotations

import itertools
import os

import pytest

from coman_bringup.env import apply_to_this_process
from coman_bringup.processes import Graph


def pytest_configure(config):
    # coman_ros.finite tells NaN and inf by a dot product with zeros, which sets the invalid flag for 0 * inf:
    # that is its answer, not a warning (its module filter is what a node sees; pytest resets filters per test)
    config.addinivalue_line("filterwarnings", "ignore:invalid value encountered in dot:RuntimeWarning:coman_ros.finite")

_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
_WORKER_INDEX = int(_WORKER[2:]) if _WORKER.startswith("gw") and _WORKER[2:].isdigit() else 0
_WORKERS = max(1, int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")))
# COMAN_TEST_DOMAINS="first:end" moves the whole range (two suites run side by side on one machine must not share
# a domain); ROS 2 domain ids go up to 232 with Fast DDS's default ports.
_RANGE = os.environ.get("COMAN_TEST_DOMAINS", "1:102")
_RANGE_FIRST, _RANGE_END = (int(x) for x in _RANGE.split(":"))
# The demo test takes the range's last id; the others are split between the workers, each test a new one: a
# domain is reused only after a worker has run (range / workers) graph tests (the suite has fewer), so a process
# or message a test left behind can never reach a later test.
DEMO_DOMAIN = _RANGE_END - 1
_SHARE = (DEMO_DOMAIN - _RANGE_FIRST) // min(_WORKERS, 4)
_FIRST = _RANGE_FIRST + _SHARE * (_WORKER_INDEX % 4)
_DOMAINS = itertools.cycle(range(_FIRST, _FIRST + _SHARE))


@pytest.fixture(scope="session")
def demo_domain() -> int:
    """The ROS_DOMAIN_ID of tests/test_demo.py's run, outside every worker's share."""
    return DEMO_DOMAIN


@pytest.fixture
def domain_id() -> int:
    return next(_DOMAINS)


@pytest.fixture
def graph(domain_id, tmp_path, request):
    """A Graph of node processes in a fresh domain; this test process joins the same domain."""
    apply_to_this_process(domain_id, tmp_path / "ros_logs")
    g = Graph(domain_id, tmp_path)
    yield g
    g.stop_all()
    if getattr(request.node, "rep_call_failed", False):
        for node in g.nodes.values():
            if node.log_path.exists():
                print(f"----- {node.name} log -----\n{node.log_path.read_text()[-4000:]}")


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    rep = yield
    if rep.when == "call":
        item.rep_call_failed = rep.failed
    return rep


@pytest.fixture
def ros_node(graph):
    """An rclpy node in the test process (for publishing inputs and observing outputs)."""
    import rclpy

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=graph.domain_id)
    node = rclpy.create_node("test_probe", context=context)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


@pytest.fixture
def fault_run(graph, tmp_path):
    """A `coman fault-test` run (FaultRun with its Recorder) on the test's graph."""
    from coman_bringup.fault_test import FaultRun
    from coman_bringup.recorder import Recorder

    rec = Recorder(graph.domain_id)
    run = FaultRun(graph, rec, tmp_path, {"flag": False})
    yield run
    graph.stop_all()
    rec.close()

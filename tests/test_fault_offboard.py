"""The IK on another host (a network namespace on a veth link, unicast discovery): a 2 s link cut, and the
allow-list against a third host on the same link (docs/faults.md). The run needs root and `ip netns`: where
namespaces cannot be made its two tests skip, with the reason, and a warning in pytest's summary says the
allow-list and the link cut were NOT tested. What needs no root is tested everywhere (below): the commands that
make the allow-list, the discovery peers of each host, the offboard profile."""
from __future__ import annotations

import argparse
import ipaddress
import os
import shutil
import warnings
import xml.etree.ElementTree as ET

import pytest

from coman_bringup import netns
from coman_bringup.fault_test import (add_arguments, apply_allow_list, remove_allow_list, run_offboard,
                                      static_peers)
from coman_bringup.netns import Link, unavailable


_RUN: dict = {}  # one offboard run serves the tests of this file


class NotTested(UserWarning):
    """A part of the suite that could not run here: it is not tested, and pytest's summary says so."""


@pytest.fixture
def offboard(domain_id, tmp_path):
    reason = unavailable()
    if reason:
        warnings.warn(NotTested(f"the offboard IK's link cut and the allow-list were NOT tested: {reason}"))
        pytest.skip(f"NOT TESTED (network namespaces unavailable: {reason}): the offboard link cut and the "
                    "allow-list's effect; only its commands, peers and profile are (the tests below)")
    if "result" not in _RUN:
        result = run_offboard(tmp_path, domain_id, cuts=[2.0], cut_robot_time=False)
        if "error" in result:
            for log in sorted((tmp_path / "logs").glob("*.log")):
                print(f"----- {log.name} -----\n{log.read_text()[-3000:]}")
        _RUN["result"] = result
    return _RUN["result"]


def test_link_cut_2s_the_robot_stands_and_the_offboard_ik_resumes(offboard):
    assert "error" not in offboard, offboard.get("error")
    cut = offboard["cuts"][0]
    # the cut was real: nothing came through while the link was down, in wall time and in robot time
    assert cut["solutions_received_during_cut"] == 0
    assert cut["longest_wall_time_without_solution_s"] >= cut["cut_wall_s"] - 0.2
    # in robot time: the first solution after the cut is stamped when the link was back, not earlier (one computed
    # from a state sent during the cut would be). Not the gap between the last solution before the cut and the first
    # after against t_up - t_cut: t_cut is the recorder's latest joint state when the link went down, which lags
    # the robot by the test process's own latency (in a fresh clone's quiet run 0.26 s of gap against 0.29 s)
    assert cut["resume_robot_time_s"] >= -0.02, cut
    assert cut["robot_time_without_ik_s"] >= 0.5 * cut["cut_robot_time_s"], cut  # and the IK was silent meanwhile
    assert cut["pelvis_drop_mm"] < 10.0
    # the IK continues from the q_d the limbs held: no jump; and it resumes (the 1 s figure: coman fault-test)
    assert cut["resume_jump_rad"] < 0.01  # (the operator moves the wrist at 2 cm/s meanwhile)
    assert cut["resume_after_link_up_s"] < 10.0
    assert cut["r_wrist_task_error_mm"] < 5.0


def test_allow_list_a_third_host_reaches_no_robot_node(offboard):
    assert "error" not in offboard, offboard.get("error")
    on, control = offboard["allow_list"]["allow_list_on"], offboard["allow_list"]["allow_list_off_control"]
    assert on["all_alive"]
    assert on["probe_received_solutions"] == 0 and on["probe_received_references"] == 0
    assert not on["impostor_seen_by_probe"]
    assert on["impostor_matched_subscribers"] == 0
    assert on["limb_setpoints_closest_to_impostor_rad"] > 0.2  # no limb ever held the impostor's joints
    assert on["r_wrist_reference_moved_mm"] < 1.0
    # the same probe without the allow-list does receive the impostor: the check above can fail
    assert control["probe_received_solutions"] > 0
    assert control["impostor_seen_by_probe"]


def test_without_namespaces_the_offboard_part_says_it_is_skipped_and_why(monkeypatch, tmp_path, capsys):
    import coman_bringup.netns as netns

    monkeypatch.setattr(netns.shutil, "which", lambda name: None)
    result = run_offboard(tmp_path, 0, cuts=[2.0])
    assert result == {"skipped": "iproute2's `ip` is not installed"}
    assert "SKIPPED: iproute2's `ip` is not installed" in capsys.readouterr().out
    monkeypatch.undo()
    if os.geteuid() != 0 and shutil.which("ip"):
        assert "need root" in netns.unavailable()


# ---------------------------------------------------------------------------------------------- without root
class IpRecorder:
    """Stands in for `ip` and the rp_filter writes: records the commands a Link sends, per namespace, and keeps
    what the kernel would make of them (addresses, the routes they bring, strict reverse-path filtering)."""

    def __init__(self, monkeypatch):
        self.commands: list[list[str]] = []
        self.routes: dict[str, list] = {}  # namespace -> networks the host has a route to (one per address)
        self.rp_filter: dict[str, dict[str, str]] = {}  # namespace -> scope -> value
        monkeypatch.setattr(netns, "_ip", self._ip)
        monkeypatch.setattr(netns.subprocess, "run", self._run)

    def _ip(self, *args, check=True):
        self.commands.append(list(args))
        if args[:1] == ("-n",) and args[2:4] == ("addr", "flush"):
            self.routes[args[1]] = []
        elif args[:1] == ("-n",) and args[2:4] == ("addr", "add"):
            rest = list(args[4:])
            if "peer" in rest:  # a point-to-point address: its one route is to the peer
                net = ipaddress.ip_network(rest[rest.index("peer") + 1], strict=False)
            else:
                net = ipaddress.ip_interface(rest[0]).network
            self.routes.setdefault(args[1], []).append(net)

    def _run(self, argv, check=True, **kwargs):
        assert argv[:3] == ["ip", "netns", "exec"] and argv[4:6] == ["sh", "-c"], argv
        value, path = argv[6].removeprefix("echo ").split(" > ")
        scope = path.split("/")[-2]
        self.rp_filter.setdefault(argv[3], {})[scope] = value

    def accepts(self, link, host, source_host) -> bool:
        """Whether `host` takes a packet from `source_host` (strict rp_filter: only from a source it routes to
        through its interface; loose or off: anything on the link)."""
        ns, source = link.namespace[host], ipaddress.ip_address(link.address[source_host])
        strict = self.rp_filter.get(ns, {}).get(link.device[host]) == "1" and self.rp_filter[ns].get("all") == "1"
        routed = any(source in net for net in self.routes.get(ns, []))
        return routed if strict else True

    def reach(self, link, a, b) -> bool:
        """a and b exchange packets (DDS needs both directions)."""
        return self.accepts(link, a, b) and self.accepts(link, b, a)


def _built(link, recorder):
    """The addresses a built Link gives its hosts (`_build`'s addr commands, without making namespaces)."""
    for h in link.hosts:
        recorder._ip("-n", link.namespace[h], "addr", "add", f"{link.address[h]}/24", "dev", link.device[h])


def test_the_allow_list_lets_robot_and_ik_reach_each_other_only_and_the_third_host_neither(monkeypatch):
    ip = IpRecorder(monkeypatch)
    link = Link(tag="cm12345", build=False)
    assert link.address == {"robot": "10.77.0.1", "ik": "10.77.0.2", "other": "10.77.0.3"}
    assert all(len(d) <= 15 for d in link.device.values())  # Linux interface names: 15 characters at most
    assert len(set(link.namespace.values()) | {link.switch}) == 4  # one namespace per host and the switch
    _built(link, ip)
    assert ip.reach(link, "other", "robot") and ip.reach(link, "other", "ik")  # one switch: all see each other
    apply_allow_list(link)
    assert ip.reach(link, "robot", "ik")
    assert not ip.reach(link, "other", "robot") and not ip.reach(link, "other", "ik")
    robot_ns, ik_ns = link.namespace["robot"], link.namespace["ik"]
    assert ip.routes[robot_ns] == [ipaddress.ip_network("10.77.0.2/32")]  # the IK's host only
    assert ip.routes[ik_ns] == [ipaddress.ip_network("10.77.0.1/32")]  # the robot only
    assert ip.rp_filter[robot_ns] == {"all": "1", link.device["robot"]: "1"}
    assert link.namespace["other"] not in ip.rp_filter  # the third host is not configured: it may try anything
    # the control of the real run: the allow-list removed, the third host reaches the robot again
    remove_allow_list(link)
    assert ip.reach(link, "other", "robot") and ip.reach(link, "other", "ik")
    assert ip.rp_filter[robot_ns] == {"all": "0", link.device["robot"]: "0"}
    assert all(c[0] == "-n" and c[1] in link.namespace.values() for c in ip.commands)  # only its own namespaces


def test_each_host_discovers_only_the_peers_the_allow_list_expects():
    link = Link(tag="cm12345", build=False)
    peers = static_peers(link)
    assert peers["robot"] == link.address["ik"] and peers["ik"] == link.address["robot"]
    assert set(peers["other"].split(";")) == {link.address["robot"], link.address["ik"]}  # the worst case


def test_the_offboard_profile_outlasts_the_cuts_it_rides_through_and_discovery_stays_unicast():
    from coman_bringup.env import graph_env

    env = graph_env(7, "/tmp/coman_test_logs", base={}, profile="fastdds_offboard.xml")
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"  # + ROS_STATIC_PEERS: unicast to the peers only
    path = env["FASTRTPS_DEFAULT_PROFILES_FILE"]
    assert path.endswith("fastdds_offboard.xml") and os.path.isfile(path)
    ns = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    participant = ET.parse(path).getroot().find("p:participant", ns)
    assert participant is not None and participant.get("is_default_profile") == "true"
    discovery = participant.find("p:rtps/p:builtin/p:discovery_config", ns)

    def seconds(tag):
        node = discovery.find(f"p:{tag}", ns)
        sec, nanosec = node.find("p:sec", ns), node.find("p:nanosec", ns)
        return float(sec.text if sec is not None else 0) + 1e-9 * float(nanosec.text if nanosec is not None else 0)

    lease, announce = seconds("leaseDuration"), seconds("leaseAnnouncement")
    cuts = [float(c) for c in add_arguments(argparse.ArgumentParser()).parse_args([]).cuts.split(",")]
    assert lease > max(cuts), (lease, cuts)  # both sides keep each other through every default cut
    assert announce < lease / 10.0  # many announcements per lease: a lost one does not end it

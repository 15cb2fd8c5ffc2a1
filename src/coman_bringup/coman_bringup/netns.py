"""Hosts on a network link, made of Linux network namespaces, for the offboard-IK fault tests (docs/faults.md).

    robot (10.77.0.1) ──┐
    ik    (10.77.0.2) ──┤ switch: a Linux bridge in its own namespace, one veth per host
    other (10.77.0.3) ──┘

Each host is a namespace with one veth end; the switch ends are enslaved to the bridge. `cut(host)` sets the
host's interface down (a pulled cable), `restore(host)` up again. `allow_only(host, peer)` is the network
allow-list of a host: its address becomes a /32 with a route to `peer` only, and strict reverse-path filtering
drops every packet from an address it has no route to (the kernel does this before any socket sees it).
Addresses are inside namespaces created here and nowhere else; `close()` deletes them all.
Needs root and iproute2's `ip`; `unavailable()` says why not, for a clear skip.
"""
from __future__ import annotations

import os
import shutil
import subprocess

SUBNET = "10.77.0"
HOSTS = ("robot", "ik", "other")


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], check=check, capture_output=True, text=True)


def unavailable() -> str | None:
    """None if network namespaces can be made here, else the reason (for a printed skip)."""
    if shutil.which("ip") is None:
        return "iproute2's `ip` is not installed"
    if os.geteuid() != 0:
        return "network namespaces need root (run as root, or in a container with CAP_SYS_ADMIN and CAP_NET_ADMIN)"
    probe = f"coman{os.getpid()}probe"
    made = _ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"`ip netns add` failed: {made.stderr.strip()}"
    _ip("netns", "del", probe, check=False)
    return None


class Link:
    """The three hosts on one switch; names carry the PID so two runs on one machine never share one."""

    def __init__(self, hosts=HOSTS, tag: str | None = None, build: bool = True):
        """`build=False`: the Link another process built with `tag` (it cuts and restores; it deletes nothing)."""
        self.tag = tag or f"cm{os.getpid() % 100000}"
        self.hosts = tuple(hosts)
        self.address = {h: f"{SUBNET}.{k + 1}" for k, h in enumerate(self.hosts)}
        self.namespace = {h: f"{self.tag}{h}" for h in self.hosts}
        self.device = {h: f"{self.tag}{h[:3]}0" for h in self.hosts}
        self.switch = f"{self.tag}switch"
        self._made: list[str] = []
        if not build:
            return
        try:
            self._build()
        except Exception:
            self.close()
            raise

    def _add_namespace(self, name: str) -> None:
        _ip("netns", "add", name)
        self._made.append(name)
        _ip("-n", name, "link", "set", "lo", "up")

    def _build(self) -> None:
        self._add_namespace(self.switch)
        _ip("-n", self.switch, "link", "add", "br0", "type", "bridge")
        _ip("-n", self.switch, "link", "set", "br0", "up")
        for h in self.hosts:
            ns, dev, port = self.namespace[h], self.device[h], f"port_{h[:3]}"
            self._add_namespace(ns)
            _ip("link", "add", dev, "netns", ns, "type", "veth", "peer", "name", port, "netns", self.switch)
            _ip("-n", self.switch, "link", "set", port, "master", "br0")
            _ip("-n", self.switch, "link", "set", port, "up")
            _ip("-n", ns, "addr", "add", f"{self.address[h]}/24", "dev", dev)
            _ip("-n", ns, "link", "set", dev, "up")

    def exec_prefix(self, host: str) -> list[str]:
        """argv prefix running a command on `host`."""
        return ["ip", "netns", "exec", self.namespace[host]]

    def cut(self, host: str) -> None:
        _ip("-n", self.namespace[host], "link", "set", self.device[host], "down")

    def restore(self, host: str) -> None:
        _ip("-n", self.namespace[host], "link", "set", self.device[host], "up")

    def allow_only(self, host: str, peer: str) -> None:
        """`host` exchanges packets with `peer` only: its /24 becomes a /32 whose one route is to the peer. The
        route belongs to the address (`peer`), so it comes back with the link after a cut; a route added by
        hand would go with the link and stay gone."""
        ns, dev = self.namespace[host], self.device[host]
        _ip("-n", ns, "addr", "flush", "dev", dev)
        _ip("-n", ns, "addr", "add", f"{self.address[host]}/32", "peer", f"{self.address[peer]}/32", "dev", dev)
        self._rp_filter(host, "1")

    def allow_all(self, host: str) -> None:
        """Undo `allow_only`: the host's /24 again, any peer on the link reaches it."""
        ns, dev = self.namespace[host], self.device[host]
        _ip("-n", ns, "addr", "flush", "dev", dev)
        _ip("-n", ns, "addr", "add", f"{self.address[host]}/24", "dev", dev)
        self._rp_filter(host, "0")

    def _rp_filter(self, host: str, value: str) -> None:
        # strict reverse-path filtering: a packet whose source has no route back through its interface is dropped
        for scope in ("all", self.device[host]):
            path = f"/proc/sys/net/ipv4/conf/{scope}/rp_filter"
            subprocess.run(self.exec_prefix(host) + ["sh", "-c", f"echo {value} > {path}"], check=True)

    def close(self) -> None:
        for name in reversed(self._made):  # deleting a namespace deletes its veth ends, and their peers
            _ip("netns", "del", name, check=False)
        self._made.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

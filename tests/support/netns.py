"""Linux network namespaces for the multi-host tests: the ``ip`` wrapper and the probe that
says why namespaces cannot be made here. Needs root and ``ip netns`` (CI runs as root)."""

from __future__ import annotations

import os
import shutil
import subprocess


def ip(*args: str, ns: str | None = None) -> None:
    """Run ``ip ARGS`` (inside namespace ``ns`` when given); raises on failure."""
    cmd = ["ip", *args] if ns is None else ["ip", "netns", "exec", ns, "ip", *args]
    subprocess.run(cmd, check=True, capture_output=True, timeout=10)


def unavailable(probe: str = "dcaprobe") -> str:
    """Why namespaces cannot be made here ("" when they can); ``probe`` names the
    namespace tried and removed."""
    if shutil.which("ip") is None:
        return "the `ip` command (iproute2) is not installed"
    if os.geteuid() != 0:
        return "network namespaces need root (CI runs these tests as root)"
    name = f"{probe}{os.getpid()}"
    r = subprocess.run(["ip", "netns", "add", name], capture_output=True, text=True)
    if r.returncode != 0:
        return f"`ip netns add` is not permitted here: {r.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", name], capture_output=True)
    return ""


def bridge(tag: str, hosts: list[str], addresses: list[str], made: list[str]) -> None:
    """Make the switch namespace ``<tag>sw`` with a bridge ``br0`` and join each namespace
    ``hosts[i]`` (made here) to it by the veth pair ``<tag>a<i>`` (host side, address
    ``addresses[i]/24``) / ``<tag>b<i>`` (switch side). Every namespace is appended to
    ``made`` as soon as it exists, so that a failure half-way leaves the caller able to remove
    what was made; raises on failure."""
    sw = f"{tag}sw"
    ip("netns", "add", sw)
    made.append(sw)
    ip("link", "add", "br0", "type", "bridge", ns=sw)
    ip("link", "set", "br0", "up", ns=sw)
    for i, (ns, address) in enumerate(zip(hosts, addresses, strict=True)):
        ip("netns", "add", ns)
        made.append(ns)
        a, b = f"{tag}a{i}", f"{tag}b{i}"
        ip("link", "add", a, "type", "veth", "peer", "name", b)
        ip("link", "set", a, "netns", ns)
        ip("link", "set", b, "netns", sw)
        ip("link", "set", b, "master", "br0", ns=sw)
        ip("link", "set", b, "up", ns=sw)
        ip("addr", "add", f"{address}/24", "dev", a, ns=ns)
        ip("link", "set", a, "up", ns=ns)
        ip("link", "set", "lo", "up", ns=ns)

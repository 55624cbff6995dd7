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

"""Liveness and shutdown of a node: who is up, who was lost, and when to leave.

Keys (``P`` = the link's prefix; ``H`` the host of the process, see :mod:`dcagen.dist.acl`)::

    P/alive/H/<path>        liveliness token of every bound endpoint (the nameserver)
    P/alive/H/_node/<node>  liveliness token of the node itself
    P/ctl/shutdown          put: the run is over, nodes exit (the routers take it only from
                            the runner host)

A token counts for ``<path>`` only under the host the deployment places ``<path>`` on: the
routers let no other host declare one there, and a token under another host is ignored (and
logged), so nobody can keep a dead instance "alive" or fake an instance's presence.

A token disappears when its process dies or its host's lease expires. When the token of a
child that a local supervisor started disappears, that supervisor receives ``fail(child)``
with the reason (:meth:`ControlPlane.fail_child`). When the token of the parent of a local
endpoint disappears, :attr:`Liveness.orphaned` is set and the clock halts: the node stops its
controllers and exits, so no process outlives its supervisor. Zenoh's threads only update
:attr:`Liveness.alive` and post to the clock; the rest runs on the clock's thread.
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Iterable, Mapping
from typing import Any

import zenoh

from dcagen.dist.control import ControlPlane
from dcagen.dist.link import Link

log = logging.getLogger("dca.dist")

#: how long a node waits, after its parent's token went, for a shutdown that may be on its way
ORPHAN_GRACE_S = 0.2


class Liveness:
    """Tokens, losses and shutdown of one node (see the module docs)."""

    def __init__(self, link: Link, control: ControlPlane, parents: Mapping[str, str]) -> None:
        self.link = link
        self.control = control
        self.parents = parents
        self._lock = threading.Lock()
        self._tokens: dict[str, Any] = {}
        self.alive: set[str] = set()  #: instance paths whose token is up
        self.orphaned = ""  #: why this node has lost its parent ("" while it has not)
        self.shutdown_requested = False
        s, P = link.session, link.prefix
        link.keep(s.liveliness().declare_subscriber(f"{P}/alive/**", self._on_liveliness, history=True))
        link.keep(s.declare_subscriber(f"{P}/ctl/shutdown", self._on_shutdown))

    def announce_node(self) -> None:
        """Declare the node's own token (after everything else is declared)."""
        key = self.link.key("alive", self.link.host, "_node", self.link.node)
        self.link.keep(self.link.session.liveliness().declare_token(key))

    def announce(self, path: str) -> None:
        """Declare the token of the endpoint bound as ``path``."""
        key = self.link.key("alive", self.link.host, path=path)
        self._tokens[path] = self.link.session.liveliness().declare_token(key)

    def close(self) -> None:
        """Withdraw the endpoints' tokens (before the link undeclares the rest)."""
        for t in self._tokens.values():
            t.undeclare()
        self._tokens.clear()

    # ------------------------------------------------------------ losses
    def _on_liveliness(self, sample: zenoh.Sample) -> None:
        try:
            (host,), path = self.link.split(sample.key_expr, "alive", 1)
        except ValueError:
            log.warning("%s: ignored a token of another shape: %s", self.link.node, sample.key_expr)
            return
        if path.startswith("_node."):
            return
        if self.link.host_of(path) != host:
            log.warning("%s: ignored a token for %s from host %s (it runs on %s)",
                        self.link.node, path, host, self.link.host_of(path) or "no host")  # fmt: skip
            return
        if sample.kind == zenoh.SampleKind.PUT:
            with self._lock:
                self.alive.add(path)
            return
        with self._lock:
            self.alive.discard(path)
        self.link.clock.post(lambda: self._lost(path))

    def _lost(self, path: str) -> None:
        """``path``'s process died or its host became unreachable (its token disappeared)."""
        started = self.control.started
        if path in started:
            reason = f"lost: the process of {path} died or its host became unreachable"
            self.control.fail_child(path, started[path], reason)
        for mine in self.control.endpoints:
            if mine and self.parents.get(mine) == path and not self.orphaned:
                why = f"the supervisor {path} of {mine} is gone"
                # At the end of a run the parent may exit (on shutdown) before the shutdown
                # reaches this node by another route: give it a moment to arrive. A moment of
                # wall time: the node's clock may be lock-step time, which stands still when
                # the host that ticks it is the one that was lost.
                orphan = functools.partial(self._orphan, why)
                timer = threading.Timer(ORPHAN_GRACE_S, self.link.clock.post, args=(orphan,))
                timer.daemon = True
                timer.start()
                return

    def _orphan(self, why: str) -> None:
        if self.shutdown_requested or self.orphaned:
            return
        self.orphaned = why
        log.warning("%s: %s", self.link.node, why)
        self.link.clock.halt()

    def check_parents(self, *, since: float, grace: float) -> None:
        """Orphan this node if a local endpoint's parent has not been seen ``grace`` seconds
        after ``since`` (``time.monotonic()``): its runner died before this node came up,
        so no token loss will ever tell it."""
        if self.orphaned or time.monotonic() - since < grace:
            return
        with self._lock:
            alive = set(self.alive)
        for mine in self.control.endpoints:
            parent = self.parents.get(mine)
            if mine and parent is not None and parent not in alive:
                self._orphan(f"the supervisor {parent or 'runner'} of {mine} never appeared")
                return

    def wait_alive(self, paths: Iterable[str], timeout: float) -> set[str]:
        """Wait until every path's token is up; returns the ones still missing."""
        want = set(paths)
        deadline = time.monotonic() + timeout
        while True:
            with self._lock:
                missing = want - self.alive
            if not missing or time.monotonic() >= deadline:
                return missing
            time.sleep(0.01)

    # ------------------------------------------------------------ shutdown
    def _on_shutdown(self, sample: zenoh.Sample) -> None:
        self.shutdown_requested = True
        self.link.clock.halt()

    def request_shutdown(self) -> None:
        """Tell every node of the run to exit."""
        self.link.session.put(f"{self.link.prefix}/ctl/shutdown", b"1")

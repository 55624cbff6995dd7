"""Who may say what in a distributed run: the key layout that names the sending host, the
routers' Zenoh access control keyed by certificate common name, and the placement that
receivers check senders against.

**Key layout.** Every key a process puts, replies on or declares a token on carries the
deployment host that owns it (``P`` = ``dca/<system>/<run id>``; ``F`` the host that asks,
``H`` the host that answers or owns the key; paths with ``/`` for ``.``)::

    P/ep/F/H/<path>          query by F (a request or a group report), queryable and reply by H
    P/ev/H/<path>            put by H: done/fail of the instance at <path> (its own key)
    P/out/H/<path>/<Port>    put (samples) and queryable/reply (pulls) by H
    P/set/F/H/<node>         query by F (a connection-set switch), queryable and reply by H
    P/alive/H/<path>         liveliness token by H;  P/alive/H/_node/<node> likewise
    P/trace/H/<node>         put by H: that node's trace records, collected by the runner
    P/problem/H/<node>       put by H: why that node cannot start (its parameters), to the runner
    P/ctl/shutdown           put by the runner host only
    dca/<system>/exec/H      executer requests: query by the runner host, queryable/reply by H
    dca/<system>/exec/H/exit put by H;   dca/<system>/executer/H: token by H
    dca/<system>/time/ack/H/...     put by H;  dca/<system>/time/member/H/...: token by H
    dca/<system>/time/tick          put by the time master's host (lock-step simulated time)
    dca/<system>/config/update/H    put by H: its replica's transactions (docs/config.md)
    dca/<system>/config/ack/H       put by H: its replica's state vector (for compaction)
    dca/<system>/config/state/H     queryable and reply by H; query (state/*) by any host
    dca/<system>/config/member/H    liveliness token by H

**Enforced twice.** (1) Each router's Zenoh ACL (:func:`router_acl`) lets a link whose TLS
certificate has common name ``X`` put, reply, declare queryables and tokens only on
``X``-keyed keys, send requests only as ``X`` (the ``F`` chunk), and shutdown only when ``X``
is the runner host; everything else coming in is dropped by the router. (2) Each receiver
checks the host a key names against the :class:`Placement` (the deployment's: the same on every
node): a request to ``<path>`` must come from its parent's host or the runner's, an event or
token of ``<path>`` from ``<path>``'s host, a set switch from the host of the group that owns
the set, a trace record of a node from the host that node runs on.

**Routers forward.** Leaf routers connect to the runner host's router (the star's hub), so a
leaf router accepts from the hub link (common name = the runner host) what the hub forwards
from every other host — but never keys of its own host, which only its own processes make.
The hub accepts from each leaf only that leaf's keys. So an insider holding a leaf host's
certificate can speak only as that host; the runner host, which runs the root supervisor and
sends every request anyway, is the one identity that is trusted to forward.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from dcagen.runtime import Deployment

#: the message kinds of Zenoh 1.x's ACL (``access_control.rules[].messages``)
ALL_MESSAGES = (
    "put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
    "liveliness_token", "liveliness_query", "declare_liveliness_subscriber",
)  # fmt: skip
#: what anybody with a certificate may do anywhere under the system's prefix: read
READ_MESSAGES = ("declare_subscriber", "declare_liveliness_subscriber", "liveliness_query")


@dataclass(frozen=True)
class Placement:
    """Where every instance of a run lives, as every node knows it from the deployment.

    ``hosts`` maps each instance path (and ``""``, the runtime) to its deployment host;
    ``parents`` each path to its parent's (``""``: the runtime); ``set_owner`` each connection
    set to the group whose supervisor switches it; ``host`` is this node's own host."""

    host: str
    runner: str
    hosts: Mapping[str, str]
    parents: Mapping[str, str]
    set_owner: Mapping[str, str] = field(default_factory=dict)

    @classmethod
    def of(cls, dep: Deployment, host_of: Mapping[str, str], runner: str, host: str) -> Placement:
        """The placement of ``dep`` where ``host_of`` maps each spec host name to a deployment host.
        The root's supervisor and the runtime run in the runner, on ``runner``."""
        hosts = {i.path: host_of[i.host] for i in dep.instances}
        hosts[dep.root] = runner
        hosts[""] = runner
        parents = {i.path: (i.parent if i.parent is not None else "") for i in dep.instances}
        owners = {cs.set_id: cs.group for cs in dep.connection_sets}
        return cls(host, runner, hosts, parents, owners)

    @classmethod
    def single(
        cls, paths: Iterable[str], parents: Mapping[str, str | None], host: str = "local"
    ) -> Placement:
        """Everything on one host (in-process benchmarks and tests without a deployment)."""
        ps = {k: (v if v is not None else "") for k, v in parents.items()}
        every = {"", *paths, *ps, *ps.values()}
        return cls(host, host, {p: host for p in every}, ps)

    def host_of(self, path: str) -> str:
        """The host of instance ``path`` (``""`` for one the deployment does not know)."""
        return self.hosts.get(path, "")

    def children(self, path: str) -> list[str]:
        return sorted(c for c, p in self.parents.items() if p == path and c != path)

    def may_request(self, sender: str, target: str) -> bool:
        """Whether host ``sender`` may send requests (Init/Start/Stop) to ``target``: its
        parent's host, or the runner (which stops what is left at the end of a run)."""
        parent = self.parents.get(target)
        return parent is not None and sender in (self.host_of(parent), self.runner)

    def may_report(self, sender: str, source: str, target: str) -> bool:
        """Whether host ``sender`` may report ``source``'s end to ``target``."""
        return self.parents.get(source) == target and self.host_of(source) == sender

    def may_switch(self, sender: str, set_id: str) -> bool:
        owner = self.set_owner.get(set_id)
        return owner is not None and self.host_of(owner) == sender

    def may_trace(self, sender: str, instance: str) -> bool:
        """Whether host ``sender`` records labels about ``instance``: its own instances and
        their children (a supervisor records its children's events)."""
        return sender in (self.host_of(instance), self.host_of(self.parents.get(instance, "")))


# ---------------------------------------------------------------------- the routers' ACL
def _rule(rid: str, messages: Sequence[str], keys: Sequence[str], *, deny: bool = False) -> dict[str, Any]:
    return {
        "id": rid,
        "messages": list(messages),
        "flows": ["ingress"],
        "permission": "deny" if deny else "allow",
        "key_exprs": list(keys),
    }


def _own_keys(system: str, h: str) -> dict[str, list[str]]:
    """Per message kind, the ``h``-keyed key expressions host ``h`` may use as itself."""
    E, P = f"dca/{system}", f"dca/{system}/*"
    C = f"{E}/config"
    answer = [f"{P}/ep/*/{h}/**", f"{P}/set/*/{h}/**", f"{P}/out/{h}/**", f"{E}/exec/{h}", f"{C}/state/{h}"]
    return {
        "put": [f"{P}/ev/{h}/**", f"{P}/out/{h}/**", f"{P}/trace/{h}/**", f"{P}/problem/{h}/**",
                f"{E}/exec/{h}/exit", f"{E}/time/ack/{h}/**", f"{C}/update/{h}", f"{C}/ack/{h}"],
        "query": [f"{P}/ep/{h}/**", f"{P}/set/{h}/**"],
        "reply": answer,
        "declare_queryable": answer,
        "liveliness_token": [f"{P}/alive/{h}/**", f"{E}/executer/{h}", f"{E}/time/member/{h}/**",
                             f"{C}/member/{h}"],
    }  # fmt: skip


def _allowed(
    system: str, h: str, runner: str, serve: Sequence[str], send: Sequence[str], time_master: str
) -> dict[str, list[str]]:
    """Everything host ``h`` may do: its own keys, pulls, its services and, for the runner, control."""
    E, P = f"dca/{system}", f"dca/{system}/*"
    served = [f"{E}/{k.replace('{host}', h)}" for k in serve]
    sent = [f"{E}/{k.replace('{host}', h)}" for k in send]
    keys = _own_keys(system, h)
    keys["put"] += [*served, *sent]
    keys["query"] += [f"{P}/out/**", f"{E}/config/state/*", *sent]  # pulls; a replica's catch-up
    keys["reply"] += served
    keys["declare_queryable"] += served
    keys["liveliness_token"] += served
    if h == runner:
        keys["put"].append(f"{P}/ctl/**")
        keys["query"].append(f"{E}/exec/*")
    if h == time_master:
        keys["put"].append(f"{E}/time/tick")
    return keys


def router_acl(
    system: str,
    hosts: Sequence[str],
    runner: str,
    me: str,
    *,
    serve: Mapping[str, Sequence[str]] | None = None,
    send: Mapping[str, Sequence[str]] | None = None,
    time_master: str = "",
) -> dict[str, Any]:
    """The ``access_control`` config of the router of host ``me`` (see the module docs).

    ``serve[h]``/``send[h]`` are extra key expressions under ``dca/<system>/`` that host
    ``h`` may serve (put, reply, declare queryables and tokens) or send to (put, query):
    application services such as the door example's world (``world/**``); ``{host}`` in
    one stands for ``h`` itself (``world/cmd/{host}``). ``time_master`` (default: the runner
    host) puts the ticks of lock-step simulated time."""
    time_master = time_master or runner
    serve = serve or {}
    send = send or {}
    E = f"dca/{system}"
    rules: list[dict[str, Any]] = [
        {"id": "out", "messages": list(ALL_MESSAGES), "flows": ["egress"], "permission": "allow",
         "key_exprs": ["**"]},
        _rule("read", READ_MESSAGES, [f"{E}/**"]),
    ]  # fmt: skip
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for i, h in enumerate(hosts):
        ids = ["out", "read"]
        for kind, keys in _allowed(system, h, runner, serve.get(h, ()), send.get(h, ()), time_master).items():
            rid = f"h{i}-{kind}"
            rules.append(_rule(rid, [kind], keys))
            ids.append(rid)
        if h == runner and me != runner:
            # The hub link: what the hub forwards from every host, but never this host's own keys.
            rules.append(_rule(f"h{i}-hub", ALL_MESSAGES, [f"{E}/**"]))
            ids.append(f"h{i}-hub")
            for kind, keys in _own_keys(system, me).items():
                rules.append(_rule(f"h{i}-hub-not-{kind}", [kind], keys, deny=True))
                ids.append(f"h{i}-hub-not-{kind}")
        subjects.append({"id": f"s{i}", "cert_common_names": [h]})
        policies.append({"id": f"p{i}", "rules": ids, "subjects": [f"s{i}"]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }

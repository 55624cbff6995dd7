"""Elaboration, type level, wiring: instance names, ports, aliases and connections.

* :func:`local_instance` — is a name an instance of the group? (E0201, E0206, E0304,
  with a "did you mean" hint from :mod:`semantics.elab_hints`);
* :func:`port_of` — a type's port resolved through ``external_io`` down to a controller
  port, iteratively and memoised;
* :func:`check_aliases`, :func:`check_connections` — every ``external_io`` alias and
  connection resolves, in the right direction (E0301, E0302, E0306), and the ports of
  undeclared controllers are inferred from the connections;
* :func:`check_unconnected_inputs` — W0005 for a declared input nothing feeds.
"""

from __future__ import annotations

from semantics import elab_hints as hints
from semantics.elab_context import (
    BROKEN,
    Broken,
    Conn,
    Elaboration,
    PortInfo,
    ProcInfo,
)
from semantics.syntax import (
    ConnDecl,
    Ident,
    StringLit,
)

__all__ = ["check_aliases", "check_connections", "check_unconnected_inputs", "local_instance", "port_of"]


def local_instance(
    ctx: Elaboration, proc: ProcInfo, ident: Ident, where: str, *, endpoint: bool = False
) -> bool:
    """Is ``ident`` an instance of ``proc``? Report E0201 / E0206 / E0304 when not."""
    name = ident.name
    if name in proc.instances:
        return True
    of_type = [n for n, d in proc.instances.items() if d.type_name.name == name]
    if of_type:
        ctx.suggested.update((proc.name, n) for n in of_type)
        ctx.err(
            "E0206",
            f"`{name}` is a type, not an instance, {where}",
            ident.span,
            hint=(
                f"use the instance `{of_type[0]}`"
                if len(of_type) == 1
                else f"use one of its instances {hints.quoted_list(of_type)}"
            ),
        )
        return False
    if ctx.type_kind(name) is not None or name in ctx.ctrl_decls:
        suggestion = suggest_instance(ctx, proc, name)
        ctx.err(
            "E0206",
            f"`{name}` is a type, not an instance, {where}; `{proc.name}` has no instance of it",
            ident.span,
            hint=suggestion
            or f"declare one in `instantiated_processes`: `{name.lower()} instof {name}(...);` "
            "and use that name",
        )
        return False
    owners = [p.name for p in ctx.procs.values() if p is not proc and name in p.instances]
    if owners and endpoint:
        ctx.err(
            "E0304",
            f"connection endpoint `{name}` is not an instance of `{proc.name}` "
            f"(it is an instance in `{owners[0]}`)",
            ident.span,
            hint=f"a group connects only its own instances; export the port from `{owners[0]}` with "
            f"`external_io` and connect the instance of `{owners[0]}` instead",
        )
        return False
    hint = suggest_instance(ctx, proc, name)
    if hint is None:
        if name in proc.params:
            hint = f"`{name}` is a parameter of `{proc.name}`, not an instance"
        elif owners:
            hint = f"`{name}` is an instance in `{owners[0]}`, not in `{proc.name}`"
        elif proc.instances:
            hint = f"the instances of `{proc.name}` are {hints.quoted_list(list(proc.instances))}"
        else:
            hint = f"`{proc.name}` has no instances; declare them in `instantiated_processes`"
    ctx.err("E0201", f"unknown instance `{name}` {where}", ident.span, hint=hint)
    return False


def suggest_instance(ctx: Elaboration, proc: ProcInfo, name: str) -> str | None:
    cands = [
        hints.InstanceInfo(
            n, d.type_name.name, tuple(a.value for a in d.args if isinstance(a, StringLit))
        )
        for n, d in proc.instances.items()
    ]
    best = hints.best_instance(name, cands)
    if best is None:
        return None
    ctx.suggested.add((proc.name, best.name))
    return f"did you mean `{best.name}` (instance of {best.type_name})?"


def port_of(ctx: Elaboration, type_name: str, port: str) -> PortInfo | Broken | None:
    """Resolve ``port`` of a type down to a controller port; ``None`` if it has no such port.

    Follows ``external_io`` aliases down the type tree iteratively (a chain may be as
    long as the nesting of types), memoising every step.
    """
    chain: list[tuple[tuple[str, str], str]] = []  # (key, alias's instance) walked through
    seen: set[tuple[str, str]] = set()
    t, p = type_name, port
    result: PortInfo | Broken | None
    while True:
        key = (t, p)
        if key in ctx.port_memo:
            result = ctx.port_memo[key]
            break
        if key in seen or t in ctx.cyclic:
            result = BROKEN
            break
        seen.add(key)
        step = _port_step(ctx, t, p)
        if not isinstance(step, tuple):
            result = step
            ctx.port_memo[key] = result
            break
        inst_name, t, p = step
        chain.append((key, inst_name))
    for key, inst_name in reversed(chain):
        if isinstance(result, PortInfo):
            result = PortInfo((inst_name, *result.rel), result.ctrl_type, result.port, result.direction)
        else:
            result = BROKEN  # the inner alias is wrong: reported where it is written
        ctx.port_memo[key] = result
    return result


def _port_step(
    ctx: Elaboration, type_name: str, port: str
) -> PortInfo | Broken | tuple[str, str, str] | None:
    """One step: the controller port itself, or ``(instance, its type, its port)`` to follow."""
    kind = ctx.type_kind(type_name)
    if kind == "controller":
        ct = ctx.ctrls[type_name]
        if port in ct.inputs:
            return PortInfo((), type_name, port, "in")
        if port in ct.outputs:
            return PortInfo((), type_name, port, "out")
        return None
    if kind == "undeclared":
        return PortInfo((), type_name, port, None)
    if kind == "process":
        proc = ctx.procs[type_name]
        al = proc.aliases.get(port)
        if al is None:
            return None
        inst = proc.instances.get(al.instance.name)
        if inst is None:
            return BROKEN
        return (al.instance.name, inst.type_name.name, al.port.name)
    return BROKEN  # unknown type: already reported


def ports_hint(ctx: Elaboration, type_name: str, port: str) -> str:
    kind = ctx.type_kind(type_name)
    if kind == "controller":
        ct = ctx.ctrls[type_name]
        names = [*ct.inputs, *ct.outputs]
        near = hints.closest(port, names)
        if near is not None:
            return f"did you mean `{near}`?"
        ins = hints.quoted_list(list(ct.inputs)) or "none"
        outs = hints.quoted_list(list(ct.outputs)) or "none"
        return f"controller `{type_name}` declares inputs {ins} and outputs {outs}"
    proc = ctx.procs[type_name]
    near = hints.closest(port, list(proc.aliases))
    if near is not None:
        return f"did you mean `{near}`?"
    if proc.aliases:
        return f"`{type_name}` exports {hints.quoted_list(list(proc.aliases))} (its `external_io`)"
    return f"`{type_name}` exports no ports; add one to its `external_io`: `{port} = instance, Port;`"


def endpoint(
    ctx: Elaboration,
    proc: ProcInfo,
    inst: Ident,
    port: Ident,
    where: str,
    code: str = "E0301",
    endpoint: bool = True,
) -> PortInfo | Broken | None:
    """Resolve ``inst, port`` in ``proc``; report unknown names. ``None``: not resolvable."""
    if not local_instance(ctx, proc, inst, where, endpoint=endpoint):
        return None
    tname = proc.instances[inst.name].type_name.name
    info = port_of(ctx, tname, port.name)
    if info is None:
        kind = ctx.type_kind(tname)
        what = "exports no port" if kind == "process" else "has no port"
        ctx.err(
            code,
            f"`{inst.name}` ({tname}) {what} `{port.name}`",
            port.span,
            hint=ports_hint(ctx, tname, port.name),
        )
    return info


def check_aliases(ctx: Elaboration, proc: ProcInfo) -> None:
    for al in proc.aliases.values():
        endpoint(
            ctx,
            proc,
            al.instance,
            al.port,
            f"in the `external_io` of `{proc.name}`",
            code="E0306",
            endpoint=False,
        )


def check_connections(ctx: Elaboration, proc: ProcInfo) -> None:
    before = len(ctx.diags)
    _check_connections(ctx, proc)
    proc.wiring_errors = any(d.is_error for d in ctx.diags[before:])


def _check_connections(ctx: Elaboration, proc: ProcInfo) -> None:
    for sec in proc.conn_sections:
        owner_ok = local_instance(
            ctx,
            proc, sec.owner, f"as the owner of a connection set in `{proc.name}`", endpoint=True
        )
        conns: list[Conn] = []
        for c in sec.connections:
            where = f"in a connection of `{proc.name}`"
            src = endpoint(ctx, proc, c.src, c.src_port, where)
            dst = endpoint(ctx, proc, c.dst, c.dst_port, where)
            if isinstance(src, PortInfo) and isinstance(dst, PortInfo):
                if check_direction(ctx, c, src, dst):
                    conns.append(
                        Conn((c.src.name, *src.rel), src.port, (c.dst.name, *dst.rel), dst.port, c.span)
                    )
                    infer_undeclared(ctx, src, "out")
                    infer_undeclared(ctx, dst, "in")
        if owner_ok:
            key = (sec.owner.name, sec.label.name)
            proc.sets.setdefault(key, []).extend(conns)
            proc.set_spans.setdefault(key, sec.label.span)


def infer_undeclared(ctx: Elaboration, info: PortInfo, direction: str) -> None:
    und = ctx.undeclared.get(info.ctrl_type)
    if und is not None:
        (und.outputs if direction == "out" else und.inputs)[info.port] = None


def check_direction(ctx: Elaboration, c: ConnDecl, src: PortInfo, dst: PortInfo) -> bool:
    s, d = src.direction, dst.direction
    src_txt, dst_txt = f"`{c.src.name}, {c.src_port.name}`", f"`{c.dst.name}, {c.dst_port.name}`"
    if s == "in" and d == "out":
        ctx.err(
            "E0302",
            f"connection written backwards: {src_txt} is an input and {dst_txt} is an output",
            c.src_port.span,
            hint=f"connections go output -> input: write `{c.dst.name}, {c.dst_port.name} -> "
            f"{c.src.name}, {c.src_port.name};`",
        )
        return False
    if s == "in":
        ctx.err(
            "E0302",
            f"input connected to input: {src_txt} is an input of `{src.ctrl_type}`",
            c.src_port.span,
            hint="a connection starts at an output (`src, OutPort -> dst, InPort`)",
        )
        return False
    if d == "out":
        ctx.err(
            "E0302",
            f"output connected to output: {dst_txt} is an output of `{dst.ctrl_type}`",
            c.dst_port.span,
            hint="a connection ends at an input (`src, OutPort -> dst, InPort`)",
        )
        return False
    return True


def check_unconnected_inputs(ctx: Elaboration) -> None:
    """W0005: a declared input of a child controller that no connection of the group feeds
    and that the group does not export."""
    for proc in ctx.procs.values():
        if proc.wiring_errors:
            continue
        fed: set[tuple[str, str]] = set()
        for conns in proc.sets.values():
            # Deeper destinations are inputs of a sub-group's own children: that
            # group exports them, and its own check covers them.
            fed.update((c.dst_rel[0], c.dst_port) for c in conns if len(c.dst_rel) == 1)
        exported = {(a.instance.name, a.port.name) for a in proc.aliases.values()}
        for name, inst in proc.instances.items():
            ct = ctx.ctrls.get(inst.type_name.name)
            if ct is None:
                continue
            for port in ct.inputs:
                if (name, port) not in fed and (name, port) not in exported:
                    needed = port in ct.needs
                    ctx.warn(
                        "W0005",
                        f"input `{port}` of `{name}` ({ct.name}) is never connected"
                        + (" although it `needs` it: it can never terminate" if needed else ""),
                        inst.name.span,
                        hint=f"connect an output to it in an `internal_connections` section of "
                        f"`{proc.name}`, e.g. `src, Out -> {name}, {port};`",
                    )

"""Elaboration, type level, declarations: what each ``process`` and ``controller`` declares.

Each pass reads and extends the shared :class:`~semantics.elab_context.Elaboration` and
reports its diagnostics there:

* :func:`collect_declarations` — every process and controller name, once (E0204);
* :func:`elaborate_controllers` — a declared controller's parameters, ports and clauses
  become its :class:`~semantics.model.ControllerType` (E0204, E0208, E0305);
* :func:`gather_sections` — a process's sections, merged where the language allows it
  (E0204, E0207, E0211);
* :func:`check_instances` — every instance's type and arguments (E0202, E0203, E0207);
  an unknown type not close to a process is an undeclared controller, reported by
  :func:`report_undeclared` (W0001) once all instances are known, so that its hint can
  name the type it is likely a misspelling of;
* :func:`find_cycles` — instantiation cycles among process types (E0205), iteratively.
"""

from __future__ import annotations

from collections.abc import Iterator

from semantics import elab_hints as hints
from semantics.elab_context import (
    AliasInfo,
    Elaboration,
    ProcInfo,
    Undeclared,
    keyword_span,
    location,
)
from semantics.model import (
    ControllerType,
)
from semantics.span import Span
from semantics.syntax import (
    ConnectionsSection,
    ControllerDecl,
    EventActionsSection,
    ExternalIoSection,
    HostSection,
    Ident,
    InstanceDecl,
    InstancesSection,
    MayFailClause,
    PortsClause,
    ProcessDecl,
    PropertiesSection,
    RunsForever,
    Termination,
    TerminationClause,
)

__all__ = [
    "check_instances",
    "collect_declarations",
    "elaborate_controllers",
    "find_cycles",
    "gather_sections",
    "report_undeclared",
]


def collect_declarations(ctx: Elaboration) -> None:
    for spec in ctx.specs:
        for item in spec.items:
            if isinstance(item, ProcessDecl | ControllerDecl):
                name = item.name.name
                if name in ctx.decl_spans:
                    first = ctx.decl_spans[name]
                    what = "process" if isinstance(item, ProcessDecl) else "controller"
                    ctx.err(
                        "E0204",
                        f"duplicate declaration of `{name}`: a {what} of that name is already declared",
                        item.name.span,
                        hint=f"`{name}` is first declared at {location(first)}; rename one of them",
                    )
                    continue
                ctx.decl_spans[name] = item.name.span
                if isinstance(item, ProcessDecl):
                    ctx.procs[name] = ProcInfo(item)
                else:
                    ctx.ctrl_decls[name] = item


def check_params(ctx: Elaboration, params: tuple[Ident, ...], owner: str) -> list[str]:
    seen: dict[str, Ident] = {}
    for p in params:
        if p.name in seen:
            ctx.err(
                "E0204",
                f"duplicate parameter `{p.name}` of `{owner}`",
                p.span,
                hint="each parameter needs its own name",
            )
        else:
            seen[p.name] = p
    return list(seen)


def elaborate_controllers(ctx: Elaboration) -> None:
    for name, decl in ctx.ctrl_decls.items():
        params = check_params(ctx, decl.params, name)
        clauses: dict[str, Span] = {}
        ports: dict[str, list[Ident]] = {"inputs": [], "outputs": [], "needs": [], "uses": []}
        termination = Termination.TERMINATES
        may_fail = False
        for clause in decl.clauses:
            if isinstance(clause, PortsClause):
                key, label = clause.keyword, f"`{clause.keyword}`"
            elif isinstance(clause, TerminationClause):
                key, label = "termination", "termination clause"
            else:
                key, label = "may fail", "`may fail`"
            if key in clauses:
                ctx.err(
                    "E0208",
                    f"{label} written twice in controller `{name}`",
                    clause.span,
                    hint=f"the first is at {location(clauses[key])}; "
                    + (
                        f"list all names in one clause: `{clause.keyword} a, b;`"
                        if isinstance(clause, PortsClause)
                        else "keep one of them"
                    ),
                )
                continue
            clauses[key] = clause.span
            if isinstance(clause, PortsClause):
                ports.setdefault(clause.keyword, []).extend(clause.names)
            elif isinstance(clause, TerminationClause):
                termination = clause.termination
            elif isinstance(clause, MayFailClause):
                may_fail = True
        port_seen: dict[str, str] = {}
        inputs: list[str] = []
        outputs: list[str] = []
        for kw, dest in (("inputs", inputs), ("outputs", outputs)):
            for ident in ports[kw]:
                if ident.name in port_seen:
                    ctx.err(
                        "E0204",
                        f"duplicate port `{ident.name}` in controller `{name}`",
                        ident.span,
                        hint=f"`{ident.name}` is already one of its {port_seen[ident.name]}",
                    )
                    continue
                port_seen[ident.name] = kw
                dest.append(ident.name)
        needs: list[str] = []
        for ident in ports["needs"]:
            if ident.name not in inputs:
                is_out = ident.name in outputs
                ctx.err(
                    "E0305",
                    f"`needs {ident.name}`: `{ident.name}` is "
                    + ("an output" if is_out else "not an input")
                    + f" of controller `{name}`",
                    ident.span,
                    hint="a controller can only need data on one of its inputs"
                    + (
                        f"; did you mean `{c}`?"
                        if (c := hints.closest(ident.name, inputs)) is not None
                        else (
                            f" ({hints.quoted_list(inputs)})" if inputs else "; declare it with `inputs`"
                        )
                    ),
                )
            elif ident.name not in needs:
                needs.append(ident.name)
        uses = list(dict.fromkeys(i.name for i in ports["uses"]))
        ctx.ctrls[name] = ControllerType(
            name=name,
            params=tuple(params),
            inputs=tuple(inputs),
            outputs=tuple(outputs),
            termination=termination,
            needs=tuple(needs),
            may_fail=may_fail,
            uses=tuple(uses),
            declared=True,
            span=decl.name.span,
        )


def gather_sections(ctx: Elaboration, proc: ProcInfo) -> None:
    proc.params = check_params(ctx, proc.decl.params, proc.name)
    host_span: Span | None = None
    term_span: Span | None = None
    for sec in proc.decl.sections:
        if isinstance(sec, HostSection):
            if host_span is not None:
                ctx.err(
                    "E0211",
                    f"`host` written twice in process `{proc.name}`",
                    keyword_span(sec.span, "host"),
                    hint=f"the first is at {location(host_span)}; a group's supervisor runs on one host",
                )
                continue
            host_span = sec.span
            proc.host = sec.host
            if isinstance(sec.host, Ident) and sec.host.name not in proc.params:
                unknown_param(ctx, proc, sec.host, "as the host")
        elif isinstance(sec, InstancesSection):
            for inst in sec.instances:
                name = inst.name.name
                if name in proc.instances:
                    first = proc.instances[name]
                    ctx.err(
                        "E0204",
                        f"duplicate instance name `{name}` in process `{proc.name}`",
                        inst.name.span,
                        hint=f"`{name}` is already an instance of `{first.type_name.name}` "
                        f"(at {location(first.name.span)}); give each instance its own name",
                    )
                    continue
                proc.instances[name] = inst
        elif isinstance(sec, ExternalIoSection):
            for al in sec.aliases:
                if al.name.name in proc.aliases:
                    first_al = proc.aliases[al.name.name]
                    ctx.err(
                        "E0204",
                        f"duplicate external port `{al.name.name}` in process `{proc.name}`",
                        al.name.span,
                        hint=f"`{al.name.name}` is already exported at {location(first_al.name.span)}",
                    )
                    continue
                proc.aliases[al.name.name] = AliasInfo(al, al.name, al.instance, al.port)
        elif isinstance(sec, ConnectionsSection):
            proc.conn_sections.append(sec)
        elif isinstance(sec, EventActionsSection):
            if term_span is not None:
                ctx.err(
                    "E0211",
                    f"`internal_event_actions` written twice in process `{proc.name}`",
                    keyword_span(sec.span, "internal_event_actions"),
                    hint=f"the first is at {location(term_span)}; combine the terms with an operator",
                )
                continue
            term_span = sec.span
            proc.term = sec.term
            proc.has_term_section = True
        elif isinstance(sec, PropertiesSection):
            for np in sec.properties:
                if isinstance(np.prop, RunsForever):
                    proc.runs_forever = True
                proc.props.append(np)


def unknown_param(ctx: Elaboration, proc: ProcInfo, ident: Ident, where: str) -> None:
    near = hints.closest(ident.name, proc.params)
    if near is not None:
        hint = f"did you mean the parameter `{near}`?"
    elif proc.params:
        hint = (
            f"the parameters of `{proc.name}` are {hints.quoted_list(proc.params)}; "
            f'write a string for a literal: `"{ident.name}"`'
        )
    else:
        hint = (
            f"`{proc.name}` has no parameters; add `{ident.name}` to them "
            f'or write a string: `"{ident.name}"`'
        )
    ctx.err(
        "E0207",
        f"unknown parameter `{ident.name}` {where} in process `{proc.name}`",
        ident.span,
        hint=hint,
    )


def check_instances(ctx: Elaboration, proc: ProcInfo) -> None:
    for inst in proc.instances.values():
        tname = inst.type_name.name
        for arg in inst.args:
            if isinstance(arg, Ident) and arg.name not in proc.params:
                unknown_param(ctx, proc, arg, f"in the arguments of `{inst.name.name}`")
        kind = ctx.type_kind(tname)
        if kind is None:
            # A misspelt *process* (defined here, with as many parameters as the
            # instance has arguments) is an error; anything else is a controller
            # written in code, which the spec need not declare (W0001).
            nargs = len(inst.args)
            near = hints.closest(
                tname, [n for n, p in ctx.procs.items() if len(p.params) == nargs], hints.TYPE_CUTOFF
            )
            if near is not None:
                ctx.suggested_types.add(near)
                ctx.err(
                    "E0202",
                    f"unknown type `{tname}` of instance `{inst.name.name}`",
                    inst.type_name.span,
                    hint=f"did you mean `{near}` (the process declared at "
                    f"{location(ctx.decl_spans[near])})?",
                )
                continue
            ctx.undeclared[tname] = Undeclared(tname, inst.type_name.span, len(inst.args))
            continue
        if kind == "undeclared":
            continue
        params = ctx.procs[tname].params if kind == "process" else list(ctx.ctrls[tname].params)
        if len(inst.args) != len(params):
            n = len(params)
            ctx.err(
                "E0203",
                f"`{tname}` takes {n} argument{'s' if n != 1 else ''}, "
                f"but `{inst.name.name}` gives {len(inst.args)}",
                inst.type_name.span,
                hint=f"write `{inst.name.name} instof {tname}({', '.join(params)});`"
                if params
                else f"write `{inst.name.name} instof {tname}();`",
            )


def report_undeclared(ctx: Elaboration) -> None:
    """W0001 once per undeclared controller type, with a hint that names the type it
    may be a misspelling of: a declared controller, else an undeclared type that more
    instances use (or as many, first used earlier), since a typo is the rarer spelling."""
    users: dict[str, list[str]] = {}
    for proc in ctx.procs.values():
        for name, inst in proc.instances.items():
            users.setdefault(inst.type_name.name, []).append(name)
    order = list(ctx.undeclared)
    for rank, und in enumerate(ctx.undeclared.values()):
        tname, nargs = und.name, und.arity
        declare = f"declare `{tname}` too"
        near = hints.closest(tname, list(ctx.ctrls), hints.TYPE_CUTOFF)
        if near is not None:
            hint = (
                f"did you mean `{near}` (the controller declared at "
                f"{location(ctx.decl_spans[near])})? If not, {declare}"
            )
        else:
            n_uses = len(users[tname])
            likelier = [
                other
                for i, other in enumerate(order)
                if other != tname
                and (len(users[other]) > n_uses or (len(users[other]) == n_uses and i < rank))
            ]
            near = hints.closest(tname, likelier, hints.TYPE_CUTOFF)
            if near is not None:
                hint = (
                    f"did you mean `{near}` (the controller type of "
                    f"{hints.quoted_list(users[near], limit=3)})? If not, {declare}"
                )
            else:
                hint = (
                    f"declare it to check its ports and behaviour: `controller {tname}("
                    + ", ".join(["host", *(f"arg{i + 2}" for i in range(nargs - 1))][:nargs])
                    + ") { inputs ...; outputs ...; terminates; }`"
                )
        ctx.warn(
            "W0001",
            f"controller type `{tname}` is not declared: it is assumed to terminate, never fail, "
            "and have the ports its connections use",
            und.span,
            hint=hint,
        )


def find_cycles(ctx: Elaboration) -> None:
    """Report every instantiation cycle among process types (E0205), iteratively."""
    colour: dict[str, int] = {}  # 1: on the stack, 2: done
    reported: set[frozenset[str]] = set()
    for start in ctx.procs:
        if colour.get(start):
            continue
        stack: list[tuple[str, Iterator[InstanceDecl]]] = [
            (start, iter(ctx.procs[start].instances.values()))
        ]
        path = [start]
        colour[start] = 1
        while stack:
            name, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                stack.pop()
                path.pop()
                colour[name] = 2
                continue
            child = nxt.type_name.name
            if child not in ctx.procs:
                continue
            c = colour.get(child, 0)
            if c == 1:
                cycle = path[path.index(child) :]
                ctx.cyclic.update(cycle)
                key = frozenset(cycle)
                if key not in reported:
                    reported.add(key)
                    chain = " -> ".join(f"`{n}`" for n in [*cycle, child])
                    ctx.err(
                        "E0205",
                        f"instantiation cycle: {chain}",
                        nxt.type_name.span,
                        hint="a process cannot contain itself, directly or through its sub-processes; "
                        "to repeat a behaviour use the recurrent operator `:;` in the term",
                    )
            elif c == 0:
                colour[child] = 1
                path.append(child)
                stack.append((child, iter(ctx.procs[child].instances.values())))

"""Elaboration, instance level: the root(s) and the :class:`~semantics.model.Model`.

:func:`find_roots` picks the root processes (``main``, else every process no other one
instantiates; E0209) and warns of processes never instantiated from them (W0004).
:func:`build` runs only for a spec without errors: it unfolds the instance tree from
the roots with resolved arguments and hosts, one :class:`~semantics.model.ConnectionSet`
per group instance and label, and the properties of every group instance with their
formulas resolved (:func:`semantics.elab_formulas.resolve_formulas`, E0210).
"""

from __future__ import annotations

from semantics.elab_context import (
    Elaboration,
    arg_value,
)
from semantics.elab_formulas import resolve_formulas
from semantics.model import Alias as MAlias
from semantics.model import (
    Connection,
    ConnectionSet,
    ControllerType,
    GroupType,
    Instance,
    Kind,
    Model,
    PortRef,
    PropertyDecl,
)
from semantics.span import Span
from semantics.syntax import (
    Ident,
    RunsForever,
    Termination,
)

__all__ = ["DEFAULT_HOST", "build", "find_roots"]

#: Host of a root process that has no ``host`` section.
DEFAULT_HOST = "localhost"


def find_roots(ctx: Elaboration) -> list[str]:
    if "main" in ctx.procs:
        roots = ["main"]
    else:
        instantiated = {d.type_name.name for p in ctx.procs.values() for d in p.instances.values()}
        roots = [n for n in ctx.procs if n not in instantiated]
    if not roots:
        span = Span(ctx.root_file, 1, 1, 1, 1)
        if not ctx.procs:
            ctx.err(
                "E0209",
                "no root process: the spec declares no `process`",
                span,
                hint="add a root group: `process main() { instantiated_processes { ... } "
                "internal_event_actions { ... } }`",
            )
        else:
            ctx.err(
                "E0209",
                "no root process: every process is instantiated by another one",
                span,
                hint="name the root `main`, or break the instantiation cycle",
            )
        return []
    reachable: set[str] = set()
    stack = list(roots)
    while stack:
        n = stack.pop()
        if n in reachable:
            continue
        reachable.add(n)
        stack.extend(
            d.type_name.name for d in ctx.procs[n].instances.values() if d.type_name.name in ctx.procs
        )
    for name, proc in ctx.procs.items():
        if name not in reachable and name not in ctx.suggested_types:
            ctx.warn(
                "W0004",
                f"process `{name}` is never instantiated from the root `{roots[0]}`",
                proc.decl.name.span,
                hint="instantiate it in a group below the root, or remove it",
            )
    return roots


def build(ctx: Elaboration, roots: list[str]) -> Model:
    instances: dict[str, Instance] = {}
    sets: list[ConnectionSet] = []
    props: list[PropertyDecl] = []
    runs_forever: set[str] = set()
    # (path, name, type, args, env of the enclosing group, host of the parent, parent, span)
    todo: list[tuple[str, str, str, tuple[str, ...], str, str | None, Span]] = []
    for root in reversed(roots):
        rp = ctx.procs[root]
        todo.append((root, root, root, tuple(rp.params), DEFAULT_HOST, None, rp.decl.span))
    while todo:
        path, name, tname, args, parent_host, parent, span = todo.pop()
        proc = ctx.procs.get(tname)
        if proc is None:
            host = args[0] if args else parent_host
            kind = Kind.CONTROLLER
            children: tuple[str, ...] = ()
        else:
            kind = Kind.GROUP
            env = dict(zip(proc.params, args, strict=False))
            host = parent_host
            if proc.host is not None:
                host = env[proc.host.name] if isinstance(proc.host, Ident) else arg_value(proc.host)
            children = tuple(f"{path}.{n}" for n in proc.instances)
            for (owner, label), conns in proc.sets.items():
                sets.append(
                    ConnectionSet(
                        group=path,
                        owner=f"{path}.{owner}",
                        label=label,
                        connections=tuple(
                            Connection(
                                PortRef(".".join((path, *c.src_rel)), c.src_port),
                                PortRef(".".join((path, *c.dst_rel)), c.dst_port),
                                c.span,
                            )
                            for c in conns
                        ),
                        span=proc.set_spans[(owner, label)],
                    )
                )
            if proc.runs_forever:
                runs_forever.add(path)
            props.extend(
                PropertyDecl(path, np) for np in proc.props if not isinstance(np.prop, RunsForever)
            )
            for cname, decl in reversed(proc.instances.items()):
                cargs = tuple(env[a.name] if isinstance(a, Ident) else arg_value(a) for a in decl.args)
                todo.append((f"{path}.{cname}", cname, decl.type_name.name, cargs, host, path, decl.span))
        instances[path] = Instance(
            path=path,
            name=name,
            type_name=tname,
            kind=kind,
            host=host,
            args=args,
            parent=parent,
            children=children,
            span=span,
        )
    controller_types: dict[str, ControllerType] = dict(ctx.ctrls)
    for und in ctx.undeclared.values():
        controller_types[und.name] = ControllerType(
            name=und.name,
            params=tuple(f"arg{i + 1}" for i in range(und.arity)),
            inputs=tuple(und.inputs),
            outputs=tuple(und.outputs),
            termination=Termination.TERMINATES,
            declared=False,
            span=und.span,
        )
    group_types = {
        name: GroupType(
            name=name,
            params=tuple(p.params),
            instances=tuple((n, d.type_name.name) for n, d in p.instances.items()),
            aliases=tuple(
                MAlias(a.name.name, a.instance.name, a.port.name, a.name.span) for a in p.aliases.values()
            ),
            term=p.model_term,
            host=None if p.host is None else arg_value(p.host),
            span=p.decl.span,
        )
        for name, p in ctx.procs.items()
    }
    props, formula_errors = resolve_formulas(props, ctx.formulas, instances)
    ctx.diags.extend(formula_errors)
    return Model(
        roots=tuple(roots),
        instances=instances,
        controller_types=controller_types,
        group_types=group_types,
        connection_sets=tuple(sets),
        positions=tuple(ctx.positions),
        properties=tuple(props),
        runs_forever=frozenset(runs_forever),
        sources=dict(ctx.sources),
    )

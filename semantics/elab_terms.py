"""Elaboration, type level, behaviour: a group's event-action term and its properties.

* :func:`check_term` — every name in the term is an instance of the group and every
  label a connection set of it (E0201, E0206, E0303); builds the model's term with one
  :class:`~semantics.model.Position` per node (its span and abbreviated text from
  :func:`semantics.printer.subterm_texts`); W0002 for a set never activated, W0003 for
  an instance never used;
* :func:`check_properties` — duplicate names (E0204), property paths (E0210), and each
  ``formula "…"`` parsed once (E0212, :mod:`semantics.elab_formulas`).

Terms are walked with an explicit stack, so a term of any depth is fine.
"""

from __future__ import annotations

from collections.abc import Iterable

from semantics import elab_hints as hints
from semantics.diagnostics import Diagnostic
from semantics.elab_context import (
    Elaboration,
    ProcInfo,
    location,
)
from semantics.elab_formulas import parse_property_formula
from semantics.elab_wiring import local_instance
from semantics.model import (
    Bin,
    Leaf,
    Position,
    TermNode,
)
from semantics.printer import subterm_texts
from semantics.span import Span
from semantics.syntax import (
    Always,
    BinOp,
    BoolBin,
    Formula,
    Ident,
    NamedProperty,
    Never,
    Not,
    PathRef,
    Precedence,
    Ref,
    Response,
    Running,
    StateFormula,
    Term,
)

__all__ = ["check_properties", "check_term"]

#: A position's text longer than this is abbreviated to its first and last
#: :data:`_TEXT_END` characters around ``" ... "``.
_TEXT_MAX = 160
_TEXT_END = 60


def check_term(ctx: Elaboration, proc: ProcInfo) -> None:
    where = f"in the event actions of `{proc.name}`"
    used: set[str] = set()
    activated: set[tuple[str, str]] = set()
    labels_of: dict[str, set[str]] = {}
    for owner, label in proc.set_spans:
        labels_of.setdefault(owner, set()).add(label)
    term = proc.term
    if term is not None:
        # Pre-order list of the syntax nodes, then bottom-up construction (no recursion).
        order: list[Term] = []
        stack: list[Term] = [term]
        while stack:
            node = stack.pop()
            order.append(node)
            if isinstance(node, BinOp):
                stack.append(node.right)
                stack.append(node.left)
        base = len(ctx.positions)
        built: list[TermNode] = []
        for i in range(len(order) - 1, -1, -1):
            node = order[i]
            pos = base + i
            if isinstance(node, Ref):
                name = node.name.name
                labels: list[str] = []
                if local_instance(ctx, proc, node.name, where):
                    used.add(name)
                    declared = labels_of.get(name, set())
                    for lab in node.labels:
                        if lab.name in labels:
                            continue
                        labels.append(lab.name)
                        activated.add((name, lab.name))
                        if lab.name not in declared:
                            unknown_label(ctx, proc, name, lab, sorted(declared))
                built.append(Leaf(pos, name, tuple(labels)))
            else:
                left = built.pop()
                right = built.pop()
                built.append(Bin(pos, node.op, left, right))
        # The same pre-order as `order`: texts[i] is the text of order[i].
        texts = subterm_texts(term, _TEXT_MAX, _TEXT_END)
        proc.model_term = built[0]
        for i, node in enumerate(order):
            ctx.positions.append(Position(base + i, proc.name, node.span, texts[i]))
    for key, span in proc.set_spans.items():
        if key not in activated and key[0] in proc.instances:
            ctx.warn(
                "W0002",
                f"connection set `{key[1]}` of `{key[0]}` is never activated",
                span,
                hint=f"activate it in the event actions by writing `{key[0]}[{key[1]}]`",
            )
    for name, inst in proc.instances.items():
        if name not in used and (proc.name, name) not in ctx.suggested:
            ctx.warn(
                "W0003",
                f"instance `{name}` of `{proc.name}` is never used in its event actions",
                inst.name.span,
                hint=f"name `{name}` in the `internal_event_actions` of `{proc.name}`, or remove it",
            )


def unknown_label(ctx: Elaboration, proc: ProcInfo, owner: str, lab: Ident, declared: list[str]) -> None:
    near = hints.closest(lab.name, declared)
    if near is not None:
        hint = f"did you mean `{near}`?"
    elif declared:
        hint = f"the connection sets of `{owner}` are {hints.quoted_list(declared)}"
    else:
        hint = f"declare it: `internal_connections({owner}, {lab.name}) {{ ... }}`"
    ctx.err(
        "E0303",
        f"`{owner}` has no connection set `{lab.name}` in `{proc.name}`",
        lab.span,
        hint=hint,
    )


def check_properties(ctx: Elaboration, proc: ProcInfo) -> None:
    names: dict[str, Span] = {}
    for np in proc.props:
        if np.name is not None:
            if np.name.name in names:
                ctx.err(
                    "E0204",
                    f"duplicate property name `{np.name.name}` in process `{proc.name}`",
                    np.name.span,
                    hint=f"the first is at {location(names[np.name.name])}",
                )
            else:
                names[np.name.name] = np.name.span
        for path in _property_paths(np):
            check_path(ctx, proc, path)
        if isinstance(np.prop, Formula):
            parsed = parse_property_formula(np.prop)
            if isinstance(parsed, Diagnostic):
                ctx.diags.append(parsed)
            else:
                ctx.formulas[id(np)] = parsed


def check_path(ctx: Elaboration, proc: ProcInfo, path: PathRef) -> None:
    cur: ProcInfo | None = proc
    walked: list[str] = []
    for part in path.parts:
        if cur is None:
            ctx.err(
                "E0210",
                f"`{'.'.join(walked)}` is a controller: it has no instance `{part.name}`",
                part.span,
                hint="a path names instances from the group down: `group.child`",
            )
            return
        inst = cur.instances.get(part.name)
        if inst is None and not walked and part.name == proc.name:
            ctx.err(
                "E0210",
                f"`{part.name}` in a property path: paths are relative to `{proc.name}`",
                part.span,
                hint=f"name the instances of `{proc.name}` ({hints.quoted_list(list(proc.instances))}); "
                "the group itself is not a path",
            )
            return
        if inst is None:
            near = hints.closest(part.name, list(cur.instances))
            prefix = f"`{'.'.join(walked)}` ({cur.name})" if walked else f"`{cur.name}`"
            ctx.err(
                "E0210",
                f"unknown instance `{part.name}` in a property path: {prefix} has no such instance",
                part.span,
                hint=f"did you mean `{near}`?"
                if near is not None
                else (
                    f"the instances of `{cur.name}` are {hints.quoted_list(list(cur.instances))}"
                    if cur.instances
                    else f"`{cur.name}` has no instances"
                ),
            )
            return
        walked.append(part.name)
        cur = ctx.procs.get(inst.type_name.name)


def _property_paths(np: NamedProperty) -> Iterable[PathRef]:
    prop = np.prop
    if isinstance(prop, Response):
        yield prop.trigger.path
        yield prop.response.path
    elif isinstance(prop, Precedence):
        yield prop.event.path
        yield prop.after.path
    elif isinstance(prop, Never | Always):
        stack: list[StateFormula] = [prop.formula]
        while stack:
            f = stack.pop()
            if isinstance(f, Running):
                yield f.path
            elif isinstance(f, Not):
                stack.append(f.operand)
            elif isinstance(f, BoolBin):
                stack.append(f.right)
                stack.append(f.left)

"""Elaborated model -> runtime :class:`~dcagen.runtime.Deployment` (what generated code holds as a literal).

This is the only place where the compiler's model meets the runtime's description;
``dca run`` uses the result directly and :mod:`dcagen.generate` prints it as Python.
"""

from __future__ import annotations

from dcagen.runtime import (
    ConnectionSetDecl,
    ControllerTypeDecl,
    Deployment,
    GroupTypeDecl,
    InstanceDecl,
    Leaf,
    Node,
    Op,
    Term,
    flatten,
)
from semantics.model import Bin, Kind, Model, TermNode
from semantics.model import Leaf as ModelLeaf

_OPS = {op.value: op for op in Op}


def runtime_term(node: TermNode) -> Term:
    """The model's binary term as the runtime's static term (operators mapped by their symbol).

    The deployment holds terms :func:`~dcagen.runtime.flatten` ed, as generated code writes them."""
    # Iterative post-order: terms from the front end may nest thousands deep.
    out: dict[int, Term] = {}
    stack: list[tuple[TermNode, bool]] = [(node, False)]
    while stack:
        n, seen = stack.pop()
        if isinstance(n, ModelLeaf):
            out[id(n)] = Leaf(n.child, tuple(n.labels), n.pos)
        elif not seen:
            stack.append((n, True))
            stack.append((n.right, False))
            stack.append((n.left, False))
        else:
            assert isinstance(n, Bin)
            out[id(n)] = Node(_OPS[n.op.value], (out[id(n.left)], out[id(n.right)]), n.pos)
    return out[id(node)]


def deployment_of(model: Model, root: str | None = None, *, spec: str = "", sha256: str = "") -> Deployment:
    """The deployment of ``root`` (default: the model's first root): the instances below it,
    the group and controller types they use, and the connection sets among them."""
    if root is None:
        if not model.roots:
            raise ValueError("the model has no root process (define `process main`)")
        root = model.roots[0]
    if root not in model.instances:
        raise ValueError(f"{root!r} is not a root of the spec (roots: {', '.join(model.roots)})")
    paths = model.descendants(root)
    instances: list[InstanceDecl] = []
    group_names: list[str] = []
    ctrl_names: list[str] = []
    for p in paths:
        inst = model.instances[p]
        kind = "group" if inst.kind is Kind.GROUP else "controller"
        instances.append(InstanceDecl(p, inst.type_name, kind, inst.host, tuple(inst.args), inst.parent))
        names = group_names if kind == "group" else ctrl_names
        if inst.type_name not in names:
            names.append(inst.type_name)
    groups = []
    for name in group_names:
        gt = model.group_types[name]
        term = flatten(runtime_term(gt.term)) if gt.term is not None else None
        groups.append(GroupTypeDecl(name, tuple(gt.params), tuple(gt.instances), term))
    ctrls = []
    for name in ctrl_names:
        ct = model.controller_types[name]
        ctrls.append(ControllerTypeDecl(name, tuple(ct.params), tuple(ct.inputs), tuple(ct.outputs)))
    inside = set(paths)
    sets = tuple(
        ConnectionSetDecl(
            cs.group, cs.owner, cs.label, tuple((str(c.src), str(c.dst)) for c in cs.connections)
        )
        for cs in model.connection_sets
        if cs.group in inside
    )
    return Deployment(
        root=root,
        instances=tuple(instances),
        group_types=tuple(groups),
        controller_types=tuple(ctrls),
        connection_sets=sets,
        spec=spec,
        spec_sha256=sha256,
    )

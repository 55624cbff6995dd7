"""Hypothesis strategies for random DCA specs, shared by the reference, SPIN, LTS, logic,
frontend and runtime tests.

A generated spec is text (so it goes through the whole front end) plus the facts the
tests need about it. It reaches every construct of the language:

* controllers with every termination clause, ``may fail``, ``needs`` (an input that
  must be fed to end) and ``uses`` (an exclusive resource);
* process groups nested two levels below ``main`` (``main → G0 → G1``), empty groups
  (they end as soon as they start), and one group type instantiated twice;
* ports exported through ``external_io``, a level or two up, and connections between
  them across group boundaries;
* connection sets owned by controllers *and* groups, activated by labels in the terms
  (``g0[l1]``), on some occurrences of the owner and not on others;
* the same instance in several places of one term (``c0 , (c0 # g0)``: concurrent use)
  and in sequence (``g0 ; g0``: a group restarted with a fresh term).

Specs stay small so that their LTSs stay tiny: at most ``max_controllers`` controller
types and at most ``MAX_LEAVES`` controller instances in the whole instance tree.
"""

from __future__ import annotations

from dataclasses import dataclass

from hypothesis import strategies as st

OPS = ("#", ",", ";", ":", ":;")  # `#` first: what hypothesis tries (and shrinks to) first
TERMINATIONS = ("terminates", "may terminate", "runs forever")
MAX_LEAVES = 6  # controller instances in the instance tree (paths), at most


@dataclass(frozen=True)
class ControllerSpec:
    """One generated controller type; its instances are named like the type in lower case."""

    name: str
    termination: str
    may_fail: bool
    needs_input: bool  # declares `inputs In; needs In;`
    has_output: bool   # declares `outputs Out;`
    uses: str | None   # an exclusive resource name

    @property
    def instance(self) -> str:
        return self.name.lower()

    def declaration(self) -> str:
        clauses: list[str] = []
        if self.needs_input:
            clauses.append("inputs In;")
        if self.has_output:
            clauses.append("outputs Out;")
        clauses.append(f"{self.termination};")
        if self.needs_input:
            clauses.append("needs In;")
        if self.may_fail:
            clauses.append("may fail;")
        if self.uses:
            clauses.append(f"uses {self.uses};")
        return f"controller {self.name}(h) {{ {' '.join(clauses)} }}"


@dataclass(frozen=True)
class GroupSpec:
    """One generated process type (``main`` included) and what it contains."""

    name: str
    controllers: tuple[str, ...]  # controller type names, one local instance each
    groups: tuple[tuple[str, str], ...]  # (local instance name, group type name)
    exports: tuple[tuple[str, str], ...]  # (port, local instance): `Port = inst, Port;`
    sets: tuple[tuple[str, str, tuple[tuple[str, str], ...]], ...]  # (owner, label, ((src, dst), …))
    term: str | None  # None: an empty group

    @property
    def locals(self) -> tuple[str, ...]:
        return (*(c.lower() for c in self.controllers), *(g for g, _t in self.groups))

    def text(self) -> str:
        if self.term is None:
            return f"process {self.name}() {{ }}"
        insts = [f'{c.lower()} instof {c}("h1");' for c in self.controllers]
        insts += [f"{g} instof {t}();" for g, t in self.groups]
        lines = [f"process {self.name}() {{", f"    instantiated_processes {{ {' '.join(insts)} }}"]
        if self.exports:
            body = " ".join(f"{port} = {inst}, {port};" for port, inst in self.exports)
            lines.append(f"    external_io {{ {body} }}")
        for owner, label, conns in self.sets:
            body = " ".join(f"{src}, Out -> {dst}, In;" for src, dst in conns)
            lines.append(f"    internal_connections({owner}, {label}) {{ {body} }}")
        lines.append(f"    internal_event_actions {{ {self.term} }}")
        lines.append("}")
        return "\n".join(lines)


@dataclass(frozen=True)
class GeneratedSpec:
    text: str
    controllers: tuple[ControllerSpec, ...]
    term: str  # the term of `main`
    groups: tuple[GroupSpec, ...] = ()  # every process type, `main` last
    controller_paths: tuple[str, ...] = ()  # every controller instance, by path

    @property
    def paths(self) -> tuple[str, ...]:
        """Every instance below ``main`` that a term can name (controllers and groups)."""
        return tuple(sorted(_paths(self.groups, "main", self.groups[-1]) if self.groups else ()))


def _paths(groups: tuple[GroupSpec, ...], path: str, g: GroupSpec) -> list[str]:
    by_name = {x.name: x for x in groups}
    out = [f"{path}.{c.lower()}" for c in g.controllers]
    for local, type_name in g.groups:
        out.append(f"{path}.{local}")
        out += _paths(groups, f"{path}.{local}", by_name[type_name])
    return out


@st.composite
def controller_specs(draw: st.DrawFn, name: str, allow_forever: bool = True) -> ControllerSpec:
    terms_ = TERMINATIONS if allow_forever else TERMINATIONS[:2]
    return ControllerSpec(
        name=name,
        termination=draw(st.sampled_from(terms_)),
        may_fail=draw(st.booleans()),
        needs_input=draw(st.booleans()),
        has_output=draw(_often()),
        uses=draw(st.sampled_from([None, None, None, "arm"])),
    )


def _often() -> st.SearchStrategy[bool]:
    """``True`` two times in three (and what hypothesis tries first)."""
    return st.sampled_from((True, True, False))


Tree = str | tuple[object, str, object]  # a leaf name, or (left, op, right)


@st.composite
def term_trees(draw: st.DrawFn, names: list[str], max_depth: int = 3) -> Tree:
    """Terms over ``names`` as trees of up to ``2**max_depth`` leaves (a few, mostly: what
    hypothesis tries first is three); a name may occur several times (concurrent use)."""
    top = 2**max_depth
    sizes = [k for k in (3, 4, 2, 5, 1, 6, 7, 8) if k <= top] or [1]
    return _tree(draw, names, draw(st.sampled_from(sizes)))


def _tree(draw: st.DrawFn, names: list[str], n: int) -> Tree:
    if n == 1:
        return draw(st.sampled_from(names))
    k = draw(st.integers(1, n - 1))
    op = draw(st.sampled_from(OPS))
    return (_tree(draw, names, k), op, _tree(draw, names, n - k))


def render(tree: Tree, leaf: dict[str, list[str]] | None = None) -> str:
    """Fully parenthesised text of a term tree; ``leaf`` gives, per occurrence in order,
    the text of each leaf (a name with its labels), consumed from the front."""
    if isinstance(tree, str):
        return leaf[tree].pop(0) if leaf is not None else tree
    left, op, right = tree
    return f"({render(left, leaf)} {op} {render(right, leaf)})"  # type: ignore[arg-type]


def terms(names: list[str], max_depth: int = 3) -> st.SearchStrategy[str]:
    """Fully parenthesised terms over ``names``; a name may occur several times (``a, a``
    is a legal spec that the concurrent-use check reports)."""
    return term_trees(names, max_depth).map(render)


def _leaves(tree: Tree) -> list[str]:
    if isinstance(tree, str):
        return [tree]
    left, _op, right = tree
    return _leaves(left) + _leaves(right)  # type: ignore[arg-type]


@st.composite
def _group(
    draw: st.DrawFn,
    name: str,
    ctrls: tuple[ControllerSpec, ...],
    sub_types: list[GroupSpec],
    size: dict[str, int],
    budget: int,
    with_connections: bool,
    max_depth: int,
    may_be_empty: bool,
    exportable: bool,
) -> GroupSpec:
    """A process type over some of ``ctrls`` and sub-groups of ``sub_types`` (already made),
    with at most ``budget`` controller instances below it."""
    by_name = {c.name: c for c in ctrls}
    if may_be_empty and draw(st.integers(0, 5)) == 5:
        size[name] = 0
        return GroupSpec(name, (), (), (), (), None)
    groups: list[tuple[str, str]] = []
    used = 0
    for sub in sub_types:
        for copy_no in range(draw(st.sampled_from((1, 1, 2, 0)))):
            if used + size[sub.name] > budget:
                break
            used += size[sub.name]
            groups.append((sub.name.lower() + ("" if copy_no == 0 else "b"), sub.name))
    room = max(0, budget - used)
    chosen = draw(st.lists(st.sampled_from([c.name for c in ctrls]), unique=True, max_size=min(room, 3)))
    if not chosen and not groups:
        chosen = [draw(st.sampled_from([c.name for c in ctrls]))]
    size[name] = len(chosen) + sum(size[t] for _g, t in groups)
    locals_ = [g for g, _t in groups] + [c.lower() for c in chosen]  # sub-groups first
    # Ports of the local instances: a controller's own, a sub-group's exported ones.
    types = {t.name: t for t in sub_types}
    outs = [c.lower() for c in chosen if by_name[c].has_output]
    ins = [c.lower() for c in chosen if by_name[c].needs_input]
    for g, t in groups:
        exported = {port for port, _i in types[t].exports}
        outs += [g] if "Out" in exported else []
        ins += [g] if "In" in exported else []
    exports: list[tuple[str, str]] = []
    sets: list[tuple[str, str, tuple[tuple[str, str], ...]]] = []
    if with_connections:
        if exportable and outs and draw(_often()):
            exports.append(("Out", draw(st.sampled_from(outs))))
        if exportable and ins and draw(_often()):
            exports.append(("In", draw(st.sampled_from(ins))))
        pairs = [(s, d) for s in outs for d in ins if s != d]
        if pairs:
            for label in ("l1", "l2")[: draw(st.sampled_from((1, 2, 0)))]:
                conns = draw(st.lists(st.sampled_from(pairs), min_size=1, max_size=2, unique=True))
                # The source owns the set (the paper's habit), or a sub-group, or any local instance.
                subs = [g for g, _t in groups]
                whose = draw(st.sampled_from(("source", "group", "any")))
                if whose == "source" or (whose == "group" and not subs):
                    owner = conns[0][0]
                else:
                    owner = draw(st.sampled_from(subs if whose == "group" else locals_))
                sets.append((owner, label, tuple(conns)))
    tree = draw(term_trees(locals_, max_depth))
    if sets and draw(_often()):
        # Make data flow likely: the owner, the source and the destination of a set run
        # side by side, next to (or preempted by) the random rest.
        owner, _label, ((src, dst), *_more) = sets[0]
        flow: Tree = owner
        for x in dict.fromkeys((src, dst)):
            if x != owner:
                flow = (flow, ",", x)
        tree = (tree, draw(st.sampled_from((",", "#"))), flow)
    # Each occurrence of a set's owner activates the set or not.
    leaf_text: dict[str, list[str]] = {}
    for occurrence in _leaves(tree):
        labels = [lab for owner, lab, _c in sets if owner == occurrence and draw(st.integers(0, 3)) < 3]
        text = f"{occurrence}[{', '.join(labels)}]" if labels else occurrence
        leaf_text.setdefault(occurrence, []).append(text)
    term = render(tree, leaf_text)
    return GroupSpec(name, tuple(chosen), tuple(groups), tuple(exports), tuple(sets), term)


@st.composite
def specs(
    draw: st.DrawFn,
    min_controllers: int = 1,
    max_controllers: int = 4,
    allow_forever: bool = True,
    with_connections: bool = True,
    max_depth: int = 3,
    max_groups: int = 2,
) -> GeneratedSpec:
    """A complete spec: controller declarations, up to ``max_groups`` process types nested
    in a chain (``G0`` may contain ``G1``, …), each instantiated by ``main`` or by an
    earlier one, exports, connection sets and random terms (``max_depth`` for ``main``,
    one less below). ``max_groups=0`` gives a flat ``main``."""
    n = draw(st.integers(min_controllers, max_controllers))
    ctrls = tuple(draw(controller_specs(f"C{i}", allow_forever)) for i in range(n))
    # The deepest nesting first: it is what hypothesis tries most (and shrinks towards).
    n_groups = draw(st.sampled_from((max_groups, *range(max_groups, -1, -1))))
    size: dict[str, int] = {}
    made: list[GroupSpec] = []
    for i in reversed(range(n_groups)):  # innermost first: G{i} may contain G{i+1}
        subs = made[-1:]
        depth = max(1, max_depth - 1)
        g = draw(_group(f"G{i}", ctrls, subs, size, MAX_LEAVES // 2, with_connections, depth, True, True))
        made.append(g)
    top = [g for g in made if g.name == "G0"]
    main = draw(_group("main", ctrls, top, size, MAX_LEAVES, with_connections, max_depth, False, False))
    reachable = _reachable(made, main)
    groups = (*(g for g in reversed(made) if g.name in reachable), main)
    texts = [c.declaration() for c in ctrls] + [g.text() for g in groups]
    spec = GeneratedSpec(text="\n".join(texts) + "\n", controllers=ctrls, term=main.term or "", groups=groups)
    by_type = {c.name.lower() for c in ctrls}
    paths = tuple(p for p in spec.paths if p.rsplit(".", 1)[1] in by_type)
    return GeneratedSpec(spec.text, ctrls, spec.term, groups, paths)


def _reachable(made: list[GroupSpec], main: GroupSpec) -> set[str]:
    by_name = {g.name: g for g in made}
    seen: set[str] = set()
    todo = [t for _g, t in main.groups]
    while todo:
        t = todo.pop()
        if t not in seen:
            seen.add(t)
            todo += [u for _g, u in by_name[t].groups]
    return seen

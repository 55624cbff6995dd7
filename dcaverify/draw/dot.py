"""LTS pictures as Graphviz text: what each state is, which steps are controller events.

A :class:`Drawing` is an LTS with, for each state, the explored states it stands for (one
for an explored LTS, a whole class for a minimised one, none for an ``.aut`` file) and,
for each transition, whether it is a controller event. :func:`to_dot` draws it:

* a stable state is a rounded box showing its number and the *running set*: the
  instances running there, as paths below the root (or only those matching
  :attr:`Options.project`); ``idle`` before the root starts, ``done``/``failed`` (a
  double border) once it has ended; a class whose members differ shows each variant;
* a state inside a reaction chain is a small grey dot (its running set in the tooltip);
  ``unordered`` views collapse the chains away;
* controller events (the world's ``done``/``fail`` of a controller) are bold blue edges,
  the supervisors' reactions thin grey ones, ``tau`` dashed;
* :attr:`Options.highlight` fills one state (the animator's current state),
  :attr:`Options.marked` draws some transitions thick red (a counterexample's run).

:func:`side_by_side` puts two drawings next to each other (``dca equiv``'s picture) and
:func:`trace_path` finds the transitions a trace takes, to mark them.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

from dcaverify.abstraction import Viewed, glob
from dcaverify.bisim.generic import TAU, GenericLts
from semantics.lts import RootStatus, StateInfo

__all__ = ["Drawing", "Options", "running_set", "side_by_side", "to_dot", "trace_path"]

WORLD = "#1f5fbf"
REACTION = "gray45"
MARK = "#d62728"
HIGHLIGHT = "#ffe680"


@dataclass(frozen=True)
class Drawing:
    """See the module docstring; ``members[s]`` may be empty (nothing known about ``s``)."""

    lts: GenericLts
    members: tuple[tuple[StateInfo, ...], ...]
    world: tuple[bool, ...]
    root: str = "main"

    @staticmethod
    def of(v: Viewed) -> Drawing:
        return Drawing(v.lts, tuple(() if i is None else (i,) for i in v.states), v.world, v.root)

    @staticmethod
    def of_quotient(v: Viewed, q: GenericLts, mapping: Sequence[int]) -> Drawing:
        """The quotient ``q`` of ``v.lts`` (``mapping``: each state's class, see
        :func:`dcaverify.minimise.quotient`): a class shows what its members are, a step is a
        controller event when one of the steps it stands for is."""
        members: list[list[StateInfo]] = [[] for _ in range(q.n_states)]
        for s, c in enumerate(mapping):
            info = v.states[s]
            if c >= 0 and info is not None and info not in members[c]:
                members[c].append(info)
        events = {
            (mapping[s], a, mapping[t])
            for (s, a, t), w in zip(v.lts.transitions, v.world, strict=True)
            if w and mapping[s] >= 0
        }
        world = tuple(tr in events for tr in q.transitions)
        return Drawing(q, tuple(tuple(m) for m in members), world, v.root)


@dataclass(frozen=True)
class Options:
    project: tuple[str, ...] | None = None
    highlight: int | None = None
    marked: frozenset[int] = field(default_factory=frozenset)
    title: str = ""


def _q(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def running_set(info: StateInfo, root: str, project: tuple[str, ...] | None = None) -> str:
    """What a state shows: ``idle``, ``done``, ``failed``, or ``{paths}`` of the running
    instances below the root (those matching ``project`` only, when given)."""
    if info.root is RootStatus.IDLE:
        return "idle"
    if info.root.ended:
        return info.root.value
    prefix = root + "."
    paths = sorted(p[len(prefix):] for p in info.running if p.startswith(prefix))
    if project is not None:
        pats = [glob(p) for p in project]
        paths = [p for p in paths if any(m.fullmatch(p) for m in pats)]
    return "{" + ", ".join(paths) + "}"


def _edge_label(label: str) -> str:
    # Collapsed reactions ("e / {r1, r2}") read better on lines of their own.
    head, sep, rest = label.partition(" / ")
    if not sep or rest == "{}":
        return head
    return head + "\n" + rest.replace(", ", ",\n")


def _nodes(d: Drawing, o: Options, prefix: str) -> list[str]:
    g = d.lts
    has_out = {s for s, _a, _t in g.transitions}
    lines: list[str] = []
    for s in range(g.n_states):
        infos = d.members[s]
        texts = list(dict.fromkeys(running_set(i, d.root, o.project) for i in infos))
        attrs: list[str] = []
        if infos and not any(i.stable or i.root is RootStatus.IDLE for i in infos):
            tip = " | ".join(texts)
            attrs += ['shape=point', 'width=0.09', f'color={REACTION}', f'tooltip={_q(f"{s}: {tip}")}']
        else:
            final = (infos and all(i.root.ended for i in infos)) or s not in has_out
            body = "\n".join(texts) if texts else ""
            label = f"{s}\n{body}" if body else str(s)
            attrs += ['shape=box', 'style="rounded"', f"label={_q(label)}"]
            if final:
                attrs.append("peripheries=2")
        if o.highlight == s:
            attrs = [a for a in attrs if not a.startswith("style=")]
            style = "filled" if attrs[0] == "shape=point" else '"rounded,filled"'
            attrs += [f"style={style}", f'fillcolor="{HIGHLIGHT}"', "penwidth=2"]
            if attrs[0] == "shape=point":
                attrs.append("width=0.2")
        lines.append(f"    {prefix}{s} [{', '.join(attrs)}];")
    lines.append(f'    {prefix}start [shape=point, width=0.05, label=""];')
    lines.append(f"    {prefix}start -> {prefix}{g.initial};")
    for i, ((s, a, t), w) in enumerate(zip(g.transitions, d.world, strict=True)):
        colour = WORLD if w else REACTION
        attrs = [f"label={_q(_edge_label(a))}", f"color={_q(colour)}", f"fontcolor={_q(colour)}"]
        if w:
            attrs.append("penwidth=1.8")
        if a == TAU:
            attrs.append("style=dashed")
        if i in o.marked:
            attrs = [x for x in attrs if not x.startswith(("color", "fontcolor", "penwidth"))]
            attrs += [f'color="{MARK}"', f'fontcolor="{MARK}"', "penwidth=3"]
        lines.append(f"    {prefix}{s} -> {prefix}{t} [{', '.join(attrs)}];")
    return lines


_HEAD = [
    "  rankdir=LR;",
    '  graph [fontname="Helvetica", fontsize=11];',
    '  node [fontname="Helvetica", fontsize=10];',
    '  edge [fontname="Helvetica", fontsize=9];',
]
_LEGEND = "bold blue: controller events;  grey: supervisor reactions;  dashed: tau"


def to_dot(d: Drawing, o: Options = Options()) -> str:
    """The Graphviz text of one drawing (see the module docstring)."""
    title = f"{o.title}\n" if o.title else ""
    out = ["digraph lts {", *_HEAD, f"  label={_q(title + _LEGEND)}; labelloc=t;"]
    out += _nodes(d, o, "s")
    out.append("}")
    return "\n".join(out) + "\n"


def side_by_side(left: Drawing, lo: Options, right: Drawing, ro: Options, title: str = "") -> str:
    """Two drawings in one picture, each in a box titled by its :attr:`Options.title`."""
    out = ["digraph compare {", *_HEAD, "  compound=true;"]
    out.append(f"  label={_q((title + chr(10) if title else '') + _LEGEND)}; labelloc=t;")
    # With rankdir=LR, dot stacks clusters bottom-up in the order given: the right one first
    # puts the left one on top.
    for tag, d, o in (("b", right, ro), ("a", left, lo)):
        out.append(f"  subgraph cluster_{tag} {{")
        out.append(f'    label={_q(o.title)}; color="gray70"; style=rounded;')
        out += _nodes(d, o, f"{tag}_s")
        out.append("  }")
    out.append("}")
    return "\n".join(out) + "\n"


def trace_path(g: GenericLts, trace: Sequence[str], weak: bool) -> tuple[list[int], int]:
    """The transitions of a shortest run of ``g`` doing ``trace`` (``tau`` steps in between
    when ``weak``), or of its longest prefix that ``g`` can do; and the state it ends in."""
    start = (g.initial, 0)
    parent: dict[tuple[int, int], tuple[tuple[int, int], int] | None] = {start: None}
    queue = deque([start])
    best = start
    while queue:
        s, k = node = queue.popleft()
        if k > best[1]:
            best = node
        if k == len(trace):
            break
        for i, (src, a, t) in enumerate(g.transitions):
            if src != s:
                continue
            nxt = (t, k + 1) if a == trace[k] else (t, k) if weak and a == TAU else None
            if nxt is not None and nxt not in parent:
                parent[nxt] = (node, i)
                queue.append(nxt)
    path: list[int] = []
    cur = parent[best]
    while cur is not None:
        prev, i = cur
        path.append(i)
        cur = parent[prev]
    return path[::-1], best[0]

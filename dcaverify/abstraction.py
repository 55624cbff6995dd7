"""What a comparison or a picture sees of an LTS: views, hiding and renaming of labels.

* :class:`LabelMap` — ``--hide PATTERN`` (the label becomes ``tau``) and ``--rename
  FROM=TO``, patterns over whole labels where ``*`` matches any characters (``start(*)``,
  ``done(arm.*)``). Hiding applies to the labels as they are, then renaming to what is
  still visible; a ``*`` on both sides of a renaming carries the matched text over
  (``done(*)=end(*)``).
* :class:`View` — the three views of the README's table of algebraic laws: ``exact`` (every
  label), ``events`` (only the controller events and the root's ``done``/``fail``; the
  supervisors' ``start``/``stop`` and the groups' ends become ``tau``), ``unordered``
  (each reaction chain ``e, r1, …, rk`` is one step labelled ``e / {r1, …, rk}``: what
  happens, not in which order the supervisors say it; a reaction that never ends leads to
  a state that diverges).
* :func:`view` applies a view and a :class:`LabelMap` to an explored
  :class:`~semantics.lts.Lts` and keeps, for pictures, what each state is and which steps
  are controller events (:class:`Viewed`); :func:`view_generic` does the same for an LTS
  read from an ``.aut`` file, which has only the ``exact`` view.
"""

from __future__ import annotations

import enum
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

from dcaverify.bisim.generic import TAU, GenericLts
from semantics.lts import LabelKind, Lts, StateInfo

__all__ = ["LabelMap", "LabelMapError", "View", "Viewed", "glob", "view", "view_generic"]


class LabelMapError(ValueError):
    """A malformed ``--hide``/``--rename`` argument; the message says how to write it."""


def glob(pattern: str) -> re.Pattern[str]:
    """A pattern over labels or paths: ``*`` matches any characters (one group each)."""
    return re.compile("".join("(.*)" if ch == "*" else re.escape(ch) for ch in pattern))


@dataclass(frozen=True)
class LabelMap:
    """Hidden label patterns and renamings ``(from, to)`` (see the module docstring)."""

    hide: tuple[str, ...] = ()
    rename: tuple[tuple[str, str], ...] = ()

    @staticmethod
    def parse(hide: Sequence[str] = (), rename: Sequence[str] = ()) -> LabelMap:
        """From command-line arguments: each ``hide`` a pattern (or several, comma-separated
        outside parentheses), each ``rename`` ``FROM=TO``; :class:`LabelMapError` otherwise."""
        hidden: list[str] = []
        for h in hide:
            hidden.extend(p for p in _split_top(h) if p)
        pairs: list[tuple[str, str]] = []
        for r in rename:
            for item in _split_top(r):
                src, eq, dst = item.partition("=")
                if not eq or not src.strip() or not dst.strip():
                    raise LabelMapError(f"bad renaming {item!r}: write FROM=TO, e.g. 'done(a)=done(b)'")
                src, dst = src.strip(), dst.strip()
                if "*" in dst and dst.count("*") != src.count("*"):
                    raise LabelMapError(
                        f"bad renaming {item!r}: TO may use * only as often as FROM does "
                        "(each * carries what FROM's matched)"
                    )
                pairs.append((src, dst))
        return LabelMap(tuple(hidden), tuple(pairs))

    @property
    def identity(self) -> bool:
        return not self.hide and not self.rename

    @cached_property
    def _compiled(self) -> tuple[tuple[re.Pattern[str], ...], tuple[tuple[re.Pattern[str], str], ...]]:
        return tuple(glob(h) for h in self.hide), tuple((glob(a), b) for a, b in self.rename)

    def __call__(self, label: str) -> str:
        if label == TAU:
            return label
        hidden, renames = self._compiled
        if any(p.fullmatch(label) for p in hidden):
            return TAU
        for pat, dst in renames:
            m = pat.fullmatch(label)
            if m is not None:
                parts = iter(m.groups())
                return "".join(next(parts, "") if ch == "*" else ch for ch in dst)
        return label

    def unused(self, labels: frozenset[str]) -> list[str]:
        """The patterns that match none of ``labels`` (likely typos)."""
        hidden, renames = self._compiled
        out = [h for h, p in zip(self.hide, hidden, strict=True) if not any(p.fullmatch(a) for a in labels)]
        out += [f"{a}={b}" for (a, b), (p, _) in zip(self.rename, renames, strict=True)
                if not any(p.fullmatch(x) for x in labels)]
        return out


def _split_top(text: str) -> list[str]:
    """Split at commas that are not inside parentheses (``start(a),stop(*)``)."""
    parts: list[str] = []
    depth, cur = 0, list[str]()
    for ch in text:
        if ch == "," and depth == 0:
            parts.append("".join(cur).strip())
            cur = []
            continue
        depth += (ch == "(") - (ch == ")")
        cur.append(ch)
    parts.append("".join(cur).strip())
    return parts


class View(enum.Enum):
    EXACT = "exact"
    EVENTS = "events"
    UNORDERED = "unordered"

    @staticmethod
    def parse(text: str) -> View:
        try:
            return View(text.strip().lower())
        except ValueError:
            raise ValueError(f"unknown view {text!r}; choose one of: exact, events, unordered") from None


@dataclass(frozen=True)
class Viewed:
    """An LTS as seen: ``states[s]`` says what state ``s`` is (``None``: a state the view
    made up, or the LTS came from an ``.aut`` file) and ``world[i]`` whether transition
    ``i`` of ``lts`` starts with a controller event."""

    lts: GenericLts
    states: tuple[StateInfo | None, ...]
    world: tuple[bool, ...]
    root: str = "main"


def view_generic(lts: GenericLts, labels: LabelMap = LabelMap()) -> Viewed:
    """An ``.aut`` LTS with ``labels`` applied (it has no other view: nothing says which
    steps are controller events)."""
    g = lts.relabel(labels) if not labels.identity else lts
    return Viewed(g, (None,) * g.n_states, (False,) * len(g.transitions))


def view(
    lts: Lts, which: View, name: Callable[[str], str] = lambda a: a, labels: LabelMap = LabelMap()
) -> Viewed:
    """``lts`` through view ``which``; ``name`` rewrites each §3 label first (e.g. paths
    relative to the root), then ``labels`` hides and renames. Only the reachable part is
    kept, in the order of ``lts``'s states."""
    def shown(i: int) -> str:
        return labels(name(str(lts.transitions[i].label)))

    trans: list[tuple[int, str, int]] = []
    world: list[bool] = []
    extra = 0
    if which is View.EXACT or which is View.EVENTS:
        for i, t in enumerate(lts.transitions):
            keep = which is View.EXACT or t.world or (
                t.label.kind in (LabelKind.DONE, LabelKind.FAIL) and t.label.instance == lts.root
            )
            trans.append((t.src, shown(i) if keep else TAU, t.dst))
            world.append(t.world)
    elif which is View.UNORDERED:
        livelock = lts.n_states  # where a reaction that never ends leads
        starts = [lts.initial] + [s for s, info in enumerate(lts.states) if info.stable]
        for s in dict.fromkeys(starts):
            for ti in lts.out[s]:
                t = lts.transitions[ti]
                parts = [shown(ti)]
                cur, seen = t.dst, {s}
                while not lts.states[cur].stable and cur not in seen:
                    seen.add(cur)
                    (nxt,) = lts.out[cur]  # inside a chain: exactly one successor
                    parts.append(shown(nxt))
                    cur = lts.transitions[nxt].dst
                head = parts[0] if t.world and parts[0] != TAU else "react"
                rest = [p for p in parts[(1 if t.world else 0):] if p != TAU]
                if lts.states[cur].stable:
                    label = TAU if head == "react" and not rest else f"{head} / {{{', '.join(sorted(rest))}}}"
                    trans.append((s, label, cur))
                else:
                    trans.append((s, f"{head} / loop {{{', '.join(sorted(set(rest)))}}}", livelock))
                    extra = 1
                world.append(t.world)
        if extra:
            trans.append((livelock, TAU, livelock))
            world.append(False)
    else:  # pragma: no cover - exhaustive over View
        raise AssertionError(which)
    infos: list[StateInfo | None] = [*lts.states, *([None] * extra)]
    return _reachable(GenericLts(lts.initial, lts.n_states + extra, tuple(trans)), infos, world, lts.root)


def _reachable(g: GenericLts, infos: Sequence[StateInfo | None], world: Sequence[bool], root: str) -> Viewed:
    """Drop the states the view made unreachable (inside collapsed chains), keeping the
    others in their order, so that an ``exact`` view numbers states as the LTS does."""
    seen = {g.initial}
    stack = [g.initial]
    while stack:
        for _a, t in g.out[stack.pop()]:
            if t not in seen:
                seen.add(t)
                stack.append(t)
    index = {s: i for i, s in enumerate(sorted(seen))}
    keep = [k for k, (s, _a, _t) in enumerate(g.transitions) if s in index]
    trans = tuple((index[g.transitions[k][0]], g.transitions[k][1], index[g.transitions[k][2]]) for k in keep)
    return Viewed(
        GenericLts(index[g.initial], len(index), trans),
        tuple(infos[s] for s in sorted(seen)),
        tuple(world[k] for k in keep),
        root,
    )

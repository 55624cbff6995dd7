"""What the law tests share: random linear terms with controller behaviours, spec text
built from them, and three views of a spec's LTS to compare laws under.

Views (all compared modulo branching bisimulation):

* ``exact`` — the LTS with every §3 label (what ``--aut`` exports);
* ``unordered`` — each reaction chain ``e, r1, …, rk`` becomes one step labelled by ``e``
  and the multiset of ``r1 … rk``: what happens, not in which order the supervisors say it;
* ``events`` — only the controller events and the root's end are visible (every
  ``start``/``stop`` and group ``done``/``fail`` below the root is internal): what the
  world can do and how the whole ends.
"""

from __future__ import annotations

from dataclasses import dataclass

from hypothesis import strategies as st

from dcaverify.bisim.generic import TAU, GenericLts, from_lts
from semantics.explore import explore
from semantics.frontend import load_text
from semantics.lts import LabelKind, Lts

NAMES = tuple("abcdefgh")
TERMINATIONS = ("terminates", "may terminate", "runs forever")
VIEWS = ("exact", "unordered", "events")


@dataclass(frozen=True)
class Behaviour:
    """A controller's termination clause and whether it may fail; ``termination ==
    "instant"`` makes the name an empty process group instead, which ends ✓ as soon as it
    starts (the one way two sides of ``#`` can end in the same reaction without sharing
    an instance)."""

    termination: str
    may_fail: bool = False

    @property
    def instant(self) -> bool:
        return self.termination == INSTANT

    def declaration(self, name: str) -> str:
        if self.instant:
            return f"process C{name}() {{ }}"
        fail = " may fail;" if self.may_fail else ""
        return f"controller C{name}(h) {{ {self.termination};{fail} }}"

    def instance(self, name: str) -> str:
        return f"{name} instof C{name}();" if self.instant else f'{name} instof C{name}("h");'


INSTANT = "instant"


def behaviours(allow_forever: bool = True, allow_instant: bool = False) -> st.SearchStrategy[Behaviour]:
    terms = TERMINATIONS if allow_forever else TERMINATIONS[:2]
    if allow_instant:
        terms = (*terms, INSTANT)
    return st.builds(Behaviour, st.sampled_from(terms), st.booleans())


OPS = (",", ";", "#", ":", ":;")


@st.composite
def linear_terms(draw: st.DrawFn, names: list[str], ops: tuple[str, ...] = OPS) -> str:
    """A fully parenthesised term using each of ``names`` exactly once, in random shape."""
    if len(names) == 1:
        return names[0]
    cut = draw(st.integers(1, len(names) - 1))
    left = draw(linear_terms(names[:cut], ops))
    right = draw(linear_terms(names[cut:], ops))
    return f"({left} {draw(st.sampled_from(ops))} {right})"


@st.composite
def operands(
    draw: st.DrawFn,
    k: int,
    max_leaves: int = 2,
    may_fail: bool = True,
    allow_instant: bool = False,
    ops: tuple[str, ...] = OPS,
) -> tuple[list[str], dict[str, Behaviour]]:
    """``k`` terms P, Q, … over disjoint instance names (1..``max_leaves`` leaves each, built
    with ``ops``) and a behaviour for every name (none may fail unless ``may_fail``)."""
    pool = list(NAMES)
    terms: list[str] = []
    used: list[str] = []
    for _ in range(k):
        n = draw(st.integers(1, max_leaves))
        mine, pool = pool[:n], pool[n:]
        used += mine
        terms.append(draw(linear_terms(mine, ops)))
    beh = {name: draw(behaviours(allow_instant=allow_instant)) for name in used}
    if not may_fail:
        beh = {n: Behaviour(b.termination, False) for n, b in beh.items()}
    return terms, beh


def spec_text(term: str, beh: dict[str, Behaviour]) -> str:
    """A spec with one controller (or empty group) per name, instance ``x`` of type ``Cx``,
    and root ``main``."""
    decls = "\n".join(b.declaration(n) for n, b in sorted(beh.items()))
    insts = " ".join(b.instance(n) for n, b in sorted(beh.items()))
    return f"{decls}\nprocess main() {{\n    instantiated_processes {{ {insts} }}\n" \
           f"    internal_event_actions {{ {term} }}\n}}\n"


def lts_of(term: str, beh: dict[str, Behaviour]) -> Lts:
    result = load_text(spec_text(term, beh))
    assert result.model is not None, [d.message for d in result.diagnostics]
    lts = explore(result.model, max_states=50_000)
    assert lts.complete
    return lts


def view(lts: Lts, name: str) -> GenericLts:
    """The LTS as seen through view ``name`` (see the module docstring)."""
    if name == "exact":
        return from_lts(lts)
    if name == "events":
        def keep(t_world: bool, label: str, kind: LabelKind, inst: str) -> str:
            if t_world or (kind in (LabelKind.DONE, LabelKind.FAIL) and inst == lts.root):
                return label
            return TAU

        return GenericLts(
            lts.initial,
            lts.n_states,
            tuple((t.src, keep(t.world, str(t.label), t.label.kind, t.label.instance), t.dst)
                  for t in lts.transitions),
        )
    assert name == "unordered"
    trans: list[tuple[int, str, int]] = []
    livelock = lts.n_states  # where a reaction that never ends leads (an instantaneous loop)
    starts = [lts.initial] + [s for s, info in enumerate(lts.states) if info.stable]
    for s in dict.fromkeys(starts):
        for ti in lts.out[s]:
            t = lts.transitions[ti]
            labels = [str(t.label)]
            cur = t.dst
            seen = {s}
            while not lts.states[cur].stable and cur not in seen:
                seen.add(cur)
                (nxt,) = lts.out[cur]  # inside a chain: exactly one successor
                labels.append(str(lts.transitions[nxt].label))
                cur = lts.transitions[nxt].dst
            head, rest = (labels[0], labels[1:]) if t.world else ("react", labels)
            if lts.states[cur].stable:
                trans.append((s, f"{head} / {{{', '.join(sorted(rest))}}}", cur))
            else:  # a reaction that never ends: what it does for ever, as a set
                trans.append((s, f"{head} / loop {{{', '.join(sorted(set(rest)))}}}", livelock))
    trans.append((livelock, TAU, livelock))
    return GenericLts(lts.initial, lts.n_states + 1, tuple(trans))

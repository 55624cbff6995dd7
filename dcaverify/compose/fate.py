"""What the product of a part's operands knows about one combination, and what the part's
ends lead to (docs/compositional.md, "Non-termination", "Non-termination of a root `:` and
`:;`").

A combination (one local part per operand) can end the decomposed term ✓ iff every operand
of some side can end ✓ (``P , Q`` is ✓ iff both are; a ``#`` is its winner's, and either side
can win while the other stays put), and ✗ iff every operand of some side can end and one
of them ✗: :class:`State` accumulates these flags operand by operand, per side. A
:class:`Fate` says which of those ends leave the root able to end — for a part of a root
``;``, ``:`` or ``:;`` — so that :meth:`State.doomed` is the flat check's "cannot end the
root", and which lead back through the other part of a ``:;`` (:meth:`State.merged`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["ROOT", "Fate", "State", "advance", "start_state"]


@dataclass(frozen=True)
class Fate:
    """What an end of the decomposed term leads to, when it is a part of a root ``;``, ``:``
    or ``:;`` (docs/compositional.md, "Non-termination of a root `:` and `:;`"): whether after a
    ✓ (a ✗) end of the part the root can still end — a state of the part is doomed iff it
    can reach neither such end — and whether a ✓ (a ✗) end leads back, through the other
    part of a ``:;``, to the first part's start: a product component that can reach such an
    end lies in the one flat component through both parts (:mod:`dcaverify.compose.loop`),
    not on its own. A root, or a part whose every end leaves the root able to end: the
    default."""

    ok_ends: bool = True
    fail_ends: bool = True
    ok_loops: bool = False
    fail_loops: bool = False


#: a root's fate (or a part's whose every end leaves the root able to end)
ROOT = Fate()


@dataclass(frozen=True)
class State:
    """The accumulated flags of a combination, per side of the root's ``#`` (one side for a
    plain ``,``; an empty side has none set): every operand can reach a ✓ end, every
    operand can reach an end, some operand can reach a ✗ end, every operand has ended; and
    over all operands: a declared group, a loose controller, how many special parts (0, 1,
    2 = more)."""

    ok: tuple[bool, bool]
    end: tuple[bool, bool]
    fail: tuple[bool, bool]
    ended: tuple[bool, bool]
    grouped: bool = False
    loose: bool = False
    special: int = 0

    @property
    def can_ok(self) -> bool:
        # `P , Q` ends ✓ iff both do; a `#` as its winner does (either side can win while the
        # other stays put)
        return self.ok[0] or self.ok[1]

    @property
    def can_fail(self) -> bool:
        # every operand of a side ends, one of them ✗ (each independently of the others)
        return (self.end[0] and self.fail[0]) or (self.end[1] and self.fail[1])

    def doomed(self, fate: Fate) -> bool:
        """No end of the term that leaves the root able to end is reachable."""
        return not ((fate.ok_ends and self.can_ok) or (fate.fail_ends and self.can_fail))

    def merged(self, fate: Fate) -> bool:
        """The combination lies in the flat component through both parts of a ``:;``."""
        return (fate.ok_loops and self.can_ok) or (fate.fail_loops and self.can_fail)

    @property
    def final(self) -> bool:
        return self.ended[0] or self.ended[1]


def advance(
    st: State,
    side: int,
    can_ok: bool,
    can_fail: bool,
    ended: bool,
    grouped: bool = False,
    loose: bool = False,
    special: int = 0,
) -> State:
    """``st`` with one more operand of ``side``: whether it can end ✓, ✗, and has ended (and
    whether a declared group or a loose controller runs throughout it, how many special
    parts it brings)."""
    ok, end, fail, done = st.ok, st.end, st.fail, st.ended
    can_end = can_ok or can_fail
    # built directly, not by `replace`: the product's programme calls this per combination
    if side == 0:
        ok, end = (ok[0] and can_ok, ok[1]), (end[0] and can_end, end[1])
        fail, done = (fail[0] or can_fail, fail[1]), (done[0] and ended, done[1])
    else:
        ok, end = (ok[0], ok[1] and can_ok), (end[0], end[1] and can_end)
        fail, done = (fail[0], fail[1] or can_fail), (done[0], done[1] and ended)
    return State(ok, end, fail, done, st.grouped or grouped, st.loose or loose, min(2, st.special + special))


def start_state(sides: Sequence[int]) -> State:
    """The flags before any operand (``sides``: each operand's side)."""
    # an empty side can reach no end and has not ended (a plain `,` has one side)
    has = (any(s == 0 for s in sides), any(s == 1 for s in sides))
    return State(has, has, (False, False), has)

"""Name suggestions for elaboration diagnostics ("did you mean `opengrip` ...?").

A name written where an instance belongs is matched against the group's instances by
similarity to the instance name, to its type name, and to its type combined with its
string arguments: ``OpenGripper`` names nothing, but ``opengrip instof
GripperControl(host3, "open")`` is what the author meant (``"open"`` + ``Gripper``).
All comparisons are case-insensitive; scores are :class:`difflib.SequenceMatcher`
ratios in ``[0, 1]``.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

#: Below this score a candidate is not suggested.
INSTANCE_CUTOFF = 0.6
#: An unknown type this close to a defined type is a misspelling (E0202), not an
#: undeclared controller (W0001): ``DistDetector`` for ``DistanceDetector`` scores 0.86.
TYPE_CUTOFF = 0.8

_WORD = re.compile(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|[0-9]+")


def words(name: str) -> list[str]:
    """Split ``GripperControl`` / ``lbl_1`` into lower-case words: ``["gripper", "control"]``."""
    return [w.lower() for w in _WORD.findall(name)]


def ratio(a: str, b: str) -> float:
    return difflib.SequenceMatcher(None, a.lower(), b.lower(), autojunk=False).ratio()


#: Score of an abbreviation: every word of one name is a prefix of the matching word of
#: the other (``DistDetector`` / ``DistanceDetector``, ``MotionCtrl`` / ``MotionControl``
#: do not quite: ``ctrl`` is no prefix of ``control``).
ABBREVIATION_SCORE = 0.95


#: Score of two names that differ by one swap of adjacent letters (``Stpe`` / ``Step``):
#: difflib rates that 0.75 for a short name, although it is the commonest typing slip.
TRANSPOSITION_SCORE = 0.9


def transposed(a: str, b: str) -> bool:
    """Whether ``a`` is ``b`` with two adjacent, different letters swapped (case-insensitive)."""
    x, y = a.lower(), b.lower()
    if len(x) != len(y) or len(x) < 3:
        return False
    diff = [i for i, (p, q) in enumerate(zip(x, y, strict=True)) if p != q]
    return len(diff) == 2 and diff[1] == diff[0] + 1 and x[diff[0]] == y[diff[1]] and x[diff[1]] == y[diff[0]]


def similarity(a: str, b: str) -> float:
    """How alike two names are: the difflib ratio, raised for word-by-word abbreviations
    and for one swap of adjacent letters."""
    score = ratio(a, b)
    if transposed(a, b):
        score = max(score, TRANSPOSITION_SCORE)
    wa, wb = words(a), words(b)
    if (
        wa
        and len(wa) == len(wb)
        and all(x.startswith(y) or y.startswith(x) for x, y in zip(wa, wb, strict=True))
    ):
        score = max(score, ABBREVIATION_SCORE)
    return score


@dataclass(frozen=True)
class InstanceInfo:
    """What a hint may say about an instance of the enclosing group."""

    name: str
    type_name: str
    string_args: tuple[str, ...] = ()

    def descriptors(self) -> list[str]:
        out = [self.name, self.type_name]
        type_words = words(self.type_name)
        for arg in self.string_args:
            # "open" + GripperControl -> "opengrippercontrol", "opengripper"
            out.append(arg + self.type_name)
            if type_words:
                out.append(arg + type_words[0])
                out.append(type_words[0] + arg)
        return out

    def score(self, query: str) -> float:
        if not query:
            return 0.0
        return max(similarity(query, d) for d in self.descriptors())


def best_instance(query: str, candidates: Sequence[InstanceInfo]) -> InstanceInfo | None:
    """The candidate most like ``query`` (ties: declaration order), or ``None`` below the cutoff."""
    best: InstanceInfo | None = None
    best_score = INSTANCE_CUTOFF
    for cand in candidates:
        s = cand.score(query)
        if s > best_score or (best is None and s >= best_score):
            best, best_score = cand, s
    return best


def closest(query: str, names: Iterable[str], cutoff: float = INSTANCE_CUTOFF) -> str | None:
    """The name in ``names`` most like ``query`` (case-insensitive), or ``None``."""
    best: str | None = None
    best_score = cutoff
    for name in names:
        if name == query:
            continue
        s = similarity(query, name)
        if s > best_score or (best is None and s >= best_score):
            best, best_score = name, s
    return best


def quoted_list(names: Sequence[str], limit: int = 8) -> str:
    """```a`, `b` and `c``` (at most ``limit`` names, then "and N more")."""
    shown = [f"`{n}`" for n in names[:limit]]
    if len(names) > limit:
        return ", ".join(shown) + f" and {len(names) - limit} more"
    if len(shown) <= 1:
        return "".join(shown)
    return ", ".join(shown[:-1]) + " and " + shown[-1]

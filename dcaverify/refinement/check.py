"""Refinement checks in FDR's three models, and trace equivalences, with checked counterexamples.

``SPEC ⊑ IMPL`` (IMPL refines SPEC) in

* the **traces** model (``T``): every trace of IMPL is a trace of SPEC;
* the **stable failures** model (``F``): also, whatever IMPL refuses in a stable state
  after a trace, SPEC can refuse in a stable state after that trace;
* the **failures-divergences** model (``FD``): also, IMPL diverges (can do internal steps
  for ever) only after a trace after which SPEC may diverge; after such a trace SPEC is
  chaos (anything goes), as in FDR.

The algorithm is FDR's (Roscoe, *Understanding Concurrent Systems*, 2010, ch. 8): SPEC is
normalised (:mod:`dcaverify.refinement.normal`) and the pairs (SPEC node, IMPL state) are
explored breadth-first from the initial pair, so the first violation found has a
shortest trace. Each counterexample is replayed on both LTSs (:func:`confirm`) before it
is returned.

Trace equivalence (``τ`` an ordinary label) and weak trace equivalence (τ-steps aside)
are trace refinement both ways (:func:`trace_equivalent`).
"""

from __future__ import annotations

import enum
from collections import deque
from dataclasses import dataclass

from dcaverify.bisim.generic import TAU, GenericLts
from dcaverify.refinement.normal import Node, Normaliser

__all__ = [
    "Counterexample",
    "RefinementModel",
    "RefinementResult",
    "TraceKind",
    "TraceResult",
    "Violation",
    "confirm",
    "refines",
    "trace_equivalent",
]


class RefinementModel(enum.Enum):
    """FDR's semantic models."""

    TRACES = "T"
    FAILURES = "F"
    FAILURES_DIVERGENCES = "FD"

    @staticmethod
    def parse(text: str) -> RefinementModel:
        key = text.strip().upper()
        aliases = {
            "T": RefinementModel.TRACES,
            "TRACES": RefinementModel.TRACES,
            "F": RefinementModel.FAILURES,
            "FAILURES": RefinementModel.FAILURES,
            "STABLE-FAILURES": RefinementModel.FAILURES,
            "FD": RefinementModel.FAILURES_DIVERGENCES,
            "FAILURES-DIVERGENCES": RefinementModel.FAILURES_DIVERGENCES,
        }
        if key not in aliases:
            raise ValueError(f"unknown refinement model {text!r}; choose one of: T, F, FD")
        return aliases[key]

    @property
    def description(self) -> str:
        return {
            RefinementModel.TRACES: "traces",
            RefinementModel.FAILURES: "stable failures",
            RefinementModel.FAILURES_DIVERGENCES: "failures-divergences",
        }[self]


class TraceKind(enum.Enum):
    """The trace equivalences of ``dca equiv``."""

    #: Equal sets of traces, τ an ordinary label.
    TRACE = "trace"
    #: Equal sets of visible traces (τ-steps aside).
    WEAK_TRACE = "weak-trace"

    def __str__(self) -> str:
        return self.value

    @property
    def description(self) -> str:
        return {TraceKind.TRACE: "trace equivalence", TraceKind.WEAK_TRACE: "weak trace equivalence"}[self]

    @property
    def weak(self) -> bool:
        return self is TraceKind.WEAK_TRACE


class Violation(enum.Enum):
    TRACE = "trace"
    REFUSAL = "refusal"
    DIVERGENCE = "divergence"


@dataclass(frozen=True)
class Counterexample:
    """Why IMPL does not refine SPEC.

    ``TRACE``: IMPL can do ``trace`` (visible labels), SPEC cannot (it can do ``trace[:-1]``).
    ``REFUSAL``: after ``trace`` IMPL reaches a stable state that refuses ``refusal``; no
    stable state SPEC reaches after ``trace`` refuses it (each offers one of ``spec_offers``).
    ``DIVERGENCE``: after ``trace`` IMPL can diverge and SPEC cannot.
    """

    violation: Violation
    trace: tuple[str, ...]
    refusal: frozenset[str] = frozenset()
    spec_offers: tuple[frozenset[str], ...] = ()


@dataclass(frozen=True)
class RefinementResult:
    holds: bool
    model: RefinementModel
    counterexample: Counterexample | None = None

    def explain(self, spec: str = "SPEC", impl: str = "IMPL") -> str:
        """The verdict in words."""
        rel = f"{impl} refines {spec}" if self.holds else f"{impl} does not refine {spec}"
        head = f"{rel} ({self.model.description})"
        c = self.counterexample
        if c is None:
            return head
        after = f"after {', '.join(c.trace[:-1] if c.violation is Violation.TRACE else c.trace)}"
        if after == "after ":
            after = "initially"
        if c.violation is Violation.TRACE:
            why = f"{after}, {impl} can do {c.trace[-1]} and {spec} cannot"
        elif c.violation is Violation.REFUSAL:
            offers = " or ".join("{" + ", ".join(sorted(o)) + "}" for o in c.spec_offers) or "nothing stable"
            refused = "{" + ", ".join(sorted(c.refusal)) + "}"
            why = (
                f"{after}, {impl} can refuse {refused} in a stable state; "
                f"{spec} cannot: it offers {offers}"
            )
        else:
            why = f"{after}, {impl} can diverge (internal steps for ever) and {spec} cannot"
        return f"{head}\n{why}"


def refines(
    spec: GenericLts, impl: GenericLts, model: RefinementModel, internal: str | None = TAU
) -> RefinementResult:
    """Whether ``impl`` refines ``spec`` in ``model``; if not, a shortest counterexample,
    replayed on both (``internal=None``: ``tau`` is visible, for strong traces)."""
    spec.validate()
    impl.validate()
    norm = Normaliser(spec, internal)
    imp = Normaliser(impl, internal)
    alphabet = frozenset(a for a in spec.labels | impl.labels if a != internal)
    failures = model is not RefinementModel.TRACES
    fd = model is RefinementModel.FAILURES_DIVERGENCES

    Pair = tuple[Node, int]
    start: Pair = (norm.start(), impl.initial)
    parent: dict[Pair, tuple[Pair, str | None] | None] = {start: None}
    queue = deque([start])

    def trace_to(p: Pair) -> tuple[str, ...]:
        out: list[str] = []
        cur = parent[p]
        while cur is not None:
            prev, label = cur
            if label is not None:
                out.append(label)
            cur = parent[prev]
        return tuple(reversed(out))

    found: Counterexample | None = None
    while queue and found is None:
        pair = queue.popleft()
        node, s = pair
        if fd and norm.divergent(node):
            continue  # SPEC may diverge here: chaos, IMPL may do anything from now on
        if fd and imp.diverges(s):
            found = Counterexample(Violation.DIVERGENCE, trace_to(pair))
            break
        if failures and imp.stable(s):
            refusal = alphabet - imp.offers(s)
            if not norm.can_refuse(node, refusal):
                accs = norm.acceptances(node)
                # Only the labels SPEC might offer matter: the rest it refuses anyway, and
                # what is left still meets every offer of SPEC's.
                needed = frozenset().union(*accs) if accs else frozenset()
                found = Counterexample(
                    Violation.REFUSAL, trace_to(pair), refusal & needed, tuple(sorted(accs, key=sorted))
                )
                break
        for a, t in impl.out[s]:
            if imp.is_internal(a):
                nxt: Pair = (node, t)
                label: str | None = None
            else:
                after = norm.after(node, a)
                if not after:
                    found = Counterexample(Violation.TRACE, (*trace_to(pair), a))
                    break
                nxt, label = (after, t), a
            if nxt not in parent:
                parent[nxt] = (pair, label)
                queue.append(nxt)
    result = RefinementResult(found is None, model, found)
    if found is not None and not confirm(spec, impl, result, internal):  # pragma: no cover - a bug
        raise AssertionError(f"internal error: the counterexample {found} does not replay")
    return result


def confirm(spec: GenericLts, impl: GenericLts, result: RefinementResult, internal: str | None = TAU) -> bool:
    """Replay ``result``'s counterexample on both LTSs: True when it shows what it claims."""
    c = result.counterexample
    if c is None:
        return result.holds
    ns, ni = Normaliser(spec, internal), Normaliser(impl, internal)
    if c.violation is Violation.TRACE:
        return bool(ni.walk(c.trace)) and bool(ns.walk(c.trace[:-1])) and not ns.walk(c.trace)
    at_impl, at_spec = ni.walk(c.trace), ns.walk(c.trace)
    if not at_impl:
        return False
    if c.violation is Violation.REFUSAL:
        impl_refuses = any(ni.stable(s) and not (ni.offers(s) & c.refusal) for s in at_impl)
        return impl_refuses and not ns.can_refuse(at_spec, c.refusal)
    # Divergence: IMPL diverges after the trace; SPEC does not, nor after any prefix
    # (else it would be chaos there).
    spec_ok = all(not ns.divergent(ns.walk(c.trace[:i])) for i in range(len(c.trace) + 1))
    return any(ni.diverges(s) for s in at_impl) and spec_ok and bool(at_spec)


@dataclass(frozen=True)
class TraceResult:
    """The answer of :func:`trace_equivalent`: when the trace sets differ, ``trace`` is in
    the set of side ``side`` (0 or 1) and not in the other's."""

    equivalent: bool
    trace: tuple[str, ...] = ()
    side: int = 0


def trace_equivalent(a: GenericLts, b: GenericLts, kind: TraceKind) -> TraceResult:
    """Whether ``a`` and ``b`` have the same (visible, for ``WEAK_TRACE``) traces; if not, a
    shortest trace one has and the other has not (the shorter of the two directions)."""
    internal = TAU if kind.weak else None
    ab = refines(a, b, RefinementModel.TRACES, internal)  # b's traces within a's
    ba = refines(b, a, RefinementModel.TRACES, internal)
    found = [(r.counterexample.trace, side) for r, side in ((ab, 1), (ba, 0)) if r.counterexample is not None]
    if not found:
        return TraceResult(True)
    trace, side = min(found, key=lambda f: (len(f[0]), f[1]))
    return TraceResult(False, trace, side)

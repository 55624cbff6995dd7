"""Hypothesis strategies for random DCA specs, shared by the semantics, verifier, SPIN
cross-check and runtime conformance tests.

A generated spec is text (so it goes through the whole front end) plus the facts the
tests need about it. Specs are small on purpose: a handful of controllers, terms of
bounded depth, at most one level of sub-groups, so that their LTSs stay tiny.
"""

from __future__ import annotations

from dataclasses import dataclass

from hypothesis import strategies as st

OPS = (",", ";", "#", ":", ":;")
TERMINATIONS = ("terminates", "may terminate", "runs forever")


@dataclass(frozen=True)
class ControllerSpec:
    """One generated controller type (one instance of it is made, named like the type in lower case)."""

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
class GeneratedSpec:
    text: str
    controllers: tuple[ControllerSpec, ...]
    term: str


@st.composite
def controller_specs(draw: st.DrawFn, name: str, allow_forever: bool = True) -> ControllerSpec:
    terms = TERMINATIONS if allow_forever else TERMINATIONS[:2]
    return ControllerSpec(
        name=name,
        termination=draw(st.sampled_from(terms)),
        may_fail=draw(st.booleans()),
        needs_input=draw(st.booleans()),
        has_output=draw(st.booleans()),
        uses=draw(st.sampled_from([None, None, None, "arm"])),
    )


def terms(names: list[str], max_depth: int = 3) -> st.SearchStrategy[str]:
    """Fully parenthesised terms over ``names``; every leaf appears at most once per draw
    is *not* guaranteed (``a, a`` is a legal spec that the concurrent-use check reports)."""
    leaf = st.sampled_from(names)
    return st.recursive(
        leaf,
        lambda inner: st.tuples(inner, st.sampled_from(OPS), inner).map(lambda t: f"({t[0]} {t[1]} {t[2]})"),
        max_leaves=2**max_depth,
    )


@st.composite
def specs(
    draw: st.DrawFn,
    min_controllers: int = 1,
    max_controllers: int = 4,
    allow_forever: bool = True,
    with_connections: bool = True,
    max_depth: int = 3,
) -> GeneratedSpec:
    """A complete spec: controller declarations, a `main` group with one instance of each,
    optional connection sets from producers to consumers, and a random term."""
    n = draw(st.integers(min_controllers, max_controllers))
    ctrls = tuple(draw(controller_specs(f"C{i}", allow_forever)) for i in range(n))
    names = [c.instance for c in ctrls]
    term = draw(terms(names, max_depth))
    producers = [c for c in ctrls if c.has_output]
    consumers = [c for c in ctrls if c.needs_input]
    conn_sections: list[str] = []
    labelled: dict[str, str] = {}
    if with_connections:
        for p in producers:
            targets = [c for c in consumers if c is not p and draw(st.booleans())]
            if targets:
                body = " ".join(f"{p.instance}, Out -> {c.instance}, In;" for c in targets)
                conn_sections.append(f"    internal_connections({p.instance}, l1) {{ {body} }}")
                labelled[p.instance] = f"{p.instance}[l1]"
    # Activate every declared set where its owner appears in the term.
    for inst, with_label in labelled.items():
        term = _replace_name(term, inst, with_label)
    decls = "\n".join(c.declaration() for c in ctrls)
    insts = " ".join(f"{c.instance} instof {c.name}(\"h1\");" for c in ctrls)
    conns = "\n".join(conn_sections)
    text = (
        f"{decls}\n"
        f"process main() {{\n"
        f"    instantiated_processes {{ {insts} }}\n"
        f"{conns}\n"
        f"    internal_event_actions {{ {term} }}\n"
        f"}}\n"
    )
    return GeneratedSpec(text=text, controllers=ctrls, term=term)


def _replace_name(term: str, name: str, replacement: str) -> str:
    import re

    return re.sub(rf"\b{re.escape(name)}\b", replacement, term)

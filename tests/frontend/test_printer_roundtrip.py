"""Round trip over random ASTs: ``parse(format_spec(ast)) == ast`` and formatting is
idempotent. The strategies build ASTs directly (not text), so every shape of tree is
tried, including ones no person would write (``a, (b, c)``, ``(a : b) : c``)."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from semantics.parse import _reference_parse, parse, parse_term
from semantics.printer import format_spec, format_term
from semantics.syntax import (
    Alias,
    Always,
    Arg,
    BinOp,
    BoolBin,
    BoolOp,
    ConnDecl,
    ConnectionsSection,
    ControllerClause,
    ControllerDecl,
    EventActionsSection,
    EventKind,
    EventPat,
    ExternalIoSection,
    Formula,
    HostSection,
    Ident,
    Import,
    InstanceDecl,
    InstancesSection,
    Item,
    MayFailClause,
    NamedProperty,
    Never,
    Not,
    NumberLit,
    Op,
    PathRef,
    PortsClause,
    Precedence,
    ProcessDecl,
    PropertiesSection,
    Property,
    Ref,
    Response,
    Running,
    RunsForever,
    Section,
    Spec,
    StateFormula,
    StringLit,
    Term,
    Termination,
    TerminationClause,
)

KEYWORDS = [
    "import", "controller", "process", "host", "instof", "instantiated_processes", "external_io",
    "internal_connections", "internal_event_actions", "inputs", "outputs", "needs", "uses",
    "terminates", "may", "terminate", "runs", "forever", "fail", "properties", "never", "always",
    "after", "eventually", "only", "formula", "running", "start", "stop", "done",
]
#: Words that begin a property, so a property cannot be named by them.
PROPERTY_STARTERS = {"runs", "never", "always", "after", "formula", "start", "stop", "done", "fail"}

names = st.one_of(
    st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,8}", fullmatch=True),
    st.sampled_from(KEYWORDS),
)
idents = names.map(Ident)
strings = st.text(max_size=12).map(StringLit)
numbers = st.from_regex(r"-?[0-9]{1,4}(\.[0-9]{1,3})?([eE][+-]?[0-9]{1,2})?", fullmatch=True).map(NumberLit)
args: st.SearchStrategy[Arg] = st.one_of(idents, strings, numbers)
small = {"max_size": 3}


def refs() -> st.SearchStrategy[Term]:
    return st.builds(Ref, idents, st.lists(idents, **small).map(tuple))


terms: st.SearchStrategy[Term] = st.recursive(
    refs(),
    lambda inner: st.builds(BinOp, st.sampled_from(list(Op)), inner, inner),
    max_leaves=12,
)

#: Terms long enough to be broken over lines (long names, many leaves), so that the line
#: breaking of ``term_lines`` is exercised, not only the one-line form.
long_names = st.one_of(
    st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{8,24}", fullmatch=True), st.sampled_from(KEYWORDS)
)
long_refs = st.builds(Ref, long_names.map(Ident), st.lists(long_names.map(Ident), **small).map(tuple))
long_terms: st.SearchStrategy[Term] = st.recursive(
    long_refs,
    lambda inner: st.builds(BinOp, st.sampled_from(list(Op)), inner, inner),
    max_leaves=24,
)

paths = st.lists(idents, min_size=1, max_size=3).map(lambda xs: PathRef(tuple(xs)))
formulas: st.SearchStrategy[StateFormula] = st.recursive(
    st.builds(Running, paths),
    lambda inner: st.one_of(
        st.builds(Not, inner),
        st.builds(BoolBin, st.sampled_from(list(BoolOp)), inner, inner),
    ),
    max_leaves=8,
)
events = st.builds(EventPat, st.sampled_from(list(EventKind)), paths)
properties: st.SearchStrategy[Property] = st.one_of(
    st.builds(RunsForever),
    st.builds(Never, formulas),
    st.builds(Always, formulas),
    st.builds(Response, events, events),
    st.builds(Precedence, events, events),
    st.builds(Formula, strings),
)
prop_names = st.one_of(st.none(), idents.filter(lambda i: i.name not in PROPERTY_STARTERS))
named_props = st.builds(NamedProperty, prop_names, properties)

instance_decls = st.builds(InstanceDecl, idents, idents, st.lists(args, **small).map(tuple))
sections: st.SearchStrategy[Section] = st.one_of(
    st.builds(HostSection, args),
    st.builds(
        InstancesSection,
        st.lists(instance_decls, **small).map(tuple),
    ),
    st.builds(ExternalIoSection, st.lists(st.builds(Alias, idents, idents, idents), **small).map(tuple)),
    st.builds(
        ConnectionsSection,
        idents,
        idents,
        st.lists(st.builds(ConnDecl, idents, idents, idents, idents), **small).map(tuple),
    ),
    st.builds(EventActionsSection, st.none() | terms),
    st.builds(PropertiesSection, st.lists(named_props, **small).map(tuple)),
)
clauses: st.SearchStrategy[ControllerClause] = st.one_of(
    st.builds(
        PortsClause,
        st.sampled_from(["inputs", "outputs", "needs", "uses"]),
        st.lists(idents, min_size=1, max_size=3).map(tuple),
    ),
    st.builds(TerminationClause, st.sampled_from(list(Termination))),
    st.builds(MayFailClause),
)
params = st.lists(idents, **small).map(tuple)
items: st.SearchStrategy[Item] = st.one_of(
    st.builds(Import, strings),
    st.builds(ControllerDecl, idents, params, st.lists(clauses, max_size=4).map(tuple)),
    st.builds(ProcessDecl, idents, params, st.lists(sections, max_size=4).map(tuple)),
)
specs = st.lists(items, max_size=4).map(lambda xs: Spec(tuple(xs)))

SETTINGS = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(specs)
def test_parse_of_format_is_the_identity(spec: Spec) -> None:
    text = format_spec(spec)
    again, diags = parse(text)
    assert diags == [], (text, diags)
    assert again == spec, text


@SETTINGS
@given(specs)
def test_format_is_idempotent(spec: Spec) -> None:
    text = format_spec(spec)
    again, _ = parse(text)
    assert again is not None
    assert format_spec(again) == text


@settings(max_examples=500, deadline=None)
@given(terms)
def test_terms_round_trip(term: Term) -> None:
    text = format_term(term)
    again, diags = parse_term(text)
    assert diags == [] and again == term, text
    assert format_term(again) == text
    assert _reference_parse(text, "term_only") == term  # lark's own loop agrees


@settings(max_examples=200, deadline=None)
@given(terms)
def test_printed_spans_point_at_the_printed_text(term: Term) -> None:
    # Every reference's span in the re-parsed text covers exactly its name and labels.
    text = format_term(term)
    again, _ = parse_term(text)
    stack: list[Term] = [again] if again is not None else []
    while stack:
        t = stack.pop()
        if isinstance(t, BinOp):
            stack += [t.left, t.right]
            continue
        shown = text[t.span.column - 1 : t.span.end_column - 1]
        assert shown.startswith(t.name.name)
        assert shown.endswith("]" if t.labels else t.name.name)


@SETTINGS
@given(long_terms)
def test_broken_terms_round_trip_and_are_stable(term: Term) -> None:
    spec = Spec((ProcessDecl(Ident("P"), (), (EventActionsSection(term),)),))
    text = format_spec(spec)
    again, diags = parse(text)
    assert diags == [] and again == spec, text
    assert format_spec(again) == text

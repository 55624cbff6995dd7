"""Declarations: imports, controllers and their clauses, processes and every section,
both spellings of the section keywords, literals, comments, and the properties section."""

from __future__ import annotations

import pytest

from semantics.parse import parse
from semantics.span import Span
from semantics.syntax import (
    Alias,
    Always,
    BinOp,
    BoolBin,
    BoolOp,
    ConnDecl,
    ConnectionsSection,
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
    Ref,
    Response,
    Running,
    RunsForever,
    Spec,
    StringLit,
    Termination,
    TerminationClause,
)


def I(name: str) -> Ident:  # noqa: E743 - short helper for expected trees
    return Ident(name)


def ok(text: str) -> Spec:
    spec, diags = parse(text, "t.dca")
    assert diags == [], diags
    assert spec is not None
    return spec


def only_process(text: str) -> ProcessDecl:
    spec = ok(text)
    assert len(spec.items) == 1 and isinstance(spec.items[0], ProcessDecl)
    return spec.items[0]


def sections(body: str) -> tuple[object, ...]:
    return only_process(f"process P(h) {{ {body} }}").sections


# ---------------------------------------------------------------- top level
def test_empty_text_is_an_empty_spec() -> None:
    assert ok("") == Spec(())
    assert ok("  \n// only a comment\n/* and\n another */\n") == Spec(())


def test_spec_records_its_file() -> None:
    assert ok("").file == "t.dca"


def test_import() -> None:
    assert ok('import "lib/door.dca";').items == (Import(StringLit("lib/door.dca")),)


def test_items_keep_their_order() -> None:
    spec = ok('process B() {}\nimport "x.dca";\ncontroller A() {}\n')
    assert [type(i).__name__ for i in spec.items] == ["ProcessDecl", "Import", "ControllerDecl"]


# ---------------------------------------------------------------- controllers
def test_controller_with_every_clause() -> None:
    spec = ok(
        """
        controller HitDetector(host, mode) {
            inputs  In1, In2;
            outputs Out1;
            may terminate;
            needs In1;
            may fail;
            uses arm, gripper;
        }
        """
    )
    assert spec.items == (
        ControllerDecl(
            I("HitDetector"),
            (I("host"), I("mode")),
            (
                PortsClause("inputs", (I("In1"), I("In2"))),
                PortsClause("outputs", (I("Out1"),)),
                TerminationClause(Termination.MAY_TERMINATE),
                PortsClause("needs", (I("In1"),)),
                MayFailClause(),
                PortsClause("uses", (I("arm"), I("gripper"))),
            ),
        ),
    )


@pytest.mark.parametrize(
    ("clause", "termination"),
    [
        ("terminates", Termination.TERMINATES),
        ("may terminate", Termination.MAY_TERMINATE),
        ("runs forever", Termination.RUNS_FOREVER),
    ],
)
def test_termination_clauses(clause: str, termination: Termination) -> None:
    spec = ok(f"controller C() {{ {clause}; }}")
    decl = spec.items[0]
    assert isinstance(decl, ControllerDecl)
    assert decl.clauses == (TerminationClause(termination),)


def test_duplicate_clauses_are_kept_for_elaboration_to_report() -> None:
    decl = ok("controller C() { terminates; runs forever; inputs a; inputs b; }").items[0]
    assert isinstance(decl, ControllerDecl) and len(decl.clauses) == 4


def test_controller_without_parameters_or_clauses() -> None:
    assert ok("controller C() {}").items == (ControllerDecl(I("C")),)


# ---------------------------------------------------------------- processes
def test_process_with_parameters_and_no_sections() -> None:
    assert only_process("process G(h1, h2) { }") == ProcessDecl(I("G"), (I("h1"), I("h2")))


@pytest.mark.parametrize(
    ("text", "arg"),
    [("h1", I("h1")), ('"c1.nada.kth.se"', StringLit("c1.nada.kth.se")), ("42", NumberLit("42"))],
)
def test_host_takes_a_name_a_string_or_a_number(text: str, arg: object) -> None:
    assert sections(f"host({text})") == (HostSection(arg),)  # type: ignore[arg-type]


def test_instances_with_every_kind_of_argument() -> None:
    got = sections('instantiated_processes { g instof Gripper(h, "open", 3, 0.25, -1, 1e-3); n instof N(); }')
    assert got == (
        InstancesSection(
            (
                InstanceDecl(
                    I("g"),
                    I("Gripper"),
                    (I("h"), StringLit("open"), NumberLit("3"), NumberLit("0.25"), NumberLit("-1"),
                     NumberLit("1e-3")),
                ),
                InstanceDecl(I("n"), I("N")),
            )
        ),
    )


def test_external_io() -> None:
    assert sections("external_io { In = redundancy, In; Out = add, Out; }") == (
        ExternalIoSection((Alias(I("In"), I("redundancy"), I("In")), Alias(I("Out"), I("add"), I("Out")))),
    )


def test_internal_connections() -> None:
    got = sections(
        "internal_connections(forcedata, lbl1) { forcedata, Out1 -> compliant, In1; f, O -> h, I; }"
    )
    assert got == (
        ConnectionsSection(
            I("forcedata"),
            I("lbl1"),
            (
                ConnDecl(I("forcedata"), I("Out1"), I("compliant"), I("In1")),
                ConnDecl(I("f"), I("O"), I("h"), I("I")),
            ),
        ),
    )


def test_event_actions() -> None:
    assert sections("internal_event_actions { a, b }") == (
        EventActionsSection(BinOp(Op.PAR, Ref(I("a")), Ref(I("b")))),
    )


def test_empty_sections() -> None:
    assert sections(
        "instantiated_processes { } external_io { } internal_connections(a, l) { } internal_event_actions { }"
    ) == (InstancesSection(), ExternalIoSection(), ConnectionsSection(I("a"), I("l")), EventActionsSection())


@pytest.mark.parametrize(
    ("underscore", "hyphen"),
    [
        ("instantiated_processes { a instof A(); }", "instantiated-processes { a instof A(); }"),
        ("external_io { X = a, Y; }", "external-io { X = a, Y; }"),
        ("internal_connections(a, l) { a, O -> b, I; }", "internal-connections(a, l) { a, O -> b, I; }"),
        ("internal_event_actions { a ; b }", "internal-event-actions { a ; b }"),
    ],
)
def test_both_spellings_of_the_section_keywords_give_the_same_tree(underscore: str, hyphen: str) -> None:
    assert sections(underscore) == sections(hyphen)


def test_sections_keep_their_order_and_repetitions() -> None:
    got = sections("internal_event_actions { a } host(h) internal_connections(a, l) { } host(g)")
    assert [type(s).__name__ for s in got] == [
        "EventActionsSection", "HostSection", "ConnectionsSection", "HostSection",
    ]


@pytest.mark.parametrize(
    "word",
    ["process", "controller", "instof", "host", "done", "start", "inputs", "may", "properties", "running"],
)
def test_keywords_can_be_names_where_no_keyword_fits(word: str) -> None:
    proc = only_process(
        f"process {word}({word}) {{ host({word}) instantiated_processes {{ {word} instof {word}({word}); }}"
        f" external_io {{ {word} = {word}, {word}; }}"
        f" internal_connections({word}, {word}) {{ {word}, {word} -> {word}, {word}; }}"
        f" internal_event_actions {{ {word}[{word}] }} }}"
    )
    assert proc.name == I(word)
    inst = proc.sections[1]
    assert isinstance(inst, InstancesSection) and inst.instances[0].type_name == I(word)


# ---------------------------------------------------------------- literals and comments
@pytest.mark.parametrize(
    ("literal", "value"),
    [
        (r'"plain"', "plain"),
        (r'"a \"quoted\" word"', 'a "quoted" word'),
        (r'"back\\slash"', "back\\slash"),
        (r'"line\nbreak"', "line\nbreak"),
        (r'"tab\there"', "tab\there"),
        (r'""', ""),
        ('"ünïcödé ✓"', "ünïcödé ✓"),
    ],
)
def test_string_escapes_are_decoded(literal: str, value: str) -> None:
    assert sections(f"host({literal})") == (HostSection(StringLit(value)),)


def test_comments_everywhere() -> None:
    spec = ok(
        """// heading
        /* block
           comment */ process /* inline */ main() { // trailing
            instantiated_processes { a /* x */ instof A(); } // more
        } /* end */"""
    )
    assert only_process_from(spec).name == I("main")


def only_process_from(spec: Spec) -> ProcessDecl:
    item = spec.items[0]
    assert isinstance(item, ProcessDecl)
    return item


def test_comment_markers_inside_strings_are_text() -> None:
    assert sections('host("a // b /* c */")') == (HostSection(StringLit("a // b /* c */")),)


def test_windows_line_endings() -> None:
    assert only_process("process main() {\r\n    host(h)\r\n}\r\n").sections == (HostSection(I("h")),)


# ---------------------------------------------------------------- properties
def props(body: str) -> tuple[NamedProperty, ...]:
    got = sections(f"properties {{ {body} }}")
    assert len(got) == 1 and isinstance(got[0], PropertiesSection)
    return got[0].properties


START, STOP, DONE, FAIL = EventKind.START, EventKind.STOP, EventKind.DONE, EventKind.FAIL


def P(*names: str) -> PathRef:
    return PathRef(tuple(I(n) for n in names))


def test_every_kind_of_property() -> None:
    got = props(
        "forever: runs forever;"
        " never running(a) && running(b.c);"
        " inv: always running(a) -> running(b);"
        " resp: after start(a) eventually done(b);"
        " stop(x.y) only after fail(z);"
        ' f: formula "[true*] <done(main)> true";'
    )
    run = Running
    assert got == (
        NamedProperty(I("forever"), RunsForever()),
        NamedProperty(None, Never(BoolBin(BoolOp.AND, run(P("a")), run(P("b", "c"))))),
        NamedProperty(I("inv"), Always(BoolBin(BoolOp.IMPLIES, run(P("a")), run(P("b"))))),
        NamedProperty(I("resp"), Response(EventPat(START, P("a")), EventPat(DONE, P("b")))),
        NamedProperty(None, Precedence(EventPat(STOP, P("x", "y")), EventPat(FAIL, P("z")))),
        NamedProperty(I("f"), Formula(StringLit("[true*] <done(main)> true"))),
    )


def test_state_formula_precedence_and_associativity() -> None:
    (p,) = props("never !running(a) || running(b) && running(c) -> running(d) -> running(e);")
    assert isinstance(p.prop, Never)
    r = {x: Running(P(x)) for x in "abcde"}
    assert p.prop.formula == BoolBin(
        BoolOp.IMPLIES,
        BoolBin(BoolOp.OR, Not(r["a"]), BoolBin(BoolOp.AND, r["b"], r["c"])),
        BoolBin(BoolOp.IMPLIES, r["d"], r["e"]),
    )


def test_state_formula_left_associative_and_parentheses() -> None:
    (p, q) = props("never running(a) && running(b) && running(c); never !(running(a) || running(b));")
    r = {x: Running(P(x)) for x in "abc"}
    assert isinstance(p.prop, Never) and isinstance(q.prop, Never)
    assert p.prop.formula == BoolBin(BoolOp.AND, BoolBin(BoolOp.AND, r["a"], r["b"]), r["c"])
    assert q.prop.formula == Not(BoolBin(BoolOp.OR, r["a"], r["b"]))


def test_keywords_inside_property_paths_are_names() -> None:
    (p,) = props("after done(done) eventually start(never.always);")
    assert p.prop == Response(EventPat(DONE, P("done")), EventPat(START, P("never", "always")))


def test_empty_properties_section() -> None:
    assert props("") == ()


# ---------------------------------------------------------------- spans
def test_spans_of_declarations() -> None:
    text = 'process main() {\n    instantiated_processes {\n        a instof A(h, "x");\n    }\n}\n'
    proc = only_process(text)
    assert proc.span == Span("t.dca", 1, 1, 5, 2)
    assert proc.name.span == Span("t.dca", 1, 9, 1, 13)
    inst = proc.sections[0]
    assert isinstance(inst, InstancesSection)
    assert inst.span == Span("t.dca", 2, 5, 4, 6)
    decl = inst.instances[0]
    assert decl.span == Span("t.dca", 3, 9, 3, 28)
    assert decl.type_name.span == Span("t.dca", 3, 18, 3, 19)
    assert decl.args[1].span == Span("t.dca", 3, 23, 3, 26)


def test_columns_after_a_multiline_comment() -> None:
    proc = only_process("/* one\n two */ process main() {}")
    assert proc.span == Span("t.dca", 2, 9, 2, 26)


def test_spans_of_controller_clauses() -> None:
    decl = ok("controller C(h) {\n  may fail;\n  inputs a, b;\n}").items[0]
    assert isinstance(decl, ControllerDecl)
    assert decl.clauses[0].span == Span("t.dca", 2, 3, 2, 12)
    assert decl.clauses[1].span == Span("t.dca", 3, 3, 3, 15)

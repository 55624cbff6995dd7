"""Elaboration diagnostics: precise spans, helpful hints, imports, and no crash on any input."""

from __future__ import annotations

import re
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.lark import from_lark
from lark import Lark

from semantics import elab_hints
from semantics.diagnostics import CODES, Diagnostic, Severity
from semantics.elaborate import elaborate
from semantics.frontend import load_file, load_text
from semantics.parse import grammar_text
from semantics.printer import format_term
from semantics.syntax import (
    BinOp,
    EventActionsSection,
    Ident,
    InstanceDecl,
    InstancesSection,
    Op,
    ProcessDecl,
    Ref,
    Spec,
    StringLit,
    Term,
)

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
CORPUS = ROOT / "tests" / "corpus" / "elaborate"


def _diags(text: str) -> list[Diagnostic]:
    return list(load_text(text, "t.dca").diagnostics)


def _one(text: str, code: str) -> Diagnostic:
    found = [d for d in _diags(text) if d.code == code]
    assert len(found) == 1, [(d.code, d.message) for d in _diags(text)]
    return found[0]


# ---------------------------------------------------------------- the paper's listing
def test_as_printed_door_system_reports_the_mistakes_the_reference_names() -> None:
    result = load_file(str(EXAMPLES / "door_opening_as_printed.dca"))
    assert not result.ok and result.model is None
    by_name = {re.search(r"`([^`]+)`", d.message).group(1): d for d in result.diagnostics}  # type: ignore[union-attr]
    assert by_name["MotionControl"].code == "E0206"
    assert by_name["MotionControl"].hint == "use the instance `motionctrl`"
    assert by_name["OpenGripper"].code == "E0201"
    assert by_name["OpenGripper"].hint == "did you mean `opengrip` (instance of GripperControl)?"
    assert by_name["CloseGripper"].hint == "did you mean `closegrip` (instance of GripperControl)?"
    assert by_name["Approach"].hint == "did you mean `approach` (instance of LinearTrajectory)?"
    assert by_name["HitDetector"].hint == "use the instance `hit`"
    e0202 = [d for d in result.diagnostics if d.code == "E0202"]
    assert len(e0202) == 1 and "`DistDetector`" in e0202[0].message
    assert e0202[0].hint is not None and "`DistanceDetector`" in e0202[0].hint
    # the misspelt uses are not reported again as "never used" / "never instantiated"
    assert not [d for d in result.diagnostics if d.code in ("W0003", "W0004")]
    # the term error is under the identifier, not the whole section
    d = by_name["OpenGripper"]
    assert (d.span.line, d.span.column, d.span.end_line, d.span.end_column) == (96, 12, 96, 23)


def test_a_type_without_an_instance_in_the_group_gets_a_declaration_hint() -> None:
    d = _one(
        "controller C(h) { terminates; }\ncontroller D(h) { terminates; }\n"
        'process main() { instantiated_processes { c instof C("h"); } internal_event_actions { c, D } }\n',
        "E0206",
    )
    assert "has no instance of it" in d.message
    assert d.hint is not None and "instof D(" in d.hint


def test_type_and_argument_similarity_finds_the_instance() -> None:
    cands = [
        elab_hints.InstanceInfo("g1", "GripperControl", ("open",)),
        elab_hints.InstanceInfo("g2", "GripperControl", ("close",)),
    ]
    best = elab_hints.best_instance("OpenGripper", cands)
    assert best is not None and best.name == "g1"
    best = elab_hints.best_instance("CloseGripper", cands)
    assert best is not None and best.name == "g2"
    assert elab_hints.best_instance("Zebra", cands) is None


def test_abbreviations_count_as_misspellings() -> None:
    assert elab_hints.similarity("DistDetector", "DistanceDetector") > elab_hints.similarity(
        "DistDetector", "HitDetector"
    )
    assert elab_hints.closest("DistDetector", ["HitDetector", "DistanceDetector"], 0.8) == "DistanceDetector"
    assert elab_hints.quoted_list(["a", "b", "c"]) == "`a`, `b` and `c`"


def test_unknown_type_far_from_every_defined_type_is_an_undeclared_controller() -> None:
    text = (
        "process Group() { internal_event_actions { } }\n"
        'process main() { instantiated_processes { x instof Zebra("h"); g instof Group(); } '
        "internal_event_actions { x, g } }\n"
    )
    codes = [d.code for d in _diags(text)]
    assert codes == ["W0001"]


def test_connection_diagnostics_point_at_the_port() -> None:
    d = _one(
        "controller S(h) { outputs Out; runs forever; }\ncontroller T(h) { inputs In; terminates; }\n"
        'process main() { instantiated_processes { s instof S("h"); t instof T("h"); }\n'
        "    internal_connections(s, l) { s, Outt -> t, In; }\n"
        "    internal_event_actions { s[l], t } }\n",
        "E0301",
    )
    assert (d.span.line, d.span.column, d.span.end_column) == (4, 37, 41)
    assert d.hint == "did you mean `Out`?"


def test_errors_do_not_stop_elaboration_at_the_first() -> None:
    result = load_file(str(CORPUS / "should_fail" / "many_errors_still_reported.dca"))
    codes = sorted({d.code for d in result.diagnostics if d.is_error})
    assert codes == ["E0201", "E0203", "E0204", "E0206", "E0301", "E0303"]


def test_every_code_the_front_end_uses_is_listed() -> None:
    used: set[str] = set()
    for name in ("elaborate.py", "elab_imports.py"):
        used |= set(re.findall(r'"([EW]\d{4})"', (ROOT / "semantics" / name).read_text(encoding="utf-8")))
    assert used and used <= set(CODES)
    corpus_codes = set()
    for f in (CORPUS / "should_fail").glob("*.expected"):
        corpus_codes |= set(re.findall(r"\[([EW]\d{4})\]", f.read_text(encoding="utf-8")))
    # one should_fail case (at least) per code elaboration reports
    assert used <= corpus_codes, used - corpus_codes


def test_warnings_only_still_give_a_model() -> None:
    result = load_text(
        'process main() { instantiated_processes { x instof Thing("h"); } internal_event_actions { x } }'
    )
    assert result.ok and result.model is not None
    assert [d.severity for d in result.diagnostics] == [Severity.WARNING]


def test_diagnostics_are_sorted_by_place() -> None:
    result = load_file(str(EXAMPLES / "door_opening_as_printed.dca"))
    keys = [(d.span.file, d.span.line, d.span.column) for d in result.diagnostics]
    assert keys == sorted(keys)


# ---------------------------------------------------------------- imports
def _write(tmp: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        p = tmp / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")


MAIN_USING_W = 'process main() { instantiated_processes { w instof W("h"); } internal_event_actions { w } }\n'


def test_import_paths_are_relative_to_the_importing_file(tmp_path: Path) -> None:
    _write(
        tmp_path,
        {
            "main.dca": 'import "a/b/c.dca";\n' + MAIN_USING_W,
            "a/b/c.dca": 'import "../d.dca";\n',
            "a/d.dca": "controller W(h) { terminates; }\n",
        },
    )
    result = load_file(str(tmp_path / "main.dca"))
    assert result.ok, result.diagnostics
    assert str(tmp_path / "a" / "d.dca") in result.sources


def test_import_cycle_is_reported_once_at_the_closing_import(tmp_path: Path) -> None:
    _write(
        tmp_path,
        {
            "main.dca": 'import "x.dca";\n' + MAIN_USING_W,
            "x.dca": 'import "y.dca";\ncontroller W(h) { terminates; }\n',
            "y.dca": 'import "x.dca";\n',
        },
    )
    result = load_file(str(tmp_path / "main.dca"))
    (d,) = result.diagnostics
    assert d.code == "E0003" and d.span.file == str(tmp_path / "y.dca")
    assert "x.dca` -> `" in d.message and (d.span.line, d.span.column) == (1, 8)


def test_missing_import_and_self_import(tmp_path: Path) -> None:
    _write(tmp_path, {"main.dca": 'import "nope.dca";\nimport "main.dca";\n' + MAIN_USING_W})
    result = load_file(str(tmp_path / "main.dca"))
    assert [d.code for d in result.diagnostics] == ["E0004", "E0003"]
    assert result.diagnostics[0].span.line == 1 and result.diagnostics[1].span.line == 2
    assert result.model is None


def test_declarations_from_two_files_clash(tmp_path: Path) -> None:
    _write(
        tmp_path,
        {
            "main.dca": 'import "lib.dca";\ncontroller W(h) { terminates; }\n' + MAIN_USING_W,
            "lib.dca": "controller W(h) { terminates; }\n",
        },
    )
    result = load_file(str(tmp_path / "main.dca"))
    (d,) = result.diagnostics
    assert d.code == "E0204" and d.span.file == str(tmp_path / "main.dca")
    assert d.hint is not None and "lib.dca:1:12" in d.hint


# ---------------------------------------------------------------- position texts
NAMES = ("a", "b", "c")


def _terms() -> st.SearchStrategy[Term]:
    leaf = st.builds(
        lambda n, labelled: Ref(Ident(n), (Ident("l"),) if labelled else ()),
        st.sampled_from(NAMES),
        st.booleans(),
    )
    return st.recursive(
        leaf,
        lambda inner: st.builds(BinOp, st.sampled_from(list(Op)), inner, inner),
        max_leaves=12,
    )


def _preorder(term: Term) -> list[Term]:
    out: list[Term] = []
    stack = [term]
    while stack:
        t = stack.pop()
        out.append(t)
        if isinstance(t, BinOp):
            stack.extend((t.right, t.left))
    return out


@settings(max_examples=150, deadline=None)
@given(_terms())
def test_position_texts_are_the_printers_text_of_each_subterm(term: Term) -> None:
    from semantics.syntax import ConnDecl, ConnectionsSection, ControllerDecl, PortsClause

    ctrl = ControllerDecl(Ident("C"), (Ident("h"),), (PortsClause("outputs", (Ident("O"),)),))
    insts = InstancesSection(tuple(InstanceDecl(Ident(n), Ident("C"), (StringLit("h"),)) for n in NAMES))
    sets = tuple(ConnectionsSection(Ident(n), Ident("l"), ()) for n in NAMES)
    proc = ProcessDecl(Ident("main"), (), (insts, *sets, EventActionsSection(term)))
    model, diags = elaborate(Spec((ctrl, proc), file="<gen>"))
    assert model is not None, diags
    for node, pos in zip(_preorder(term), model.positions, strict=True):
        assert pos.text == format_term(node)
    assert ConnDecl  # imported for completeness of the AST vocabulary


# ---------------------------------------------------------------- never crash
_FUZZ_GRAMMAR = Lark(grammar_text(), parser="lalr", start="start")

_SEEDS = sorted(
    [p.read_text(encoding="utf-8") for p in (CORPUS / "should_pass").glob("*.dca")]
    + [p.read_text(encoding="utf-8") for p in EXAMPLES.glob("*.dca")]
)


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(from_lark(_FUZZ_GRAMMAR, start="start"))
def test_grammar_fuzzing_never_crashes_the_front_end(text: str) -> None:
    result = load_text(text, "fuzz.dca")
    assert result.ok == (result.model is not None)
    for d in result.diagnostics:
        assert d.code in CODES


@settings(max_examples=120, deadline=None)
@given(st.sampled_from(_SEEDS), st.data())
def test_mutated_specs_never_crash_the_front_end(seed: str, data: st.DataObject) -> None:
    """Swap, drop or rename identifiers in real specs: elaboration must report, not raise."""
    tokens = re.split(r"(\W)", seed)
    idx = [i for i, t in enumerate(tokens) if re.fullmatch(r"[A-Za-z_]\w*", t)]
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.sampled_from(idx))
        j = data.draw(st.sampled_from(idx))
        action = data.draw(st.sampled_from(["swap", "drop", "rename", "dup"]))
        if action == "swap":
            tokens[i], tokens[j] = tokens[j], tokens[i]
        elif action == "drop":
            tokens[i] = ""
        elif action == "rename":
            tokens[i] = tokens[i] + "x"
        else:
            tokens[i] = tokens[j]
    result = load_text("".join(tokens), "mut.dca")
    assert result.ok == (result.model is not None)
    for d in result.diagnostics:
        assert d.code in CODES and d.span.line >= 1 and d.span.column >= 1


def test_a_name_close_to_a_declared_controller_stays_a_warning() -> None:
    """Controllers are code: `PlaceB` next to a declared `PlaceA` is accepted (W0001), with a hint."""
    text = (
        "controller PlaceA(h) { terminates; }\n"
        'process main() { instantiated_processes { a instof PlaceA("h"); b instof PlaceB("h"); } '
        "internal_event_actions { a, b } }\n"
    )
    (d,) = _diags(text)
    assert d.code == "W0001" and d.hint is not None and "`PlaceA`" in d.hint


def test_a_misspelt_controller_type_beside_a_declared_one_gets_a_did_you_mean() -> None:
    text = (
        "controller Step(h) { terminates; }\n"
        'process main() { instantiated_processes { a instof Step("h"); b instof Stpe("h"); } '
        "internal_event_actions { a ; b } }\n"
    )
    (d,) = _diags(text)
    assert (d.code, d.span.line, d.span.column) == ("W0001", 2, 72)
    assert d.hint == "did you mean `Step` (the controller declared at t.dca:1:12)? If not, declare `Stpe` too"


def test_a_misspelt_controller_type_beside_one_other_instances_use_gets_a_did_you_mean() -> None:
    """Undeclared controllers are "declared" by their use: the spelling more instances use
    (or, as many, the one used first) is the one meant; it gets no hint itself."""
    text = (
        'process main() { instantiated_processes { a instof Step("h"); b instof Step("h"); '
        'c instof Stpe("h"); } internal_event_actions { a ; b ; c } }\n'
    )
    by_type = {d.message.split("`")[1]: d for d in _diags(text)}
    assert set(by_type) == {"Step", "Stpe"}
    assert by_type["Stpe"].hint == (
        "did you mean `Step` (the controller type of `a` and `b`)? If not, declare `Stpe` too"
    )
    assert by_type["Step"].hint is not None and by_type["Step"].hint.startswith("declare it")
    tie = (
        'process main() { instantiated_processes { a instof Step("h"); c instof Stpe("h"); } '
        "internal_event_actions { a ; c } }\n"
    )
    hints = {d.message.split("`")[1]: d.hint for d in _diags(tie)}
    assert hints["Stpe"] is not None and hints["Stpe"].startswith("did you mean `Step`")
    assert hints["Step"] is not None and hints["Step"].startswith("declare it")


def test_a_swap_of_two_letters_counts_as_close() -> None:
    assert elab_hints.transposed("Stpe", "Step") and not elab_hints.transposed("Step", "Step")
    assert not elab_hints.transposed("Spet", "Step")  # two swaps apart
    assert elab_hints.similarity("Stpe", "Step") >= elab_hints.TYPE_CUTOFF
    assert elab_hints.closest("Stpe", ["Step", "Stop"], elab_hints.TYPE_CUTOFF) == "Step"


def test_a_process_name_with_another_arity_is_not_a_misspelling() -> None:
    text = (
        "process DistanceDetector(a, b) { internal_event_actions { } }\n"
        'process main() { instantiated_processes { d instof DistDetector("h"); '
        'x instof DistanceDetector("1", "2"); } internal_event_actions { d, x } }\n'
    )
    assert [d.code for d in _diags(text)] == ["W0001"]

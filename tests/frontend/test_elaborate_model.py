"""Elaboration builds the model of ``semantics/model.py`` exactly: paths, hosts, arguments,
connection sets resolved through ``external_io``, terms with unique positions, controller
types (declared and inferred), properties, and the paper's examples."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings

from semantics.elaborate import elaborate
from semantics.frontend import load_file, load_text
from semantics.model import Bin, Kind, Leaf, Model, PortRef, TermNode
from semantics.parse import parse
from semantics.syntax import Never, Op, Response, Termination
from tests.support.strategies import GeneratedSpec, specs

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _model(text: str, file: str = "<test>") -> Model:
    result = load_text(text, file)
    assert result.ok, [f"{d.span}: {d.code} {d.message}" for d in result.errors]
    assert result.model is not None
    return result.model


def _leaves(term: TermNode | None) -> list[Leaf]:
    out: list[Leaf] = []
    stack = [term] if term is not None else []
    while stack:
        node = stack.pop()
        if isinstance(node, Leaf):
            out.append(node)
        else:
            stack.extend((node.right, node.left))
    return out


def _nodes(term: TermNode | None) -> list[TermNode]:
    out: list[TermNode] = []
    stack = [term] if term is not None else []
    while stack:
        node = stack.pop()
        out.append(node)
        if isinstance(node, Bin):
            stack.extend((node.right, node.left))
    return out


# ---------------------------------------------------------------- the examples
@pytest.mark.parametrize("name", ["door_opening", "compliant_motion", "tidy_up"])
def test_examples_elaborate_without_errors_or_warnings(name: str) -> None:
    result = load_file(str(EXAMPLES / f"{name}.dca"))
    assert result.ok
    assert result.model is not None
    assert [d.code for d in result.diagnostics] == []


@pytest.mark.parametrize(
    "path",
    [p for p in sorted(EXAMPLES.glob("*.dca")) if p.stem != "door_opening_as_printed"],
    ids=lambda p: p.name,
)
def test_every_example_but_the_as_printed_listing_elaborates(path: Path) -> None:
    result = load_file(str(path))
    assert result.ok, [f"{d.span}: {d.code} {d.message}" for d in result.errors]


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.dca")), ids=lambda p: p.name)
def test_every_example_starts_with_a_title_comment(path: Path) -> None:
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[0].startswith("// ") and len(lines[0]) > 10
    assert sum(1 for line in lines[:12] if line.startswith("//")) >= 4


def test_door_opening_tree_hosts_and_arguments() -> None:
    result = load_file(str(EXAMPLES / "door_opening.dca"))
    m = result.model
    assert m is not None
    assert m.roots == ("main",)
    sys_ = m.instance("main.dooropensyst")
    assert sys_.kind is Kind.GROUP
    assert sys_.args == ("c1.nada.kth.se", "c2.nada.kth.se", "c3.nada.kth.se")
    assert sys_.host == "c3.nada.kth.se"  # host(host3)
    assert m.instance("main").host == "localhost"
    # a controller is placed by its first argument, resolved through the parameters
    assert m.instance("main.dooropensyst.visualserv").host == "c1.nada.kth.se"
    assert m.instance("main.dooropensyst.distdetect").host == "c2.nada.kth.se"
    assert m.instance("main.dooropensyst.distdetect.laser").host == "c2.nada.kth.se"
    assert m.instance("main.dooropensyst.dooropen.xr4000").host == "c2.nada.kth.se"
    assert m.instance("main.dooropensyst.opengrip").args == ("c3.nada.kth.se", "open")
    hit = m.instance("main.dooropensyst.hit")
    assert hit.children == ("main.dooropensyst.hit.force", "main.dooropensyst.hit.threshold")
    assert m.instance("main.dooropensyst.hit.force").parent == "main.dooropensyst.hit"
    assert m.descendants("main.dooropensyst.hit") == [
        "main.dooropensyst.hit",
        "main.dooropensyst.hit.force",
        "main.dooropensyst.hit.threshold",
    ]
    assert len(m.instances) == 25
    assert sum(1 for i in m.instances.values() if i.kind is Kind.CONTROLLER) == 19
    # every controller type it uses is declared
    assert all(t.declared for t in m.controller_types.values())
    used = {i.type_name for i in m.instances.values() if i.kind is Kind.CONTROLLER}
    assert used == set(m.controller_types)
    assert m.runs_forever == frozenset({"main.dooropensyst.motionctrl", "main.dooropensyst.dooropen"})
    assert "examples" in next(iter(m.sources)) and m.sources[str(EXAMPLES / "door_opening.dca")]


def test_door_opening_connections_follow_the_figures() -> None:
    m = load_file(str(EXAMPLES / "door_opening.dca")).model
    assert m is not None
    sets = m.sets_by_owner
    motion_in = PortRef("main.dooropensyst.motionctrl.redundancy", "In")
    # everything on the left of figure 2 sends velocities to motionctrl's exported `In`
    for owner in ("visualserv", "approach", "presshandle", "dooropen"):
        cs = sets[(f"main.dooropensyst.{owner}", "lbl1")]
        assert cs.group == "main.dooropensyst"
        assert [c.dst for c in cs.connections] == [motion_in]
    # DoorOpen's exported `Out` is `add.Out`
    (c,) = sets[("main.dooropensyst.dooropen", "lbl1")].connections
    assert c.src == PortRef("main.dooropensyst.dooropen.add", "Out")
    red = sets[("main.dooropensyst.motionctrl.redundancy", "lbl1")]
    dsts = {str(c.dst) for c in red.connections}
    assert {"main.dooropensyst.motionctrl.xr4000.Vel", "main.dooropensyst.motionctrl.puma.Vel"} <= dsts
    # every connection goes from a declared output to a declared input
    for cs in m.connection_sets:
        for conn in cs.connections:
            assert conn.src.port in m.controller_type_of(conn.src.instance).outputs
            assert conn.dst.port in m.controller_type_of(conn.dst.instance).inputs
    # every declared input is fed by some connection
    fed = {c.dst for cs in m.connection_sets for c in cs.connections}
    for path, inst in m.instances.items():
        if inst.kind is Kind.CONTROLLER:
            for port in m.controller_type_of(path).inputs:
                assert PortRef(path, port) in fed, (path, port)


def test_door_opening_corrected_term() -> None:
    m = load_file(str(EXAMPLES / "door_opening.dca")).model
    assert m is not None
    term = m.group_types["DoorOpenSystem"].term
    assert term is not None
    assert m.positions[term.pos].text == (
        "motionctrl, visualserv[lbl1] # distdetect ; (opengrip, approach[lbl1]) # hit ; "
        "closegrip ; presshandle[lbl1] ; dooropen[lbl1]"
    )
    assert isinstance(term, Bin) and term.op is Op.PAR
    assert [leaf.child for leaf in _leaves(term)] == [
        "motionctrl", "visualserv", "distdetect", "opengrip", "approach", "hit",
        "closegrip", "presshandle", "dooropen",
    ]  # fmt: skip


def test_controller_declarations_are_elaborated() -> None:
    m = load_file(str(EXAMPLES / "door_opening.dca")).model
    assert m is not None
    thr = m.controller_types["ForceThreshold"]
    assert thr.inputs == ("In",) and thr.needs == ("In",) and thr.termination is Termination.TERMINATES
    assert m.controller_types["Puma560Ctrl"].uses == ("arm",)
    assert m.controller_types["ForceTorque"].termination is Termination.RUNS_FOREVER
    assert not m.controller_types["ForceTorque"].can_terminate
    assert m.controller_types["GripperControl"].params == ("host", "mode")
    tidy = load_file(str(EXAMPLES / "tidy_up.dca")).model
    assert tidy is not None
    assert tidy.controller_types["FindObject"].may_fail
    assert not tidy.controller_types["Timeout"].may_fail
    assert tidy.instance("main.timeout").args == ("robot", "120")


def test_compliant_motion_root_keeps_symbolic_parameters() -> None:
    m = load_file(str(EXAMPLES / "compliant_motion.dca")).model
    assert m is not None
    assert m.roots == ("CompliantMotion",)
    root = m.instance("CompliantMotion")
    assert root.args == ("host1", "host2") and root.host == "host1" and root.parent is None
    assert m.instance("CompliantMotion.puma").host == "host2"


# ---------------------------------------------------------------- positions
@pytest.mark.parametrize("name", ["door_opening", "compliant_motion", "tidy_up"])
def test_positions_are_unique_and_match_the_term_nodes(name: str) -> None:
    m = load_file(str(EXAMPLES / f"{name}.dca")).model
    assert m is not None
    assert [p.pos for p in m.positions] == list(range(len(m.positions)))
    seen: list[int] = []
    for gt in m.group_types.values():
        for node in _nodes(gt.term):
            pos = m.positions[node.pos]
            assert pos.group_type == gt.name
            seen.append(node.pos)
            if isinstance(node, Leaf):
                assert pos.text.startswith(node.child)
                assert node.child in dict(gt.instances)
    assert sorted(seen) == list(range(len(m.positions)))


def test_position_text_is_the_printed_subterm_and_span_points_at_it() -> None:
    text = (
        "controller C(h) { terminates; }\n"
        "process main() {\n"
        '    instantiated_processes { a instof C("h"); b instof C("h"); c instof C("h"); }\n'
        "    internal_event_actions { (a ; b) # c }\n"
        "}\n"
    )
    m = _model(text)
    term = m.group_types["main"].term
    assert isinstance(term, Bin) and term.op is Op.DIS
    spec, _ = parse(text, "<test>")
    assert m.positions[term.pos].text == "(a ; b) # c"
    assert m.positions[term.left.pos].text == "a ; b"
    c = m.positions[term.right.pos]
    assert (c.span.line, c.span.column, c.span.end_column) == (4, 40, 41)
    assert spec is not None


def test_huge_terms_get_abbreviated_texts_without_recursion() -> None:
    n = 10_000
    names = [f"c{i}" for i in range(n)]
    text = (
        "controller C(h) { terminates; }\nprocess main() {\n    instantiated_processes {\n"
        + "".join(f'        {x} instof C("h");\n' for x in names)
        + "    }\n    internal_event_actions { "
        + " ; ".join(names)
        + " }\n}\n"
    )
    m = _model(text)
    assert len(m.positions) == 2 * n - 1
    top = m.positions[0]
    assert "..." in top.text and len(top.text) < 200
    assert m.positions[-1].text == names[-1]
    assert len({p.pos for p in m.positions}) == len(m.positions)


def test_deep_chain_of_process_types_does_not_recurse() -> None:
    depth = 1_500  # deeper than Python's default recursion limit
    parts = ["controller Leaf(h) { terminates; }"]
    for i in range(depth):
        child = f"g{i + 1} instof P{i + 1}(h);" if i + 1 < depth else "leaf instof Leaf(h);"
        name = f"g{i + 1}" if i + 1 < depth else "leaf"
        parts.append(
            f"process P{i}(h) {{ instantiated_processes {{ {child} }} internal_event_actions {{ {name} }} }}"
        )
    parts.append(
        'process main() { instantiated_processes { top instof P0("h"); } internal_event_actions { top } }'
    )
    m = _model("\n".join(parts))
    assert len(m.instances) == depth + 2
    deepest = max(m.instances, key=len)
    assert deepest.endswith(".leaf") and m.instances[deepest].host == "h"


# ---------------------------------------------------------------- inferred controllers
def test_undeclared_controllers_get_the_ports_their_connections_use() -> None:
    result = load_text(
        "process main() {\n"
        '    instantiated_processes { f instof ForceSensor("h"); c instof Ctrl("h"); }\n'
        "    internal_connections(f, l) { f, Out1 -> c, In1; f, Out2 -> c, In2; }\n"
        "    internal_event_actions { f[l], c }\n"
        "}\n"
    )
    assert result.ok and result.model is not None
    assert [d.code for d in result.diagnostics] == ["W0001", "W0001"]
    fs = result.model.controller_types["ForceSensor"]
    assert not fs.declared and fs.outputs == ("Out1", "Out2") and fs.inputs == ()
    assert fs.termination is Termination.TERMINATES and fs.params == ("arg1",)
    ctrl = result.model.controller_types["Ctrl"]
    assert ctrl.inputs == ("In1", "In2") and ctrl.outputs == ()


# ---------------------------------------------------------------- properties
def test_properties_are_kept_per_group_instance() -> None:
    m = _model(
        "controller C(h) { terminates; }\n"
        "process Pair(h) {\n"
        "    instantiated_processes { a instof C(h); b instof C(h); }\n"
        "    internal_event_actions { a ; b }\n"
        "    properties {\n"
        "        never running(a) && running(b); after done(a) eventually start(b); runs forever;\n"
        "    }\n"
        "}\n"
        "process main() {\n"
        '    instantiated_processes { p instof Pair("h"); q instof Pair("h"); }\n'
        "    internal_event_actions { p, q }\n"
        "}\n"
    )
    assert m.runs_forever == frozenset({"main.p", "main.q"})
    groups = [(p.group, type(p.decl.prop)) for p in m.properties]
    assert groups == [("main.p", Never), ("main.p", Response), ("main.q", Never), ("main.q", Response)]
    assert m.properties[0].resolve(("a",)) == "main.p.a"


# ---------------------------------------------------------------- imports through the API
def test_in_memory_imports_with_sources_and_diamond_loaded_once() -> None:
    sources = {
        "dir/main.dca": 'import "lib/a.dca";\nimport "lib/b.dca";\n'
        'process main() { instantiated_processes { x instof A("h"); y instof B("h"); } '
        "internal_event_actions { x, y } }\n",
        "dir/lib/a.dca": 'import "common.dca";\nprocess A(h) { instantiated_processes { w instof W(h); } '
        "internal_event_actions { w } }\n",
        "dir/lib/b.dca": 'import "../lib/common.dca";\n'
        "process B(h) { instantiated_processes { w instof W(h); } internal_event_actions { w } }\n",
        "dir/lib/common.dca": "controller W(h) { terminates; }\n",
    }
    calls: list[str] = []

    def load(path: str):  # type: ignore[no-untyped-def]
        calls.append(path)
        spec, diags = parse(sources[path], path)
        return spec, diags, sources[path]

    spec, diags = parse(sources["dir/main.dca"], "dir/main.dca")
    assert spec is not None and not diags
    known: dict[str, str] = {"dir/main.dca": sources["dir/main.dca"]}
    model, diags = elaborate(spec, load=load, sources=known)
    assert not [d for d in diags if d.is_error]
    assert model is not None
    assert sorted(calls) == ["dir/lib/a.dca", "dir/lib/b.dca", "dir/lib/common.dca"]
    assert set(model.sources) == set(sources) == set(known)
    assert model.instance("main.y.w").type_name == "W"


def test_default_loader_reads_imports_from_sources_then_disk(tmp_path: Path) -> None:
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "ctl.dca").write_text("controller W(h) { terminates; }\n", encoding="utf-8")
    main = tmp_path / "main.dca"
    main.write_text(
        'import "lib/ctl.dca";\nprocess main() { instantiated_processes { w instof W("h"); } '
        "internal_event_actions { w } }\n",
        encoding="utf-8",
    )
    result = load_file(str(main))
    assert result.ok, result.diagnostics
    assert str(tmp_path / "lib" / "ctl.dca") in result.sources
    spec, _ = parse(main.read_text(encoding="utf-8"), str(main))
    assert spec is not None
    model, diags = elaborate(spec)  # default loader, no sources
    assert model is not None and not diags


def test_deep_external_io_chain_resolves_without_recursion() -> None:
    depth = 1_500
    parts = [
        "controller Leaf(h) { inputs In; runs forever; }",
        "controller Cmd(h) { outputs Out; terminates; }",
    ]
    for i in range(depth):
        child, ctype = (f"g{i + 1}", f"P{i + 1}") if i + 1 < depth else ("leaf", "Leaf")
        parts.append(
            f"process P{i}(h) {{ instantiated_processes {{ {child} instof {ctype}(h); }} "
            f"external_io {{ In = {child}, In; }} internal_event_actions {{ {child} }} }}"
        )
    parts.append(
        'process main() { instantiated_processes { top instof P0("h"); cmd instof Cmd("h"); } '
        "internal_connections(cmd, l) { cmd, Out -> top, In; } internal_event_actions { top, cmd[l] } }"
    )
    m = _model("\n".join(parts))
    (cs,) = m.connection_sets
    (conn,) = cs.connections
    assert conn.dst.port == "In" and conn.dst.instance.endswith(".g1499.leaf")
    assert conn.dst.instance.count(".") == depth + 1


@settings(max_examples=60, deadline=None)
@given(specs())
def test_the_shared_spec_strategy_gives_specs_that_elaborate(gen: GeneratedSpec) -> None:
    """``tests/support/strategies.py`` feeds the semantics, verifier and runtime tests."""
    result = load_text(gen.text, "gen.dca")
    assert result.ok, [f"{d.span}: {d.code} {d.message}" for d in result.errors]
    assert result.model is not None
    assert set(result.model.controller_types) == {c.name for c in gen.controllers}

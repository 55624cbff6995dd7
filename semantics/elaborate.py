"""Elaboration: a parsed spec (and its imports) -> the elaborated :class:`~semantics.model.Model`.

``elaborate(spec)`` resolves every name of ``shared/dca-language.md`` §2 and builds the
instance tree, or returns ``None`` with located diagnostics. It is the single place
where wiring is validated (style principle 3): later phases trust the model.

The work is split in two halves:

* **type level** (once per ``process`` / ``controller`` declaration): declarations,
  parameters, instance types and arguments, ``external_io`` aliases, connections and
  their port directions, terms and their connection-set labels, property paths,
  instantiation cycles. Every diagnostic comes from here, so a group type instantiated
  a thousand times reports a mistake once.
* **instance level** (only for a spec without errors): the tree of instances from the
  root(s) with resolved arguments and hosts, and one :class:`ConnectionSet` per group
  instance and label, resolved through ``external_io`` down to controller ports.

Decisions where the reference is silent (documented here and tested):

* An instance type that is neither declared nor a ``process`` is an undeclared
  controller (W0001, once per type) *unless* it is close to the name of a ``process``
  with as many parameters as the instance has arguments
  (:data:`semantics.elab_hints.TYPE_CUTOFF`): then it is a misspelling (E0202), as
  ``DistDetector`` for ``DistanceDetector`` in the paper's listing. (Controllers are
  written in code and need not be declared, so a name close to a declared controller
  stays a warning, whose hint names the declared one.)
* An undeclared controller's inputs and outputs are the ports that connections use as
  destinations and sources; its arguments are not counted.
* ``host`` and ``internal_event_actions`` may appear once per process (E0211); several
  ``instantiated_processes``, ``external_io``, ``properties`` or same-label
  ``internal_connections`` sections are merged.
* A name argument (``ForceSensor(host1)``) must be a parameter of the enclosing
  process (E0207); it is replaced by the enclosing instance's value. A root's
  parameters stay symbolic: their value is their own name.
* When a file cannot be loaded or parsed, elaboration stops after reporting it: the
  names it would have declared are unknown, and reporting them would only mislead.

Every pass is iterative or bounded by the nesting of *types* (not terms), so deep terms
and long chains cannot overflow the interpreter stack, and the cost is linear in the
size of the spec plus the size of the instance tree.
"""

from __future__ import annotations

import gc
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

from semantics import elab_hints as hints
from semantics.diagnostics import Diagnostic, error, has_errors, sort_key, warning
from semantics.elab_imports import Loader, default_loader, load_all
from semantics.model import Alias as MAlias
from semantics.model import (
    Bin,
    Connection,
    ConnectionSet,
    ControllerType,
    GroupType,
    Instance,
    Kind,
    Leaf,
    Model,
    PortRef,
    Position,
    PropertyDecl,
    TermNode,
)
from semantics.span import Span
from semantics.syntax import (
    Always,
    Arg,
    BinOp,
    BoolBin,
    ConnDecl,
    ConnectionsSection,
    ControllerDecl,
    EventActionsSection,
    ExternalIoSection,
    HostSection,
    Ident,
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
    StateFormula,
    StringLit,
    Term,
    Termination,
    TerminationClause,
)

__all__ = ["elaborate"]

#: Host of a root process that has no ``host`` section.
DEFAULT_HOST = "localhost"

#: A position's text longer than this is abbreviated to its first and last
#: :data:`_TEXT_END` characters around ``" ... "``.
_TEXT_MAX = 160
_TEXT_END = 60


def elaborate(
    spec: Spec,
    *,
    load: Loader | None = None,
    sources: dict[str, str] | None = None,
) -> tuple[Model | None, list[Diagnostic]]:
    """Elaborate ``spec`` and what it imports.

    ``load(path)`` reads and parses an imported file (default: from ``sources`` when the
    path is a key there, else :func:`semantics.parse.parse_file`). ``sources`` maps file
    names to their text; elaboration adds the text of every file it loads to it (so a
    caller can render diagnostics in imported files) and copies it to :attr:`Model.sources`.
    Returns the model (``None`` when there are errors) and every diagnostic found,
    sorted by place. Never raises on bad input.
    """
    # Elaboration allocates many small objects and frees almost none: the cyclic garbage
    # collector's passes over the growing heap would cost more than the work itself
    # (measured: about half of the time on 10,000 instances). Pause it meanwhile.
    paused = gc.isenabled()
    gc.disable()
    try:
        return _elaborate(spec, load, sources)
    finally:
        if paused:
            gc.enable()


def _elaborate(
    spec: Spec, load: Loader | None, sources: dict[str, str] | None
) -> tuple[Model | None, list[Diagnostic]]:
    srcs = sources if sources is not None else {}
    loaded = load_all(spec, load or default_loader(srcs), dict(srcs))
    srcs.update(loaded.sources)  # the caller sees every file read, even when there are errors
    diags = list(loaded.diagnostics)
    if not loaded.complete or has_errors(diags):
        return None, sorted(diags, key=sort_key)
    el = _Elaborator(loaded.specs, loaded.sources, spec.file)
    model = el.run()
    diags.extend(el.diags)
    diags.sort(key=sort_key)
    if has_errors(diags):
        return None, diags
    return model, diags


# ====================================================================== working data
@dataclass
class _Proc:
    """A process declaration with its sections gathered (first declaration of each name wins)."""

    decl: ProcessDecl
    params: list[str] = field(default_factory=list)
    host: Arg | None = None
    instances: dict[str, InstanceDecl] = field(default_factory=dict)
    aliases: dict[str, _AliasInfo] = field(default_factory=dict)
    conn_sections: list[ConnectionsSection] = field(default_factory=list)
    term: Term | None = None
    has_term_section: bool = False
    props: list[NamedProperty] = field(default_factory=list)
    runs_forever: bool = False
    # filled by later passes
    sets: dict[tuple[str, str], list[_Conn]] = field(default_factory=dict)
    set_spans: dict[tuple[str, str], Span] = field(default_factory=dict)
    model_term: TermNode | None = None
    wiring_errors: bool = False  # a connection could not be resolved: W0005 would guess

    @property
    def name(self) -> str:
        return self.decl.name.name


@dataclass(frozen=True)
class _AliasInfo:
    decl: object  # the syntax Alias (kept for its spans)
    name: Ident
    instance: Ident
    port: Ident


@dataclass(frozen=True)
class _PortInfo:
    """A port of a type resolved down to a controller: ``rel`` is the path below the instance."""

    rel: tuple[str, ...]
    ctrl_type: str
    port: str
    direction: str | None  # "in", "out", or None (undeclared controller)


@dataclass(frozen=True)
class _Conn:
    src_rel: tuple[str, ...]
    src_port: str
    dst_rel: tuple[str, ...]
    dst_port: str
    span: Span


@dataclass
class _Undeclared:
    name: str
    span: Span
    arity: int
    inputs: dict[str, None] = field(default_factory=dict)  # ordered sets
    outputs: dict[str, None] = field(default_factory=dict)


class _Broken:
    """A port whose resolution failed for a reason already reported."""


_BROKEN = _Broken()


def _arg_value(arg: Arg) -> str:
    if isinstance(arg, StringLit):
        return arg.value
    if isinstance(arg, NumberLit):
        return arg.text
    return arg.name


def _keyword_span(section: Span, keyword: str) -> Span:
    """The span of the keyword a section starts with (both spellings have its length)."""
    return Span(section.file, section.line, section.column, section.line, section.column + len(keyword))


def _location(span: Span) -> str:
    return f"{span.file}:{span.line}:{span.column}"


# ====================================================================== the elaborator
class _Elaborator:
    def __init__(self, specs: list[Spec], sources: dict[str, str], root_file: str) -> None:
        self.specs = specs
        self.sources = sources
        self.root_file = root_file
        self.diags: list[Diagnostic] = []
        self.procs: dict[str, _Proc] = {}
        self.ctrl_decls: dict[str, ControllerDecl] = {}
        self.ctrls: dict[str, ControllerType] = {}
        self.undeclared: dict[str, _Undeclared] = {}
        self.decl_spans: dict[str, Span] = {}
        self.port_memo: dict[tuple[str, str], _PortInfo | _Broken | None] = {}
        self.cyclic: set[str] = set()
        self.positions: list[Position] = []
        # (process, instance) pairs that a hint suggested: a misspelt use is still a use,
        # so W0003 ("never used") is not reported for them on top of the error.
        self.suggested: set[tuple[str, str]] = set()
        self.suggested_types: set[str] = set()  # likewise for W0004 after an E0202 hint

    # ------------------------------------------------------------------ helpers
    def err(self, code: str, message: str, span: Span, hint: str | None = None) -> None:
        self.diags.append(error(code, message, span, hint))

    def warn(self, code: str, message: str, span: Span, hint: str | None = None) -> None:
        self.diags.append(warning(code, message, span, hint))

    def type_kind(self, name: str) -> str | None:
        """``"process"``, ``"controller"``, ``"undeclared"`` or ``None`` (unknown / misspelt)."""
        if name in self.procs:
            return "process"
        if name in self.ctrls:
            return "controller"
        if name in self.undeclared:
            return "undeclared"
        return None

    # ------------------------------------------------------------------ driver
    def run(self) -> Model | None:
        self.collect_declarations()
        self.elaborate_controllers()
        for proc in self.procs.values():
            self.gather_sections(proc)
        for proc in self.procs.values():
            self.check_instances(proc)
        self.find_cycles()
        for proc in self.procs.values():
            self.check_aliases(proc)
        for proc in self.procs.values():
            self.check_connections(proc)
        for proc in self.procs.values():
            self.check_term(proc)
            self.check_properties(proc)
        roots = self.find_roots()
        self.check_unconnected_inputs()
        if has_errors(self.diags) or not roots:
            return None
        return self.build(roots)

    # ------------------------------------------------------------------ declarations
    def collect_declarations(self) -> None:
        for spec in self.specs:
            for item in spec.items:
                if isinstance(item, ProcessDecl | ControllerDecl):
                    name = item.name.name
                    if name in self.decl_spans:
                        first = self.decl_spans[name]
                        what = "process" if isinstance(item, ProcessDecl) else "controller"
                        self.err(
                            "E0204",
                            f"duplicate declaration of `{name}`: a {what} of that name is already declared",
                            item.name.span,
                            hint=f"`{name}` is first declared at {_location(first)}; rename one of them",
                        )
                        continue
                    self.decl_spans[name] = item.name.span
                    if isinstance(item, ProcessDecl):
                        self.procs[name] = _Proc(item)
                    else:
                        self.ctrl_decls[name] = item

    def check_params(self, params: tuple[Ident, ...], owner: str) -> list[str]:
        seen: dict[str, Ident] = {}
        for p in params:
            if p.name in seen:
                self.err(
                    "E0204",
                    f"duplicate parameter `{p.name}` of `{owner}`",
                    p.span,
                    hint="each parameter needs its own name",
                )
            else:
                seen[p.name] = p
        return list(seen)

    def elaborate_controllers(self) -> None:
        for name, decl in self.ctrl_decls.items():
            params = self.check_params(decl.params, name)
            clauses: dict[str, Span] = {}
            ports: dict[str, list[Ident]] = {"inputs": [], "outputs": [], "needs": [], "uses": []}
            termination = Termination.TERMINATES
            may_fail = False
            for clause in decl.clauses:
                if isinstance(clause, PortsClause):
                    key, label = clause.keyword, f"`{clause.keyword}`"
                elif isinstance(clause, TerminationClause):
                    key, label = "termination", "termination clause"
                else:
                    key, label = "may fail", "`may fail`"
                if key in clauses:
                    self.err(
                        "E0208",
                        f"{label} written twice in controller `{name}`",
                        clause.span,
                        hint=f"the first is at {_location(clauses[key])}; "
                        + (
                            f"list all names in one clause: `{clause.keyword} a, b;`"
                            if isinstance(clause, PortsClause)
                            else "keep one of them"
                        ),
                    )
                    continue
                clauses[key] = clause.span
                if isinstance(clause, PortsClause):
                    ports.setdefault(clause.keyword, []).extend(clause.names)
                elif isinstance(clause, TerminationClause):
                    termination = clause.termination
                elif isinstance(clause, MayFailClause):
                    may_fail = True
            port_seen: dict[str, str] = {}
            inputs: list[str] = []
            outputs: list[str] = []
            for kw, dest in (("inputs", inputs), ("outputs", outputs)):
                for ident in ports[kw]:
                    if ident.name in port_seen:
                        self.err(
                            "E0204",
                            f"duplicate port `{ident.name}` in controller `{name}`",
                            ident.span,
                            hint=f"`{ident.name}` is already one of its {port_seen[ident.name]}",
                        )
                        continue
                    port_seen[ident.name] = kw
                    dest.append(ident.name)
            needs: list[str] = []
            for ident in ports["needs"]:
                if ident.name not in inputs:
                    is_out = ident.name in outputs
                    self.err(
                        "E0305",
                        f"`needs {ident.name}`: `{ident.name}` is "
                        + ("an output" if is_out else "not an input")
                        + f" of controller `{name}`",
                        ident.span,
                        hint="a controller can only need data on one of its inputs"
                        + (
                            f"; did you mean `{c}`?"
                            if (c := hints.closest(ident.name, inputs)) is not None
                            else (
                                f" ({hints.quoted_list(inputs)})" if inputs else "; declare it with `inputs`"
                            )
                        ),
                    )
                elif ident.name not in needs:
                    needs.append(ident.name)
            uses = list(dict.fromkeys(i.name for i in ports["uses"]))
            self.ctrls[name] = ControllerType(
                name=name,
                params=tuple(params),
                inputs=tuple(inputs),
                outputs=tuple(outputs),
                termination=termination,
                needs=tuple(needs),
                may_fail=may_fail,
                uses=tuple(uses),
                declared=True,
                span=decl.name.span,
            )

    # ------------------------------------------------------------------ process sections
    def gather_sections(self, proc: _Proc) -> None:
        proc.params = self.check_params(proc.decl.params, proc.name)
        host_span: Span | None = None
        term_span: Span | None = None
        for sec in proc.decl.sections:
            if isinstance(sec, HostSection):
                if host_span is not None:
                    self.err(
                        "E0211",
                        f"`host` written twice in process `{proc.name}`",
                        _keyword_span(sec.span, "host"),
                        hint=f"the first is at {_location(host_span)}; a group's supervisor runs on one host",
                    )
                    continue
                host_span = sec.span
                proc.host = sec.host
                if isinstance(sec.host, Ident) and sec.host.name not in proc.params:
                    self.unknown_param(proc, sec.host, "as the host")
            elif isinstance(sec, InstancesSection):
                for inst in sec.instances:
                    name = inst.name.name
                    if name in proc.instances:
                        first = proc.instances[name]
                        self.err(
                            "E0204",
                            f"duplicate instance name `{name}` in process `{proc.name}`",
                            inst.name.span,
                            hint=f"`{name}` is already an instance of `{first.type_name.name}` "
                            f"(at {_location(first.name.span)}); give each instance its own name",
                        )
                        continue
                    proc.instances[name] = inst
            elif isinstance(sec, ExternalIoSection):
                for al in sec.aliases:
                    if al.name.name in proc.aliases:
                        first_al = proc.aliases[al.name.name]
                        self.err(
                            "E0204",
                            f"duplicate external port `{al.name.name}` in process `{proc.name}`",
                            al.name.span,
                            hint=f"`{al.name.name}` is already exported at {_location(first_al.name.span)}",
                        )
                        continue
                    proc.aliases[al.name.name] = _AliasInfo(al, al.name, al.instance, al.port)
            elif isinstance(sec, ConnectionsSection):
                proc.conn_sections.append(sec)
            elif isinstance(sec, EventActionsSection):
                if term_span is not None:
                    self.err(
                        "E0211",
                        f"`internal_event_actions` written twice in process `{proc.name}`",
                        _keyword_span(sec.span, "internal_event_actions"),
                        hint=f"the first is at {_location(term_span)}; combine the terms with an operator",
                    )
                    continue
                term_span = sec.span
                proc.term = sec.term
                proc.has_term_section = True
            elif isinstance(sec, PropertiesSection):
                for np in sec.properties:
                    if isinstance(np.prop, RunsForever):
                        proc.runs_forever = True
                    proc.props.append(np)

    def unknown_param(self, proc: _Proc, ident: Ident, where: str) -> None:
        near = hints.closest(ident.name, proc.params)
        if near is not None:
            hint = f"did you mean the parameter `{near}`?"
        elif proc.params:
            hint = (
                f"the parameters of `{proc.name}` are {hints.quoted_list(proc.params)}; "
                f'write a string for a literal: `"{ident.name}"`'
            )
        else:
            hint = (
                f"`{proc.name}` has no parameters; add `{ident.name}` to them "
                f'or write a string: `"{ident.name}"`'
            )
        self.err(
            "E0207",
            f"unknown parameter `{ident.name}` {where} in process `{proc.name}`",
            ident.span,
            hint=hint,
        )

    # ------------------------------------------------------------------ instances
    def check_instances(self, proc: _Proc) -> None:
        for inst in proc.instances.values():
            tname = inst.type_name.name
            for arg in inst.args:
                if isinstance(arg, Ident) and arg.name not in proc.params:
                    self.unknown_param(proc, arg, f"in the arguments of `{inst.name.name}`")
            kind = self.type_kind(tname)
            if kind is None:
                # A misspelt *process* (defined here, with as many parameters as the
                # instance has arguments) is an error; anything else is a controller
                # written in code, which the spec need not declare (W0001).
                nargs = len(inst.args)
                near = hints.closest(
                    tname, [n for n, p in self.procs.items() if len(p.params) == nargs], hints.TYPE_CUTOFF
                )
                if near is not None:
                    self.suggested_types.add(near)
                    self.err(
                        "E0202",
                        f"unknown type `{tname}` of instance `{inst.name.name}`",
                        inst.type_name.span,
                        hint=f"did you mean `{near}` (the process declared at "
                        f"{_location(self.decl_spans[near])})?",
                    )
                    continue
                self.undeclared[tname] = _Undeclared(tname, inst.type_name.span, len(inst.args))
                similar = hints.closest(tname, list(self.ctrls), hints.TYPE_CUTOFF)
                self.warn(
                    "W0001",
                    f"controller type `{tname}` is not declared: it is assumed to terminate, never fail, "
                    "and have the ports its connections use",
                    inst.type_name.span,
                    hint=(
                        f"did you mean the declared controller `{similar}`? If not, declare `{tname}` too"
                        if similar is not None
                        else f"declare it to check its ports and behaviour: `controller {tname}("
                        + ", ".join(["host", *(f"arg{i + 2}" for i in range(nargs - 1))][:nargs])
                        + ") { inputs ...; outputs ...; terminates; }`"
                    ),
                )
                continue
            if kind == "undeclared":
                continue
            params = self.procs[tname].params if kind == "process" else list(self.ctrls[tname].params)
            if len(inst.args) != len(params):
                n = len(params)
                self.err(
                    "E0203",
                    f"`{tname}` takes {n} argument{'s' if n != 1 else ''}, "
                    f"but `{inst.name.name}` gives {len(inst.args)}",
                    inst.type_name.span,
                    hint=f"write `{inst.name.name} instof {tname}({', '.join(params)});`"
                    if params
                    else f"write `{inst.name.name} instof {tname}();`",
                )

    def find_cycles(self) -> None:
        """Report every instantiation cycle among process types (E0205), iteratively."""
        colour: dict[str, int] = {}  # 1: on the stack, 2: done
        reported: set[frozenset[str]] = set()
        for start in self.procs:
            if colour.get(start):
                continue
            stack: list[tuple[str, Iterator[InstanceDecl]]] = [
                (start, iter(self.procs[start].instances.values()))
            ]
            path = [start]
            colour[start] = 1
            while stack:
                name, it = stack[-1]
                nxt = next(it, None)
                if nxt is None:
                    stack.pop()
                    path.pop()
                    colour[name] = 2
                    continue
                child = nxt.type_name.name
                if child not in self.procs:
                    continue
                c = colour.get(child, 0)
                if c == 1:
                    cycle = path[path.index(child) :]
                    self.cyclic.update(cycle)
                    key = frozenset(cycle)
                    if key not in reported:
                        reported.add(key)
                        chain = " -> ".join(f"`{n}`" for n in [*cycle, child])
                        self.err(
                            "E0205",
                            f"instantiation cycle: {chain}",
                            nxt.type_name.span,
                            hint="a process cannot contain itself, directly or through its sub-processes; "
                            "to repeat a behaviour use the recurrent operator `:;` in the term",
                        )
                elif c == 0:
                    colour[child] = 1
                    path.append(child)
                    stack.append((child, iter(self.procs[child].instances.values())))

    # ------------------------------------------------------------------ names in a group
    def local_instance(self, proc: _Proc, ident: Ident, where: str, *, endpoint: bool = False) -> bool:
        """Is ``ident`` an instance of ``proc``? Report E0201 / E0206 / E0304 when not."""
        name = ident.name
        if name in proc.instances:
            return True
        of_type = [n for n, d in proc.instances.items() if d.type_name.name == name]
        if of_type:
            self.suggested.update((proc.name, n) for n in of_type)
            self.err(
                "E0206",
                f"`{name}` is a type, not an instance, {where}",
                ident.span,
                hint=(
                    f"use the instance `{of_type[0]}`"
                    if len(of_type) == 1
                    else f"use one of its instances {hints.quoted_list(of_type)}"
                ),
            )
            return False
        if self.type_kind(name) is not None or name in self.ctrl_decls:
            suggestion = self.suggest_instance(proc, name)
            self.err(
                "E0206",
                f"`{name}` is a type, not an instance, {where}; `{proc.name}` has no instance of it",
                ident.span,
                hint=suggestion
                or f"declare one in `instantiated_processes`: `{name.lower()} instof {name}(...);` "
                "and use that name",
            )
            return False
        owners = [p.name for p in self.procs.values() if p is not proc and name in p.instances]
        if owners and endpoint:
            self.err(
                "E0304",
                f"connection endpoint `{name}` is not an instance of `{proc.name}` "
                f"(it is an instance in `{owners[0]}`)",
                ident.span,
                hint=f"a group connects only its own instances; export the port from `{owners[0]}` with "
                f"`external_io` and connect the instance of `{owners[0]}` instead",
            )
            return False
        hint = self.suggest_instance(proc, name)
        if hint is None:
            if name in proc.params:
                hint = f"`{name}` is a parameter of `{proc.name}`, not an instance"
            elif owners:
                hint = f"`{name}` is an instance in `{owners[0]}`, not in `{proc.name}`"
            elif proc.instances:
                hint = f"the instances of `{proc.name}` are {hints.quoted_list(list(proc.instances))}"
            else:
                hint = f"`{proc.name}` has no instances; declare them in `instantiated_processes`"
        self.err("E0201", f"unknown instance `{name}` {where}", ident.span, hint=hint)
        return False

    def suggest_instance(self, proc: _Proc, name: str) -> str | None:
        cands = [
            hints.InstanceInfo(
                n, d.type_name.name, tuple(a.value for a in d.args if isinstance(a, StringLit))
            )
            for n, d in proc.instances.items()
        ]
        best = hints.best_instance(name, cands)
        if best is None:
            return None
        self.suggested.add((proc.name, best.name))
        return f"did you mean `{best.name}` (instance of {best.type_name})?"

    # ------------------------------------------------------------------ ports
    def port_of(self, type_name: str, port: str) -> _PortInfo | _Broken | None:
        """Resolve ``port`` of a type down to a controller port; ``None`` if it has no such port.

        Follows ``external_io`` aliases down the type tree iteratively (a chain may be as
        long as the nesting of types), memoising every step.
        """
        chain: list[tuple[tuple[str, str], str]] = []  # (key, alias's instance) walked through
        seen: set[tuple[str, str]] = set()
        t, p = type_name, port
        result: _PortInfo | _Broken | None
        while True:
            key = (t, p)
            if key in self.port_memo:
                result = self.port_memo[key]
                break
            if key in seen or t in self.cyclic:
                result = _BROKEN
                break
            seen.add(key)
            step = self._port_step(t, p)
            if not isinstance(step, tuple):
                result = step
                self.port_memo[key] = result
                break
            inst_name, t, p = step
            chain.append((key, inst_name))
        for key, inst_name in reversed(chain):
            if isinstance(result, _PortInfo):
                result = _PortInfo((inst_name, *result.rel), result.ctrl_type, result.port, result.direction)
            else:
                result = _BROKEN  # the inner alias is wrong: reported where it is written
            self.port_memo[key] = result
        return result

    def _port_step(self, type_name: str, port: str) -> _PortInfo | _Broken | tuple[str, str, str] | None:
        """One step: the controller port itself, or ``(instance, its type, its port)`` to follow."""
        kind = self.type_kind(type_name)
        if kind == "controller":
            ct = self.ctrls[type_name]
            if port in ct.inputs:
                return _PortInfo((), type_name, port, "in")
            if port in ct.outputs:
                return _PortInfo((), type_name, port, "out")
            return None
        if kind == "undeclared":
            return _PortInfo((), type_name, port, None)
        if kind == "process":
            proc = self.procs[type_name]
            al = proc.aliases.get(port)
            if al is None:
                return None
            inst = proc.instances.get(al.instance.name)
            if inst is None:
                return _BROKEN
            return (al.instance.name, inst.type_name.name, al.port.name)
        return _BROKEN  # unknown type: already reported

    def ports_hint(self, type_name: str, port: str) -> str:
        kind = self.type_kind(type_name)
        if kind == "controller":
            ct = self.ctrls[type_name]
            names = [*ct.inputs, *ct.outputs]
            near = hints.closest(port, names)
            if near is not None:
                return f"did you mean `{near}`?"
            ins = hints.quoted_list(list(ct.inputs)) or "none"
            outs = hints.quoted_list(list(ct.outputs)) or "none"
            return f"controller `{type_name}` declares inputs {ins} and outputs {outs}"
        proc = self.procs[type_name]
        near = hints.closest(port, list(proc.aliases))
        if near is not None:
            return f"did you mean `{near}`?"
        if proc.aliases:
            return f"`{type_name}` exports {hints.quoted_list(list(proc.aliases))} (its `external_io`)"
        return f"`{type_name}` exports no ports; add one to its `external_io`: `{port} = instance, Port;`"

    def endpoint(
        self, proc: _Proc, inst: Ident, port: Ident, where: str, code: str = "E0301", endpoint: bool = True
    ) -> _PortInfo | _Broken | None:
        """Resolve ``inst, port`` in ``proc``; report unknown names. ``None``: not resolvable."""
        if not self.local_instance(proc, inst, where, endpoint=endpoint):
            return None
        tname = proc.instances[inst.name].type_name.name
        info = self.port_of(tname, port.name)
        if info is None:
            kind = self.type_kind(tname)
            what = "exports no port" if kind == "process" else "has no port"
            self.err(
                code,
                f"`{inst.name}` ({tname}) {what} `{port.name}`",
                port.span,
                hint=self.ports_hint(tname, port.name),
            )
        return info

    def check_aliases(self, proc: _Proc) -> None:
        for al in proc.aliases.values():
            self.endpoint(
                proc,
                al.instance,
                al.port,
                f"in the `external_io` of `{proc.name}`",
                code="E0306",
                endpoint=False,
            )

    # ------------------------------------------------------------------ connections
    def check_connections(self, proc: _Proc) -> None:
        before = len(self.diags)
        self._check_connections(proc)
        proc.wiring_errors = any(d.is_error for d in self.diags[before:])

    def _check_connections(self, proc: _Proc) -> None:
        for sec in proc.conn_sections:
            owner_ok = self.local_instance(
                proc, sec.owner, f"as the owner of a connection set in `{proc.name}`", endpoint=True
            )
            conns: list[_Conn] = []
            for c in sec.connections:
                where = f"in a connection of `{proc.name}`"
                src = self.endpoint(proc, c.src, c.src_port, where)
                dst = self.endpoint(proc, c.dst, c.dst_port, where)
                if isinstance(src, _PortInfo) and isinstance(dst, _PortInfo):
                    if self.check_direction(c, src, dst):
                        conns.append(
                            _Conn((c.src.name, *src.rel), src.port, (c.dst.name, *dst.rel), dst.port, c.span)
                        )
                        self.infer_undeclared(src, "out")
                        self.infer_undeclared(dst, "in")
            if owner_ok:
                key = (sec.owner.name, sec.label.name)
                proc.sets.setdefault(key, []).extend(conns)
                proc.set_spans.setdefault(key, sec.label.span)

    def infer_undeclared(self, info: _PortInfo, direction: str) -> None:
        und = self.undeclared.get(info.ctrl_type)
        if und is not None:
            (und.outputs if direction == "out" else und.inputs)[info.port] = None

    def check_direction(self, c: ConnDecl, src: _PortInfo, dst: _PortInfo) -> bool:
        s, d = src.direction, dst.direction
        src_txt, dst_txt = f"`{c.src.name}, {c.src_port.name}`", f"`{c.dst.name}, {c.dst_port.name}`"
        if s == "in" and d == "out":
            self.err(
                "E0302",
                f"connection written backwards: {src_txt} is an input and {dst_txt} is an output",
                c.src_port.span,
                hint=f"connections go output -> input: write `{c.dst.name}, {c.dst_port.name} -> "
                f"{c.src.name}, {c.src_port.name};`",
            )
            return False
        if s == "in":
            self.err(
                "E0302",
                f"input connected to input: {src_txt} is an input of `{src.ctrl_type}`",
                c.src_port.span,
                hint="a connection starts at an output (`src, OutPort -> dst, InPort`)",
            )
            return False
        if d == "out":
            self.err(
                "E0302",
                f"output connected to output: {dst_txt} is an output of `{dst.ctrl_type}`",
                c.dst_port.span,
                hint="a connection ends at an input (`src, OutPort -> dst, InPort`)",
            )
            return False
        return True

    # ------------------------------------------------------------------ terms
    def check_term(self, proc: _Proc) -> None:
        where = f"in the event actions of `{proc.name}`"
        used: set[str] = set()
        activated: set[tuple[str, str]] = set()
        labels_of: dict[str, set[str]] = {}
        for owner, label in proc.set_spans:
            labels_of.setdefault(owner, set()).add(label)
        term = proc.term
        if term is not None:
            # Pre-order list of the syntax nodes, then bottom-up construction (no recursion).
            order: list[Term] = []
            stack: list[Term] = [term]
            while stack:
                node = stack.pop()
                order.append(node)
                if isinstance(node, BinOp):
                    stack.append(node.right)
                    stack.append(node.left)
            base = len(self.positions)
            built: list[TermNode] = []
            pieces: list[_Text] = []  # the texts of the subterms just built, like `built`
            texts: list[str] = [""] * len(order)
            for i in range(len(order) - 1, -1, -1):
                node = order[i]
                pos = base + i
                if isinstance(node, Ref):
                    name = node.name.name
                    labels: list[str] = []
                    if self.local_instance(proc, node.name, where):
                        used.add(name)
                        declared = labels_of.get(name, set())
                        for lab in node.labels:
                            if lab.name in labels:
                                continue
                            labels.append(lab.name)
                            activated.add((name, lab.name))
                            if lab.name not in declared:
                                self.unknown_label(proc, name, lab, sorted(declared))
                    built.append(Leaf(pos, name, tuple(labels)))
                    pieces.append(_Text.of(_ref_text(node)))
                else:
                    left = built.pop()
                    right = built.pop()
                    built.append(Bin(pos, node.op, left, right))
                    ltext, rtext = pieces.pop(), pieces.pop()
                    pieces.append(_bin_text(node, ltext, rtext))
                texts[i] = pieces[-1].show()
            proc.model_term = built[0]
            for i, node in enumerate(order):
                self.positions.append(Position(base + i, proc.name, node.span, texts[i]))
        for key, span in proc.set_spans.items():
            if key not in activated and key[0] in proc.instances:
                self.warn(
                    "W0002",
                    f"connection set `{key[1]}` of `{key[0]}` is never activated",
                    span,
                    hint=f"activate it in the event actions by writing `{key[0]}[{key[1]}]`",
                )
        for name, inst in proc.instances.items():
            if name not in used and (proc.name, name) not in self.suggested:
                self.warn(
                    "W0003",
                    f"instance `{name}` of `{proc.name}` is never used in its event actions",
                    inst.name.span,
                    hint=f"name `{name}` in the `internal_event_actions` of `{proc.name}`, or remove it",
                )

    def unknown_label(self, proc: _Proc, owner: str, lab: Ident, declared: list[str]) -> None:
        near = hints.closest(lab.name, declared)
        if near is not None:
            hint = f"did you mean `{near}`?"
        elif declared:
            hint = f"the connection sets of `{owner}` are {hints.quoted_list(declared)}"
        else:
            hint = f"declare it: `internal_connections({owner}, {lab.name}) {{ ... }}`"
        self.err(
            "E0303",
            f"`{owner}` has no connection set `{lab.name}` in `{proc.name}`",
            lab.span,
            hint=hint,
        )

    # ------------------------------------------------------------------ properties
    def check_properties(self, proc: _Proc) -> None:
        names: dict[str, Span] = {}
        for np in proc.props:
            if np.name is not None:
                if np.name.name in names:
                    self.err(
                        "E0204",
                        f"duplicate property name `{np.name.name}` in process `{proc.name}`",
                        np.name.span,
                        hint=f"the first is at {_location(names[np.name.name])}",
                    )
                else:
                    names[np.name.name] = np.name.span
            for path in _property_paths(np):
                self.check_path(proc, path)

    def check_path(self, proc: _Proc, path: PathRef) -> None:
        cur: _Proc | None = proc
        walked: list[str] = []
        for part in path.parts:
            if cur is None:
                self.err(
                    "E0210",
                    f"`{'.'.join(walked)}` is a controller: it has no instance `{part.name}`",
                    part.span,
                    hint="a path names instances from the group down: `group.child`",
                )
                return
            inst = cur.instances.get(part.name)
            if inst is None and not walked and part.name == proc.name:
                self.err(
                    "E0210",
                    f"`{part.name}` in a property path: paths are relative to `{proc.name}`",
                    part.span,
                    hint=f"name the instances of `{proc.name}` ({hints.quoted_list(list(proc.instances))}); "
                    "the group itself is not a path",
                )
                return
            if inst is None:
                near = hints.closest(part.name, list(cur.instances))
                prefix = f"`{'.'.join(walked)}` ({cur.name})" if walked else f"`{cur.name}`"
                self.err(
                    "E0210",
                    f"unknown instance `{part.name}` in a property path: {prefix} has no such instance",
                    part.span,
                    hint=f"did you mean `{near}`?"
                    if near is not None
                    else (
                        f"the instances of `{cur.name}` are {hints.quoted_list(list(cur.instances))}"
                        if cur.instances
                        else f"`{cur.name}` has no instances"
                    ),
                )
                return
            walked.append(part.name)
            cur = self.procs.get(inst.type_name.name)

    # ------------------------------------------------------------------ roots
    def find_roots(self) -> list[str]:
        if "main" in self.procs:
            roots = ["main"]
        else:
            instantiated = {d.type_name.name for p in self.procs.values() for d in p.instances.values()}
            roots = [n for n in self.procs if n not in instantiated]
        if not roots:
            span = Span(self.root_file, 1, 1, 1, 1)
            if not self.procs:
                self.err(
                    "E0209",
                    "no root process: the spec declares no `process`",
                    span,
                    hint="add a root group: `process main() { instantiated_processes { ... } "
                    "internal_event_actions { ... } }`",
                )
            else:
                self.err(
                    "E0209",
                    "no root process: every process is instantiated by another one",
                    span,
                    hint="name the root `main`, or break the instantiation cycle",
                )
            return []
        reachable: set[str] = set()
        stack = list(roots)
        while stack:
            n = stack.pop()
            if n in reachable:
                continue
            reachable.add(n)
            stack.extend(
                d.type_name.name for d in self.procs[n].instances.values() if d.type_name.name in self.procs
            )
        for name, proc in self.procs.items():
            if name not in reachable and name not in self.suggested_types:
                self.warn(
                    "W0004",
                    f"process `{name}` is never instantiated from the root `{roots[0]}`",
                    proc.decl.name.span,
                    hint="instantiate it in a group below the root, or remove it",
                )
        return roots

    def check_unconnected_inputs(self) -> None:
        """W0005: a declared input of a child controller that no connection of the group feeds
        and that the group does not export."""
        for proc in self.procs.values():
            if proc.wiring_errors:
                continue
            fed: set[tuple[str, str]] = set()
            for conns in proc.sets.values():
                # Deeper destinations are inputs of a sub-group's own children: that
                # group exports them, and its own check covers them.
                fed.update((c.dst_rel[0], c.dst_port) for c in conns if len(c.dst_rel) == 1)
            exported = {(a.instance.name, a.port.name) for a in proc.aliases.values()}
            for name, inst in proc.instances.items():
                ct = self.ctrls.get(inst.type_name.name)
                if ct is None:
                    continue
                for port in ct.inputs:
                    if (name, port) not in fed and (name, port) not in exported:
                        needed = port in ct.needs
                        self.warn(
                            "W0005",
                            f"input `{port}` of `{name}` ({ct.name}) is never connected"
                            + (" although it `needs` it: it can never terminate" if needed else ""),
                            inst.name.span,
                            hint=f"connect an output to it in an `internal_connections` section of "
                            f"`{proc.name}`, e.g. `src, Out -> {name}, {port};`",
                        )

    # ------------------------------------------------------------------ the model
    def build(self, roots: list[str]) -> Model:
        instances: dict[str, Instance] = {}
        sets: list[ConnectionSet] = []
        props: list[PropertyDecl] = []
        runs_forever: set[str] = set()
        # (path, name, type, args, env of the enclosing group, host of the parent, parent, span)
        todo: list[tuple[str, str, str, tuple[str, ...], str, str | None, Span]] = []
        for root in reversed(roots):
            rp = self.procs[root]
            todo.append((root, root, root, tuple(rp.params), DEFAULT_HOST, None, rp.decl.span))
        while todo:
            path, name, tname, args, parent_host, parent, span = todo.pop()
            proc = self.procs.get(tname)
            if proc is None:
                host = args[0] if args else parent_host
                kind = Kind.CONTROLLER
                children: tuple[str, ...] = ()
            else:
                kind = Kind.GROUP
                env = dict(zip(proc.params, args, strict=False))
                host = parent_host
                if proc.host is not None:
                    host = env[proc.host.name] if isinstance(proc.host, Ident) else _arg_value(proc.host)
                children = tuple(f"{path}.{n}" for n in proc.instances)
                for (owner, label), conns in proc.sets.items():
                    sets.append(
                        ConnectionSet(
                            group=path,
                            owner=f"{path}.{owner}",
                            label=label,
                            connections=tuple(
                                Connection(
                                    PortRef(".".join((path, *c.src_rel)), c.src_port),
                                    PortRef(".".join((path, *c.dst_rel)), c.dst_port),
                                    c.span,
                                )
                                for c in conns
                            ),
                            span=proc.set_spans[(owner, label)],
                        )
                    )
                if proc.runs_forever:
                    runs_forever.add(path)
                props.extend(
                    PropertyDecl(path, np) for np in proc.props if not isinstance(np.prop, RunsForever)
                )
                for cname, decl in reversed(proc.instances.items()):
                    cargs = tuple(env[a.name] if isinstance(a, Ident) else _arg_value(a) for a in decl.args)
                    todo.append((f"{path}.{cname}", cname, decl.type_name.name, cargs, host, path, decl.span))
            instances[path] = Instance(
                path=path,
                name=name,
                type_name=tname,
                kind=kind,
                host=host,
                args=args,
                parent=parent,
                children=children,
                span=span,
            )
        controller_types: dict[str, ControllerType] = dict(self.ctrls)
        for und in self.undeclared.values():
            controller_types[und.name] = ControllerType(
                name=und.name,
                params=tuple(f"arg{i + 1}" for i in range(und.arity)),
                inputs=tuple(und.inputs),
                outputs=tuple(und.outputs),
                termination=Termination.TERMINATES,
                declared=False,
                span=und.span,
            )
        group_types = {
            name: GroupType(
                name=name,
                params=tuple(p.params),
                instances=tuple((n, d.type_name.name) for n, d in p.instances.items()),
                aliases=tuple(
                    MAlias(a.name.name, a.instance.name, a.port.name, a.name.span) for a in p.aliases.values()
                ),
                term=p.model_term,
                host=None if p.host is None else _arg_value(p.host),
                span=p.decl.span,
            )
            for name, p in self.procs.items()
        }
        return Model(
            roots=tuple(roots),
            instances=instances,
            controller_types=controller_types,
            group_types=group_types,
            connection_sets=tuple(sets),
            positions=tuple(self.positions),
            properties=tuple(props),
            runs_forever=frozenset(runs_forever),
            sources=dict(self.sources),
        )


# ====================================================================== term and property walks
@dataclass(frozen=True)
class _Text:
    """The canonical text of a subterm, kept whole when short, else only its two ends.

    Texts are composed bottom-up (cost linear in the size of the term, whatever its
    shape) with the printer's layout, so a short text is exactly
    :func:`semantics.printer.format_term` of the subterm (a test checks it).
    """

    head: str
    tail: str
    whole: bool

    @staticmethod
    def of(text: str) -> _Text:
        return (
            _Text(text, text, True)
            if len(text) <= _TEXT_MAX
            else _Text(text[:_TEXT_END], text[-_TEXT_END:], False)
        )

    def show(self) -> str:
        return self.head if self.whole else f"{self.head} ... {self.tail}"

    @staticmethod
    def cat(parts: list[_Text]) -> _Text:
        if all(p.whole for p in parts):
            return _Text.of("".join(p.head for p in parts))
        head = ""
        for p in parts:
            head += p.head
            if not p.whole or len(head) >= _TEXT_END:
                break
        tail = ""
        for p in reversed(parts):
            tail = p.tail + tail
            if not p.whole or len(tail) >= _TEXT_END:
                break
        return _Text(head[:_TEXT_END], tail[-_TEXT_END:], False)


_OPEN, _CLOSE = _Text.of("("), _Text.of(")")
_SEPARATORS = {op: _Text.of(", " if op is Op.PAR else f" {op.value} ") for op in Op}


def _ref_text(ref: Ref) -> str:
    if ref.labels:
        return f"{ref.name.name}[{', '.join(lab.name for lab in ref.labels)}]"
    return ref.name.name


def _needs_parens(parent: Op, child: Term, right: bool) -> bool:
    """The printer's rule: fewest parentheses that keep the tree."""
    if not isinstance(child, BinOp):
        return False
    p, c = _PRECEDENCE[parent], _PRECEDENCE[child.op]
    if c != p:
        return c < p
    return right != parent.right_assoc


_PRECEDENCE = {op: op.precedence for op in Op}  # Op.precedence builds a dict per call


def _bin_text(node: BinOp, left: _Text, right: _Text) -> _Text:
    parts: list[_Text] = []
    for child, text, is_right in ((node.left, left, False), (node.right, right, True)):
        if is_right:
            parts.append(_SEPARATORS[node.op])
        if _needs_parens(node.op, child, is_right):
            parts.extend((_OPEN, text, _CLOSE))
        else:
            parts.append(text)
    return _Text.cat(parts)


def _property_paths(np: NamedProperty) -> Iterable[PathRef]:
    prop = np.prop
    if isinstance(prop, Response):
        yield prop.trigger.path
        yield prop.response.path
    elif isinstance(prop, Precedence):
        yield prop.event.path
        yield prop.after.path
    elif isinstance(prop, Never | Always):
        stack: list[StateFormula] = [prop.formula]
        while stack:
            f = stack.pop()
            if isinstance(f, Running):
                yield f.path
            elif isinstance(f, Not):
                stack.append(f.operand)
            elif isinstance(f, BoolBin):
                stack.append(f.right)
                stack.append(f.left)

"""Elaboration: a parsed spec (and its imports) -> the elaborated :class:`~semantics.model.Model`.

``elaborate(spec)`` resolves every name of ``docs/language.md`` §2 and builds the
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
  written in code and need not be declared, so a name close to a known controller type
  stays a warning, whose hint names it: a declared controller, else an undeclared type
  that more instances use, or as many and first used earlier: ``Stpe`` beside ``Step``.)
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

The passes are functions of one shared :class:`~semantics.elab_context.Elaboration`, in
modules by subject: :mod:`~semantics.elab_declarations` (declarations, sections,
instance types, cycles), :mod:`~semantics.elab_wiring` (instance names, ports,
connections), :mod:`~semantics.elab_terms` (terms, properties),
:mod:`~semantics.elab_build` (roots, the model), with :mod:`~semantics.elab_imports`
(loading imported files), :mod:`~semantics.elab_formulas` (``formula "…"`` properties)
and :mod:`~semantics.elab_hints` (name suggestions).

Every pass is iterative or bounded by the nesting of *types* (not terms), so deep terms
and long chains cannot overflow the interpreter stack, and the cost is linear in the
size of the spec plus the size of the instance tree.
"""

from __future__ import annotations

from semantics.diagnostics import Diagnostic, has_errors, sort_key
from semantics.elab_build import build, find_roots
from semantics.elab_context import Elaboration
from semantics.elab_declarations import (
    check_instances,
    collect_declarations,
    elaborate_controllers,
    find_cycles,
    gather_sections,
    report_undeclared,
)
from semantics.elab_imports import Loader, default_loader, load_all
from semantics.elab_terms import check_properties, check_term
from semantics.elab_wiring import check_aliases, check_connections, check_unconnected_inputs
from semantics.gcpause import gc_paused
from semantics.model import Model
from semantics.syntax import Spec

__all__ = ["elaborate"]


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
    with gc_paused():  # elaboration allocates much and frees little (see gcpause)
        return _elaborate(spec, load, sources)


def _elaborate(
    spec: Spec, load: Loader | None, sources: dict[str, str] | None
) -> tuple[Model | None, list[Diagnostic]]:
    srcs = sources if sources is not None else {}
    loaded = load_all(spec, load or default_loader(srcs), dict(srcs))
    srcs.update(loaded.sources)  # the caller sees every file read, even when there are errors
    diags = list(loaded.diagnostics)
    if not loaded.complete or has_errors(diags):
        return None, sorted(diags, key=sort_key)
    ctx = Elaboration(loaded.specs, loaded.sources, spec.file)
    model = _run(ctx)
    diags.extend(ctx.diags)
    diags.sort(key=sort_key)
    if has_errors(diags):
        return None, diags
    return model, diags


def _run(ctx: Elaboration) -> Model | None:
    """The passes in order: type level for every declaration, then (without errors) the
    instance level. Each pass after the first may rely on what the earlier ones gathered."""
    collect_declarations(ctx)
    elaborate_controllers(ctx)
    for proc in ctx.procs.values():
        gather_sections(ctx, proc)
    for proc in ctx.procs.values():
        check_instances(ctx, proc)
    report_undeclared(ctx)
    find_cycles(ctx)
    for proc in ctx.procs.values():
        check_aliases(ctx, proc)
    for proc in ctx.procs.values():
        check_connections(ctx, proc)
    for proc in ctx.procs.values():
        check_term(ctx, proc)
        check_properties(ctx, proc)
    roots = find_roots(ctx)
    check_unconnected_inputs(ctx)
    if has_errors(ctx.diags) or not roots:
        return None
    model = build(ctx, roots)
    return None if has_errors(ctx.diags) else model

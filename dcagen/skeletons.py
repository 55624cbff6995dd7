"""``skeletons.py`` of a generated package: one :class:`~dcagen.runtime.Controller` class
per controller type, with its ports and empty hooks, for the user to copy and fill in.

Port names that would shadow a :class:`~dcagen.runtime.Controller` attribute (or start
with ``_``) are declared through ``EXTRA_INPUTS`` / ``EXTRA_OUTPUTS`` instead.
"""

from __future__ import annotations

from collections.abc import Sequence

from dcagen import pyemit
from dcagen.geninfo import Names, SpecInfo, header
from dcagen.pyemit import fmt
from dcagen.runtime import Controller, Deployment
from semantics.model import Model

__all__ = ["skeletons"]

_RESERVED_ATTRS = set(dir(Controller)) | {"period"}


def skeletons(deps: Sequence[Deployment], model: Model, names: Names, spec: SpecInfo) -> str:
    """The text of ``skeletons.py``."""
    out = [
        header(spec, "controller skeletons"),
        '"""Controller skeletons: one class per controller type of the spec, with its ports.\n',
        "Copy this file to a module of your own (generation overwrites this one, never yours),",
        "fill in the hooks, and run the spec with it: ``dca run SPEC --controllers yourmodule``.",
        "The runtime finds a class by its type name (a module attribute) or in ``CONTROLLERS``.",
        '"""\n',
        "from __future__ import annotations\n",
    ]
    seen: list[str] = []
    for d in deps:
        for c in d.controller_types:
            if c.name not in seen:
                seen.append(c.name)
    needs_in = needs_out = False
    classes = []
    for tname in seen:
        ct = model.controller_types.get(tname)
        decl = next(c for d in deps for c in d.controller_types if c.name == tname)
        cname = names.classes[tname]
        lines = [f"class {cname}(Controller):"]
        clauses = []
        if ct is not None:
            clauses.append(ct.termination.value)
            if ct.needs:
                clauses.append("needs " + ", ".join(pyemit.py_name(n, what="port") for n in ct.needs))
            if ct.may_fail:
                clauses.append("may fail")
            if ct.uses:
                clauses.append("uses " + ", ".join(pyemit.py_name(n, what="resource") for n in ct.uses))
            if not ct.declared:
                clauses.append("undeclared in the spec: default behaviour assumed")
        params = ", ".join(pyemit.py_name(p, what="parameter") for p in decl.params)
        lines.append(
            f'    """Controller type ``{pyemit.py_name(tname, what="type name")}({params})``'
            + (f": {'; '.join(clauses)}." if clauses else ".")
            + '"""'
        )
        lines.append("")
        extra_in: list[str] = []
        extra_out: list[str] = []
        for p in decl.inputs:
            pyemit.py_name(p, what="port")
            if p in _RESERVED_ATTRS or p.startswith("_"):
                extra_in.append(p)
            else:
                lines.append(f"    {p} = Input()")
                needs_in = True
        for p in decl.outputs:
            pyemit.py_name(p, what="port")
            if p in _RESERVED_ATTRS or p.startswith("_"):
                extra_out.append(p)
            else:
                lines.append(f"    {p} = Output()")
                needs_out = True
        if extra_in:
            lines.append(f"    EXTRA_INPUTS = {fmt(tuple(extra_in), 4)}")
        if extra_out:
            lines.append(f"    EXTRA_OUTPUTS = {fmt(tuple(extra_out), 4)}")
        lines.append("    period = None  # seconds between calc() calls while running; None: no calls")
        lines.append("")
        for hook, doc in (
            ("init", "Once, before the run signal."),
            ("run", "The supervisor started this controller (``self.value``: the value from ``:``)."),
            ("calc", "One period of work; end with ``self.done(value)`` or ``self.fail(reason)``."),
            ("stop", "The supervisor preempted this controller: make its hardware safe."),
        ):
            lines.append(f"    def {hook}(self) -> None:")
            lines.append(f'        """{doc}"""')
            lines.append("")
        classes.append("\n".join(lines).rstrip() + "\n")
    imports = ["Controller"] + (["Input"] if needs_in else []) + (["Output"] if needs_out else [])
    out.append(pyemit.import_line("dcagen.runtime", imports) + "\n")
    out.append("\n\n".join(classes))
    entries = "".join(f"    {t!a}: {names.classes[t]},\n" for t in seen)
    out.append("\n#: Controller type name (as the spec writes it) -> class.")
    out.append("CONTROLLERS: dict[str, type[Controller]] = {\n" + entries + "}")
    return "\n".join(out) + "\n"

"""Model (+ verdicts) -> a generated Python package of supervisors, deterministically.

:func:`render_package` returns the files as data (path, text) — the same bytes on
every run for the same spec; :func:`generate` writes them; :func:`check_package` tells
whether a package on disk still matches its spec. The package::

    OUT/__init__.py                  DEPLOYMENT (and DEPLOYMENTS per root), how to run it
    OUT/deployment.py                every instance with its host, every connection set
    OUT/supervisors/<type>.py        one per process type: its term, compiled to the
                                     runtime's static structure (Leaf / Node literals)
    OUT/skeletons.py                 one Controller class per controller type, with its
                                     ports: copy it to your own module and fill it in
    OUT/manifest.json                the deployment as data, for tools and executers

Every file starts with a header naming the spec and its sha256. Generation never
writes anything but these files (your own modules beside them are left alone), and
removes nothing. Strings from the spec reach the code only as ``ascii()`` literals,
names only after :func:`dcagen.pyemit.py_name` (see :mod:`dcagen.pyemit`).
"""

from __future__ import annotations

import textwrap
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Protocol

from dcagen import pyemit
from dcagen.build import deployment_of
from dcagen.geninfo import GeneratedFile, GenerationError, Names, SpecInfo, Verdict, header, names_of
from dcagen.manifest import manifest
from dcagen.pyemit import Call, Code, fmt
from dcagen.runtime import Deployment, GroupTypeDecl, compile_term, term_text
from dcagen.runtime.term import flatten
from dcagen.skeletons import skeletons
from semantics.model import Model

__all__ = [
    "GeneratedFile",
    "GenerationError",
    "GenerationRefused",
    "SpecInfo",
    "Verdict",
    "check_package",
    "generate",
    "render_package",
    "write_package",
]


class _Valued(Protocol):
    @property
    def value(self) -> str: ...


class ResultLike(Protocol):
    """What :func:`generate` reads of a verifier result (:class:`dcaverify.verdict.CheckResult`)."""

    @property
    def check(self) -> _Valued: ...
    @property
    def status(self) -> _Valued: ...
    @property
    def subject(self) -> str: ...
    @property
    def failed(self) -> bool: ...


class VerifyReportLike(Protocol):
    """What :func:`generate` reads of a :class:`dcaverify.verify.VerifyReport`."""

    @property
    def results(self) -> Mapping[str, Sequence[ResultLike]]: ...


# ---------------------------------------------------------------- files
def _supervisor_module(g: GroupTypeDecl, spec: SpecInfo) -> str:
    term = flatten(g.term) if g.term is not None else None
    depth = compile_term(term).depth if term is not None else 0
    lines = [
        header(spec, f"the supervisor of process type {g.name}"),
        f'"""Supervisor of process type ``{g.name}``.\n',
        "Its event actions, compiled to the runtime's static structure (associative chains",
        "merged into n-ary nodes; ``pos`` is the term position in the spec, for tracing):\n",
    ]
    if term is not None:
        wrapped = textwrap.wrap(term_text(term), width=80, break_long_words=False, break_on_hyphens=False)
        lines.append("\n".join("    " + w for w in wrapped) + "\n")
        lines.append(f"Depth {depth}: one event costs at most {depth} steps up the term.")
    else:
        lines.append("    (empty: the group ends normally as soon as it starts)")
    lines.append('"""\n')
    lines.append("from __future__ import annotations\n")
    imports = ["GroupTypeDecl"]
    if term is not None:
        imports += ["Leaf", "Node", "Op"] if not _only_leaf(term) else ["Leaf"]
    lines.append(pyemit.import_line("dcagen.runtime", imports))
    decl = GroupTypeDecl(g.name, g.params, g.children, term)
    lines.append(f"GROUP = {fmt(decl, 0, len('GROUP = '))}")
    return "\n".join(lines) + "\n"


def _only_leaf(term: object) -> bool:
    from dcagen.runtime import Leaf

    return isinstance(term, Leaf)


def _deployment_module(deps: Sequence[Deployment], names: Names, spec: SpecInfo) -> str:
    mods = sorted({names.modules[g.name] for d in deps for g in d.group_types})
    out = [
        header(spec, "the deployment"),
        '"""Every supervisor and controller with its logical host, every connection set with',
        "its endpoints resolved to controller ports (through ``external_io``), per root.\n",
        "``DEPLOYMENT`` is the first root's; ``DEPLOYMENTS`` maps every root to its own.",
        '"""\n',
        "from __future__ import annotations\n",
    ]
    used = {"Deployment", "InstanceDecl"}
    if any(d.connection_sets for d in deps):
        used.add("ConnectionSetDecl")
    if any(d.controller_types for d in deps):
        used.add("ControllerTypeDecl")
    out.append(pyemit.import_line("dcagen.runtime", sorted(used)))
    out.append(pyemit.import_line(".supervisors", mods))
    body = []
    for d in deps:
        kwargs: list[tuple[str, object]] = [
            ("root", d.root),
            ("instances", d.instances),
            ("group_types", tuple(Code(f"{names.modules[g.name]}.GROUP") for g in d.group_types)),
            ("controller_types", d.controller_types),
        ]
        if d.connection_sets:
            kwargs.append(("connection_sets", d.connection_sets))
        kwargs += [("spec", d.spec), ("spec_sha256", d.spec_sha256)]
        lit = Call("Deployment", tuple(kwargs))
        body.append(f"    {d.root!a}: {fmt(lit, 4, len(ascii(d.root)) + 2)},\n")
    out.append("DEPLOYMENTS: dict[str, Deployment] = {\n" + "".join(body) + "}")
    out.append(f"DEPLOYMENT = DEPLOYMENTS[{deps[0].root!a}]")
    return "\n".join(out) + "\n"


def _init_module(deps: Sequence[Deployment], spec: SpecInfo) -> str:
    return (
        header(spec, "the package")
        + '"""Supervisors generated from a DCA spec, for the embedded runtime (``dcagen.runtime``).\n\n'
        + "Run it (simulated time; ``WallClock()`` for real time) with your controllers::\n\n"
        + "    from dcagen.runtime import Runtime, SimClock\n"
        + "    from this_package import DEPLOYMENT\n"
        + "    from my_controllers import CONTROLLERS\n\n"
        + "    result = Runtime(DEPLOYMENT, CONTROLLERS, clock=SimClock()).run()\n"
        + '"""\n\n'
        + "from __future__ import annotations\n\n"
        + "from .deployment import DEPLOYMENT, DEPLOYMENTS\n\n"
        + f"SPEC = {spec.name!a}\n"
        + f"SPEC_SHA256 = {spec.sha256!a}\n"
        + f"ROOTS = {fmt(tuple(d.root for d in deps), 0, 8)}\n\n"
        + '__all__ = ["DEPLOYMENT", "DEPLOYMENTS", "ROOTS", "SPEC", "SPEC_SHA256"]\n'
    )


def _main_module(spec: SpecInfo) -> str:
    return (
        header(spec, "the launcher")
        + '"""Run these supervisors without the compiler: ``python -m PACKAGE --controllers MODULE``.\n\n'
        + "Options and exit codes: see :mod:`dcagen.runtime.launch`.\n"
        + '"""\n\n'
        + "from __future__ import annotations\n\n"
        + "import sys\n\n"
        + "from dcagen.runtime.launch import main\n\n"
        + "from .deployment import DEPLOYMENTS\n\n"
        + 'if __name__ == "__main__":\n'
        + '    sys.exit(main(DEPLOYMENTS, prog=f"python -m {__package__}"))\n'
    )


def render_package(
    model: Model, spec: SpecInfo, verdicts: Sequence[Verdict] = (), roots: Iterable[str] | None = None
) -> list[GeneratedFile]:
    """Every file of the package, in a fixed order (see the module docs)."""
    root_list = list(roots) if roots is not None else list(model.roots)
    if not root_list:
        raise GenerationError("the spec has no root process (define `process main`)")
    deps = [deployment_of(model, r, spec=spec.name, sha256=spec.sha256) for r in root_list]
    names = names_of(deps)
    files = [
        GeneratedFile("__init__.py", _init_module(deps, spec)),
        GeneratedFile("__main__.py", _main_module(spec)),
        GeneratedFile("deployment.py", _deployment_module(deps, names, spec)),
        GeneratedFile("skeletons.py", skeletons(deps, model, names, spec)),
        GeneratedFile("manifest.json", manifest(deps, names, spec, verdicts)),
        GeneratedFile(
            "supervisors/__init__.py",
            header(spec, "supervisor modules") + '"""One module per process type of the spec."""\n',
        ),
    ]
    done: set[str] = set()
    for d in deps:
        for g in d.group_types:
            if g.name in done:
                continue
            done.add(g.name)
            files.append(
                GeneratedFile(f"supervisors/{names.modules[g.name]}.py", _supervisor_module(g, spec))
            )
    return files


def write_package(files: Sequence[GeneratedFile], out_dir: str | Path) -> list[Path]:
    """Write ``files`` under ``out_dir`` (created if needed); returns the paths written.

    Only the generated files are written; nothing else in ``out_dir`` is touched."""
    base = Path(out_dir)
    written = []
    for f in files:
        p = base / f.path
        p.parent.mkdir(parents=True, exist_ok=True)
        data = f.text.encode("utf-8")
        if not p.exists() or p.read_bytes() != data:
            p.write_bytes(data)
        written.append(p)
    return written


def check_package(files: Sequence[GeneratedFile], out_dir: str | Path) -> list[str]:
    """Problems that make ``out_dir`` differ from ``files`` (empty: it matches)."""
    base = Path(out_dir)
    problems = []
    if not base.is_dir():
        return [f"{base}: no such directory (generate it first)"]
    expected = {f.path for f in files}
    for f in files:
        p = base / f.path
        if not p.is_file():
            problems.append(f"{p}: missing")
        elif p.read_bytes() != f.text.encode("utf-8"):
            problems.append(f"{p}: differs from what the spec generates")
    sup = base / "supervisors"
    if sup.is_dir():
        for p in sorted(sup.glob("*.py")):
            rel = f"supervisors/{p.name}"
            if rel not in expected and p.read_text(encoding="utf-8", errors="replace").startswith(
                "# Generated by"
            ):
                problems.append(f"{p}: a supervisor module the spec no longer generates")
    return problems


class GenerationRefused(GenerationError):
    """The verifier found failing checks that were not accepted; ``findings`` names them."""

    def __init__(self, findings: Sequence[tuple[str, str]]) -> None:
        self.findings = tuple(findings)
        names = ", ".join(f"{c}:{s}" for c, s in self.findings)
        super().__init__(f"failing checks not accepted: {names}")


def generate(
    model: Model,
    report: VerifyReportLike | None,
    out_dir: str | Path,
    *,
    spec: SpecInfo,
    accepted: Iterable[tuple[str, str]] = (),
) -> list[Path]:
    """Write the package for ``model`` into ``out_dir``; the library form of ``dca-gen``.

    ``report`` is the verifier's :class:`~dcaverify.verify.VerifyReport` (anything with
    ``results: {root: [result with .check.value, .status.value, .subject, .failed]}``);
    every failing result must be in ``accepted`` as ``(check, subject)``, or
    :class:`GenerationRefused` is raised and nothing is written. ``None`` skips the
    verdicts (the manifest then records none)."""
    acc = set(accepted)
    verdicts: list[Verdict] = []
    refused: list[tuple[str, str]] = []
    if report is not None:
        for root, results in report.results.items():
            for r in results:
                key = (r.check.value, r.subject)
                verdicts.append(Verdict(root, key[0], r.status.value, r.subject, r.failed and key in acc))
                if r.failed and key not in acc:
                    refused.append(key)
    if refused:
        raise GenerationRefused(refused)
    return write_package(render_package(model, spec, verdicts), out_dir)

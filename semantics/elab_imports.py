"""Import resolution: a spec and every file it imports, each loaded once.

``import "path";`` is relative to the directory of the importing file. Files are
identified by their real path, so a diamond (``a`` imports ``b`` and ``c``, both
import ``d``) loads ``d`` once, and a cycle (``a`` imports ``b`` imports ``a``) is
reported (E0003) at the import that closes it. An import of a file that does not exist
is E0004 at the import's string literal. Syntax errors in an imported file are
reported in that file.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable
from dataclasses import dataclass, field

from semantics.diagnostics import Diagnostic, error
from semantics.span import Span
from semantics.syntax import Import, Spec

#: ``load(path) -> (spec or None, diagnostics, text or None)``: ``semantics.parse.parse_file``.
Loader = Callable[[str], "tuple[Spec | None, list[Diagnostic], str | None]"]


#: The largest spec file read (a guard against reading a device or a huge file into
#: memory; real specs are kilobytes).
MAX_FILE_BYTES = 64 * 1024 * 1024


def unreadable_file(path: str) -> Diagnostic | None:
    """E0001 for a path that must not be read: a device, FIFO or socket, or a huge file.

    ``None`` when reading may be tried (missing files and directories included: the
    reader reports those).
    """
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    here = Span.whole_file(path)
    if stat.S_ISDIR(st.st_mode):
        return None
    if not stat.S_ISREG(st.st_mode):
        return error("E0001", f"`{path}` is not a regular file", here, "give the path of a `.dca` file")
    if st.st_size > MAX_FILE_BYTES:
        mib = 1024 * 1024
        return error(
            "E0001",
            f"`{path}` is {st.st_size // mib} MiB, "
            f"more than the {MAX_FILE_BYTES // mib} MiB a spec file may have",
            here,
            "is this the right file?",
        )
    return None


def default_loader(sources: dict[str, str] | None) -> Loader:
    """Parse from ``sources`` (path -> text) when the path is there, else from disk."""

    def load(path: str) -> tuple[Spec | None, list[Diagnostic], str | None]:
        from semantics import parse as _parse  # imported late: parse is a sibling phase

        if sources is not None and path in sources:
            text = sources[path]
            spec, diags = _parse.parse(text, path)
            return spec, diags, text
        bad = unreadable_file(path)
        if bad is not None:
            return None, [bad], None
        return _parse.parse_file(path)

    return load


def _key(path: str) -> str:
    """Identity of a file: its real path when it exists, else its normalised path."""
    try:
        if os.path.exists(path):
            return os.path.realpath(path)
    except (OSError, ValueError):
        pass
    return os.path.normpath(path)


def resolve_import_path(importer: str, target: str) -> str:
    """The path of ``import "target";`` written in file ``importer``."""
    base = "" if importer.startswith("<") else os.path.dirname(importer)
    return os.path.normpath(os.path.join(base, target))


@dataclass
class Loaded:
    """The outcome of loading a spec with its imports."""

    specs: list[Spec] = field(default_factory=list)  # imports before importers (post-order)
    diagnostics: list[Diagnostic] = field(default_factory=list)
    sources: dict[str, str] = field(default_factory=dict)
    complete: bool = True  # False when some file could not be loaded or parsed


def load_all(root: Spec, load: Loader, sources: dict[str, str]) -> Loaded:
    """Load ``root`` and, transitively, what it imports (depth first, iteratively)."""
    out = Loaded(sources=dict(sources))
    done: set[str] = set()
    root_key = _key(root.file)
    # Explicit stack of (spec, key, index of the next import to follow): no recursion,
    # so a long import chain cannot overflow the interpreter stack.
    stack: list[tuple[Spec, str, list[Import]]] = [(root, root_key, _imports(root))]
    on_stack: dict[str, int] = {root_key: 0}
    names: list[str] = [root.file]
    while stack:
        spec, key, pending = stack[-1]
        if not pending:
            stack.pop()
            names.pop()
            del on_stack[key]
            done.add(key)
            out.specs.append(spec)
            continue
        imp = pending.pop(0)
        path = resolve_import_path(spec.file, imp.path.value)
        ikey = _key(path)
        if ikey in on_stack:
            chain = [*names[on_stack[ikey] :], path]
            out.diagnostics.append(
                error(
                    "E0003",
                    "import cycle: " + " -> ".join(f"`{n}`" for n in chain),
                    imp.path.span,
                    hint="remove one of these imports; a file's declarations are visible to every file "
                    "that imports it, directly or not",
                )
            )
            out.complete = False
            continue
        if ikey in done:
            continue  # diamond: loaded once
        spec2, diags, text = load(path)
        if text is not None:
            out.sources[path] = text
        if spec2 is None:
            out.complete = False
            done.add(ikey)
            read_errors = [d for d in diags if d.code == "E0001"]
            if read_errors:
                missing = not os.path.exists(path) and path not in sources
                out.diagnostics.append(
                    error(
                        "E0004" if missing else "E0001",
                        f"imported file `{imp.path.value}` not found (looked for `{path}`)"
                        if missing
                        else f"cannot read imported file `{path}`: {read_errors[0].message}",
                        imp.path.span,
                        hint="import paths are relative to the directory of the importing file",
                    )
                )
                out.diagnostics.extend(d for d in diags if d.code != "E0001")
            else:
                out.diagnostics.extend(diags)
            continue
        if any(d.is_error for d in diags):
            out.complete = False
        out.diagnostics.extend(diags)
        on_stack[ikey] = len(names)
        names.append(path)
        stack.append((spec2, ikey, _imports(spec2)))
    return out


def _imports(spec: Spec) -> list[Import]:
    return [item for item in spec.items if isinstance(item, Import)]

"""``dca equiv A B``: are two behaviours equivalent? If not, why not.

Each operand is one of:

* an Aldebaran file (``*.aut``), compared as it is;
* a spec file (``*.dca``), explored from its root;
* a term written inline (``"a, b? ; c!"``, :mod:`semantics.inline`): every name in it
  becomes a controller instance of a generated spec whose root is ``main``, with the
  behaviour its suffix gives and ``--terminates`` (the default), ``--may-terminate``,
  ``--forever`` and ``--may-fail``.

Labels of instances are compared by their path below the root (``main.a`` is written
``a``), so two terms over the same names compare naturally; the root itself is called
``main`` in every operand (``start(main)``, ``done(main)``), whatever its name in a
``.dca`` spec (its first root is used). The default equivalence
is branching bisimulation (τ-steps aside, branching kept); ``--equivalence strong`` or
``divbranching`` (which also keeps divergence, i.e. non-termination) choose another.

The commands ``dca equiv``, ``dca refines`` and ``dca minimise`` (:mod:`dcacli.equiv`) load
their operands with :func:`load` (an :class:`Operand`: the LTS compared, and for a spec or
a term also the explored LTS and its model, for views and pictures) or
:func:`load_operand` (the LTS only); bad input is an :class:`InputError` whose message is
ready to print (located, with a hint).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

from dcaverify.bisim.generic import GenericLts, from_lts
from dcaverify.formats import AutError, read_aut
from semantics.diagnostics import Diagnostic, render
from semantics.explore import explore
from semantics.frontend import FrontendResult, load_file
from semantics.inline import ROOT, Behaviours, is_inline, load_inline, names_of
from semantics.lts import Lts
from semantics.model import Model

__all__ = ["Behaviours", "InputError", "Operand", "check_names_used", "load", "load_operand"]


class InputError(Exception):
    """Bad input: the message is ready to print (located, with a hint)."""


def _render_all(diags: Sequence[Diagnostic], result: FrontendResult | None, text: str | None = None) -> str:
    def source(file: str) -> str | None:
        if result is not None and result.source(file) is not None:
            return result.source(file)
        return text

    return "\n".join(render(d, source) for d in diags if d.is_error)


def _strip_root(label: str, root: str = ROOT) -> str:
    """``kind(root.x.y)`` -> ``kind(x.y)``; ``kind(root)`` -> ``kind(main)`` (every operand's
    root is called ``main``, so that roots of different names compare)."""
    kind, paren, rest = label.partition("(")
    if not paren:
        return label
    path = rest[:-1]
    if path == root:
        return f"{kind}({ROOT})"
    if path.startswith(root + "."):
        return f"{kind}({path[len(root) + 1 :]})"
    return label


@dataclass(frozen=True)
class Operand:
    """A loaded operand: ``generic`` is what is compared (labels relative to the root, see
    the module docstring); ``lts``/``model``/``root`` are set for a spec or a term."""

    generic: GenericLts
    lts: Lts | None = None
    model: Model | None = None
    root: str = ROOT

    def name(self, label: str) -> str:
        """A §3 label of :attr:`lts` as :attr:`generic` writes it."""
        return _strip_root(label, self.root)


def load_operand(operand: str, tag: str, behaviours: Behaviours, max_states: int) -> GenericLts:
    """The LTS an operand stands for (see the module docstring); :class:`InputError` on bad input."""
    return load(operand, tag, behaviours, max_states).generic


def load(operand: str, tag: str, behaviours: Behaviours, max_states: int) -> Operand:
    """The operand loaded (see :class:`Operand`); :class:`InputError` on bad input."""
    is_file = not is_inline(operand, os.path.exists(operand))
    if is_file and not operand.endswith(".dca"):
        try:
            with open(operand, encoding="utf-8") as f:
                text = f.read()
        except (OSError, UnicodeDecodeError) as e:
            raise InputError(f"{operand}: error: cannot read the .aut file of {tag}: {e}") from None
        try:
            return Operand(read_aut(text, operand))
        except AutError as e:
            raise InputError(render(e.diagnostic(), lambda _f: text)) from None
    if is_file:
        result = load_file(operand)
        if result.model is None:
            raise InputError(_render_all(result.diagnostics, result))
        root = result.model.roots[0]
        lts = _explored(result, operand, max_states)
        generic = from_lts(lts).relabel(lambda label: _strip_root(label, root))
        return Operand(generic, lts, result.model, root)
    return _inline(operand, tag, behaviours, max_states)


def _inline(text: str, tag: str, behaviours: Behaviours, max_states: int) -> Operand:
    result = load_inline(text, f"<{tag}>", behaviours)
    if result.model is None:
        raise InputError(_render_all(result.diagnostics, result) or f"<{tag}>: error: not a term")
    lts = _explored(result, f"<{tag}>", max_states)
    return Operand(from_lts(lts).relabel(_strip_root), lts, result.model, ROOT)


def _explored(result: FrontendResult, where: str, max_states: int) -> Lts:
    assert result.model is not None
    lts = explore(result.model, max_states=max_states)
    if not lts.complete:
        raise InputError(
            f"{where}: error: the LTS has more than {max_states} states; "
            "raise --max-states or compare smaller terms"
        )
    return lts


def check_names_used(behaviours: Behaviours, operands: Sequence[str]) -> None:
    """Every name in a behaviour option must occur in an inline term."""
    used = names_of(op for op in operands if is_inline(op, os.path.exists(op)))
    if not used:
        return
    unknown = sorted(behaviours.named - used)
    if unknown:
        raise InputError(
            f"error: {', '.join(unknown)} named in a behaviour option but in neither term; "
            f"the terms use: {', '.join(sorted(used))}"
        )

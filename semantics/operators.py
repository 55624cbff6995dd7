"""The composition operators of event-action terms: one closed enum, one table of facts.

Every layer that needs a fact about an operator reads it here: the printer (symbol,
separator, precedence, associativity), the configuration layout and the Promela export
(whether a chain may be rebalanced), the error hints (the word for each operator). The
grammar (``semantics/grammar.lark``) writes the same precedence and associativity as
rules; ``tests/semantics/test_operator_table.py`` parses every pair of operators and
checks that it agrees with this table, and that the runtime's own copy of the operator
set (``dcagen.runtime.term.Op``, which may not import the compiler) has the same
members and symbols.

Adding an operator means: a member of :class:`Op`, a row of :data:`OPERATORS` (checked
complete at import), a rule in the grammar, and a case in every dispatch on ``Op``;
those dispatches end in :func:`typing.assert_never`, so mypy names each one missed.

Precedence, loosest first (higher binds tighter)::

    ,   concurrent     0   left
    ;   sequential     1   left
    #   disabling      2   left
    :   conditional    3   right
    :;  recurrent      3   right   (one level with ``:``)
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

__all__ = ["OPERATORS", "Assoc", "Op", "Operator", "by_symbol"]


class Assoc(enum.Enum):
    """How a chain of operators of one precedence level groups when written without parentheses."""

    LEFT = "left"  #: ``a , b , c`` is ``(a , b) , c``
    RIGHT = "right"  #: ``a : b : c`` is ``a : (b : c)``


@dataclass(frozen=True)
class Operator:
    """The facts about one operator.

    ``precedence``: binding strength, higher binds tighter; operators of one level share
    an associativity. ``reassociable``: the nesting of a chain of this operator changes
    no reaction (labels, order, result), so a chain may be rebalanced or flattened
    (``#`` is not: its nesting fixes the order of an abort's ``stop``s; ``:;`` is binary).
    ``word`` is the operator named in one word, as error hints list them;
    ``name`` in full, as documentation and messages say it. ``separator`` is the symbol
    with the spacing the canonical printer puts around it.
    """

    symbol: str
    name: str
    word: str
    precedence: int
    assoc: Assoc
    reassociable: bool
    separator: str


class Op(enum.Enum):
    """The composition operators of event-action terms, loosest first; values are the symbols.

    The properties read :data:`OPERATORS` (one dictionary look-up each)."""

    PAR = ","  #: concurrent composition
    SEQ = ";"  #: sequential composition
    DIS = "#"  #: disabling composition
    COND = ":"  #: conditional composition
    REC = ":;"  #: synchronous recurrent composition

    @property
    def info(self) -> Operator:
        """This operator's row of :data:`OPERATORS`."""
        return OPERATORS[self]

    @property
    def symbol(self) -> str:
        return OPERATORS[self].symbol

    @property
    def precedence(self) -> int:
        """Binding strength: higher binds tighter (``:`` and ``:;`` share the top level)."""
        return OPERATORS[self].precedence

    @property
    def right_assoc(self) -> bool:
        """``:`` and ``:;`` group to the right; ``,`` ``;`` ``#`` to the left."""
        return OPERATORS[self].assoc is Assoc.RIGHT

    @property
    def reassociable(self) -> bool:
        """Whether a chain of this operator may be rebalanced (see :class:`Operator`)."""
        return OPERATORS[self].reassociable


#: The table, in the order of :class:`Op` (loosest first).
OPERATORS: dict[Op, Operator] = {
    Op.PAR: Operator(",", "concurrent composition", "concurrent", 0, Assoc.LEFT, True, ", "),
    Op.SEQ: Operator(";", "sequential composition", "sequence", 1, Assoc.LEFT, True, " ; "),
    Op.DIS: Operator("#", "disabling composition", "disabling", 2, Assoc.LEFT, False, " # "),
    Op.COND: Operator(":", "conditional composition", "conditional", 3, Assoc.RIGHT, True, " : "),
    Op.REC: Operator(":;", "synchronous recurrent composition", "recurrent", 3, Assoc.RIGHT, False, " :; "),
}


def _check_table() -> None:
    """The table is complete, keyed consistently, and each level has one associativity
    (a grammar cannot group two operators of one level in different directions)."""
    if list(OPERATORS) != list(Op):
        raise AssertionError("OPERATORS must have one row per Op, in the order of Op")
    assoc_of: dict[int, Assoc] = {}
    for op, row in OPERATORS.items():
        if row.symbol != op.value or row.separator.strip() != row.symbol:
            raise AssertionError(f"the row of {op.name} does not match its symbol {op.value!r}")
        if assoc_of.setdefault(row.precedence, row.assoc) is not row.assoc:
            raise AssertionError(f"precedence level {row.precedence} mixes associativities")


_check_table()

_BY_SYMBOL = {row.symbol: op for op, row in OPERATORS.items()}


def by_symbol(symbol: str) -> Op | None:
    """The operator written ``symbol``, or ``None``."""
    return _BY_SYMBOL.get(symbol)

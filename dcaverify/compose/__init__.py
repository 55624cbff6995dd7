"""The compositional engine: verdicts of a root whose term is a ``,`` of independent
operands (or a ``#`` whose sides are ``,`` chains of them), from each operand's own LTS
(explored once per operand shape), without their product. :mod:`.structure` finds the
operands and builds their sub-models, :mod:`.local` turns local runs into flat runs,
:mod:`.context` holds what the checks share, :mod:`.engine` decides the checks (and says
which it leaves to the flat engine), with :mod:`.deadlock`, :mod:`.nonterm` and
:mod:`.dis` (the root's ``#``). ``docs/compositional.md`` explains why each is exact."""

from dcaverify.compose.engine import Composed, compose_root
from dcaverify.compose.structure import Decomposition, NotDecomposable, decompose

__all__ = ["Composed", "Decomposition", "NotDecomposable", "compose_root", "decompose"]

"""The compositional engine: verdicts of a root whose term is a ``,`` of independent
operands (or a ``#`` whose sides are ``,`` chains of them), from each operand's own LTS
(explored once per operand shape), without their product. :mod:`.structure` finds the
operands (following nested ``,`` groups down to their leaves, :mod:`.nest`) and builds
their sub-models, :mod:`.clusters` says which operands interact, :mod:`.local` turns
local runs into flat runs, :mod:`.context` holds what the checks share, :mod:`.engine`
decides the checks (and says which it leaves to the flat engine), with :mod:`.deadlock`,
:mod:`.nonterm` (with :mod:`.fate`: what a part's ends lead to, and :mod:`.loop`: the
cycle through both parts of a ``:;``), :mod:`.dis` (the root's ``#``, or a part's), :mod:`.seq` (a root ``;``,
``:`` or ``:;``),
:mod:`.conflict` and :mod:`.conflict_count` (resource conflicts, counted at scale) and
:mod:`.props` (user properties); :mod:`.interface` minimises an operand at its
interface; :mod:`.por` decides deadlock of interacting operands by stubborn sets
(:mod:`.por_stubborn`) and :mod:`.por_preemption` their preemption by goal-directed ones.
``docs/compositional.md`` explains why each is exact."""

from dcaverify.compose.clusters import Cluster, interacting_clusters
from dcaverify.compose.engine import Composed, compose_root
from dcaverify.compose.structure import Decomposition, NotDecomposable, decompose

__all__ = [
    "Cluster",
    "Composed",
    "Decomposition",
    "NotDecomposable",
    "compose_root",
    "decompose",
    "interacting_clusters",
]

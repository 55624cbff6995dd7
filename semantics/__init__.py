"""DCA language front end and operational semantics: text -> AST -> Model -> LTS.

Phases, each a function from one typed description to the next:

* :func:`semantics.parse.parse`            text  -> :class:`semantics.syntax.Spec`
* :func:`semantics.elaborate.elaborate`    Spec  -> :class:`semantics.model.Model`
* :func:`semantics.explore.explore`        Model -> :class:`semantics.lts.Lts`

No module here imports ``dcaverify``, ``dcagen``, ``models`` or ``examples``.
"""

"""The DCA language server (``dca lsp``), for editors that speak the Language Server Protocol.

Only :mod:`dcacli.lsp.server` imports pygls (the ``lsp`` extra); the rest is plain Python over
the toolkit's phases, shared with the SARIF writer (:mod:`dcacli.sarif`):

* :mod:`~dcacli.lsp.analysis` — a document through the front end, and the trees of its imports;
* :mod:`~dcacli.lsp.index` — where every name is declared and used (definition, references, rename);
* :mod:`~dcacli.lsp.hover` — hover texts and the document outline;
* :mod:`~dcacli.lsp.findings` — the verifier's findings, located, with their witness steps;
* :mod:`~dcacli.lsp.formatting` — what ``dca fmt`` makes of a document;
* :mod:`~dcacli.lsp.command` — the ``dca lsp`` command.
"""

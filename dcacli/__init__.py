"""dcacli: the DCA toolkit's commands — the one layer that wires every phase together.

``dca`` (and its subcommands ``check``, ``fmt``, ``gen``, ``run``, ``equiv``,
``minimise``, ``executer``), ``dca-check`` and ``dca-gen`` (:mod:`dcacli.main`). Each
command is a module of its own with one :class:`~dcacli.registry.Subcommand`; they share
one exit-code enum (:mod:`dcacli.exitcodes`), one guard (:mod:`dcacli.guard`), one
validation of shared options (:mod:`dcacli.options`), and one way of loading a spec
(:mod:`dcacli.spec`) and of refusing one that is not verified (:mod:`dcacli.gate`).

The phases (``semantics`` -> ``dcaverify`` -> ``dcagen``) never import this package.
"""

__version__ = "0.1.0"

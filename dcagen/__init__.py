"""dcagen: compile verified DCA specs into runnable supervisors, and run them.

* :mod:`dcagen.runtime` — the embedded runtime, the only thing generated code imports
  (it imports nothing from the compiler);
* :mod:`dcagen.build` — elaborated model -> runtime :class:`~dcagen.runtime.Deployment`;
* :mod:`dcagen.generate` — model + verdicts -> a deterministic Python package;
* :mod:`dcagen.monitor` — online check of a run against the verified LTS;
* :mod:`dcagen.cli` — ``dca-gen`` / ``dca gen`` (:func:`~dcagen.cli.gen_main`) and
  ``dca run`` (:func:`~dcagen.cli.run_main`).

This module imports nothing, so that importing the runtime stays light.
"""

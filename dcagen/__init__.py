"""dcagen: compile verified DCA specs into runnable supervisors, and run them.

* :mod:`dcagen.runtime` — the embedded runtime, the only thing generated code imports
  (it imports nothing from the compiler);
* :mod:`dcagen.build` — elaborated model -> runtime :class:`~dcagen.runtime.Deployment`;
* :mod:`dcagen.generate` — model + verdicts -> a deterministic Python package;
* :mod:`dcagen.monitor` — online check of a run against the verified LTS.

The commands ``dca-gen`` / ``dca gen`` and ``dca run`` are in :mod:`dcacli`.

This module imports nothing, so that importing the runtime stays light.
"""

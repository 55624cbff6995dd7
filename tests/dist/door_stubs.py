"""Stand-in controllers for every type of examples/door/door_opening_runnable.dca (no physics).

Each has the ports the spec declares; outputs are written every period; a type that can
terminate ends ``done`` after a delay that depends on its instance (0.1 s steps, so that
concurrent ends are far apart on a wall clock too), one that runs forever never ends.
They exercise the door spec's supervisors, connections and hosts, not the door task."""

from __future__ import annotations

from pathlib import Path

from dcagen.runtime import Controller
from semantics.frontend import load_file
from semantics.model import Termination

SPEC = Path(__file__).resolve().parents[2] / "examples" / "door" / "door_opening_runnable.dca"

_model = load_file(str(SPEC)).model
assert _model is not None
_paths = sorted(p for p, i in _model.instances.items() if i.type_name in _model.controller_types)
RANK = {p: k for k, p in enumerate(_paths)}


def _make(name: str) -> type[Controller]:
    ct = _model.controller_types[name]
    ends = ct.termination is not Termination.RUNS_FOREVER

    def run(self: Controller) -> None:
        self._t0 = self.now()  # type: ignore[attr-defined]
        self._delay = 0.1 * (1 + RANK[self.path])  # type: ignore[attr-defined]

    def calc(self: Controller) -> None:
        for out in ct.outputs:
            self.output(out).write(round(self.now() - self._t0, 3))  # type: ignore[attr-defined]
        if ends and self.now() - self._t0 >= self._delay:  # type: ignore[attr-defined]
            self.done(None)

    return type(name, (Controller,), {"EXTRA_INPUTS": ct.inputs, "EXTRA_OUTPUTS": ct.outputs,
                                      "period": 0.01, "run": run, "calc": calc})  # fmt: skip


CONTROLLERS = {name: _make(name) for name in _model.controller_types}

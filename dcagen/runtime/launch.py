"""Run a generated package without the compiler: ``python -m PACKAGE --controllers MODULE``.

A generated package's ``__main__`` calls :func:`main` with its deployments, so a
robot that runs the supervisors needs only ``dcagen.runtime`` (no spec, no front end,
no verifier). The options and exit codes are those of ``dca run`` (without
``--monitor``, which needs the LTS, and without its gate: the package was generated from a
verified spec): 0 done, 1 failed, 2 bad input (a controller module or class, a
controller that raised while starting, a parameter the configuration repository does not
provide: ``--config-db``/``--config-key`` as for ``dca run``), 5 did not end, 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType

from dcagen.config.locate import open_for_run
from dcagen.config.values import ConfigError
from dcagen.runtime.clock import Clock, SimClock, WallClock
from dcagen.runtime.controller import Controller
from dcagen.runtime.deployment import Runtime
from dcagen.runtime.description import Deployment, DeploymentError
from dcagen.runtime.trace import JsonlWriter, TraceEvent, TraceSink, format_event


class LaunchError(LookupError):
    """A controller module or class cannot be found (exit code 2)."""


def load_module(name: str) -> ModuleType:
    """Import ``name`` (from the current directory too), or load it from a ``.py`` file."""
    if name.endswith(".py") or os.sep in name:
        path = Path(name)
        if not path.is_file():
            raise LaunchError(f"--controllers {name}: no such file")
        spec = importlib.util.spec_from_file_location(path.stem, path)
        if spec is None or spec.loader is None:
            raise LaunchError(f"--controllers {name}: cannot load it as a Python module")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[path.stem] = mod
        spec.loader.exec_module(mod)
        return mod
    if os.getcwd() not in sys.path and "" not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as e:
        raise LaunchError(f"--controllers {name}: module not found ({e})") from None


def controller_classes(mod: ModuleType, type_names: Sequence[str]) -> dict[str, type[Controller]]:
    """The class of every type in ``type_names``: ``mod.CONTROLLERS[name]`` if ``mod`` has that
    dict, else the module attribute ``name``; it must be a :class:`Controller` subclass."""
    table = getattr(mod, "CONTROLLERS", None)
    out: dict[str, type[Controller]] = {}
    missing = []
    for name in type_names:
        cls = table.get(name) if isinstance(table, Mapping) else None
        if cls is None:
            cls = getattr(mod, name, None)
        if isinstance(cls, type) and issubclass(cls, Controller):
            out[name] = cls
        else:
            missing.append(name)
    if missing:
        raise LaunchError(
            f"module {mod.__name__} has no Controller class for: {', '.join(missing)} "
            "(define a class of that name, or list it in a CONTROLLERS dict; "
            "the generated skeletons.py is a start)"
        )
    return out


def main(deployments: Mapping[str, Deployment], argv: Sequence[str] | None = None, prog: str = "") -> int:
    """Parse ``argv`` and run one of ``deployments``; returns the exit code."""
    p = argparse.ArgumentParser(prog=prog or None, description="run generated DCA supervisors")
    p.add_argument("--controllers", required=True, metavar="MODULE", help="module or .py with the classes")
    p.add_argument("--root", default=None, help=f"which root (one of: {', '.join(deployments)})")
    p.add_argument("--trace", metavar="FILE", default=None, help="write the trace as JSON lines")
    p.add_argument("--clock", choices=("sim", "wall"), default="sim")
    p.add_argument("--until", type=float, default=None, help="time limit in seconds (sim default: 600)")
    p.add_argument("--quiet", action="store_true", help="do not print the trace live")
    p.add_argument("--config-db", default=None, metavar="FILE", help="the configuration repository")
    p.add_argument("--config-key", default=None, metavar="FILE", help="the key file of its secrets")
    args = p.parse_args(argv)
    root = args.root if args.root is not None else next(iter(deployments))
    if root not in deployments:
        sys.stderr.write(f"--root {root}: not a root of this package ({', '.join(deployments)})\n")
        return 2
    dep = deployments[root]
    try:
        classes = controller_classes(load_module(args.controllers), [c.name for c in dep.controller_types])
        config = open_for_run(args.config_db, args.config_key)
    except (LaunchError, ConfigError) as e:
        sys.stderr.write(f"{e}\n")
        return 2
    clock: Clock = SimClock() if args.clock == "sim" else WallClock(keep_alive=True)
    until = args.until if args.until is not None else (600.0 if args.clock == "sim" else None)
    sinks: list[TraceSink] = []
    if not args.quiet:

        def live(ev: TraceEvent) -> None:
            sys.stdout.write(format_event(ev) + "\n")

        sinks.append(live)
    stream = open(args.trace, "w", encoding="utf-8") if args.trace else None
    try:
        if stream is not None:
            sinks.append(JsonlWriter(stream))
        try:
            rt = Runtime(dep, classes, clock=clock, sinks=sinks, config=config)
        except DeploymentError as e:
            sys.stderr.write(f"{e}\n")
            return 2
        try:
            res = rt.run(until=until)
        except KeyboardInterrupt:
            rt.shutdown()
            sys.stderr.write("interrupted: every running controller was stopped\n")
            return 130
    finally:
        if stream is not None:
            stream.close()
    why = f": {res.reason}" if res.reason else ""
    sys.stderr.write(f"{root}: {res.status.value}{why}\n")
    return res.exit_code

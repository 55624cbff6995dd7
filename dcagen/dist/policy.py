"""What an executer may run: its own host's allow-lists, never the requester's choice.

An executer starts a node only for a spec (a ``.dca`` file or a package ``dca-gen``
wrote) that lies inside one of its ``specs`` directories and for a controllers *module
name* that is found in one of its ``controllers`` directories. A requester names the
spec and the module; it never chooses a directory: a path outside the allowed ones
(``..``, a symbolic link out of them, an absolute path elsewhere) is refused, a
controllers value that is a path is refused, and the node runs in the executer's own
work directory with only the allowed controllers directory on ``sys.path`` (the
interpreter runs with ``-P``). The node's environment is built from an allow-list:
:data:`BASE_ENV` and the names the host configuration adds; nothing else of the
executer's environment, and nothing from the request.

The host configuration is a TOML file (``dca executer --config exec.toml``; relative
paths are relative to it) and/or command-line options::

    [allow]
    specs = ["/srv/dca/specs"]              # --allow-specs DIR (repeatable)
    controllers = ["/srv/dca/controllers"]  # --allow-controllers DIR
    env = ["MUJOCO_GL"]                     # --pass-env NAME: passed on to nodes

    [executer]
    state_dir = "/var/lib/dca/executer"     # --state-dir: nonces, work directory (0700)
    grace_s = 2.0                           # --grace: SIGTERM -> SIGKILL for its nodes

With no ``specs`` or no ``controllers`` directory the executer starts nothing.
"""

from __future__ import annotations

import argparse
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: variables every node gets from the executer's environment (when set there)
BASE_ENV = ("PATH", "HOME", "LANG", "LC_ALL", "LC_CTYPE", "TZ", "TMPDIR", "USER", "LOGNAME")
ENV_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,63}$")
MODULE_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")
#: variables that change what Python loads, never passed on even when listed
UNSAFE_ENV = frozenset({"PYTHONPATH", "PYTHONSTARTUP", "PYTHONHOME", "PYTHONUSERBASE", "LD_PRELOAD",
                        "LD_LIBRARY_PATH", "PYTHONINSPECT", "PYTHONSAFEPATH"})  # fmt: skip
MAX_GRACE_S = 10.0
#: the help of every ``--insecure`` (what it gives up: dcagen.dist.tls.INSECURE_COST)
INSECURE_HELP = (
    "accept plaintext tcp/ endpoints: no encryption, no authentication of hosts, no access control — "
    "anyone who can reach a router can read and forge every message"
)


class RequestRefused(ValueError):
    """A request was authentic but asks for something this executer will not do."""


class PolicyError(ValueError):
    """The executer's host configuration is wrong (the message names the place)."""


def default_state_dir(system: str, host: str) -> Path:
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "dca" / f"executer-{system}-{host}"


@dataclass(frozen=True)
class ExecPolicy:
    """An executer's host configuration (see the module docs)."""

    specs: tuple[Path, ...] = ()
    controllers: tuple[Path, ...] = ()
    env: tuple[str, ...] = ()
    state_dir: Path | None = None
    grace: float = 2.0
    source: str = "the command line"

    def spec(self, value: object) -> str:
        """The real path of the spec ``value`` names, if it lies in an allowed directory."""
        if not isinstance(value, str) or not value or "\0" in value:
            raise RequestRefused(f"start: spec = {value!r} is not a path")
        if not self.specs:
            raise RequestRefused(
                f"start: this executer allows no spec directory ({self.source}: [allow] specs)"
            )
        cands = [Path(value)] if Path(value).is_absolute() else [d / value for d in self.specs]
        for c in cands:
            real = Path(os.path.realpath(c))
            if not any(real.is_relative_to(d) for d in self.specs):
                continue
            if (real.is_file() and real.suffix == ".dca") or _is_package(real):
                return str(real)
        raise RequestRefused(
            f"start: spec {value!r} is no .dca file or generated package inside the allowed directories "
            f"({', '.join(map(str, self.specs))})"
        )

    def controllers_module(self, value: object) -> tuple[str, Path]:
        """``(module, directory)`` of the controllers module ``value`` names: the first allowed
        directory that holds it. A path is refused: the requester names a module only."""
        if not isinstance(value, str) or not MODULE_RE.match(value):
            raise RequestRefused(
                f"start: controllers = {value!r} is not a module name (a path is never accepted)"
            )
        parts = value.split(".")
        for d in self.controllers:
            base = d.joinpath(*parts)
            for f in (base.with_suffix(".py"), base / "__init__.py"):
                if f.is_file() and Path(os.path.realpath(f)).is_relative_to(d):
                    return value, d
        raise RequestRefused(
            f"start: controllers module {value!r} is in none of the allowed directories "
            f"({', '.join(map(str, self.controllers)) or f'none: {self.source}: [allow] controllers'})"
        )

    def environment(self, source: Mapping[str, str] | None = None) -> dict[str, str]:
        """The nodes' environment: the allowed names' values from ``source`` (the executer's)."""
        src = os.environ if source is None else source
        names = [n for n in (*BASE_ENV, *self.env) if n not in UNSAFE_ENV]
        return {n: src[n] for n in names if n in src}

    def stop_grace(self, value: object) -> float:
        """A requested grace period, checked: a finite number of seconds within [0, 10]."""
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= MAX_GRACE_S:
            raise RequestRefused(f"stop_run: grace = {value!r}: give seconds between 0 and {MAX_GRACE_S:g}")
        return float(value)


def _is_package(p: Path) -> bool:
    return p.is_dir() and (p / "__init__.py").is_file() and (p / "manifest.json").is_file()


def _dirs(v: Any, where: str, base: Path) -> tuple[Path, ...]:
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise PolicyError(f'{where} must be a list of directories like ["/srv/dca/specs"]')
    out = []
    for x in v:
        p = Path(os.path.realpath(base / x))
        if not p.is_dir():
            raise PolicyError(f"{where}: {x!r} is no directory")
        out.append(p)
    return tuple(out)


def _names(v: Any, where: str) -> tuple[str, ...]:
    if not isinstance(v, list) or not all(isinstance(x, str) and ENV_NAME_RE.match(x) for x in v):
        raise PolicyError(f'{where} must be a list of environment variable names like ["MUJOCO_GL"]')
    bad = [x for x in v if x in UNSAFE_ENV]
    if bad:
        raise PolicyError(f"{where}: {', '.join(bad)} change what Python loads; they are never passed on")
    return tuple(v)


def load_policy(
    config: str | None = None, *, specs: Sequence[str] = (), controllers: Sequence[str] = (),
    env: Sequence[str] = (), state_dir: str | None = None, grace: float | None = None,
) -> ExecPolicy:  # fmt: skip
    """The host configuration from the ``config`` file (if any) and command-line additions."""
    doc: dict[str, Any] = {}
    base = Path.cwd()
    source = "the command line"
    if config:
        p = Path(config)
        try:
            doc = tomllib.loads(p.read_text(encoding="utf-8"))
        except OSError as e:
            raise PolicyError(f"{p}: cannot read the executer configuration: {e.strerror}") from None
        except tomllib.TOMLDecodeError as e:
            raise PolicyError(f"{p}: not valid TOML: {e}") from None
        base, source = p.resolve().parent, str(p)
    allow = doc.get("allow", {})
    ex = doc.get("executer", {})
    if not isinstance(allow, dict) or not isinstance(ex, dict):
        raise PolicyError(f"{source}: [allow] and [executer] must be tables")
    unknown = sorted(set(allow) - {"specs", "controllers", "env"}) + sorted(
        set(ex) - {"state_dir", "grace_s"}
    )
    if unknown:
        raise PolicyError(f"{source}: unknown setting(s) {', '.join(unknown)}")
    cwd = Path.cwd()
    spec_dirs = _dirs(allow.get("specs", []), f"{source}: [allow] specs", base) + _dirs(
        list(specs), "--allow-specs", cwd)  # fmt: skip
    ctl_dirs = _dirs(allow.get("controllers", []), f"{source}: [allow] controllers", base) + _dirs(
        list(controllers), "--allow-controllers", cwd)  # fmt: skip
    names = _names(allow.get("env", []), f"{source}: [allow] env") + _names(list(env), "--pass-env")
    sd = state_dir if state_dir is not None else ex.get("state_dir")
    if sd is not None and not isinstance(sd, str):
        raise PolicyError(f"{source}: [executer] state_dir must be a path")
    g = grace if grace is not None else ex.get("grace_s", 2.0)
    if isinstance(g, bool) or not isinstance(g, int | float) or not 0 <= g <= MAX_GRACE_S:
        raise PolicyError(f"{source}: grace = {g!r}: give seconds between 0 and {MAX_GRACE_S:g}")
    return ExecPolicy(
        spec_dirs, ctl_dirs, names, None if sd is None else (base if state_dir is None else cwd) / sd,
        float(g), source,
    )  # fmt: skip


def add_executer_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``dca executer`` (and ``python -m dcagen.dist.executer``); no Zenoh needed."""
    p.add_argument("--host", required=True, help="this host's name in the deployment file")
    p.add_argument("--deploy", required=True, help="the deployment file (deploy.toml)")
    p.add_argument(
        "--config", default=None, help="this host's executer configuration (TOML: [allow], [executer])"
    )
    p.add_argument(
        "--allow-specs",
        action="append",
        default=[],
        metavar="DIR",
        help="a directory whose specs and generated packages may run (repeatable)",
    )
    p.add_argument(
        "--allow-controllers",
        action="append",
        default=[],
        metavar="DIR",
        help="a directory whose modules may be loaded as controllers (repeatable)",
    )
    p.add_argument(
        "--pass-env",
        action="append",
        default=[],
        metavar="NAME",
        help="an environment variable passed on to the nodes (repeatable)",
    )
    p.add_argument(
        "--state-dir",
        default=None,
        help="nonces and the nodes' work directory (default: ~/.local/state/dca/executer-SYSTEM-HOST)",
    )
    p.add_argument("--grace", type=float, default=None, help="seconds from SIGTERM to SIGKILL for its nodes")
    p.add_argument("--insecure", action="store_true", help=INSECURE_HELP)
    p.add_argument("--log-dir", default=None, help="where node logs go (default: a temp directory)")
    p.add_argument("-v", "--verbose", action="store_true", help="log every request")  # fmt: skip

"""CasADi Functions compiled to machine code for the control rate, cached on disk.

CasADi's virtual machine interprets a ``Function`` instruction by instruction: the
redundancy QP's matrices are ~850 instructions, and its conic plugin call adds its own
set-up, together ~11 us a call in a tight loop and a median of ~27 us a solve inside an
episode (cold caches). The same Function generated as C (``Function.generate``),
compiled with the system's C compiler and loaded back with ``casadi.external`` takes ~4
and ~12 us, with the same numbers: the generated code is CasADi's own arithmetic, and a
QP's daqp solve links the ``libdaqp`` that the CasADi wheel ships (what the plugin
calls). (Measured on the 2-core development machine under load, 2026-12-18.)

:func:`compiled` returns the compiled Function, or the original one (and a
``NativeFallback`` warning, once per Function and reason) when it cannot: no C compiler, a failed
compile, ``DCA_DOOR_NATIVE=0`` in the environment. The caller sees the same signature
either way. Shared objects are cached under :func:`cache_dir`, named by a hash of the
generated source, the compiler and its flags: a change of any of them compiles anew,
and concurrent processes (the benchmark's jobs) each write a temporary file and rename
it into place, so none loads a half-written one.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

#: Set to ``0`` to keep CasADi's virtual machine (no compiler is run).
ENV_SWITCH = "DCA_DOOR_NATIVE"
#: Overrides where the compiled shared objects are kept.
ENV_CACHE = "DCA_DOOR_NATIVE_CACHE"
#: Compiler flags: a position-independent shared object at -O2 (0.3 s for the QP).
CFLAGS: tuple[str, ...] = ("-O2", "-fPIC", "-shared")
#: Seconds a compile may take before it counts as failed.
COMPILE_TIMEOUT = 120.0


class NativeFallback(UserWarning):
    """A Function runs on CasADi's virtual machine because it could not be compiled."""


_warned: set[tuple[str, str]] = set()  #: (Function, reason) pairs already warned about


def _fallback(fn: ca.Function, reason: str) -> ca.Function:
    if (fn.name(), reason) not in _warned:
        _warned.add((fn.name(), reason))
        warnings.warn(
            f"{fn.name()} runs on CasADi's virtual machine (slower, the same numbers): {reason}",
            NativeFallback,
            stacklevel=3,
        )
    return fn


def cache_dir() -> Path:
    """Where compiled Functions are kept: ``$DCA_DOOR_NATIVE_CACHE``, else
    ``$XDG_CACHE_HOME/dca-toolkit/casadi``, else ``~/.cache/dca-toolkit/casadi``."""
    if explicit := os.environ.get(ENV_CACHE):
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "dca-toolkit" / "casadi"


def _command(source: Path, target: Path, compiler: str, uses_daqp: bool) -> list[str]:
    casadi_dir = ca.GlobalOptions.getCasadiPath()
    cmd = [compiler, *CFLAGS, str(source), "-o", str(target), f"-I{ca.GlobalOptions.getCasadiIncludePath()}"]
    if uses_daqp:  # the daqp the CasADi wheel ships; found at load time through the rpath
        cmd += [f"-L{casadi_dir}", "-ldaqp", f"-Wl,-rpath,{casadi_dir}"]
    return [*cmd, "-lm"]


def compiled(fn: ca.Function) -> ca.Function:
    """``fn`` compiled to machine code (see the module docs), else ``fn`` itself."""
    if os.environ.get(ENV_SWITCH, "1").strip() == "0":
        return fn  # asked for: no warning
    compiler = os.environ.get("CC", "cc")
    if shutil.which(compiler) is None:
        return _fallback(fn, f"no C compiler {compiler!r} on the PATH (set CC to one)")
    name = fn.name()
    with tempfile.TemporaryDirectory(prefix="dca-native-") as tmp:
        try:
            # generate() writes into the working directory; give it the temporary one.
            source = Path(tmp) / f"{name}.c"
            gen = ca.CodeGenerator(source.name, {"with_header": False})
            gen.add(fn)
            gen.generate(tmp + os.sep)
            text = source.read_text()
        except RuntimeError as exc:  # a Function CasADi cannot generate C for
            return _fallback(fn, f"no C code generation for it ({str(exc).splitlines()[0]})")
        uses_daqp = "daqp/api.h" in text
        # The key: what decides the machine code, not where the files lie.
        probe = _command(Path("in.c"), Path("out.so"), compiler, uses_daqp)
        key = hashlib.sha256("\0".join([text, ca.CasadiMeta.version(), *probe]).encode()).hexdigest()[:20]
        folder = cache_dir()
        target = folder / f"{name}-{key}.so"
        if not target.exists():
            try:
                folder.mkdir(parents=True, exist_ok=True)
                fd, partial = tempfile.mkstemp(dir=folder, prefix=f".{name}-", suffix=".so")
                os.close(fd)
            except OSError as exc:
                return _fallback(fn, f"cannot write the cache {folder} ({exc.strerror}; set {ENV_CACHE})")
            try:
                done = subprocess.run(
                    _command(source, Path(partial), compiler, uses_daqp),
                    capture_output=True,
                    text=True,
                    timeout=COMPILE_TIMEOUT,
                    check=False,
                )
                if done.returncode != 0:
                    first = (done.stderr.strip().splitlines() or ["no message"])[0]
                    return _fallback(fn, f"{compiler} failed on the generated C: {first}")
                os.replace(partial, target)  # atomic: a concurrent loader sees all or nothing
            except (OSError, subprocess.TimeoutExpired) as exc:
                return _fallback(fn, f"{compiler} did not run ({exc})")
            finally:
                if os.path.exists(partial):
                    os.unlink(partial)
    try:
        return ca.external(name, str(target))
    except RuntimeError as exc:
        return _fallback(fn, f"cannot load {target} ({str(exc).splitlines()[0]})")

"""Run SPIN on Promela text: ``spin -a``, compile ``pan.c`` with gcc, run ``./pan``, read its report.

This is how the verifier is cross-checked (:mod:`dcaverify.promela` writes the model):
SPIN's invalid end states are the deadlocks of ``docs/language.md`` §4.6, and the
number of states it stores is the number of stable configurations plus one (the idle
initial state) plus one per deadlock.

``run_spin(text)`` never hangs: every program runs under a timeout; ``pan`` is first
interrupted (it then prints what it has explored so far) and killed if it does not stop.
A missing ``spin`` or ``gcc`` raises :class:`SpinUnavailable` naming the fix.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["SpinError", "SpinResult", "SpinUnavailable", "run_spin", "spin_available", "spin_version"]

MODEL = "model.pml"
_LABEL = re.compile(r"LBL (\S+)")


class SpinError(RuntimeError):
    """SPIN or the C compiler failed on a model (the message holds their output)."""


class SpinUnavailable(SpinError):
    """``spin`` or ``gcc`` is not installed."""


@dataclass(frozen=True)
class SpinResult:
    """What one verification run found.

    ``complete`` is False when the search was cut short (``stopped`` says why:
    ``"timeout"``, ``"memory"`` or ``"depth"``); the counts are then those reached so far.
    ``trail``: the labels of the first error's trail (``spin -t`` replay) when SPIN found an
    invalid end state, else None.
    ``compile_s``: ``spin -a`` plus gcc; ``verify_s``: the wall time of ``./pan``;
    ``pan_s``: the time ``pan`` itself reports.
    """

    invalid_end_state: bool
    errors: int
    states_stored: int
    transitions: int
    compile_s: float
    verify_s: float
    trail: list[str] | None
    raw_output: str
    states_matched: int = 0
    assertion_violated: bool = False
    state_vector_bytes: int = 0
    depth_reached: int = 0
    complete: bool = True
    stopped: str | None = None
    pan_s: float = 0.0
    memory_mb: float = 0.0


def _which(tool: str, package: str) -> str:
    path = shutil.which(tool)
    if path is None:
        raise SpinUnavailable(
            f"`{tool}` is not installed; it is needed to cross-check with SPIN. "
            f"Install it with `apt-get install {package}` (or run `make deps`)."
        )
    return path


def spin_available() -> bool:
    """Whether both ``spin`` and ``gcc`` are on ``PATH``."""
    return shutil.which("spin") is not None and shutil.which("gcc") is not None


def spin_version() -> str:
    """``spin -V``'s line, e.g. ``Spin Version 6.5.2 -- 6 December 2019``."""
    spin = _which("spin", "spin")
    out = subprocess.run([spin, "-V"], capture_output=True, text=True, timeout=30)
    return (out.stdout or out.stderr).strip()


def _run(cmd: list[str], cwd: Path, timeout_s: float, what: str) -> subprocess.CompletedProcess[str]:
    try:
        return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired as exc:
        raise SpinError(f"{what} took longer than {timeout_s:.0f} s and was stopped") from exc


def _int(pattern: str, text: str) -> int:
    m = re.search(pattern, text)
    return int(m.group(1)) if m else 0


def run_spin(
    promela_text: str,
    *,
    workdir: str | os.PathLike[str] | None = None,
    max_depth: int = 100_000,
    timeout_s: float = 120.0,
    max_errors: int = 1,
    memory_mb: int = 4096,
    hash_bits: int | None = None,
    optimize: bool = False,
    no_reduce: bool = True,
    shortest_trail: bool = False,
    want_trail: bool = True,
) -> SpinResult:
    """Verify ``promela_text`` for safety (invalid end states, assertions) with SPIN.

    ``workdir`` is reused if given (its ``model.pml``, ``pan*`` and trail files are
    overwritten); otherwise a temporary directory is used and removed. ``max_errors``
    is pan's ``-c`` (0: count every error, the search goes on past them; a trail is
    written per error, and the first one is replayed).
    ``memory_mb`` bounds pan (``-DMEMLIM``); ``hash_bits`` is pan's ``-w`` (by default
    sized from the model). ``optimize`` compiles with ``-O2`` (slower to compile, faster
    to verify large models). ``no_reduce`` turns off partial-order reduction
    (``-DNOREDUCE``): the export has one process, so there is nothing to reduce and the
    state count stays exact. ``shortest_trail`` searches for the shortest error trail
    (``-DREACH``, ``pan -i``). Raises :class:`SpinUnavailable` without spin or gcc,
    :class:`SpinError` if spin rejects the model or gcc fails.
    """
    spin = _which("spin", "spin")
    gcc = _which("gcc", "gcc")
    with (
        tempfile.TemporaryDirectory(prefix="dca-spin-")
        if workdir is None
        else contextlib.nullcontext(os.fspath(workdir))
    ) as where:
        wd = Path(where)
        wd.mkdir(parents=True, exist_ok=True)
        return _run_in(
            wd, promela_text, spin, gcc, max_depth, timeout_s, max_errors, memory_mb,
            hash_bits, optimize, no_reduce, shortest_trail, want_trail,
        )  # fmt: skip


def _run_in(
    wd: Path,
    text: str,
    spin: str,
    gcc: str,
    max_depth: int,
    timeout_s: float,
    max_errors: int,
    memory_mb: int,
    hash_bits: int | None,
    optimize: bool,
    no_reduce: bool,
    shortest_trail: bool,
    want_trail: bool,
) -> SpinResult:
    for old in wd.glob("*.trail"):
        old.unlink()
    (wd / MODEL).write_text(text)
    deadline = time.perf_counter() + timeout_s

    def left() -> float:
        return max(deadline - time.perf_counter(), 1.0)

    t0 = time.perf_counter()
    gen = _run([spin, "-a", MODEL], wd, left(), "spin -a")
    if gen.returncode != 0 or not (wd / "pan.c").exists():
        raise SpinError(f"spin -a rejected the model:\n{gen.stdout}{gen.stderr}")
    flags = ["-O2" if optimize else "-O0", "-w", "-DSAFETY", f"-DMEMLIM={memory_mb}"]
    if no_reduce:
        flags.append("-DNOREDUCE")
    if shortest_trail:
        flags.append("-DREACH")
    cc = _run([gcc, *flags, "-o", "pan", "pan.c"], wd, left(), "gcc pan.c")
    if cc.returncode != 0:
        raise SpinError(f"gcc could not compile SPIN's pan.c:\n{cc.stdout}{cc.stderr}")
    compile_s = time.perf_counter() - t0

    if hash_bits is None:
        # Hash table sized to the model: small models start fast, big ones do not thrash.
        n_vars = text.count("unsigned s")
        hash_bits = min(24, max(14, n_vars // 2 + 12))
    args = ["./pan", f"-m{max_depth}", f"-c{max_errors}", f"-w{hash_bits}"]
    if max_errors != 1:
        args.append("-e")  # pan -cN writes no trail without -e; the first one is replayed
    if shortest_trail:
        args.append("-i")
    t1 = time.perf_counter()
    proc = subprocess.Popen(args, cwd=wd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    stopped: str | None = None
    try:
        raw, _ = proc.communicate(timeout=left())
    except subprocess.TimeoutExpired:
        stopped = "timeout"
        proc.send_signal(signal.SIGINT)  # pan prints its statistics when interrupted
        try:
            raw, _ = proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            raw, _ = proc.communicate()
    verify_s = time.perf_counter() - t1
    raw = raw or ""

    if stopped is None:
        if "-DMEMLIM bound" in raw or "out of memory" in raw:
            stopped = "memory"
        elif "max search depth too small" in raw:
            stopped = "depth"
    errors = _int(r"errors: (\d+)", raw)
    invalid_end = re.search(r"^pan:\d+: invalid end state", raw, re.M) is not None
    trail: list[str] | None = None
    if invalid_end and want_trail:
        # (Only deadlock trails are replayed: a trail into a divergent reaction would make
        # the simulator loop until its timeout.)
        trail = _replay(wd, spin, min(left(), 30.0))
    pan_s = 0.0
    m = re.search(r"pan: elapsed time ([\d.e+-]+) seconds", raw)
    if m:
        pan_s = float(m.group(1))
    mem = re.search(r"([\d.]+)\s+total actual memory usage", raw)
    return SpinResult(
        invalid_end_state=invalid_end,
        errors=errors,
        states_stored=_int(r"(\d+) states, stored", raw),
        transitions=_int(r"(\d+) transitions \(= stored\+matched\)", raw),
        compile_s=compile_s,
        verify_s=verify_s,
        trail=trail,
        raw_output=raw,
        states_matched=_int(r"(\d+) states, matched", raw),
        assertion_violated=re.search(r"^pan:\d+: assertion violated", raw, re.M) is not None,
        state_vector_bytes=_int(r"State-vector (\d+) byte", raw),
        depth_reached=_int(r"depth reached (\d+)", raw),
        complete=stopped is None,
        stopped=stopped,
        pan_s=pan_s,
        memory_mb=float(mem.group(1)) if mem else 0.0,
    )


def _replay(wd: Path, spin: str, timeout_s: float) -> list[str] | None:
    """The ``LBL`` lines of the first trail, replayed with ``spin -t``."""
    trails = sorted(wd.glob("*.trail"))
    if not trails:
        return None
    name = trails[0].name
    m = re.fullmatch(re.escape(MODEL) + r"(\d*)\.trail", name)
    flag = f"-t{m.group(1)}" if m and m.group(1) else "-t"
    try:
        out = subprocess.run([spin, flag, MODEL], cwd=wd, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return None
    return [m2.group(1) for m2 in _LABEL.finditer(out.stdout)]

"""Run every benchmark and print the README's tables (`make bench`).

Each benchmark is its own script (``python -m benchmarks.bench_X``); this runs them in
turn, in subprocesses so that one's memory and threads do not colour the next, and
prints the machine and date first. Pass ``--quick`` for a smoke run with smaller sizes.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import subprocess
import sys

BENCHES: list[tuple[str, list[str], list[str]]] = [
    # (module, full arguments, quick arguments)
    ("benchmarks.bench_frontend", [], []),
    ("benchmarks.bench_verify", ["--max-n", "12", "--max-states", "1000000"], ["--max-n", "6"]),
    ("benchmarks.bench_runtime", [], ["--quick"]),
    ("benchmarks.bench_qp_solvers", [], ["--problems", "20"]),
    ("benchmarks.bench_door", ["--scenarios", "100", "--compliance", "10", "--faults"], ["--scenarios", "2"]),
    ("benchmarks.bench_dist", [], ["--n", "100"]),
    ("benchmarks.bench_config", [], ["--quick"]),
]


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{os.cpu_count()} cores, {cpu}, Python {platform.python_version()}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="smaller sizes (a smoke run)")
    ap.add_argument("--only", action="append", default=None, help="only modules containing this")
    args = ap.parse_args(argv)
    print(f"# Benchmarks — {datetime.date.today().isoformat()} — {machine()}\n", flush=True)
    failed = []
    for module, full, quick in BENCHES:
        if args.only and not any(o in module for o in args.only):
            continue
        print(f"## {module}\n", flush=True)
        code = subprocess.call([sys.executable, "-m", module, *(quick if args.quick else full)])
        if code != 0:
            failed.append(module)
        print(flush=True)
    if failed:
        print(f"failed: {', '.join(failed)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

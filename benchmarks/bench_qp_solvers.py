"""Which QP solver the redundancy resolution may use: the README's validation table.

Runs every CasADi conic plugin that is installed on the same random box QPs of the
redundancy-resolution class (``examples/door/control/qp_validation.py``) and prints, per
plugin, how often it reported success and how often that answer was wrong (KKT error
above ``WRONG_TOL``). Deterministic: the problems come from a fixed seed.

    python -m benchmarks.bench_qp_solvers [--problems 200] [--seed 0]
"""

from __future__ import annotations

import argparse
import contextlib
import os

import casadi as ca

from examples.door.control.qp_validation import WRONG_TOL, validate_solver

#: The plugins compared, in the README's order.
SOLVERS = ("daqp", "qpoases", "highs", "osqp", "proxqp", "qrqp")


@contextlib.contextmanager
def _quiet_stdout():  # type: ignore[no-untyped-def]
    """Silence what plugins print from C (qpOASES prints its licence on first use)."""
    saved = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--problems", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    print(
        f"QP solvers on {args.problems} random box QPs (n = 9, seed {args.seed}); "
        f"wrong: reported success with KKT error > {WRONG_TOL:g}\n"
    )
    print("| solver | reported success | wrong | largest KKT error |")
    print("|---|---:|---:|---:|")
    for name in SOLVERS:
        if not ca.has_conic(name):
            print(f"| {name} | not installed | | |")
            continue
        with _quiet_stdout():
            v = validate_solver(name, args.problems, args.seed)
        n = v.problems
        print(f"| {v.solver} | {v.reported_success} / {n} | {v.wrong} / {n} | {v.max_kkt_error:.1e} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

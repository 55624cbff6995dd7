"""The main job (`make demo`): the paper's door-opening system, from text to a door opened in MuJoCo.

1. The listing *as printed* in the paper is rejected, with located hints (type names where
   instance names belong, a misspelt group type).
2. The corrected spec (the paper's own terms, every controller declared) is verified: the
   verifier finds that the task gets stuck after visual servoing, with the witness.
3. The runnable spec (the detector groups fixed: `laser[lbl1] # threshold`), the safe
   spec (plus a force-limit preemption) and the robust spec (failure paths that end
   safely: bounded retry, grasp/latch/jam monitors, a safe stop) verify; `dca-gen`
   compiles the runnable one into a supervisor package.
4. Supervisors built from the robust spec drive the mobile manipulator in MuJoCo: the door
   is opened; a report folder gets metrics, plots, an event timeline and a video.
5. A fault: with a jammed latch, the robust spec's latch monitor gives the pull up, and the
   safe stop opens the gripper, backs off and halts; every controller is stopped cleanly.

The exit code is 0 when every stage behaved as expected.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

from dcacli.main import check_main

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
AS_PRINTED = HERE / "door_opening_as_printed.dca"
CORRECTED = HERE / "door_opening.dca"
RUNNABLE = HERE / "door" / "door_opening_runnable.dca"
SAFE = HERE / "door" / "door_opening_safe.dca"
ROBUST = HERE / "door" / "door_opening_robust.dca"
REPORT = ROOT / "report"
GENERATED = ROOT / "build" / "door_supervisors"


def _heading(text: str) -> None:
    bar = "=" * len(text)
    print(f"\n{bar}\n{text}\n{bar}", flush=True)


def _rel(p: Path) -> str:
    return os.path.relpath(p, Path.cwd())


def _expect(what: str, got: int, wanted: set[int]) -> bool:
    if got in wanted:
        return True
    print(f"!! {what}: expected exit {sorted(wanted)}, got {got}", flush=True)
    return False


def _stage(title: str, body: Callable[[], bool]) -> bool:
    _heading(title)
    t0 = time.perf_counter()
    ok = body()
    print(f"-- {'ok' if ok else 'UNEXPECTED'} ({time.perf_counter() - t0:.1f} s)", flush=True)
    return ok


def _as_printed() -> bool:
    return _expect("the as-printed listing must be rejected", check_main([_rel(AS_PRINTED)]), {2})


def _corrected() -> bool:
    return _expect("the paper's terms get stuck: a failing verdict", check_main([_rel(CORRECTED)]), {1})


def _runnable() -> bool:
    from dcacli.main import gen_main

    ok = _expect("the runnable spec verifies", check_main([_rel(RUNNABLE)]), {0})
    ok &= _expect("the safe spec verifies", check_main([_rel(SAFE)]), {0})
    ok &= _expect("the robust spec (failure paths) verifies", check_main([_rel(ROBUST)]), {0})
    print(f"\n$ dca-gen {_rel(RUNNABLE)} -o {_rel(GENERATED)}", flush=True)
    ok &= _expect("dca-gen writes the package", gen_main([_rel(RUNNABLE), "-o", _rel(GENERATED)]), {0})
    check_only = gen_main([_rel(RUNNABLE), "-o", _rel(GENERATED), "--check-only"])
    ok &= _expect("the package matches its spec", check_only, {0})
    return ok


def _simulate() -> bool:
    from examples.door.report import run_demo

    metrics = run_demo(REPORT, seed=0, spec=ROBUST)
    _print_metrics(metrics)
    print(f"report written to {_rel(REPORT)}/", flush=True)
    return bool(metrics.get("success"))


def _fault() -> bool:
    from examples.door.report import run_demo

    out = REPORT / "jammed-latch"
    metrics = run_demo(out, seed=0, spec=ROBUST, jammed_latch=True, gif=False)
    _print_metrics(metrics)
    print(f"report written to {_rel(out)}/", flush=True)
    # The pull must be given up through the spec's safe stop (not succeed), and every
    # process must have ended: nothing left running, nothing crashed.
    return metrics.get("outcome") == "ended safely" and metrics.get("instances_not_ended") == []


def _print_metrics(metrics: dict[str, object]) -> None:
    for key, value in metrics.items():
        if isinstance(value, dict | list) and len(str(value)) > 100:
            print(f"  {key}:")
            items = value.items() if isinstance(value, dict) else enumerate(value)
            for k, v in items:
                print(f"      {k}: {v}")
        else:
            print(f"  {key}: {value}")


def main() -> int:
    stages = [
        ("1. The door-opening system as printed in the paper", _as_printed),
        ("2. The corrected spec, with the paper's own terms: what the verifier finds", _corrected),
        ("3. The runnable, safe and robust specs verify; dca-gen compiles the supervisors", _runnable),
        ("4. The robust spec's supervisors open the door in MuJoCo (seed 0)", _simulate),
        ("5. Fault: a jammed latch ends through the robust spec's safe stop", _fault),
    ]
    results = [_stage(title, body) for title, body in stages]
    _heading("Summary")
    for (title, _), ok in zip(stages, results, strict=True):
        print(f"  {'ok ' if ok else 'BAD'}  {title}")
    return 0 if all(results) else 1


if __name__ == "__main__":
    sys.exit(main())

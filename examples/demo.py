"""The main job (`make demo`): the paper's door-opening system, from text to verdicts and beyond.

1. Check the listing *as printed* in the paper: the checker reports its mistakes (type
   names where instance names belong, a misspelt group type) with located hints.
2. Check the corrected, complete spec: elaboration, the LTS, and every verdict with its
   witness trace mapped to the source.
3. When the generator and the simulation are installed, generate the supervisors and
   run the door-opening task in MuJoCo, writing a report folder.

Each stage prints a heading; the exit code is 0 when every stage behaved as expected
(the as-printed listing *must* be rejected; the corrected one must elaborate).
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from pathlib import Path

from dcaverify.cli import check_main

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
AS_PRINTED = HERE / "door_opening_as_printed.dca"
CORRECTED = HERE / "door_opening.dca"


def _heading(text: str) -> None:
    bar = "=" * len(text)
    print(f"\n{bar}\n{text}\n{bar}", flush=True)


def _rel(p: Path) -> str:
    return os.path.relpath(p, Path.cwd())


def main() -> int:
    ok = True
    _heading("1. The door-opening system as printed in the paper")
    code = check_main([_rel(AS_PRINTED), "--no-checks"]) if _supports_no_checks() else check_main(
        [_rel(AS_PRINTED)]
    )
    if code != 2:
        print(f"expected the as-printed listing to be rejected (exit 2), got exit {code}")
        ok = False

    _heading("2. The corrected door-opening system: model, LTS, verdicts")
    code = check_main([_rel(CORRECTED)])
    if code == 2:
        print("the corrected spec must elaborate without errors")
        ok = False

    stage3 = importlib.util.find_spec("examples.door.report") is not None
    if stage3:
        _heading("3. Generated supervisors drive the door-opening task in MuJoCo")
        report = importlib.import_module("examples.door.report")
        out = ROOT / "report"
        metrics = report.run_demo(out, seed=0)
        for key, value in metrics.items():
            print(f"  {key}: {value}")
        print(f"report written to {_rel(out)}/")
    return 0 if ok else 1


def _supports_no_checks() -> bool:
    from dcaverify import cli

    return "--no-checks" in (cli.__doc__ or "") or hasattr(cli, "NO_CHECKS_FLAG")


if __name__ == "__main__":
    sys.exit(main())

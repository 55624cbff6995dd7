"""``control.native``: CasADi Functions compiled to machine code give the virtual machine's
numbers (the redundancy QP with its daqp solve, the admittance), are cached, and fall back
to the virtual machine, with a warning that says why, when they cannot be compiled."""

from __future__ import annotations

import subprocess
import warnings
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest

from examples.door.control import native
from examples.door.control.compliant import AdmittanceParams, admittance_function
from examples.door.control.native import NativeFallback, compiled
from examples.door.control.numeric import NumpyFunction
from examples.door.control.qp import RedundancyQP
from examples.door.controllers import CompliantCtrl
from models.kinematics import Kinematics


@pytest.fixture(autouse=True)
def _own_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Each test compiles into its own cache and sees every fallback warning."""
    monkeypatch.setenv(native.ENV_CACHE, str(tmp_path / "cache"))
    monkeypatch.delenv(native.ENV_SWITCH, raising=False)
    monkeypatch.setattr(native, "_warned", set())
    return tmp_path / "cache"


def _square() -> ca.Function:
    x = ca.SX.sym("x", 3)
    return ca.Function("square_test", [x], [x * x + 1.0])


def test_the_compiled_qp_gives_the_virtual_machines_answers() -> None:
    qp = RedundancyQP()
    assert qp.native and "External" in str(qp._fused.fn)
    vm = NumpyFunction(qp.fused)
    kin = Kinematics()
    lo, hi = kin.model.lowerPositionLimit.copy(), kin.model.upperPositionLimit.copy()
    lo[:3], hi[:3] = -2.0, 2.0
    rng = np.random.default_rng(7)
    for _ in range(200):
        q = rng.uniform(lo - 0.1, hi + 0.1)  # some outside the limits: bounds active
        v, pref = rng.normal(size=6) * 0.5, rng.normal(size=9) * 0.2
        (want,) = vm(q, v, pref)
        (got,) = qp._fused(q, v, pref)
        np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-12)


def test_the_compiled_admittance_gives_the_virtual_machines_numbers() -> None:
    fn = admittance_function(AdmittanceParams())
    fast, slow = NumpyFunction(compiled(fn)), NumpyFunction(fn)
    assert "External" in str(fast.fn)
    rng = np.random.default_rng(3)
    v = np.zeros(6)
    for _ in range(200):
        w = rng.normal(0.0, 50.0, 6)
        (got,) = fast(w, np.zeros(6), v, 0.002)
        (want,) = slow(w, np.zeros(6), v, 0.002)
        np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-12)
        v = got


def test_two_functions_of_one_name_stay_apart() -> None:
    """The compliant controller's two laws are both named ``admittance``: each loads its own
    shared object (the name is the symbol looked up in it)."""
    pull, hold = AdmittanceParams(stall_speed=0.3), CompliantCtrl.hold_params(0.3)
    fast = [NumpyFunction(compiled(admittance_function(p))) for p in (pull, hold)]
    slow = [NumpyFunction(admittance_function(p)) for p in (pull, hold)]
    w = np.array([70.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    got = [f(w, np.zeros(6), np.zeros(6), 0.1)[0] for f in fast]
    want = [f(w, np.zeros(6), np.zeros(6), 0.1)[0] for f in slow]
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-12)
    assert not np.allclose(got[0], got[1])  # the laws differ at 70 N (over the hold's knee)


def test_a_compiled_function_is_cached(_own_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    first = compiled(_square())
    assert "External" in str(first)
    assert len(list(_own_cache.glob("square_test-*.so"))) == 1

    def no_compiler(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("the cached function was compiled again")

    monkeypatch.setattr(subprocess, "run", no_compiler)
    again = compiled(_square())
    np.testing.assert_array_equal(np.asarray(again([1.0, 2.0, 3.0])).ravel(), [2.0, 5.0, 10.0])
    assert not list(_own_cache.glob(".*"))  # no temporary file left behind


def test_switched_off_it_is_the_virtual_machine_without_a_warning(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(native.ENV_SWITCH, "0")
    fn = _square()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert compiled(fn) is fn
    assert not RedundancyQP().native


@pytest.mark.parametrize(
    ("compiler", "reason"),
    [("/nonexistent/cc", "no C compiler '/nonexistent/cc'"), ("false", "false failed on the generated C")],
    ids=["missing", "failing"],
)
def test_without_a_working_compiler_it_falls_back_and_says_why(
    compiler: str, reason: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("CC", compiler)
    fn = _square()
    with pytest.warns(NativeFallback, match=reason):
        assert compiled(fn) is fn
    with pytest.warns(NativeFallback, match="virtual machine"):
        qp = RedundancyQP()
    assert not qp.native
    q = np.r_[0.0, 0.0, 0.0, 0.297, 0.969, -3.46, 0.367, 0.953, 1.351]
    assert qp.solve(q, np.full(6, 0.1)).any() and qp.stats.failures == 0  # slower, still right


def test_an_unwritable_cache_falls_back(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv(native.ENV_CACHE, str(blocker / "cache"))  # under a file: cannot be made
    fn = _square()
    with pytest.warns(NativeFallback, match="cannot write the cache"):
        assert compiled(fn) is fn

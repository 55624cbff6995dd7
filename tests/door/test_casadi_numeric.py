"""NumpyFunction (control.numeric) gives exactly the plain CasADi call's numbers, on the
door's own hot-path functions and on matrix and scalar arguments."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from examples.door.control.compliant import AdmittanceParams, admittance_function
from examples.door.control.numeric import NumpyFunction


def test_matrix_and_scalar_arguments_match_the_plain_call() -> None:
    a, b, k = ca.SX.sym("a", 2, 3), ca.SX.sym("b", 3), ca.SX.sym("k")
    fn = ca.Function("f", [a, b, k], [k * (a @ b), a.T @ a])
    fast = NumpyFunction(fn)
    rng = np.random.default_rng(3)
    for _ in range(5):
        am, bv, kv = rng.standard_normal((2, 3)), rng.standard_normal(3), float(rng.standard_normal())
        y, gram = fast(am, bv, kv)
        ref_y, ref_gram = fn(am, bv, kv)
        np.testing.assert_array_equal(y, np.asarray(ref_y).ravel())
        # A matrix result comes back flat, column-major (CasADi's order of nonzeros).
        np.testing.assert_array_equal(gram.reshape(3, 3, order="F"), np.asarray(ref_gram))


def test_results_are_new_arrays_each_call() -> None:
    x = ca.SX.sym("x", 3)
    fast = NumpyFunction(ca.Function("g", [x], [2 * x]))
    (first,) = fast(np.ones(3))
    (second,) = fast(np.full(3, 5.0))
    np.testing.assert_array_equal(first, 2 * np.ones(3))
    np.testing.assert_array_equal(second, np.full(3, 10.0))


def test_the_admittance_law_is_unchanged() -> None:
    fn = admittance_function(AdmittanceParams())
    fast = NumpyFunction(fn)
    rng = np.random.default_rng(11)
    v = np.zeros(6)
    for _ in range(50):
        w = rng.normal(0.0, 40.0, 6)
        (fast_v,) = fast(w, np.zeros(6), v, 0.002)
        ref = np.asarray(fn(w, np.zeros(6), v, 0.002)).ravel()
        np.testing.assert_array_equal(fast_v, ref)
        v = fast_v


def test_bad_use_is_a_clear_error() -> None:
    x = ca.SX.sym("x", 3)
    fast = NumpyFunction(ca.Function("h", [x], [x]))
    with pytest.raises(TypeError, match="h takes 1 arguments, got 2"):
        fast(np.ones(3), np.ones(3))
    with pytest.raises(ValueError):
        fast(np.ones(4))
    sparse = ca.Function("s", [x], [ca.SX(ca.Sparsity.diag(3))])
    with pytest.raises(ValueError, match=r"output .* of s is not dense"):
        NumpyFunction(sparse)


def test_evaluate_returns_the_result_buffers_overwritten_by_each_call() -> None:
    x = ca.SX.sym("x", 3)
    fast = NumpyFunction(ca.Function("g", [x], [2 * x, x + 1]))
    first = fast.evaluate(np.ones(3))
    assert first is fast.results and all(a is b for a, b in zip(first, fast.results, strict=True))
    np.testing.assert_array_equal(first[0], 2 * np.ones(3))
    second = fast.evaluate(np.full(3, 5.0))
    assert second[0] is first[0]  # the same buffer, now holding the second call's values
    np.testing.assert_array_equal(first[0], np.full(3, 10.0))
    np.testing.assert_array_equal(second[1], np.full(3, 6.0))

"""CasADi Functions called from numpy at the control rate.

Calling a ``ca.Function`` on numpy arrays converts each argument to a ``DM`` first,
and in CasADi 3.8 that conversion costs 25-40 us per argument: several times what a
small function's arithmetic (or the box QP's solve) takes, at 500 Hz in every episode.
:class:`NumpyFunction` evaluates through a ``FunctionBuffer`` over numpy arrays of its
own instead: each call copies the arguments into them, evaluates, and returns copies
of the results (:meth:`NumpyFunction.evaluate`: the result buffers themselves). Same
numbers as the plain call (it is the same compiled function).

Contract: dense inputs and outputs only; a numpy matrix argument is taken in CasADi's
column-major order, and results come back flat (a matrix result column-major). One
instance holds one set of buffers: not thread-safe.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import casadi as ca
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def _bind(setter: Callable[..., None], i: int, array: FloatArray) -> None:
    """``FunctionBuffer.set_arg`` / ``set_res``: CasADi 3.8's binding takes the buffer alone
    (its stubs still list a byte size), earlier ones the buffer and its size in bytes."""
    view = memoryview(array)  # type: ignore[arg-type]  # numpy's stubs omit the buffer protocol
    try:
        setter(i, view)
    except NotImplementedError:  # SWIG's "wrong number or type of arguments"
        setter(i, view, array.nbytes)


class NumpyFunction:
    """``fn`` evaluated on numpy inputs through a FunctionBuffer (see the module docs)."""

    def __init__(self, fn: ca.Function) -> None:
        for i in range(fn.n_in()):
            if not fn.sparsity_in(i).is_dense():
                raise ValueError(f"NumpyFunction: input {fn.name_in(i)!r} of {fn.name()} is not dense")
        for i in range(fn.n_out()):
            if not fn.sparsity_out(i).is_dense():
                raise ValueError(f"NumpyFunction: output {fn.name_out(i)!r} of {fn.name()} is not dense")
        self.fn = fn
        self._args = tuple(np.zeros(fn.nnz_in(i)) for i in range(fn.n_in()))
        self._results = tuple(np.zeros(fn.nnz_out(i)) for i in range(fn.n_out()))
        # The buffer reads and writes these arrays' memory: they live as long as it does.
        self._buffer, self._eval = fn.buffer()
        for i, arg in enumerate(self._args):
            _bind(self._buffer.set_arg, i, arg)
        for i, res in enumerate(self._results):
            _bind(self._buffer.set_res, i, res)

    def __call__(self, *args: FloatArray | Sequence[float] | float) -> tuple[FloatArray, ...]:
        """Every output (flat, new arrays) of ``fn`` at ``args`` (a scalar fills its input)."""
        return tuple(res.copy() for res in self.evaluate(*args))

    @property
    def results(self) -> tuple[FloatArray, ...]:
        """The result buffers themselves (flat): what the latest :meth:`evaluate` wrote."""
        return self._results

    def evaluate(self, *args: FloatArray | Sequence[float] | float) -> tuple[FloatArray, ...]:
        """Like calling it, but the outputs are the result buffers themselves (:attr:`results`),
        not copies: they hold this call's values until the next call overwrites them. For
        a caller that reads them at once (saves a copy an output at the control rate)."""
        if len(args) != len(self._args):
            raise TypeError(f"{self.fn.name()} takes {len(self._args)} arguments, got {len(args)}")
        for buf, value in zip(self._args, args, strict=True):
            if isinstance(value, np.ndarray) and value.ndim > 1:
                value = value.ravel(order="F")  # CasADi's nonzeros are column-major
            buf[:] = value
        self._eval()
        return self._results

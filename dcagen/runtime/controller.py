"""The controller base class: users fill in hooks, the framework owns the life cycle.

A controller type is a subclass of :class:`Controller` that declares its ports and
overrides some of the hooks::

    class HitDetector(Controller):
        \"\"\"Ends when the wrist force exceeds a threshold.\"\"\"

        In1 = Input()              # pushed: the latest value written to a connected output
        Out1 = Output()
        period = 0.01              # calc() every 10 ms while running

        def calc(self) -> None:
            force = self.In1.read(default=0.0)
            if abs(force) > 40.0:
                self.done(force)

Hooks (never call them yourself; the framework calls them, in this order):

* ``init()`` — once, before the run signal (phase one of the start-up). An exception
  here makes the start-up fail, naming the controller and the exception.
* ``run()`` — each time the supervisor starts the controller. ``self.value`` is the
  value handed on by ``:`` (``None`` when none).
* ``calc()`` — every ``period`` seconds of the run's clock while running (the first
  call one period after ``run()``); no periodic calls when ``period`` is ``None``.
* ``stop()`` — when the supervisor preempts the controller. After it, no hook of this
  activation runs again.

A controller ends itself with :meth:`Controller.done` or :meth:`Controller.fail`; an
exception in ``run()`` or ``calc()`` becomes ``fail`` with the reason
``"ExceptionType: message"``. Calls after the controller ended are ignored.

Ports: ``Input()`` / ``Output()`` class attributes (the attribute name is the port
name), or ``EXTRA_INPUTS`` / ``EXTRA_OUTPUTS`` name tuples for names that cannot be
attributes; :meth:`Controller.input` / :meth:`Controller.output` reach any port by
name. ``Input(pull=True)`` reads the connected output's latest value on demand
instead of keeping what was pushed.

Parameters: a ``PARAMETERS`` tuple of :class:`~dcagen.config.Parameter` (key, type, unit,
default) says what the controller reads from the configuration repository; the runtime
resolves them all before ``init()`` (a missing or ill-typed one stops the start-up) and
``self.config[key]`` reads them (``docs/config.md``).
"""

from __future__ import annotations

import enum
import inspect
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, final, overload

from dcagen.config.params import ControllerConfig, Parameter
from dcagen.runtime.clock import TimerHandle
from dcagen.runtime.messages import Ended, Init, Ready, Reply, Report, Request, Start, Started, Stop, Stopped
from dcagen.runtime.transport import Transport


def describe_exception(exc: BaseException) -> str:
    """``"ValueError: bad gain"`` — the reason kept when a hook raises."""
    msg = str(exc)
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


_RUNTIME_DIR = Path(__file__).resolve().parent


def _in_runtime(filename: str) -> bool:
    try:
        return Path(filename).resolve().is_relative_to(_RUNTIME_DIR)
    except (OSError, ValueError):
        return False


def user_location(exc: BaseException, cls: type | None = None) -> str | None:
    """Where in the user's code ``exc`` comes from, as ``file:line``: the innermost frame of its
    traceback outside the runtime; failing that (``cls(...)`` with the wrong arguments raises
    before any of the user's lines runs), where ``cls`` defines its ``__init__``, or ``cls``
    itself. ``None`` when nothing of it is the user's."""
    where: str | None = None
    tb = exc.__traceback__
    while tb is not None:
        code = tb.tb_frame.f_code
        if not _in_runtime(code.co_filename):
            where = f"{code.co_filename}:{tb.tb_lineno}"
        tb = tb.tb_next
    if where is not None or cls is None:
        return where
    for klass in cls.__mro__:
        init_code = getattr(klass.__dict__.get("__init__"), "__code__", None)
        if init_code is not None and not _in_runtime(init_code.co_filename):
            return f"{init_code.co_filename}:{init_code.co_firstlineno}"
    try:
        lines, first = inspect.getsourcelines(cls)
        source = inspect.getsourcefile(cls)
    except (OSError, TypeError):
        return None
    return f"{source}:{first}" if source is not None and lines else None


def located(exc: BaseException, cls: type | None = None) -> str:
    """:func:`describe_exception` with the place in the user's code, if there is one."""
    where = user_location(exc, cls)
    return describe_exception(exc) + (f" (at {where})" if where else "")


class InputPort:
    """An input port of one controller instance."""

    def __init__(self, owner: ControllerProcess, name: str, pull: bool) -> None:
        self.name = name
        self.key = f"{owner.path}.{name}"
        self.pull = pull
        self._owner = owner
        self._has = False
        self._value: object = None
        if not pull:
            owner.transport.subscribe(self.key, self._deliver)

    def _deliver(self, value: object) -> None:
        self._has = True
        self._value = value

    def read(self, default: Any = None) -> Any:
        """The latest value (pushed, or pulled now); ``default`` when nothing arrived."""
        if self.pull:
            ok, value = self._owner.transport.pull(self.key)
            return value if ok else default
        return self._value if self._has else default

    @property
    def fed(self) -> bool:
        """Whether an active connection set connects an output to this input now."""
        return self._owner.transport.is_fed(self.key)


class OutputPort:
    """An output port of one controller instance."""

    def __init__(self, owner: ControllerProcess, name: str) -> None:
        self.name = name
        self.key = f"{owner.path}.{name}"
        self._owner = owner

    def write(self, value: object) -> None:
        """Send ``value`` to every input this output reaches through an active connection set."""
        self._owner.transport.publish(self.key, value)


class Input:
    """Declares an input port (a class attribute of a :class:`Controller` subclass)."""

    def __init__(self, *, pull: bool = False, doc: str = "") -> None:
        self.pull = pull
        self.doc = doc
        self.name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, objtype: type | None = None) -> Input: ...
    @overload
    def __get__(self, obj: Controller, objtype: type | None = None) -> InputPort: ...
    def __get__(self, obj: Controller | None, objtype: type | None = None) -> Input | InputPort:
        if obj is None:
            return self
        return obj.input(self.name)


class Output:
    """Declares an output port (a class attribute of a :class:`Controller` subclass)."""

    def __init__(self, *, doc: str = "") -> None:
        self.doc = doc
        self.name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, objtype: type | None = None) -> Output: ...
    @overload
    def __get__(self, obj: Controller, objtype: type | None = None) -> OutputPort: ...
    def __get__(self, obj: Controller | None, objtype: type | None = None) -> Output | OutputPort:
        if obj is None:
            return self
        return obj.output(self.name)


class Controller:
    """Base class of every controller type (see the module docs)."""

    #: Seconds between ``calc()`` calls while running; ``None``: no periodic calls.
    period: ClassVar[float | None] = None
    EXTRA_INPUTS: ClassVar[tuple[str, ...]] = ()
    EXTRA_OUTPUTS: ClassVar[tuple[str, ...]] = ()
    EXTRA_PULL: ClassVar[frozenset[str]] = frozenset()
    #: What it reads from the configuration repository (``self.config[key]``).
    PARAMETERS: ClassVar[tuple[Parameter, ...]] = ()

    _dca: ControllerProcess  # set by the framework before init()

    # ------------------------------------------------------------ hooks
    def init(self) -> None:
        """Once, before the run signal. Allocate, connect to hardware, check parameters."""

    def run(self) -> None:
        """The supervisor started this controller."""

    def calc(self) -> None:
        """One period of work (when ``period`` is set)."""

    def stop(self) -> None:
        """The supervisor preempted this controller: bring the hardware to a safe state."""

    # ------------------------------------------------------------ framework services
    @final
    def done(self, value: object = None) -> None:
        """End normally with ``value`` (JSON-encodable; anything else is kept as its repr)."""
        self._dca.end(True, value=value)

    @final
    def fail(self, reason: str = "") -> None:
        """End abnormally, saying why."""
        self._dca.end(False, reason=str(reason))

    @final
    def now(self) -> float:
        """The run's clock, in seconds."""
        return self._dca.transport.now()

    @final
    def input(self, name: str) -> InputPort:
        try:
            return self._dca.inputs[name]
        except KeyError:
            raise LookupError(f"{type(self).__name__} declares no input port {name!r}") from None

    @final
    def output(self, name: str) -> OutputPort:
        try:
            return self._dca.outputs[name]
        except KeyError:
            raise LookupError(f"{type(self).__name__} declares no output port {name!r}") from None

    @property
    def path(self) -> str:
        """This instance's path (``main.dooropensyst.hit.force``)."""
        return self._dca.path

    @property
    def args(self) -> tuple[str, ...]:
        """The instance's arguments as the spec wrote them (the first is its host)."""
        return self._dca.args

    @property
    def params(self) -> dict[str, str]:
        """Parameter name -> argument, from the spec's ``controller`` declaration."""
        return dict(zip(self._dca.params, self._dca.args, strict=False))

    @property
    def config(self) -> ControllerConfig:
        """The declared ``PARAMETERS``, resolved before ``init()``: ``self.config["door.force_limit"]``."""
        return self._dca.config

    @property
    def value(self) -> Any:
        """The value handed on by ``:`` when this activation started (``None`` when none)."""
        return self._dca.start_value

    @property
    def running(self) -> bool:
        return self._dca.state is LifeCycle.RUNNING

    # ------------------------------------------------------------ declarations
    @classmethod
    def declared_inputs(cls) -> dict[str, bool]:
        """Input port name -> pulled?"""
        out: dict[str, bool] = {}
        for klass in reversed(cls.__mro__):
            for name, attr in vars(klass).items():
                if isinstance(attr, Input):
                    out[name] = attr.pull
        for name in cls.EXTRA_INPUTS:
            out[name] = name in cls.EXTRA_PULL
        return out

    @classmethod
    def declared_outputs(cls) -> tuple[str, ...]:
        out: list[str] = []
        for klass in reversed(cls.__mro__):
            for name, attr in vars(klass).items():
                if isinstance(attr, Output) and name not in out:
                    out.append(name)
        out.extend(n for n in cls.EXTRA_OUTPUTS if n not in out)
        return tuple(out)


class LifeCycle(enum.Enum):
    """Where a controller instance is in its life cycle."""

    CREATED = "created"  #: made, ``init()`` not yet called
    READY = "ready"  #: initialised, waiting to be started
    RUNNING = "running"
    ENDED = "ended"  #: ended itself (done or fail)
    STOPPED = "stopped"  #: preempted by its supervisor


@dataclass(frozen=True)
class CalcRecord:
    """One ``calc()`` call, for observers (tests check that no loser calculates after it lost)."""

    path: str
    activation: int
    time: float


class ControllerProcess:
    """The framework side of one controller instance: the life cycle around the user's hooks.

    It is the transport endpoint at the controller's path; its supervisor is ``parent``.
    """

    def __init__(
        self,
        path: str,
        parent: str,
        impl: Controller,
        transport: Transport,
        *,
        args: tuple[str, ...] = (),
        params: tuple[str, ...] = (),
        on_calc: Callable[[CalcRecord], None] | None = None,
        config: ControllerConfig | None = None,
    ) -> None:
        self.path = path
        self.config = config if config is not None else ControllerConfig(path, {})
        self.parent = parent
        self.impl = impl
        self.transport = transport
        self.args = args
        self.params = params
        self.state = LifeCycle.CREATED
        self.activation = 0
        self.start_value: Any = None
        self._timer: TimerHandle | None = None
        self._on_calc = on_calc
        self.inputs = {n: InputPort(self, n, pull) for n, pull in type(impl).declared_inputs().items()}
        self.outputs = {n: OutputPort(self, n) for n in type(impl).declared_outputs()}
        impl._dca = self

    @property
    def running(self) -> bool:
        return self.state is LifeCycle.RUNNING

    # ------------------------------------------------------------ transport endpoint
    def handle(self, msg: Request) -> Reply:
        if isinstance(msg, Init):
            return self._init()
        if isinstance(msg, Start):
            return self._start(msg)
        if isinstance(msg, Stop):
            return self._stop()
        raise TypeError(f"controller {self.path} cannot handle {msg!r}")

    def on_report(self, msg: Report) -> None:
        raise TypeError(f"controller {self.path} has no children to report to it: {msg!r}")

    def _init(self) -> Ready:
        try:
            self.impl.init()
        except Exception as exc:  # a user hook: any exception is the user's failure
            return Ready(self.path, 0, f"{self.path}: init() raised {located(exc, type(self.impl))}")
        self.state = LifeCycle.READY
        return Ready(self.path)

    def _start(self, msg: Start) -> Started | Ended:
        self.activation = msg.activation
        self.start_value = json.loads(msg.value)
        self.state = LifeCycle.RUNNING
        try:
            self.impl.run()
        except Exception as exc:
            self.end(False, reason=describe_exception(exc))
        if self.state is LifeCycle.RUNNING and self.impl.period is not None:
            self._schedule(self.transport.now(), 1)
        return Started(self.path)

    def _stop(self) -> Stopped:
        self._cancel()
        if self.state is not LifeCycle.RUNNING:
            return Stopped(self.path)
        self.state = LifeCycle.STOPPED
        try:
            self.impl.stop()
        except Exception as exc:
            return Stopped(self.path, note=f"stop() raised {describe_exception(exc)}")
        return Stopped(self.path)

    # ------------------------------------------------------------ periodic calc
    def _schedule(self, t0: float, k: int) -> None:
        period = self.impl.period
        assert period is not None
        if period <= 0:
            raise ValueError(f"{type(self.impl).__name__}.period must be > 0, got {period}")
        activation = self.activation
        clock = self.transport.clock
        impl = self.impl
        n = k  # the next deadline's index on the grid

        # One closure per activation, rescheduled after each calc (this runs at every
        # control tick of every periodic controller).
        def tick() -> None:
            nonlocal n
            if self.state is not LifeCycle.RUNNING or self.activation != activation:
                return
            if self._on_calc is not None:
                self._on_calc(CalcRecord(self.path, activation, self.transport.now()))
            try:
                impl.calc()
            except Exception as exc:
                self.end(False, reason=describe_exception(exc))
            if self.state is LifeCycle.RUNNING and self.activation == activation:
                n += 1
                self._timer = clock.call_at(t0 + n * period, tick)

        # Deadlines on a grid from the start: calc does not drift with its own duration.
        self._timer = clock.call_at(t0 + n * period, tick)

    def _cancel(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None

    # ------------------------------------------------------------ ending
    def end(self, ok: bool, *, value: object = None, reason: str = "") -> None:
        """``done``/``fail`` from the user's code: report it once, ignore it afterwards."""
        if self.state is not LifeCycle.RUNNING:
            return
        self.state = LifeCycle.ENDED
        self._cancel()
        if not ok or value is None:
            text = "null"
        else:
            text = json.dumps(value, default=repr, sort_keys=True)
        self.transport.event(self.parent, Report(self.path, self.activation, int(ok), text, reason))

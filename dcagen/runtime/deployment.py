"""What a run is made of (:class:`Deployment`, frozen) and the embedded run itself (:class:`Runtime`).

A :class:`Deployment` lists every instance with its host, every group type with its
term, every controller type with its ports, and every connection set with its
endpoints resolved to controller ports. Generated packages build one as a literal;
``dca run`` builds one from the elaborated model (:func:`dcagen.build.deployment_of`).

:class:`Runtime` makes the tree of the paper from it, in two phases:

1. *create and init*: every supervisor and every controller is created, every
   connection set is declared (inactive), every controller's declared parameters are
   resolved from the configuration repository (one missing or ill-typed parameter, and
   nothing starts: :class:`ConfigurationError` lists them all); the runtime sends ``Init`` to the root's
   supervisor, which passes it down; each controller runs its ``init()`` hook and
   confirms; each supervisor confirms when all its children have.
2. *run*: only when the whole tree has confirmed does the runtime record
   ``start(root)`` and send the root's supervisor ``Start``.

The runtime is the root's parent: the root's end is reported to it. The description
itself lives in :mod:`dcagen.runtime.description`.
"""

from __future__ import annotations

import enum
import json
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace

from dcagen.config.params import ConfigSource, ControllerConfig, ParameterProblem, declared, resolve
from dcagen.config.secrets import REDACTED, Secret
from dcagen.config.values import ConfigError
from dcagen.runtime.clock import Clock, SimClock
from dcagen.runtime.controller import (
    CalcRecord,
    Controller,
    ControllerProcess,
    describe_exception,
    user_location,
)
from dcagen.runtime.description import (
    ConfigurationError,
    Deployment,
    DeploymentError,
    InstanceDecl,
)
from dcagen.runtime.interp import ReactionLivelock
from dcagen.runtime.messages import Ended, Init, Ready, Reply, Report, Request, Start, Started, Stop
from dcagen.runtime.supervisor import Child, ChildKind, ConcurrentUse, Supervisor
from dcagen.runtime.term import CompiledTerm, compile_term
from dcagen.runtime.trace import EventKind, TraceEvent, TraceRecorder, TraceSink
from dcagen.runtime.transport import EmbeddedTransport, Transport

#: The transport address of the runtime itself (the root's parent).
RUNTIME_ADDRESS = ""


class ControllerError(DeploymentError):
    """A controller class raised when the runtime made an instance of it: the user's error,
    with the place in the user's file (:func:`~dcagen.runtime.controller.user_location`)."""

    def __init__(self, inst: InstanceDecl, factory: object, exc: Exception) -> None:
        cls = factory if isinstance(factory, type) else None
        name = getattr(factory, "__name__", type(factory).__name__)
        where = user_location(exc, cls)
        hint = ""
        if isinstance(exc, TypeError) and cls is not None:
            hint = (
                "; the runtime makes each controller with no arguments "
                "(the spec's arguments are in self.params)"
            )
        super().__init__(
            f"{where + ': ' if where else ''}error: {name}() raised {describe_exception(exc)} "
            f"while making {inst.path} ({inst.type_name}){hint}"
        )


# ---------------------------------------------------------------- the run
class RunStatus(enum.Enum):
    """How a run ended."""

    DONE = "done"  #: the root ended ✓
    FAILED = "fail"  #: the root ended ✗
    INIT_FAILED = "init-failed"  #: some ``init()`` raised: the run signal was never given
    HALTED = "halted"  #: :meth:`Runtime.halt` (e.g. the monitor saw an event the LTS does not allow)
    TIMEOUT = "timeout"  #: the clock reached ``until`` first
    STALLED = "stalled"  #: nothing left to happen, but the root has not ended


@dataclass(frozen=True)
class RunResult:
    status: RunStatus
    value: str = "null"
    reason: str = ""
    trace: tuple[TraceEvent, ...] = field(default=(), repr=False)

    @property
    def exit_code(self) -> int:
        """The exit code of ``dca run`` for this result (the values of ``dcacli``'s
        ``ExitCode``, which the runtime does not import): 0 done, 1 fail, 2 an ``init()``
        raised (the user's controller code), 5 did not end."""
        return {
            RunStatus.DONE: 0,
            RunStatus.FAILED: 1,
            RunStatus.INIT_FAILED: 2,
            RunStatus.TIMEOUT: 5,
            RunStatus.STALLED: 5,
            RunStatus.HALTED: 5,
        }[self.status]


ControllerFactory = Callable[[InstanceDecl], Controller]


class Runtime:
    """An embedded run of a :class:`Deployment` (see the module docs).

    ``controllers`` maps a controller type name to its class (called with no
    arguments) or to a factory ``f(instance) -> Controller``. ``sinks`` receive every
    trace event in order. ``on_calc`` observes every ``calc()`` call. ``config`` is the
    repository the controllers' ``PARAMETERS`` come from (``None``: their defaults only);
    ``config_for``, when given, the instance paths whose parameters this runtime resolves
    (a node of a distributed run resolves its own: the others run, and are checked, elsewhere).
    The text of every secret handed to a controller is replaced by ``***`` in every trace
    event before a sink sees it.
    """

    def __init__(
        self,
        deployment: Deployment,
        controllers: Mapping[str, type[Controller] | ControllerFactory],
        *,
        clock: Clock | None = None,
        transport: Transport | None = None,
        sinks: Sequence[TraceSink] = (),
        on_calc: Callable[[CalcRecord], None] | None = None,
        config: ConfigSource | None = None,
        config_for: Collection[str] | None = None,
    ) -> None:
        self.deployment = deployment
        self._config = config
        self._config_for = config_for
        self._secrets: set[str] = set()
        self.clock = (
            clock if clock is not None else (transport.clock if transport is not None else SimClock())
        )
        self.recorder = TraceRecorder()
        self._sinks: list[TraceSink] = [self.recorder, *sinks]
        if transport is None:
            transport = EmbeddedTransport(self.clock, self._emit)
        elif isinstance(transport, EmbeddedTransport):
            transport.set_sink(self._emit)
        self.transport = transport
        self.supervisors: dict[str, Supervisor] = {}
        self.controllers: dict[str, ControllerProcess] = {}
        self._result: RunResult | None = None
        self._halt_reason = ""
        self._initialised = False
        self._started = False
        self._build(controllers, on_calc)
        self.transport.bind(RUNTIME_ADDRESS, self)

    # ------------------------------------------------------------ build (phase one, creation)
    def _build(
        self,
        controllers: Mapping[str, type[Controller] | ControllerFactory],
        on_calc: Callable[[CalcRecord], None] | None,
    ) -> None:
        dep = self.deployment
        if dep.root not in dep.by_path:
            raise DeploymentError(f"the root {dep.root!r} is not among the deployment's instances")
        missing = sorted({i.type_name for i in dep.controllers() if i.type_name not in controllers})
        if missing:
            raise DeploymentError(
                "no implementation for controller type(s) "
                + ", ".join(missing)
                + ": give a class for each (a module attribute of that name, or an entry in CONTROLLERS)"
            )
        for cs in dep.connection_sets:
            self.transport.declare_connection_set(cs.set_id, cs.routes)
        sets_by_group: dict[str, dict[tuple[str, str], str]] = {}
        for cs in dep.connection_sets:
            local = cs.owner.rsplit(".", 1)[-1]
            sets_by_group.setdefault(cs.group, {})[(local, cs.label)] = cs.set_id
        compiled: dict[str, CompiledTerm | None] = {}
        problems: list[str] = []
        missing_params: list[ParameterProblem] = []
        for inst in dep.instances:
            parent = inst.parent if inst.parent is not None else RUNTIME_ADDRESS
            if inst.kind == "group":
                gt = dep.group_type[inst.type_name]
                if gt.name not in compiled:
                    compiled[gt.name] = compile_term(gt.term) if gt.term is not None else None
                kids = {
                    local: Child(
                        f"{inst.path}.{local}",
                        ChildKind.GROUP
                        if dep.by_path[f"{inst.path}.{local}"].kind == "group"
                        else ChildKind.CONTROLLER,
                    )
                    for local, _ in gt.children
                }
                sup = Supervisor(
                    inst.path,
                    parent,
                    compiled[gt.name],
                    kids,
                    sets_by_group.get(inst.path, {}),
                    self.transport,
                )
                self.supervisors[inst.path] = sup
                self.transport.bind(inst.path, sup)
            elif inst.kind == "controller":
                factory = controllers[inst.type_name]
                try:
                    impl = factory() if isinstance(factory, type) else factory(inst)
                except Exception as exc:  # the user's class: its error, located in its file
                    raise ControllerError(inst, factory, exc) from exc
                if not isinstance(impl, Controller):
                    raise DeploymentError(
                        f"the implementation of {inst.type_name} made a {type(impl).__name__}, no Controller"
                    )
                ct = dep.controller_type.get(inst.type_name)
                if ct is not None:
                    have_in = type(impl).declared_inputs()
                    have_out = type(impl).declared_outputs()
                    for p in ct.inputs:
                        if p not in have_in:
                            problems.append(
                                f"{type(impl).__name__} ({inst.type_name}) lacks input port {p!r}"
                            )
                    for p in ct.outputs:
                        if p not in have_out:
                            problems.append(
                                f"{type(impl).__name__} ({inst.type_name}) lacks output port {p!r}"
                            )
                params = ct.params if ct is not None else ()
                mine = self._config_for is None or inst.path in self._config_for
                try:
                    values: dict[str, object] = {}
                    found: list[ParameterProblem] = []
                    if mine:
                        values, found = resolve(
                            declared(type(impl)), self._config,
                            instance=inst.path, controller=inst.type_name, host=inst.host,
                        )  # fmt: skip
                except ConfigError as e:
                    raise DeploymentError(f"{type(impl).__name__} ({inst.type_name}): {e}") from None
                missing_params.extend(found)
                self._secrets.update(v.reveal() for v in values.values() if isinstance(v, Secret))
                proc = ControllerProcess(
                    inst.path, parent, impl, self.transport, args=inst.args, params=params, on_calc=on_calc,
                    config=ControllerConfig(inst.path, values),
                )  # fmt: skip
                self.controllers[inst.path] = proc
                self.transport.bind(inst.path, proc)
            else:
                raise DeploymentError(f"instance {inst.path!r} has unknown kind {inst.kind!r}")
        if problems:
            raise DeploymentError("; ".join(sorted(set(problems))) + " (declare them with Input()/Output())")
        if missing_params:
            raise ConfigurationError(missing_params)

    # ------------------------------------------------------------ the root's parent
    def handle(self, msg: Request) -> Reply:
        raise TypeError(f"the runtime takes no requests: {msg!r}")

    def on_report(self, msg: Report) -> None:
        if msg.source == self.deployment.root and self._result is None:
            self._result = RunResult(
                RunStatus.DONE if msg.ok else RunStatus.FAILED,
                msg.value,
                msg.reason,
                tuple(self.recorder.events),
            )

    def _emit(self, ev: TraceEvent) -> None:
        if self._secrets:
            ev = self._redacted(ev)
        for sink in self._sinks:
            sink(ev)

    @property
    def has_secrets(self) -> bool:
        """Whether a controller here was handed a secret (all are resolved when the runtime is
        built; without one, :meth:`redact` changes nothing and need not be called)."""
        return bool(self._secrets)

    def redact(self, text: str) -> str:
        """``text`` with every secret handed to a controller replaced by ``***`` (what
        :meth:`_emit` does to each trace event; a distributed node applies it to what it sends)."""
        for secret in self._secrets:
            # the plain text, and the text as a JSON string holds it (a done value)
            for form in {secret, json.dumps(secret)[1:-1]}:
                if form:
                    text = text.replace(form, REDACTED)
        return text

    def _redacted(self, ev: TraceEvent) -> TraceEvent:
        clean = self.redact
        return replace(ev, reason=clean(ev.reason), value=clean(ev.value), note=clean(ev.note))

    def add_sink(self, sink: TraceSink) -> None:
        self._sinks.append(sink)

    # ------------------------------------------------------------ life cycle
    def init(self) -> Ready:
        """Phase one: every controller's ``init()``, confirmed up the tree."""
        reply = self.transport.request(self.deployment.root, Init(self.deployment.root))
        assert isinstance(reply, Ready)
        self._initialised = bool(reply.ok)
        if not reply.ok:
            self._result = RunResult(RunStatus.INIT_FAILED, reason=reply.reason)
        return reply

    def start(self) -> None:
        """Phase two: the run signal (after :meth:`init` confirmed the whole tree)."""
        if not self._initialised:
            raise RuntimeError("start() before the whole tree confirmed init()")
        if self._started:
            raise RuntimeError("the run has started already")
        self._started = True
        root = self.deployment.root
        if isinstance(self.transport, EmbeddedTransport):
            self.transport.adopt_thread()
        self.transport.trace(EventKind.START, root)
        reply = self.transport.request(root, Start(root, 1))
        while isinstance(reply, Started) and reply.pending:
            # The root's term has work left behind its first walk: walk it again (§4.2).
            reply = self.transport.request(root, Start(root, 1, visit=1))
        if isinstance(reply, Ended):
            self._result = RunResult(
                RunStatus.DONE if reply.ok else RunStatus.FAILED,
                reply.value,
                reply.reason,
                tuple(self.recorder.events),
            )

    def halt(self, reason: str) -> None:
        """End the run after the current reaction (e.g. from a sink); :meth:`run` then stops the tree."""
        if not self._halt_reason:
            self._halt_reason = reason or "halted"
        self.clock.halt()

    @property
    def ended(self) -> bool:
        return self._result is not None or bool(self._halt_reason)

    def run(self, until: float | None = None, *, shutdown: bool = True) -> RunResult:
        """Init, start, and run the clock until the root ends, ``until``, a halt, or a stall.

        When the root has not ended, everything still running is stopped (post-order) unless
        ``shutdown=False`` (then call :meth:`shutdown` yourself)."""
        if not self._initialised and self._result is None:
            self.init()
        if self._result is not None and not self._started:
            return self._result
        try:
            if not self._started:
                self.start()
            self.clock.run(until=until, stop=lambda: self.ended)
        except ConcurrentUse as e:
            # A group asked to start while it runs (a broken transport or parent; a term's
            # concurrent use binds instead, see ConcurrentUse): end the run cleanly.
            self._halt_reason = f"concurrent use: {e}"
        except ReactionLivelock as e:
            # `P :; Q` whose operands both end at once reacts for ever (the LTS shows a
            # divergent chain); the run ends here instead of hanging.
            self._halt_reason = f"livelock: {e}"
        if self._result is not None:
            return self._result
        status = RunStatus.HALTED if self._halt_reason else RunStatus.STALLED
        if not self._halt_reason and until is not None and self.clock.pending > 0:
            status = RunStatus.TIMEOUT
        reason = self._halt_reason or (
            "time limit reached" if status is RunStatus.TIMEOUT else "nothing left to happen"
        )
        if shutdown:
            self.shutdown()
        return RunResult(status, reason=reason, trace=tuple(self.recorder.events))

    def shutdown(self) -> None:
        """Stop everything still running (post-order), as an abort of the root would."""
        root = self.deployment.root
        sup = self.supervisors.get(root)
        if sup is not None and sup.state.value == "running":
            self.transport.request(root, Stop(root))
            self.transport.trace(EventKind.STOP, root)
        # Anything a broken reaction left running (after a ConcurrentUse) is stopped too.
        for proc in self.controllers.values():
            if proc.running:
                self.transport.request(proc.path, Stop(proc.path))

    def running(self) -> frozenset[str]:
        """Paths of every running instance (controllers and groups, the root included)."""
        out: set[str] = set()
        for path, sup in self.supervisors.items():
            if sup.state.value == "running":
                out.add(path)
                out.update(sup.running_children())
        return frozenset(out)

"""The embedded runtime: what generated supervisor packages import, and nothing else.

It imports nothing from ``semantics`` or ``dcaverify`` (a test walks the imports).

* terms: :class:`Leaf`, :class:`Node`, :class:`Op` (static structure), :func:`compile_term`
* the supervisor tree: :class:`Supervisor`, :class:`Runtime` over a :class:`Deployment`
* controllers: :class:`Controller` with :class:`Input` / :class:`Output` ports and the
  :class:`Parameter` s they read from the configuration repository (:mod:`dcagen.config`)
* time: :class:`SimClock` (deterministic) and :class:`WallClock`
* transport: :class:`Transport` (interface) and :class:`EmbeddedTransport` (default)
* trace: :class:`TraceEvent`, :class:`TraceRecorder`, :class:`JsonlWriter`
"""

from dcagen.config import Parameter, Secret
from dcagen.runtime.clock import Clock, SimClock, TimerHandle, WallClock
from dcagen.runtime.controller import CalcRecord, Controller, Input, LifeCycle, Output, describe_exception
from dcagen.runtime.deployment import RunResult, RunStatus, Runtime
from dcagen.runtime.description import (
    ConfigurationError,
    ConnectionSetDecl,
    ControllerTypeDecl,
    Deployment,
    DeploymentError,
    GroupTypeDecl,
    InstanceDecl,
)
from dcagen.runtime.interp import Interpreter, Outcome, ReactionLivelock, Status, TermState
from dcagen.runtime.supervisor import ConcurrentUse, Supervisor
from dcagen.runtime.term import CompiledTerm, Leaf, Node, Op, Term, compile_term, flatten, term_text
from dcagen.runtime.trace import EventKind, JsonlWriter, TraceEvent, TraceRecorder, format_event, read_jsonl
from dcagen.runtime.transport import EmbeddedTransport, Transport

__all__ = [
    "CalcRecord",
    "Clock",
    "CompiledTerm",
    "ConcurrentUse",
    "ConfigurationError",
    "ConnectionSetDecl",
    "Controller",
    "ControllerTypeDecl",
    "Deployment",
    "DeploymentError",
    "EmbeddedTransport",
    "EventKind",
    "GroupTypeDecl",
    "Input",
    "InstanceDecl",
    "Interpreter",
    "JsonlWriter",
    "Leaf",
    "LifeCycle",
    "Node",
    "Op",
    "Outcome",
    "Output",
    "Parameter",
    "ReactionLivelock",
    "RunResult",
    "RunStatus",
    "Runtime",
    "Secret",
    "SimClock",
    "Status",
    "Supervisor",
    "Term",
    "TermState",
    "TimerHandle",
    "TraceEvent",
    "TraceRecorder",
    "Transport",
    "WallClock",
    "compile_term",
    "describe_exception",
    "flatten",
    "format_event",
    "read_jsonl",
    "term_text",
]

"""The door task's controllers for a distributed run, physics on one host.

``dca run examples/door/door_opening_runnable.dca --controllers examples.door.distributed
--deploy deploy.toml``, with :mod:`examples.door.world_service` running on the physics
host and ``DCA_DOOR_DEPLOY`` naming the deployment file in the executers' environment.

Every class here is the example's own controller (:mod:`examples.door.controllers`,
the same control code) built on a :class:`RemoteWorld` instead of the in-process
MuJoCo :class:`~examples.door.world.World`: sensors come from the world service's
state stream, actuator commands and camera frames go to it over Zenoh. No controller
touches a MuJoCo object, on any host. The kinematic model (pinocchio, no physics) is
each process's own, as a driver's calibration would be.

Data between controllers still flows only through the DCA connections (over Zenoh in
a distributed run): port values are JSON on the wire, so the ports here encode a
:class:`~examples.door.controllers.VelocityCommand` as ``{"twist", "posture"}`` and
decode arrays back into numpy.

A node process builds every instance of the spec but runs only its own: the world
connection is opened in the first ``init()`` (phase one, before the run signal), once
per process (:func:`remote_world`).
"""

from __future__ import annotations

import json
import os
import threading
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin
import zenoh

from dcagen.dist.deploy import load_deploy
from dcagen.dist.node import open_checked
from dcagen.runtime import Controller, Input, Output
from dcagen.runtime.controller import InputPort, OutputPort
from examples.door import controllers as door
from examples.door.controllers import TUNING, VelocityCommand
from examples.door.world_service import world_prefix
from models.kinematics import Kinematics

FloatArray = npt.NDArray[np.float64]

#: The environment variable that names the deployment file (the world service's system
#: and each host's router).
DEPLOY_ENV = "DCA_DOOR_DEPLOY"
#: The fastest a distributed controller runs (s): 50 Hz. The example's 500 Hz loop is
#: meant for one process; across hosts every period costs messages on every hop, and the
#: door opens as well at 50 Hz (the compliant law integrates over the time that passed).
MIN_PERIOD = 0.02


class WorldUnavailable(RuntimeError):
    """The world service cannot be reached (the message says what to start)."""


class RemoteWorld:
    """The device-layer calls of :class:`~examples.door.world.World` that the controllers
    use, answered by the world service over Zenoh (see :mod:`examples.door.world_service`).

    Sensor reads return the latest state the service published; commands are puts;
    ``render`` is a query. ``tool_pose`` / ``kin`` use the local kinematic model."""

    def __init__(self, session: zenoh.Session, system: str, host: str, *, timeout: float = 10.0) -> None:
        self.session = session
        self.host = host
        self.prefix = world_prefix(system)
        self._lock = threading.Lock()
        self._state: dict[str, Any] | None = None
        self._got = threading.Event()
        self._sub = session.declare_subscriber(f"{self.prefix}/state", self._on_state)
        # The sending host is in the key: the access control lets only this host put there.
        self._cmd = session.declare_publisher(f"{self.prefix}/cmd/{host}")
        if not self._got.wait(timeout):
            raise WorldUnavailable(
                f"no state from the world service at {self.prefix}/state within {timeout:g} s: "
                f"start `python -m examples.door.world_service --deploy ... --host <physics host>`"
            )
        info = self._query("info", b"")
        meta = json.loads(info)
        self.render_size = (int(meta["render_size"][0]), int(meta["render_size"][1]))
        self._k = {c: np.asarray(m, dtype=float) for c, m in meta["camera_matrix"].items()}
        self.kin = Kinematics()
        self.renders = 0

    def _on_state(self, sample: zenoh.Sample) -> None:
        try:
            st = json.loads(sample.payload.to_bytes())
        except ValueError:
            return
        with self._lock:
            self._state = st
        self._got.set()

    def _query(self, what: str, payload: bytes, timeout: float = 5.0) -> bytes:
        for r in self.session.get(f"{self.prefix}/{what}", payload=payload, timeout=timeout):
            if r.ok is not None:
                return bytes(r.ok.payload.to_bytes())
            why = r.err.payload.to_bytes().decode() if r.err is not None else "no reason given"
            raise WorldUnavailable(f"world service refused {what}: {why}")
        raise WorldUnavailable(f"world service: no answer to {what} within {timeout:g} s")

    def _get(self, name: str) -> Any:
        with self._lock:
            assert self._state is not None  # set before __init__ returns
            return self._state[name]

    # ------------------------------------------------------------ sensors
    def sim_time(self) -> float:
        return float(self._get("t"))

    def arm_joints(self) -> FloatArray:
        return np.asarray(self._get("arm"), dtype=float)

    def base_pose(self) -> FloatArray:
        return np.asarray(self._get("base"), dtype=float)

    def q(self) -> FloatArray:
        with self._lock:
            assert self._state is not None
            return np.asarray(self._state["base"] + self._state["arm"], dtype=float)

    def tool_pose(self, frame: str = "tcp") -> pin.SE3:
        return self.kin.fk(self.q(), frame)

    def wrench(self) -> FloatArray:
        return np.asarray(self._get("wrench"), dtype=float)

    def laser(self) -> FloatArray:
        return np.asarray(self._get("laser"), dtype=float)

    def finger_opening(self) -> float:
        return float(self._get("finger"))

    def render(self, camera: str = "wrist_cam") -> npt.NDArray[np.uint8]:
        data = self._query("render", f"{camera}@{self.host}".encode())
        w, h = self.render_size
        self.renders += 1
        return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3)

    def camera_matrix(self, camera: str = "wrist_cam") -> FloatArray:
        return self._k[camera].copy()

    # ------------------------------------------------------------ actuators
    def _put(self, kind: str, value: object) -> None:
        self._cmd.put(json.dumps({kind: value}).encode())

    def command_base(self, v_world: FloatArray) -> None:
        self._put("base", np.asarray(v_world, dtype=float).tolist())

    def command_arm(self, qd: FloatArray) -> None:
        self._put("arm", np.asarray(qd, dtype=float).tolist())

    def command_gripper(self, opening: float) -> None:
        self._put("gripper", float(opening))

    def close(self) -> None:
        self._sub.undeclare()
        self._cmd.undeclare()


_world: RemoteWorld | None = None
_world_lock = threading.Lock()


def remote_world(spec_host: str) -> RemoteWorld:
    """This process's connection to the world service (opened on first use, through the
    router of the deployment host that ``spec_host`` maps to)."""
    global _world
    with _world_lock:
        if _world is None:
            path = os.environ.get(DEPLOY_ENV, "")
            if not path:
                raise WorldUnavailable(
                    f"{DEPLOY_ENV} is not set: set it to the deployment file in the executers' environment"
                )
            # The node this runs in already refused a plaintext deployment unless it was
            # started with --insecure; the world connection takes the links the file names
            # (TLS when it has [tls]).
            cfg = load_deploy(path, insecure=True)
            host = cfg.host_of(spec_host)
            session = open_checked(cfg.client_config(host), f"door controllers on {host}")
            _world = RemoteWorld(session, cfg.system, host)
        return _world


# ====================================================================== ports on the wire
def encode(value: object) -> object:
    """A port value as JSON-able data (a VelocityCommand as ``{"twist", "posture"}``)."""
    if isinstance(value, VelocityCommand):
        return {"twist": np.asarray(value.twist).tolist(), "posture": np.asarray(value.posture).tolist()}
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def decode(value: Any) -> Any:
    """The inverse of :func:`encode` (lists come back as float arrays)."""
    if isinstance(value, dict) and set(value) == {"twist", "posture"}:
        twist, posture = value["twist"], value["posture"]
        return VelocityCommand(np.asarray(twist, dtype=float), np.asarray(posture, dtype=float))
    if isinstance(value, list):
        return np.asarray(value, dtype=float)
    return value


class _DecodingInput:
    def __init__(self, port: InputPort) -> None:
        self._port = port

    def read(self, default: Any = None) -> Any:
        v = self._port.read(None)
        return default if v is None else decode(v)

    @property
    def fed(self) -> bool:
        return self._port.fed


class _EncodingOutput:
    def __init__(self, port: OutputPort) -> None:
        self._port = port

    def write(self, value: object) -> None:
        self._port.write(encode(value))


class WireInput(Input):
    """An input port whose reads decode :func:`encode`'s wire form."""

    def __get__(self, obj: Any, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        return _DecodingInput(obj.input(self.name))


class WireOutput(Output):
    """An output port whose writes are encoded with :func:`encode`."""

    def __get__(self, obj: Any, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        return _EncodingOutput(obj.output(self.name))


class _LazyWorld:
    """Stands for the world until the controller first uses it (then: :func:`remote_world`)."""

    def __init__(self, owner: Controller) -> None:
        self._owner = owner

    def __getattr__(self, name: str) -> Any:
        host = self._owner.params.get("host", "").strip('"')
        return getattr(remote_world(host), name)


def _distributed(cls: type[door.WorldController]) -> type[Controller]:
    """``cls`` on a :class:`RemoteWorld`, with wire-encoding ports and at most 50 Hz."""
    doc = f"{cls.__name__} of the example, on the remote world. {cls.__doc__ or ''}"
    ns: dict[str, Any] = {"__doc__": doc}
    for name, pull in cls.declared_inputs().items():
        ns[name] = WireInput(pull=pull)
    for name in cls.declared_outputs():
        ns[name] = WireOutput()
    if cls.period is not None:
        ns["period"] = max(cls.period, MIN_PERIOD)

    def __init__(self: door.WorldController) -> None:
        cls.__init__(self, _LazyWorld(self), TUNING)  # type: ignore[arg-type]

    def init(self: door.WorldController) -> None:
        # Connect to the hardware in phase one, before the run signal, not mid-run.
        self.world = remote_world(self.params.get("host", "").strip('"'))  # type: ignore[assignment]
        cls.init(self)

    ns["__init__"] = __init__
    ns["init"] = init
    if issubclass(cls, door.CompliantCtrl):
        ns["run"] = _compliant_run
        ns["calc"] = _compliant_calc
    return type(cls.__name__, (cls,), ns)


def _compliant_run(self: door.CompliantCtrl) -> None:
    door.CompliantCtrl.run(self)
    self.last_t = self.now()  # type: ignore[attr-defined]


def _compliant_calc(self: door.CompliantCtrl) -> None:
    # The example's law integrates one 500 Hz step per call; here it integrates over the
    # time that passed since the last call (the controller's period, in simulated time
    # under lock-step), or the yielding would be ten times too slow at 50 Hz.
    w = self.Wrench.read()
    now = self.now()
    dt, self.last_t = now - self.last_t, now  # type: ignore[attr-defined]
    if w is None or dt <= 0:
        return
    self.Vel.write(VelocityCommand(self.adm.step(np.asarray(w), dt)))


CONTROLLERS: dict[str, type[Controller]] = {c.__name__: _distributed(c) for c in door.ALL_TYPES}
"""Spec type name -> controller class (what ``--controllers examples.door.distributed`` loads)."""

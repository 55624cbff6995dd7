"""Controllers of the configuration tests: they read their parameters through ``self.config``."""

from __future__ import annotations

from dcagen.runtime import Controller, Parameter, Secret

#: Every ``init()`` that ran, in order (the tests check that none ran when a parameter is missing).
INITIALISED: list[str] = []


class Pusher(Controller):
    """Pushes the door up to its force limit, authenticating with the door's token."""

    PARAMETERS = (
        Parameter("door.force_limit", float, unit="N", default=60.0, doc="the most force on the handle"),
        Parameter("door.api_token", Secret, doc="what the door's controller box asks for"),
    )
    period = 0.01

    def init(self) -> None:
        INITIALISED.append(self.path)
        self.limit = self.config["door.force_limit"]
        self.token = self.config["door.api_token"]

    def calc(self) -> None:
        # A careless controller: it hands the token on in its value. The runtime redacts it.
        self.done({"limit": self.limit, "auth": f"token={self.token.reveal()}", "shown": str(self.token)})


class Watcher(Controller):
    """Checks the exposure of its robot's camera (``robot2.camera.exposure`` overrides)."""

    PARAMETERS = (
        Parameter("camera.exposure", float, unit="s"),
        Parameter("camera.modes", list, default=["auto"]),
    )

    def init(self) -> None:
        INITIALISED.append(self.path)

    def run(self) -> None:
        self.done({"exposure": self.config["camera.exposure"], "modes": self.config["camera.modes"]})

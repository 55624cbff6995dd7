"""Controllers read the repository through the runtime; what is missing stops the start-up."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from dcacli.main import dca_main
from dcagen.config import ConfigError, ConfigStore, Parameter, Secret, SecretBox, ValueType, create_key_file
from dcagen.runtime import (
    ConfigurationError,
    ControllerTypeDecl,
    Deployment,
    GroupTypeDecl,
    InstanceDecl,
    Leaf,
    Node,
    Op,
    RunStatus,
    Runtime,
)
from dcagen.runtime.description import parameter_problems

HERE = Path(__file__).resolve().parent
SPEC, CONTROLLERS = str(HERE / "door.dca"), str(HERE / "config_controllers.py")
sys.path.insert(0, str(HERE))
import config_controllers as cc  # noqa: E402


def door_deployment() -> Deployment:
    return Deployment(
        root="main",
        instances=(
            InstanceDecl("main", "Main", "group", "robot1"),
            InstanceDecl("main.push", "Pusher", "controller", "robot1", ("robot1",), parent="main"),
            InstanceDecl("main.watch", "Watcher", "controller", "robot2", ("robot2",), parent="main"),
        ),
        group_types=(
            GroupTypeDecl(
                "Main",
                (),
                (("push", "Pusher"), ("watch", "Watcher")),
                Node(Op.SEQ, (Leaf("push"), Leaf("watch"))),
            ),
        ),
        controller_types=(ControllerTypeDecl("Pusher", ("host",)), ControllerTypeDecl("Watcher", ("host",))),
    )


@pytest.fixture
def store(tmp_path: Path) -> ConfigStore:
    key = create_key_file(tmp_path / "k")
    return ConfigStore.open(tmp_path / "c.sqlite", create=True, secrets=SecretBox(key))


CLASSES = {"Pusher": cc.Pusher, "Watcher": cc.Watcher}


def test_declared_parameters_are_resolved_before_init(store: ConfigStore) -> None:
    store.set("door.api_token", "tok", vtype=ValueType.SECRET)
    store.set("camera.exposure", 0.01)
    store.set("robot2.camera.exposure", 0.02)  # robot2's own value wins there
    rt = Runtime(door_deployment(), CLASSES, config=store)
    push, watch = rt.controllers["main.push"].impl, rt.controllers["main.watch"].impl
    assert push.config["door.force_limit"] == 60.0  # the default
    assert push.config["door.api_token"] == Secret("tok")
    assert dict(watch.config) == {"camera.exposure": 0.02, "camera.modes": ["auto"]}
    with pytest.raises(KeyError, match=r"reads 'door.speed', which its class does not declare"):
        push.config["door.speed"]


def test_missing_and_ill_typed_parameters_stop_the_start_up_before_any_init(store: ConfigStore) -> None:
    store.set("camera.exposure", "bright")
    cc.INITIALISED.clear()
    with pytest.raises(ConfigurationError) as err:
        Runtime(door_deployment(), CLASSES, config=store)
    text = str(err.value)
    assert "2 controller parameter(s) cannot be provided, nothing was started" in text
    assert "main.push (Pusher) needs door.api_token: secret: nothing provides it (no default)" in text
    assert "main.watch (Watcher) needs camera.exposure: float [s]: camera.exposure holds a str" in text
    assert cc.INITIALISED == []
    assert [str(p) for p in parameter_problems(door_deployment(), CLASSES, store)] == [
        str(p) for p in err.value.problems
    ]


def test_without_a_repository_only_defaults_count(store: ConfigStore) -> None:
    problems = parameter_problems(door_deployment(), CLASSES, None)
    assert sorted(p.parameter.key for p in problems) == ["camera.exposure", "door.api_token"]


def test_a_parameter_declaration_is_checked_when_the_class_is_written() -> None:
    with pytest.raises(ConfigError, match=r"wrong type for door.force_limit: it is a float"):
        Parameter("door.force_limit", float, default="sixty")
    with pytest.raises(ConfigError, match=r"a secret has no default"):
        Parameter("door.api_token", Secret, default="x")
    with pytest.raises(ConfigError, match=r"is not a valid key"):
        Parameter("door force", float)
    with pytest.raises(ConfigError, match=r"must be int, float, bool, str, list, dict or Secret"):
        Parameter("door.force_limit", complex)
    assert Parameter("door.retries", int, default=3).describe() == "door.retries: int = 3"


def test_a_run_ends_as_it_should_with_its_parameters(store: ConfigStore) -> None:
    store.set("door.api_token", "tok", vtype=ValueType.SECRET)
    store.set("door.force_limit", 42.0)
    store.set("camera.exposure", 0.01)
    res = Runtime(door_deployment(), CLASSES, config=store).run(until=5)
    assert res.status is RunStatus.DONE
    done = [e for e in res.trace if e.label == "done(main.push)"]
    assert '"limit": 42.0' in done[0].value and "tok" not in done[0].value


def test_dca_run_refuses_to_start_and_dca_config_check_reports(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    db = str(tmp_path / "dca-config.sqlite")
    assert dca_main(["config", "set", "camera.exposure", "0.01", "--db", db]) == 0
    capsys.readouterr()
    cc.INITIALISED.clear()
    assert dca_main(["run", SPEC, "--controllers", CONTROLLERS, "--config-db", db, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "main.push (Pusher) needs door.api_token: secret: nothing provides it" in err
    assert "start(" not in err and cc.INITIALISED == []
    assert dca_main(["config", "check", SPEC, "--controllers", CONTROLLERS, "--db", db]) == 1
    report = capsys.readouterr().err
    assert "needs door.api_token" in report and "1 parameter(s) nothing provides" in report
    assert dca_main(["run", SPEC, "--controllers", CONTROLLERS, "--config-db", str(tmp_path / "no.db")]) == 2
    assert "no configuration database there" in capsys.readouterr().err

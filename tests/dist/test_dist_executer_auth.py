"""The executer protocol without a network: signatures over everything, replay across
restarts, authenticated replies, strict parsing (fuzzed), key files, the host's allow-lists."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import pytest
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dcagen.dist.auth import (
    AuthError,
    KeyFileError,
    Verifier,
    load_private_key,
    sign_notice,
    sign_reply,
    sign_request,
    verify_notice,
    verify_reply,
    write_keypair,
)
from dcagen.dist.policy import BASE_ENV, ExecPolicy, PolicyError, RequestRefused, load_policy
from tests.dist.dist_helpers import CHAIN, HERE

KEY = Ed25519PrivateKey.generate()
PUB = KEY.public_key()
T0 = 1_000_000.0


class FakeTime:
    def __init__(self, t: float) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def verifier(tmp: Path | None = None, host: str = "hostB", t: float = T0) -> Verifier:
    return Verifier(PUB, host, "sys", window=30, clock=FakeTime(t), state_dir=tmp)


def req(op: str = "ping", body: dict[str, Any] | None = None, **kw: Any) -> bytes:
    kw.setdefault("to", "hostB")
    kw.setdefault("system", "sys")
    kw.setdefault("ts", T0)
    return sign_request(KEY, op, {} if body is None else body, **kw)


def fields(data: bytes) -> dict[str, Any]:
    out: dict[str, Any] = json.loads(data)
    return out


def resign(obj: dict[str, Any]) -> bytes:
    """``obj`` signed as a request would be (to send a well-signed but bad field)."""
    from dcagen.dist.auth import canonical

    body = {k: v for k, v in obj.items() if k != "sig"}
    return json.dumps({**body, "sig": KEY.sign(canonical(body)).hex()}).encode()


# ---------------------------------------------------------------------- what the signature covers
def test_a_signed_request_verifies_once() -> None:
    v = verifier()
    r = v.verify(req("start", {"run": "r1"}))
    assert (r.op, r.body) == ("start", {"run": "r1"})
    with pytest.raises(AuthError, match="replayed"):
        v.verify(req("start", {"run": "r1"}, nonce=r.nonce))


@pytest.mark.parametrize(
    ("field", "value"),
    [("op", "start"), ("to", "hostC"), ("system", "other"), ("ts", T0 + 1), ("nonce", "ab" * 16),
     ("body", {"run": "r2", "grace": 1.0}), ("v", 3)],
)  # fmt: skip
def test_changing_any_signed_field_is_forged(field: str, value: object) -> None:
    obj = fields(req("stop_run", {"run": "r1", "grace": 1.0}))
    obj[field] = value
    with pytest.raises(AuthError, match=r"forged|malformed"):
        verifier().verify(json.dumps(obj).encode())


def test_each_argument_is_covered() -> None:
    obj = fields(req("start", {"run": "r1", "instances": ["main.a"], "epoch": 1.0}))
    for k, v in (("instances", ["main.b"]), ("epoch", 2.0), ("extra", "x")):
        bad = json.loads(json.dumps(obj))
        bad["body"][k] = v
        with pytest.raises(AuthError, match="forged"):
            verifier().verify(json.dumps(bad).encode())


def test_a_request_signed_for_one_host_is_refused_by_every_other() -> None:
    with pytest.raises(AuthError, match="misdirected"):
        verifier(host="hostC").verify(req(to="hostB"))
    with pytest.raises(AuthError, match="misdirected"):
        Verifier(PUB, "hostB", "other", clock=FakeTime(T0)).verify(req())


def test_a_replay_is_refused_after_a_restart_and_old_nonces_expire(tmp_path: Path) -> None:
    r = req()
    verifier(tmp_path).verify(r)
    with pytest.raises(AuthError, match="replayed"):
        verifier(tmp_path).verify(r)  # a new Verifier: the executer restarted
    assert os.stat(tmp_path / "nonces.jsonl").st_mode & 0o077 == 0
    # once a request is too old to be fresh its nonce is forgotten (the file stays small)
    later = verifier(tmp_path, t=T0 + 3600)
    assert len((tmp_path / "nonces.jsonl").read_text().splitlines()) == 0
    with pytest.raises(AuthError, match="stale"):
        later.verify(r)


def test_a_signature_by_another_key_is_forged() -> None:
    other = sign_request(Ed25519PrivateKey.generate(), "ping", {}, to="hostB", system="sys", ts=T0)
    with pytest.raises(AuthError, match="forged"):
        verifier().verify(other)


def test_an_executer_without_the_requester_key_accepts_nothing() -> None:
    with pytest.raises(AuthError, match="no requester key"):
        Verifier(None, "hostB", "sys").verify(req())


# ---------------------------------------------------------------------- malformed fields
@pytest.mark.parametrize(
    ("mutate", "why"),
    [
        (lambda o: o.update(sig="é" * 128), "malformed"),  # non-ASCII: was a TypeError
        (lambda o: o.update(sig="0" * 127), "malformed"),
        (lambda o: o.update(sig=12), "malformed"),
        (lambda o: o.update(ts=True), "malformed"),
        (lambda o: o.update(ts="1000"), "malformed"),
        (lambda o: o.update(nonce="zz" * 16), "malformed"),
        (lambda o: o.update(nonce=["a"]), "malformed"),
        (lambda o: o.update(op="Start; rm"), "malformed"),
        (lambda o: o.update(body=[1]), "malformed"),
        (lambda o: o.update(to=None), "malformed"),
        (lambda o: o.pop("to"), "unauthenticated"),
        (lambda o: o.update(extra=1), "unauthenticated"),
    ],
)
def test_malformed_fields_are_refused_never_raised(mutate: Any, why: str) -> None:
    obj = fields(req())
    mutate(obj)
    with pytest.raises(AuthError, match=why):
        verifier().verify(json.dumps(obj).encode())


@pytest.mark.parametrize("ts", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_a_timestamp_that_is_no_finite_number_is_refused(ts: str) -> None:
    # NaN compared with anything is False: `abs(now - NaN) > window` let it pass as fresh
    data = req().decode().replace(f'"ts": {T0}', f'"ts": {ts}').encode()
    assert ts.encode() in data
    with pytest.raises(AuthError, match="malformed"):
        verifier().verify(data)
    # signed with such a value (nothing can sign NaN in canonical JSON), still refused
    with pytest.raises(ValueError):
        sign_request(KEY, "ping", {}, to="hostB", system="sys", ts=math.nan)


def test_duplicate_keys_deep_nesting_and_huge_requests_are_refused() -> None:
    with pytest.raises(AuthError, match="malformed"):
        verifier().verify(b'{"v": 2, "v": 2}')
    with pytest.raises(AuthError, match="malformed"):
        verifier().verify(b"[" * 100_000 + b"]" * 100_000)
    with pytest.raises(AuthError, match="malformed"):
        verifier().verify(b" " * (70 * 1024))
    with pytest.raises(AuthError, match="malformed"):
        verifier().verify(b"\xff\xfe")


JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True) | st.text(max_size=20),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4),
    max_leaves=12,
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=300))
def test_fuzz_bytes_only_ever_raise_auth_error(data: bytes) -> None:
    with pytest.raises(AuthError):
        verifier().verify(data)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(["v", "op", "body", "to", "system", "ts", "nonce", "sig"]), JSON)
def test_fuzz_any_field_replaced_is_refused(field: str, value: object) -> None:
    """A valid request with one field replaced by any JSON value: refused (never accepted
    unless the value is the same, never an exception other than AuthError)."""
    good = req("stop_run", {"run": "r1", "grace": 1.0}, nonce="ab" * 16)
    obj = fields(good)
    if obj[field] == value:
        return
    obj[field] = value
    try:
        data = json.dumps(obj).encode()
    except ValueError:
        return
    with pytest.raises(AuthError):
        verifier().verify(data)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(["v", "op", "body", "to", "system", "ts", "nonce"]), JSON)
def test_fuzz_well_signed_bad_fields_never_crash(field: str, value: object) -> None:
    """Even correctly signed (a requester's bug), a bad field is refused with AuthError or
    accepted as exactly what was signed."""
    obj = fields(req())
    obj[field] = value
    try:
        data = resign(obj)
    except ValueError:
        return  # not representable in canonical JSON (NaN): nothing can sign it
    try:
        r = verifier().verify(data)
    except AuthError:
        return
    assert field in ("body", "nonce", "ts") and (r.op, r.body) == (obj["op"], obj["body"])


# ---------------------------------------------------------------------- replies
def test_replies_are_authenticated_and_bound_to_their_request() -> None:
    ex = Ed25519PrivateKey.generate()
    rep = sign_reply(ex, "hostB", "sys", "ab" * 16, answer={"ok": True})
    assert verify_reply(ex.public_key(), rep, host="hostB", system="sys", nonce="ab" * 16)["answer"] == {
        "ok": True
    }
    fake = sign_reply(Ed25519PrivateKey.generate(), "hostB", "sys", "ab" * 16, answer={"ok": True})
    for bad, kw in [
        (fake, {}),  # a fake queryable's reply
        (rep, {"nonce": "cd" * 16}),  # a recorded reply to another request
        (rep, {"host": "hostC"}),
        (json.dumps({"ok": True}).encode(), {}),  # unsigned
        (b"\x00garbage", {}),
    ]:
        args: dict[str, Any] = {"host": "hostB", "system": "sys", "nonce": "ab" * 16, **kw}
        with pytest.raises(AuthError):
            verify_reply(ex.public_key(), bad, **args)
    refusal = sign_reply(ex, "hostB", "sys", "ab" * 16, reason="refused: stale")
    got = verify_reply(ex.public_key(), refusal, host="hostB", system="sys", nonce="ab" * 16)
    assert got["ok"] is False and got["reason"] == "refused: stale"
    notice = sign_notice(ex, "hostB", "sys", {"node": "n", "code": 0})
    assert verify_notice(ex.public_key(), notice, host="hostB", system="sys") == {"node": "n", "code": 0}
    with pytest.raises(AuthError):
        verify_notice(ex.public_key(), notice, host="hostC", system="sys")


# ---------------------------------------------------------------------- key files
def test_private_keys_are_0600_and_loose_ones_are_refused(tmp_path: Path) -> None:
    pub = write_keypair(tmp_path / "k.key")
    assert pub.name == "k.pub" and os.stat(tmp_path / "k.key").st_mode & 0o777 == 0o600
    load_private_key(tmp_path / "k.key")
    (tmp_path / "k.key").chmod(0o644)
    with pytest.raises(KeyFileError, match="chmod 600"):
        load_private_key(tmp_path / "k.key")
    with pytest.raises(FileExistsError):
        write_keypair(tmp_path / "k.key")  # never overwritten
    with pytest.raises(KeyFileError, match="no such file"):
        load_private_key(tmp_path / "none.key")


# ---------------------------------------------------------------------- what an executer runs
def test_only_specs_inside_the_allowed_directories_run(tmp_path: Path) -> None:
    pol = ExecPolicy(specs=(HERE,), controllers=(HERE,))
    assert pol.spec(CHAIN) == os.path.realpath(CHAIN)
    assert pol.spec("chain.dca") == os.path.realpath(CHAIN)  # a name relative to an allowed directory
    outside = tmp_path / "evil.dca"
    outside.write_text("process main() {}")
    (tmp_path / "link.dca").symlink_to(outside)
    for bad in (str(outside), f"{HERE}/../../{outside}", "../" * 8 + str(outside)[1:], "/etc/passwd",
                str(HERE / "dist_helpers.py"), "", 5, None):  # fmt: skip
        with pytest.raises(RequestRefused, match="spec"):
            pol.spec(bad)
    escape = HERE / f"escape-{os.getpid()}.dca"
    escape.symlink_to(outside)
    try:
        with pytest.raises(RequestRefused):
            pol.spec(str(escape))  # a link out of the allowed directory
    finally:
        escape.unlink()
    with pytest.raises(RequestRefused, match="allows no spec"):
        ExecPolicy().spec(CHAIN)


def test_controllers_are_a_module_name_found_in_an_allowed_directory(tmp_path: Path) -> None:
    pol = ExecPolicy(specs=(HERE,), controllers=(HERE,))
    assert pol.controllers_module("dist_controllers") == ("dist_controllers", HERE)
    (tmp_path / "evil.py").write_text("import os\n")
    for bad in (str(tmp_path / "evil.py"), "evil", "os", "../evil", "dist_controllers.py", "", None, 3):
        with pytest.raises(RequestRefused, match="controllers"):
            pol.controllers_module(bad)


def test_the_environment_is_an_allow_list() -> None:
    src = {
        "PATH": "/bin",
        "SECRET_TOKEN": "x",
        "PYTHONPATH": "/evil",
        "LD_PRELOAD": "/evil.so",
        "MUJOCO_GL": "egl",
    }
    env = ExecPolicy(env=("MUJOCO_GL",)).environment(src)
    assert env == {"PATH": "/bin", "MUJOCO_GL": "egl"}
    assert set(env) <= set(BASE_ENV) | {"MUJOCO_GL"}
    with pytest.raises(PolicyError, match="never passed on"):
        load_policy(env=["PYTHONPATH"])


def test_grace_is_checked() -> None:
    pol = ExecPolicy()
    assert pol.stop_grace(1) == 1.0
    for bad in ("abc", -1, 11, math.nan, math.inf, True, None, [1]):
        with pytest.raises(RequestRefused, match="grace"):
            pol.stop_grace(bad)


def test_the_host_configuration_file(tmp_path: Path) -> None:
    (tmp_path / "specs").mkdir()
    cfg = tmp_path / "exec.toml"
    cfg.write_text('[allow]\nspecs = ["specs"]\ncontrollers = ["specs"]\nenv = ["MUJOCO_GL"]\n'
                   '[executer]\nstate_dir = "state"\ngrace_s = 3\n')  # fmt: skip
    pol = load_policy(str(cfg), controllers=[str(HERE)])
    assert pol.specs == (tmp_path / "specs",) and pol.controllers == (tmp_path / "specs", HERE)
    assert pol.env == ("MUJOCO_GL",) and pol.state_dir == tmp_path / "state" and pol.grace == 3.0
    for text, why in [
        ('[allow]\nspecs = ["nowhere"]\n', "no directory"),
        ("[allow]\nspecs = 1\n", "list of directories"),
        ("[allow]\nshell = true\n", "unknown setting"),
        ("[executer]\ngrace_s = 'abc'\n", "grace"),
        ("[allow\n", "not valid TOML"),
    ]:
        cfg.write_text(text)
        with pytest.raises(PolicyError, match=why):
            load_policy(str(cfg))

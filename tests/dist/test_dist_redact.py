"""What a node sends is redacted (:func:`dcagen.dist.node._cleaned`), without a copy when
there is nothing to redact."""

from __future__ import annotations

from dcagen.dist.node import _cleaned
from dcagen.runtime.messages import Ready, Report, Started


def _redact(text: str) -> str:
    return text.replace("s3cret", "***")


def test_a_message_without_a_secret_goes_as_it_is() -> None:
    msg = Report("main.c", 2, 1, value='{"x": 1}')
    assert _cleaned(msg, _redact) is msg
    reply = Started("main.c")
    assert _cleaned(reply, _redact) is reply


def test_every_string_that_holds_a_secret_is_redacted() -> None:
    msg = Report("main.c", 2, 0, value='"s3cret"', reason="token s3cret refused")
    out = _cleaned(msg, _redact)
    assert out == Report("main.c", 2, 0, value='"***"', reason="token *** refused")
    assert msg.reason == "token s3cret refused"  # the original is left as it was


def test_only_the_field_that_holds_it_changes() -> None:
    msg = Ready("main.c", 0, "no s3cret here")
    out = _cleaned(msg, _redact)
    assert out == Ready("main.c", 0, "no *** here")
    assert out.source == "main.c"

"""The door loop's clock fast path: ``SimClock.idle_until`` before ``run`` does what ``run``
alone does (the same callbacks at the same times, the same time after each step), on
schedules with periodic timers, one-shot and cancelled entries, ties and an empty queue."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from dcagen.runtime import SimClock, TimerHandle


def _scenario(clock: SimClock, seed: int, log: list[tuple[float, str]]) -> None:
    """Periodic timers (one stops itself), one-shots (some cancelled), posts from callbacks."""
    rng = np.random.default_rng(seed)
    handles: list[TimerHandle] = []

    def periodic(name: str, period: float, stop_after: int) -> None:
        count = 0

        def tick() -> None:
            nonlocal count
            log.append((clock.now(), name))
            count += 1
            if count == 3 and handles:
                handles.pop().cancel()  # cancel a pending one-shot from inside a callback
            if count % 4 == 0:
                clock.post(lambda: log.append((clock.now(), f"{name}.post")))
            if count < stop_after:
                clock.call_at(clock.now() + period, tick)

        clock.call_at(period, tick)

    periodic("fast", 0.002, 400)
    periodic("slow", 0.01, 50)
    periodic("brief", 0.004, 5)

    def once(name: str) -> Callable[[], None]:
        return lambda: log.append((clock.now(), name))

    for k, when in enumerate(rng.uniform(0.0, 0.9, 40)):
        handles.append(clock.call_at(float(when), once(f"once{k}")))
    for h in handles[::5]:
        h.cancel()


@pytest.mark.parametrize("seed", range(4))
def test_idle_until_then_run_is_run(seed: int) -> None:
    fast, plain = SimClock(), SimClock()
    fast_log: list[tuple[float, str]] = []
    plain_log: list[tuple[float, str]] = []
    _scenario(fast, seed, fast_log)
    _scenario(plain, seed, plain_log)
    idle_steps = 0
    for i in range(1200):  # past the end of every timer: the queue runs empty
        until = (i + 0.5) * 0.001
        if fast.idle_until(until):
            idle_steps += 1
        else:
            fast.run(until=until, stop=lambda: False)
        plain.run(until=until, stop=lambda: False)
        assert fast.now() == plain.now(), i
        assert fast_log == plain_log, i
    assert idle_steps > 300 and len(plain_log) > 500  # both paths were taken, much ran


def test_idle_until_leaves_due_and_cancelled_heads_to_run() -> None:
    clock = SimClock()
    assert clock.idle_until(1.0) and clock.now() == 0.0  # empty: nothing runs, time stays (as run)
    h = clock.call_at(0.5, lambda: None)
    assert not clock.idle_until(0.5)  # due at until: run must take it
    assert clock.idle_until(0.4) and clock.now() == 0.4
    h.cancel()
    assert not clock.idle_until(0.45)  # a cancelled head: run drops it and looks further
    clock.run(until=0.45)
    assert clock.now() == 0.4 and clock.pending == 0  # run found the queue empty: time stays

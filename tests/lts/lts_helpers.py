"""Small helpers for the LTS tests: building generic LTSs by hand and at random."""

from __future__ import annotations

from hypothesis import strategies as st

from dcaverify.bisim.generic import GenericLts


def lts(*transitions: tuple[int, str, int], initial: int = 0, n: int | None = None) -> GenericLts:
    """``lts((0, "a", 1), (1, "b", 2))``: states are the numbers mentioned (or ``n``)."""
    top = max([initial, *(max(s, t) for s, _a, t in transitions)])
    return GenericLts(initial, n if n is not None else top + 1, tuple(transitions))


@st.composite
def random_lts(
    draw: st.DrawFn, max_states: int = 7, labels: tuple[str, ...] = ("a", "b", "tau")
) -> GenericLts:
    """Random LTSs with many τ-steps (cycles included) over a few labels."""
    n = draw(st.integers(1, max_states))
    edges = draw(
        st.lists(
            st.tuples(st.integers(0, n - 1), st.sampled_from(labels), st.integers(0, n - 1)),
            max_size=3 * n,
            unique=True,
        )
    )
    return GenericLts(0, n, tuple(edges))

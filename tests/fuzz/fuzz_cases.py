"""Shared settings and strategies of the fuzz suite: derandomised, 1,000 cases per property.

Every property states the same contract: a reader or a stage given garbage either returns a
valid result or raises the project's own :class:`~transgrasp.core.errors.InputError` (a refusal or
an empty result where the stage defines one) — never another exception.
"""

from __future__ import annotations

from pathlib import Path

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

#: derandomize: the same 1,000 cases on every run (CI included), so a failure is reproducible;
#: no deadline (a shared 2-core machine makes timings noisy); no example database is written.
FUZZ = settings(
    derandomize=True,
    max_examples=1000,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
)

#: (position, new byte) flips applied modulo the file length, then an optional truncation.
MUTATIONS = st.tuples(
    st.lists(st.tuples(st.integers(0, 1 << 20), st.integers(0, 255)), min_size=0, max_size=6),
    st.one_of(st.none(), st.integers(0, 1 << 20)),
)


def mutate(data: bytes, mutation: tuple[list[tuple[int, int]], int | None]) -> bytes:
    """``data`` with the bytes of ``mutation`` flipped, then cut (``None``: kept whole)."""
    flips, cut = mutation
    out = bytearray(data)
    for pos, value in flips:
        if out:
            out[pos % len(out)] = value
    if cut is not None:
        out = out[: cut % (len(out) + 1)]
    return bytes(out)


def write(folder: Path, name: str, data: bytes) -> Path:
    path = folder / name
    path.write_bytes(data)
    return path

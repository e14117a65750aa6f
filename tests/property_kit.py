"""Shared pieces of the property-based tests (tests/test_property_*.py).

The invariant every surface is held to: a result, or a :class:`~problem.errors.CdprError`
subclass; never another exception, never a claimed convergence to a pose that does not solve
the equations, never a hang. :func:`outcome` classifies one example (and counts it, so the
session summary can print how many results and clean errors each surface saw); :func:`bounded`
turns a hang into a failure; :func:`examples` scales a test's example count with the profile
(``HYPOTHESIS_PROFILE=long`` or ``--hypothesis-profile long`` runs 16 times as many; profiles in
tests/conftest.py).
"""

from __future__ import annotations

import signal
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

from hypothesis import event, settings
from hypothesis.control import currently_in_test_context

from problem.errors import CdprError

#: max_examples of the default profile: a profile with k times as many scales every test by k
DEFAULT_MAX_EXAMPLES = 100
#: (surface, outcome) -> examples seen in this session
OUTCOMES: Counter[tuple[str, str]] = Counter()

T = TypeVar("T")


def examples(default: int) -> int:
    """The example count of a test: ``default`` in the default profile, scaled with the loaded one."""
    return max(1, default * settings.default.max_examples // DEFAULT_MAX_EXAMPLES)


def record(surface: str, kind: str) -> None:
    """Count one example of ``surface`` as ``kind`` ("result" or "clean error")."""
    OUTCOMES[surface, kind] += 1
    if currently_in_test_context():  # hypothesis' own statistics, for `--hypothesis-show-statistics`
        event(kind)


def outcome(surface: str, action: Callable[[], T]) -> T | CdprError:
    """Run ``action``: its value, or the CdprError it raised (any other exception propagates)."""
    try:
        value = action()
    except CdprError as exc:
        assert str(exc) and "\n" not in str(exc), f"a clean error is one line: {exc!r}"
        record(surface, "clean error")
        return exc
    record(surface, "result")
    return value


class Hang(Exception):
    """An example ran past its time bound."""


@contextmanager
def bounded(seconds: float) -> Iterator[None]:
    """Fail (raise :class:`Hang`) if the block runs longer than ``seconds`` of wall time."""

    def expire(signum: int, frame: Any) -> None:
        raise Hang(f"no answer within {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)

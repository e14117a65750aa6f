"""The rules of a budget, written once: what a method's ``Budget``, a suite's budgets file and the
command line's overrides accept.

A budget is what a method may spend on one run: its iteration cap and its time limit; a benchmark
adds how many runs (repeats) each case gets. An iteration cap of 0 is a budget (the method reports
its start, e.g. a GA's initial population: ``budget / 200 - 1`` generations of the equal-budget study
is 0 for 200 evaluations), a time limit must leave a run some time, and a case runs at least once.
Each check raises the caller's own error type, so that a suite file's mistake reads as one and a
method's as another, with the same rule behind both.
"""

from __future__ import annotations

import math
from numbers import Integral, Real

from problem.errors import CdprError


def _is_integer(value: object) -> bool:
    """An integer, numpy's included, and not a bool (``True`` is no count)."""
    return isinstance(value, Integral) and not isinstance(value, bool)


def check_iteration_cap(cap: object, what: str, error: type[CdprError]) -> None:
    """Refuse an iteration cap that is neither None (the method's own) nor an integer >= 0.

    Parameters
    ----------
    cap
        The cap given.
    what
        How the message names it (``"max_iterations"``, ``"budgets.toml [quick]: 'max_iterations'"``).
    error
        The exception type raised.
    """
    if cap is not None and not (_is_integer(cap) and cap >= 0):
        raise error(f"{what} must be an integer >= 0, got {cap!r}")


def check_time_limit(limit: object, what: str, error: type[CdprError]) -> None:
    """Refuse a time limit that is neither None (none) nor a positive, finite number of seconds.

    Parameters
    ----------
    limit
        The limit given (s).
    what
        How the message names it (``"time_limit"``, ``"--time-limit"``).
    error
        The exception type raised.
    """
    number = isinstance(limit, Real) and not isinstance(limit, bool)
    if limit is not None and not (number and math.isfinite(limit) and limit > 0):
        raise error(f"{what} must be a positive, finite number of seconds, got {limit!r}")


def check_repeats(repeats: object, what: str, error: type[CdprError]) -> None:
    """Refuse a number of repeats that is neither None (the suite's) nor an integer >= 1.

    Parameters
    ----------
    repeats
        The runs per case and method given.
    what
        How the message names it (``"repeats"``, ``"--repeats"``).
    error
        The exception type raised.
    """
    if repeats is not None and not (_is_integer(repeats) and repeats >= 1):
        raise error(f"{what} must be an integer >= 1, got {repeats!r}")

"""Comparing regenerated data with the bundled copy: discrete content exact, numbers to their accuracy.

A case's lengths and truth come out of a Newton/trust-region solve polished to the rounding level
(``problem.poses.BALANCE_TOLERANCE``, 1e-12 N on the wrench): another CPU, BLAS or libm rounds the
same steps differently in the last bits, so a regenerated number may differ from the shipped one
by a few ulps (1.4507709569540632 against ...634 was seen on an AMD machine for a suite made on an
Intel one). The numbers are therefore compared to ``RTOL`` relative (``ATOL`` absolute near zero):
far above rounding, far below any difference a wrong generator would make. Case ids, robots,
hashes, scenario and ambiguity flags are discrete outcomes and must match exactly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

RTOL = 1e-9
ATOL = 1e-12


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def assert_same_numbers(made: np.ndarray, shipped: np.ndarray, what: str) -> None:
    """Arrays equal to the accuracy of regenerated data (module docstring)."""
    np.testing.assert_allclose(made, shipped, rtol=RTOL, atol=ATOL, err_msg=what)


def assert_same_row(made: Mapping[str, str], shipped: Mapping[str, str], what: str) -> None:
    """Two CSV rows with the same keys: numeric cells to the data's accuracy, every other cell exactly."""
    assert set(made) == set(shipped), (what, set(made) ^ set(shipped))
    for key, text in made.items():
        mine, theirs = _number(text), _number(shipped[key])
        if mine is None or theirs is None or key.endswith("_id"):
            assert text == shipped[key], (what, key, text, shipped[key])
        else:
            assert math.isclose(mine, theirs, rel_tol=RTOL, abs_tol=ATOL), (what, key, text, shipped[key])

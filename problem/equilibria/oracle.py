"""The oracle's entry point for every cable model: the polynomial oracle of
:mod:`problem.equilibria.solve` for ideal and elastic cables to point anchors, and for pulleys
and sagging cables the continuation from its equilibria (:mod:`problem.equilibria.pulleys`,
:mod:`problem.equilibria.sagging`), which themselves build on that module."""

from __future__ import annotations

from typing import Callable

from ..robot import Robot
from .pulleys import pulley_equilibria
from .sagging import sagging_equilibria
from .solve import EquilibriumSet, _blas
from .solve import all_equilibria as polynomial_equilibria


def all_equilibria(robot: Robot, lengths, *, slack: bool = True,
                   stop: Callable[[], bool] | None = None) -> EquilibriumSet:
    """Every equilibrium of ``robot`` for ``lengths`` whatever its cable model
    (:func:`problem.equilibria.solve.all_equilibria` says what the set holds; ``stop()`` true
    ends the tracking early). Pulley and sagging robots' sets are never certified (their
    ``uncertified_reason`` says why). BLAS runs single-threaded, as in the polynomial oracle."""
    if robot.pulleys is None and not robot.cables.sagging:
        return polynomial_equilibria(robot, lengths, slack=slack, stop=stop)
    with _blas().limit(limits=1, user_api="blas"):
        if robot.pulleys is not None:
            return pulley_equilibria(robot, lengths, slack, stop)
        return sagging_equilibria(robot, lengths, slack, stop)


def is_ambiguous(robot: Robot, lengths) -> bool:
    """More than one stable, feasible, in-bounds equilibrium for ``lengths`` (slack ones
    included; any cable model), or degenerate lengths, whose equilibria are not even isolated."""
    found = all_equilibria(robot, lengths)
    return found.degenerate or found.ambiguous

"""Every equilibrium for given cable lengths, by parameter homotopy on a quadratic system.

``all_equilibria(robot, lengths)`` tracks stored start roots (found once by monodromy) to the
target lengths and returns every real root with its pose, tensions, feasibility, bounds and
stability, the slack-cable equilibria, and a certificate; ``classify_answer`` tells which of
them a DK method reached. See polynomial.py for the formulation, msolve.py for the exact
cross-check.
"""

from .classify import classify_answer
from .oracle import all_equilibria, is_ambiguous
from .polynomial import UnsupportedRobotError
from .solve import Certificate, Equilibrium, EquilibriumSet

__all__ = ["Certificate", "Equilibrium", "EquilibriumSet", "UnsupportedRobotError", "all_equilibria", "classify_answer",
           "is_ambiguous"]

"""Direct-kinematics methods, one module each; see :mod:`methods.base` for the interface."""

from .base import Budget, Method, MethodError, Outcome, Param, Progress, Solution
from .local import LocalMethod
from .registry import available_methods, make_method, method_class

__all__ = [
    "Budget", "LocalMethod", "Method", "MethodError", "Outcome", "Param", "Progress", "Solution",
    "available_methods", "make_method", "method_class",
]

"""Direct-kinematics methods, one module each; see :mod:`methods.core.base` for the interface.

The modules directly in this package are the solvers (the registry registers their methods);
``methods/core/`` holds what they share. A method's author imports from here
(``from methods import LocalMethod, Param``).
"""

import sys

from .core import base, local, registry
from .core.base import Budget, Method, MethodError, Outcome, Param, Progress, Solution
from .core.local import LocalMethod
from .core.registry import available_methods, make_method, method_class

# the module paths the guide named before methods/core/ existed: method files written from it
# (``from methods.base import Param``, ``from methods.local import LocalMethod``) keep working
sys.modules[f"{__name__}.base"] = base
sys.modules[f"{__name__}.local"] = local
sys.modules[f"{__name__}.registry"] = registry

__all__ = [
    "Budget", "LocalMethod", "Method", "MethodError", "Outcome", "Param", "Progress", "Solution",
    "available_methods", "make_method", "method_class",
]

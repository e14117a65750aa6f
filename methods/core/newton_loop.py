"""The whole Newton solve of :mod:`methods.newton` as one compiled C call: single solves, batches, tracking.

CasADi generates C for the Functions of :func:`methods.newton.loop_functions`: the trial point
(projection, eliminated tensions, Delta, admissibility, residual), the analytic Jacobian, and
CasADi's symbolic QR solve of the Newton system in two halves (factors; step from the factors).
The hand-written C loop (``newton_loop.c`` beside this module) is compiled with them into one library and runs what
:meth:`methods.newton.NewtonSolver.descend_reference` runs in Python: the halving line search,
the stall and iteration-cap tests, the list of starts, and loops over a batch of lengths or a
tracked sequence. A solve costs one call, and so does a batch of a million solves: one ctypes
call, or, for a single solve where Python.h is installed, one call of the Python door compiled
into the same library (the end of ``newton_loop.c``), which reads numpy arrays in place and returns the
Descent itself.

The Newton step is where the two differ. The reference takes every step by CasADi's QR solve;
the loop takes it by Gaussian elimination with partial pivoting (a third of the work), and by
the same QR solve, bit for bit, wherever a pivot falls below PIVOT_TOLERANCE times the largest
entry of J. That is the case at the centre start of every paper-robot solve, whose Jacobian is
exactly singular, so that first step, decided by rounding, is the reference's. The QR factors
of the last refused Jacobian are cached, so a batch from one start factorises it once. Later
steps differ from the reference's in the last digits only: a descent that reaches a root reaches
the same root (to rounding), one that ends without a root may end elsewhere
(docs/fast-newton.md gives the counts). The loop also takes a step only at points it goes on
from, and does not evaluate a stalled start again, so ``calls`` can be one less.

The library is built through :func:`problem.compiled.compile_program` (the signed, verified
cache); without a C compiler :func:`load_loop` returns None and the caller keeps the Python
loop. The C keeps all its state on the stack or in the caller's buffers, so one library serves
every thread.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, NamedTuple

import casadi as ca

from problem.compiled import PYTHON_MACRO, c_name, compile_program, generate_source
from problem.robot import Robot

#: first-order branch test of tracking: a step left the branch when its pose change differs from
#: the predicted one by more than BRANCH_FACTOR x |predicted change| + BRANCH_FLOOR (see track)
BRANCH_FACTOR = 0.5
BRANCH_FLOOR = 1e-9
#: the LU solve of a Newton step refuses a pivot below this times the largest entry of the
#: Jacobian, and the step is taken by CasADi's QR solve instead
PIVOT_TOLERANCE = 1e-10


class Functions(NamedTuple):
    """The CasADi Functions the loop is generated from (:mod:`methods.newton`): the trial point,
    the analytic Jacobian there, and CasADi's QR solve of the Newton system in two halves (the
    factors of J; the step from the factors and -r)."""

    point: ca.Function
    jacobian: ca.Function
    factor: ca.Function
    apply: ca.Function


#: per-solve results in the output block after z: delta, iterations, calls, root, starts tried, QR steps
RESULT_FIELDS = 6

#: the hand-written C of the loop and its Python door, compiled after CasADi's code and the robot's #defines
LOOP_FILE = Path(__file__).with_name("newton_loop.c")


def program_source(functions: Functions, n_cables: int, min_step: float) -> str:
    """The C source of the one-call solver: CasADi's code of the point, Jacobian and QR
    Functions (:mod:`methods.newton`), the robot's constants as #defines, written exactly, and
    the loop of ``LOOP_FILE`` (whose bytes are thus part of the cache key)."""
    macros = {
        field.upper(): function.name() for field, function in zip(Functions._fields, functions, strict=True)
    }
    macros |= {
        f"{field.upper()}_WORK": function.sz_w() for field, function in zip(Functions._fields, functions, strict=True)
    }
    macros |= {
        "NC": n_cables,
        "FACTORS": functions.factor.nnz_out(0),
        "PIVOT_TOLERANCE": repr(PIVOT_TOLERANCE),
        "CDPR_MIN_STEP": repr(float(min_step)),
        "CDPR_BRANCH_FACTOR": repr(BRANCH_FACTOR),
        "CDPR_BRANCH_FLOOR": repr(BRANCH_FLOOR),
        "RESULT_FIELDS": RESULT_FIELDS,
    }
    defines = "".join(f"#define {name} {value}\n" for name, value in macros.items())
    # Python.h comes before any other header, as its documentation asks
    header = f"#ifdef {PYTHON_MACRO}\n#define PY_SSIZE_T_CLEAN\n#include <Python.h>\n#endif\n"
    return header + generate_source(*functions) + defines + LOOP_FILE.read_text()


@dataclass(frozen=True)
class Loop:
    """The loaded one-call library of one robot: its entry points, typed for ctypes."""

    library: ctypes.CDLL

    def __post_init__(self) -> None:
        pointer, count, real, status = ctypes.c_void_p, ctypes.c_longlong, ctypes.c_double, ctypes.c_int
        signatures = {
            "cdpr_solve": ([pointer], status),
            "cdpr_solve_many": ([count, pointer, pointer, count, count, count, real, count, pointer], status),
            "cdpr_track": ([count, pointer, pointer, real, count, pointer, pointer], status),
            "cdpr_cache_size": ([], count),
        }
        for name, (argtypes, restype) in signatures.items():
            entry = getattr(self.library, name)
            entry.argtypes, entry.restype = argtypes, restype

    @property
    def solve(self):
        return self.library.cdpr_solve

    @property
    def solve_many(self):
        return self.library.cdpr_solve_many

    @property
    def track(self):
        return self.library.cdpr_track

    def python_solve(self, state: tuple) -> Callable | None:
        """The Python door of cdpr_solve bound to ``state`` = (address of a solver's block, the
        Descent class, a callable copying the block's z, the block), or None when the library
        was built without Python.h. ``door(lengths, starts, ftol, cap)`` returns the Descent, or
        None for inputs that are not float64 arrays of the right shapes."""
        try:
            factory = ctypes.PYFUNCTYPE(ctypes.py_object, ctypes.py_object)(("cdpr_python_solve", self.library))
        except AttributeError:
            return None
        return factory(state)

    @property
    def cache_size(self) -> int:
        """Doubles of the QR cache in cdpr_solve's block."""
        return int(self.library.cdpr_cache_size())


#: (robot, MIN_STEP) -> its loaded loop (None: no compiler), once per process (the library is thread-safe)
_loops: dict[tuple[Robot, float], Loop | None] = {}


def load_loop(robot: Robot, build: Callable[[], Functions], min_step: float) -> Loop | None:
    """The one-call library of ``robot`` around the Functions ``build()``, compiled or loaded
    from the verified cache; None, with a :class:`problem.compiled.CompilerWarning`, without a
    C compiler."""
    key = (robot, min_step)
    if key not in _loops:
        source = program_source(build(), robot.n_cables, min_step)
        purpose = f"newton on '{robot.name}' keeps its Python loop around the step kernel (slower)"
        library = compile_program(c_name("newton_loop", robot.name), source, purpose, python=True)
        _loops[key] = None if library is None else Loop(library)
    return _loops[key]


def result_width(robot: Robot) -> int:
    """Doubles per solve in an output block: z (6 + n) and the RESULT_FIELDS after it."""
    return robot.n_unknowns + RESULT_FIELDS

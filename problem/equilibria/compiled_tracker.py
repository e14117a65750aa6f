"""The path tracker of :mod:`problem.equilibria.tracker` as one compiled C call for a whole batch.

The hand-written C (``compiled_tracker.c`` beside this module) runs, path after path, the very
steps of the numpy tracker (the Hermite predictor, two Newton corrections on the moving chart, the
same acceptance and step-size rules, the final Newton iterations, here stopped at a correction of
rounding size), solving each linear system by Gaussian elimination with partial pivoting in complex
arithmetic. It evaluates the homotopy H(y, s) = F(y; p0 + s dp) and its Jacobians from the
system's own quadratic forms, which this module writes into the program as tables of their
nonzero entries (so the equations stay the ones of :mod:`problem.equilibria.polynomial`, and a
row's gradient 2 Q_e y shares its products with the row's value y^T Q_e y). Rounding differs
from numpy's evaluation and LAPACK solves in the last digits only, so a path ends at the same
root. Two more entry points polish affine roots by complex Newton (stopped the same way) and
evaluate the affine system and its Jacobian.

The library is built and loaded through :func:`problem.compiled.compile_program` (the signed,
verified kernel cache), one per robot geometry. Without a C compiler :func:`load_tracker`
returns None (with a :class:`problem.compiled.CompilerWarning`) and the callers keep numpy.
All state lives on the stack or in the caller's arrays, so one library serves every thread.
"""

from __future__ import annotations

import ctypes
import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..compiled import c_name, compile_program
from .polynomial import QuadraticSystem
from .track_types import TrackSettings

#: a final Newton correction (and a polishing one) below this, relative to the point's size,
#: ends those iterations: the next would change the point by rounding only
CONVERGED = 1e-14
#: paths per C call when the caller may stop the tracking (``stop()`` is asked between calls)
STOPPABLE_CHUNK = 16

#: the hand-written C of the tracker, compiled after CasADi's code and the system's #defines
LOOP_FILE = Path(__file__).with_name("compiled_tracker.c")


def form_tables(system: QuadraticSystem) -> dict[str, np.ndarray]:
    """The system's quadratic forms by their nonzero rows: form e's rows are r = FORM_ROWS[e] ..
    FORM_ROWS[e + 1] - 1, row r is that of unknown ROW_UNKNOWN[r] and holds the values
    ENTRY_VALUE[k] at the unknowns ENTRY_UNKNOWN[k], k = ROW_ENTRIES[r] .. ROW_ENTRIES[r + 1] - 1.
    A form's row v gives (Q_e y)_v, which is both half the gradient's entry v and, times y_v, a
    term of the row's value, so only the nonzero entries are ever multiplied."""
    form_rows, row_unknown, row_entries, entry_unknown, entry_value = [0], [], [0], [], []
    for form in system.forms:
        for v, row in enumerate(form):
            (columns,) = np.nonzero(row)
            if len(columns):
                row_unknown.append(v)
                entry_unknown.extend(columns)
                entry_value.extend(row[columns])
                row_entries.append(len(entry_unknown))
        form_rows.append(len(row_unknown))
    return {"FORM_ROWS": np.array(form_rows), "ROW_UNKNOWN": np.array(row_unknown),
            "ROW_ENTRIES": np.array(row_entries), "ENTRY_UNKNOWN": np.array(entry_unknown),
            "ENTRY_VALUE": np.array(entry_value, dtype=float)}


def _c_array(name: str, values: np.ndarray) -> str:
    """A static const int array in C."""
    return f"static const int {name}[{max(len(values), 1)}] = {{{', '.join(map(str, values.tolist())) or '0'}}};\n"


def _products_source(tables: dict[str, np.ndarray]) -> str:
    """C of ``products``: every form row's (Q_e y)_v, real and imaginary part, as straight-line
    sums with the forms' values as literals (written to round-trip exactly), which the compiler
    schedules freely; a loop over the tables' indices costs a third more."""
    lines = []
    for row, (first, last) in enumerate(zip(tables["ROW_ENTRIES"][:-1], tables["ROW_ENTRIES"][1:], strict=True)):
        for out, y in (("ur", "yr"), ("ui", "yi")):
            terms = " + ".join(f"{float(tables['ENTRY_VALUE'][k])!r} * {y}[{tables['ENTRY_UNKNOWN'][k]}]"
                               for k in range(first, last))
            lines.append(f"    {out}[{row}] = {terms};\n")
    return ("static void products(const double *yr, const double *yi, double *ur, double *ui) {\n"
            + "".join(lines) + "}\n")


def system_digest(system: QuadraticSystem) -> str:
    """A short hash of what the generated code depends on: the forms and the layout."""
    layout = np.array([system.n_cables, system.spatial], dtype=float)
    return hashlib.sha256(np.ascontiguousarray(system.forms, dtype=float).tobytes() + layout.tobytes()).hexdigest()[:16]


def program_source(system: QuadraticSystem) -> str:
    """The C program of ``system``'s tracker: its constants as #defines, its forms' rows
    (:func:`form_tables`) as a function ``products`` and two index tables, and the tracking loop
    of ``LOOP_FILE`` (whose bytes are thus part of the cache key)."""
    tables = form_tables(system)
    macros = {"M": system.n_unknowns, "NC": system.n_cables, "FIRST_LENGTH": system.length_rows[0],
              "FIRST_TENSION": system.first_tension, "CONVERGED": repr(CONVERGED),
              "FORM_ROW_COUNT": len(tables["ROW_UNKNOWN"])}
    defines = "".join(f"#define {macro} {value}\n" for macro, value in macros.items())
    indices = _c_array("FORM_ROWS", tables["FORM_ROWS"]) + _c_array("ROW_UNKNOWN", tables["ROW_UNKNOWN"])
    return defines + indices + _products_source(tables) + LOOP_FILE.read_text()


def _settings_array(settings: TrackSettings) -> np.ndarray:
    """The settings in the order of the C ``settings`` struct."""
    return np.array([settings.initial_step, settings.max_step, settings.min_step, settings.predictor_tolerance,
                     settings.corrector_tolerance, settings.contraction, settings.final_iterations,
                     settings.max_iterations, settings.max_steps], dtype=float)


def _check_shapes(*arrays: tuple[str, np.ndarray, tuple[int, int]]) -> None:
    """ValueError unless each (name, array, shape) has exactly that shape: the C code reads and
    writes count x columns entries of each, whatever numpy holds."""
    for name, array, shape in arrays:
        if array.shape != shape:
            raise ValueError(f"compiled tracker: {name} has shape {array.shape}, expected {shape}")


@dataclass(frozen=True)
class TrackerLibrary:
    """The loaded tracker of one robot geometry, its entry points typed for ctypes: ``width``
    complex entries per homogeneous point (the unknowns and h), ``n_cables`` per length vector."""

    library: ctypes.CDLL
    width: int
    n_cables: int

    def __post_init__(self) -> None:
        pointer, count = ctypes.c_void_p, ctypes.c_longlong
        self.library.equilibria_track.argtypes = [count] + [pointer] * 9
        self.library.equilibria_polish.argtypes = [count, pointer, pointer, pointer, count]
        self.library.equilibria_evaluate.argtypes = [count] + [pointer] * 5
        for entry in (self.library.equilibria_track, self.library.equilibria_polish, self.library.equilibria_evaluate):
            entry.restype = ctypes.c_int

    def track(self, starts: np.ndarray, p0: np.ndarray, p1: np.ndarray, taut: np.ndarray, settings: TrackSettings,
              stop: Callable[[], bool] | None,
              tangents: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Unit-norm endpoints (B, W), success, accepted steps and the s reached of every path;
        ``tangents`` (B, W), the paths' first tangents dy/ds, spare their solves. With ``stop``,
        the paths go in chunks of STOPPABLE_CHUNK and ``stop()`` true before a chunk leaves it
        and the later ones unfinished (failed, at s = 0)."""
        y = np.array(starts, dtype=complex, order="C")
        p0 = np.ascontiguousarray(p0, dtype=complex)
        p1 = np.ascontiguousarray(p1, dtype=complex)
        taut = np.ascontiguousarray(taut, dtype=float)
        count = len(y)
        rows = (count, self.n_cables)
        _check_shapes(("starts", y, (count, self.width)), ("p0", p0, rows), ("p1", p1, rows), ("taut", taut, rows))
        arrays = [y, p0, p1, taut]
        if tangents is not None:
            arrays.append(np.ascontiguousarray(tangents, dtype=complex))
            _check_shapes(("tangents", arrays[-1], (count, self.width)))
        reached, steps, success = np.zeros(count), np.zeros(count, dtype=np.int64), np.zeros(count, dtype=np.uint8)
        arrays += [reached, steps, success]
        addresses = [array.ctypes.data for array in arrays]
        config = _settings_array(settings)
        chunk = count if stop is None else STOPPABLE_CHUNK
        for first in range(0, count, max(chunk, 1)):
            if stop is not None and stop():
                y[first:] /= np.linalg.norm(y[first:], axis=1, keepdims=True)  # unfinished: their starts
                break
            at = [address + first * array.strides[0] for address, array in zip(addresses, arrays, strict=True)]
            inputs = at[:5] if tangents is not None else [*at[:4], None]
            self.library.equilibria_track(min(chunk, count - first), *inputs, config.ctypes.data, *at[-3:])
        return y, success.astype(bool), steps, reached

    def polish(self, x: np.ndarray, p: np.ndarray, taut: np.ndarray, iterations: int) -> np.ndarray:
        """Up to ``iterations`` complex Newton steps on the affine system of each point x (B, m),
        fewer once a correction is below CONVERGED times sqrt(1 + |x|^2)."""
        out = np.array(x, dtype=complex, order="C")
        p = np.ascontiguousarray(p, dtype=complex)
        taut = np.ascontiguousarray(taut, dtype=float)
        rows = (len(out), self.n_cables)
        _check_shapes(("x", out, (len(out), self.width - 1)), ("p", p, rows), ("taut", taut, rows))
        self.library.equilibria_polish(len(out), out.ctypes.data, p.ctypes.data, taut.ctypes.data, iterations)
        return out

    def evaluate(self, x: np.ndarray, p: np.ndarray, taut: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """F (B, m) and the affine Jacobians dF/dx (B, m, m) at the points x (B, m)."""
        x = np.ascontiguousarray(x, dtype=complex)
        p = np.ascontiguousarray(p, dtype=complex)
        taut = np.ascontiguousarray(taut, dtype=float)
        m = self.width - 1
        rows = (len(x), self.n_cables)
        _check_shapes(("x", x, (len(x), m)), ("p", p, rows), ("taut", taut, rows))
        values, jacobians = np.empty((len(x), m), dtype=complex), np.empty((len(x), m, m), dtype=complex)
        self.library.equilibria_evaluate(len(x), x.ctypes.data, p.ctypes.data, taut.ctypes.data, values.ctypes.data,
                                         jacobians.ctypes.data)
        return values, jacobians


#: system digest -> its loaded library (None: no compiler), once per process
_libraries: dict[str, TrackerLibrary | None] = {}
#: (id of a forms array, cables, spatial) -> (that array, kept so that its id is not reused, and
#: the system digest): every call of the oracle's tracking, polish and evaluation finds its library
#: without hashing the forms again (~0.1 ms a call)
_digests: dict[tuple[int, int, bool], tuple[np.ndarray, str]] = {}


def _digest(system: QuadraticSystem) -> str:
    """:func:`system_digest`, computed once per forms array and layout."""
    slot = (id(system.forms), system.n_cables, system.spatial)
    known = _digests.get(slot)
    if known is None or known[0] is not system.forms:
        known = _digests[slot] = (system.forms, system_digest(system))
    return known[1]


def load_tracker(system: QuadraticSystem) -> TrackerLibrary | None:
    """The compiled tracker of ``system``'s robot geometry (every subset shares it), built or
    loaded from the verified cache; None, with a CompilerWarning, without a C compiler, and for
    an elastic system, whose unknowns beyond the pose and tensions the C elimination order does
    not hold (its callers then keep numpy)."""
    if system.elastic:
        return None
    key = _digest(system)
    if key not in _libraries:
        name = c_name("equilibria_homotopy", key)
        purpose = "the all-equilibria oracle tracks its paths in numpy (several times slower)"
        library = compile_program(name, program_source(system), purpose)
        _libraries[key] = None if library is None else TrackerLibrary(library, system.n_unknowns + 1, system.n_cables)
    return _libraries[key]

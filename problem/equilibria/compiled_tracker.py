"""The path tracker of :mod:`problem.equilibria.tracker` as one compiled C call for a whole batch.

CasADi generates C for the homotopy of a :class:`~problem.equilibria.polynomial.QuadraticSystem`,
H(y, s) = F(y; p0 + s dp) with its Jacobians dH/dy and dH/ds, built from the system's own
quadratic forms (so the equations stay the ones of :mod:`problem.equilibria.polynomial`). CasADi
has no complex numbers, so every complex quantity is a (real, imaginary) pair and the Jacobian
in y is the one in Re y (F is holomorphic: dF/dy = d Re F / d Re y + i d Im F / d Re y).

The hand-written C (``compiled_tracker.c`` beside this module) runs, path after path, the very
steps of the numpy tracker (the Hermite predictor, two Newton corrections on the moving chart, the
same acceptance and step-size rules, the final Newton iterations, here stopped at a correction of
rounding size), solving each linear system by Gaussian elimination with partial pivoting in complex
arithmetic. Rounding differs from numpy's LAPACK solves in the last digits only, so a path ends at
the same root. Two more entry points polish affine roots by complex Newton (stopped the same way)
and evaluate the affine system and its Jacobian.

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

import casadi as ca
import numpy as np

from ..compiled import c_name, compile_program, generate_source
from .polynomial import QuadraticSystem
from .track_types import TrackSettings

#: a final Newton correction (and a polishing one) below this, relative to the point's size,
#: ends those iterations: the next would change the point by rounding only
CONVERGED = 1e-14
#: paths per C call when the caller may stop the tracking (``stop()`` is asked between calls)
STOPPABLE_CHUNK = 16

#: the hand-written C of the tracker, compiled after CasADi's code and the system's #defines
LOOP_FILE = Path(__file__).with_name("compiled_tracker.c")


def _pairs(symbol: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Real and imaginary parts of a vector stored as interleaved (re, im) pairs."""
    return symbol[0::2], symbol[1::2]


def _interleaved(real: ca.SX, imag: ca.SX) -> ca.SX:
    """The dense column of (re, im) pairs of two column vectors."""
    return ca.densify(ca.vec(ca.horzcat(real, imag).T))


def _row_major(matrix: ca.SX) -> ca.SX:
    """The dense column of a matrix's entries, row by row."""
    return ca.densify(ca.vec(matrix.T))


def homotopy_function(system: QuadraticSystem, name: str) -> ca.Function:
    """H(y, s) = F(y; p0 + s dp) of ``system`` with dH/dy and dH/ds, as a CasADi Function.

    Inputs: y (W complex), s, p0 (n complex), dp (n complex), taut (n, 1.0 for a taut cable);
    complex vectors as interleaved (re, im) pairs. Outputs: F (m complex), the real and the
    imaginary part of dF/dy (m x W, row-major) and dF/ds (m complex). Every subset of the robot
    shares the forms; ``taut`` picks each cable's row, y^T Q_e y - p_i h^2 or t_i, as in
    :meth:`QuadraticSystem.evaluate`. A form's row is y . u and its gradient 2 u with u = Q_e y
    (Q_e symmetric), which costs half of what differentiating y^T Q_e y again would.
    """
    m, n = system.n_unknowns, system.n_cables
    y, s = ca.SX.sym("y", 2 * (m + 1)), ca.SX.sym("s")
    p0, dp, taut = ca.SX.sym("p0", 2 * n), ca.SX.sym("dp", 2 * n), ca.SX.sym("taut", n)
    yr, yi = _pairs(y)
    (p0r, p0i), (dpr, dpi) = _pairs(p0), _pairs(dp)
    fr, fi, jr, ji = [], [], [], []
    for form in system.forms:
        q = ca.sparsify(ca.DM(form))
        ur, ui = ca.mtimes(q, yr), ca.mtimes(q, yi)  # u = Q y, complex
        fr.append(ca.dot(yr, ur) - ca.dot(yi, ui))
        fi.append(ca.dot(yr, ui) + ca.dot(yi, ur))
        jr.append(2 * ur.T)
        ji.append(2 * ui.T)
    hr, hi = yr[m], yi[m]
    for i, (row, col) in enumerate(zip(system.length_rows, system.tension_columns, strict=True)):
        pr, pi = p0r[i] + s * dpr[i], p0i[i] + s * dpi[i]  # the row - p_i h^2, its h-derivative - 2 p_i h
        dh = ca.SX.zeros(1, m + 1)
        dh[m] = 1.0
        unit = ca.DM.zeros(1, m + 1)
        unit[col] = 1.0
        fr[row] = ca.if_else(taut[i], fr[row] - (pr * (hr * hr - hi * hi) - pi * 2 * hr * hi), yr[col])
        fi[row] = ca.if_else(taut[i], fi[row] - (pr * 2 * hr * hi + pi * (hr * hr - hi * hi)), yi[col])
        jr[row] = ca.if_else(taut[i], jr[row] - 2 * (pr * hr - pi * hi) * dh, unit)
        ji[row] = ca.if_else(taut[i], ji[row] - 2 * (pr * hi + pi * hr) * dh, ca.DM.zeros(1, m + 1))
    fr, fi = ca.vertcat(*fr), ca.vertcat(*fi)
    outputs = [_interleaved(fr, fi), _row_major(ca.vertcat(*jr)), _row_major(ca.vertcat(*ji)),
               _interleaved(ca.jacobian(fr, s), ca.jacobian(fi, s))]
    return ca.Function(name, [y, s, p0, dp, taut], outputs, ["y", "s", "p0", "dp", "taut"],
                       ["F", "F_y_re", "F_y_im", "F_s"])


def system_digest(system: QuadraticSystem) -> str:
    """A short hash of what the generated code depends on: the forms and the layout."""
    layout = np.array([system.n_cables, system.spatial], dtype=float)
    return hashlib.sha256(np.ascontiguousarray(system.forms, dtype=float).tobytes() + layout.tobytes()).hexdigest()[:16]


def program_source(system: QuadraticSystem, name: str) -> str:
    """CasADi's C code of the homotopy function, the system's constants as #defines and the
    tracking loop of ``LOOP_FILE`` (whose bytes are thus part of the cache key)."""
    function = homotopy_function(system, name)
    macros = {"M": system.n_unknowns, "NC": system.n_cables, "FIRST_LENGTH": system.length_rows[0],
              "FIRST_TENSION": system.first_tension, "HOMOTOPY": name, "HOMOTOPY_WORK": function.sz_w(),
              "CONVERGED": repr(CONVERGED)}
    defines = "".join(f"#define {macro} {value}\n" for macro, value in macros.items())
    return generate_source(function) + defines + LOOP_FILE.read_text()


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
        self.library.equilibria_track.argtypes = [count] + [pointer] * 8
        self.library.equilibria_polish.argtypes = [count, pointer, pointer, pointer, count]
        self.library.equilibria_evaluate.argtypes = [count] + [pointer] * 5
        for entry in (self.library.equilibria_track, self.library.equilibria_polish, self.library.equilibria_evaluate):
            entry.restype = ctypes.c_int

    def track(self, starts: np.ndarray, p0: np.ndarray, p1: np.ndarray, taut: np.ndarray, settings: TrackSettings,
              stop: Callable[[], bool] | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Unit-norm endpoints (B, W), success, accepted steps and the s reached of every path.
        With ``stop``, the paths go in chunks of STOPPABLE_CHUNK and ``stop()`` true before a
        chunk leaves it and the later ones unfinished (failed, at s = 0)."""
        y = np.array(starts, dtype=complex, order="C")
        p0 = np.ascontiguousarray(p0, dtype=complex)
        p1 = np.ascontiguousarray(p1, dtype=complex)
        taut = np.ascontiguousarray(taut, dtype=float)
        count = len(y)
        rows = (count, self.n_cables)
        _check_shapes(("starts", y, (count, self.width)), ("p0", p0, rows), ("p1", p1, rows), ("taut", taut, rows))
        reached, steps, success = np.zeros(count), np.zeros(count, dtype=np.int64), np.zeros(count, dtype=np.uint8)
        arrays = (y, p0, p1, taut, reached, steps, success)
        addresses = [array.ctypes.data for array in arrays]
        config = _settings_array(settings)
        chunk = count if stop is None else STOPPABLE_CHUNK
        for first in range(0, count, max(chunk, 1)):
            if stop is not None and stop():
                y[first:] /= np.linalg.norm(y[first:], axis=1, keepdims=True)  # unfinished: their starts
                break
            at = [address + first * array.strides[0] for address, array in zip(addresses, arrays, strict=True)]
            self.library.equilibria_track(min(chunk, count - first), *at[:4], config.ctypes.data, *at[4:])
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
        library = compile_program(name, program_source(system, name), purpose)
        _libraries[key] = None if library is None else TrackerLibrary(library, system.n_unknowns + 1, system.n_cables)
    return _libraries[key]

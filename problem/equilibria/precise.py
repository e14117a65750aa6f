"""Residuals in double-double precision, for roots far out.

Some robot files have start roots of size 1e4 to 1e7 (shop4 of issue 22: a plate similar to its
frame, anchors nearly at one height): complex rotations whose columns are nearly isotropic. On
the unit-norm homogeneous point of such a root, h is 1e-4 to 1e-7, the length equations'
parameter term p h^2 is 1e-8 to 1e-14 of the forms' terms, and those terms cancel down to it.
Evaluated in double precision, the residual's rounding (1e-16 of the terms) is then 1e-8 to
1e-2 of what decides the root, and the Newton corrections, amplified by the Jacobian's
condition number (1e10 to 1e14), are noise: a deformation's path stalls when its root runs out
to 1e4 or beyond, whatever its step.

The remedy here is mixed precision: each residual is computed in double-double arithmetic
(about 32 digits; Dekker's exact products and Knuth's exact sums, vectorised in numpy) at the
double-precision point, and rounded to double only at the end, when it is small; the Jacobian
and the linear solve stay in double. A Newton correction is then accurate to its rounding,
however ill-conditioned the root, as long as the condition number stays below 1e16 (the solve
in double then still contracts). The points themselves stay in double: a root of size 1e7 is
still stored to 16 digits, coordinate by coordinate.
"""

from __future__ import annotations

import math

import numpy as np

from .polynomial import QuadraticSystem
from .track_types import PathEnds, TrackSettings
from .tracker import Homotopy, _ParameterHomotopy, affine_evaluate, batched_solve, polish, track, track_homotopy

#: Dekker's splitting constant for doubles: 2^27 + 1
_SPLITTER = 134217729.0


def _two_sum(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """a + b as an unevaluated sum s + e, exactly (Knuth)."""
    s = a + b
    back = s - a
    return s, (a - (s - back)) + (b - back)


def _split(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """a as hi + lo with 26 significant bits each (Dekker)."""
    c = _SPLITTER * a
    hi = c - (c - a)
    return hi, a - hi


def _two_product(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """a * b as an unevaluated sum p + e, exactly (Dekker)."""
    p = a * b
    a_hi, a_lo = _split(a)
    b_hi, b_lo = _split(b)
    return p, ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo


def _add(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The double-double sum of two double-doubles (error below 1e-32 of |a| + |b|)."""
    s, e = _two_sum(a[0], b[0])
    e = e + (a[1] + b[1])
    hi = s + e
    return hi, e - (hi - s)


def _multiply(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The double-double product of two double-doubles."""
    p, e = _two_product(a[0], b[0])
    e = e + (a[0] * b[1] + a[1] * b[0])
    hi = p + e
    return hi, e - (hi - p)


def _negated(a: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    return -a[0], -a[1]


def _sum_last(a: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The double-double sum over the last axis, pairwise (log2 of its length vectorised adds)."""
    hi, lo = a
    while hi.shape[-1] > 1:
        if hi.shape[-1] % 2:
            zeros = np.zeros(hi.shape[:-1] + (1,))
            hi, lo = np.concatenate([hi, zeros], axis=-1), np.concatenate([lo, zeros], axis=-1)
        hi, lo = _add((hi[..., 0::2], lo[..., 0::2]), (hi[..., 1::2], lo[..., 1::2]))
    return hi[..., 0], lo[..., 0]


#: a complex double-double: (real part, imaginary part), each a double-double (hi, lo)
Complex = tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def _complex_product(ar: np.ndarray, ai: np.ndarray, br: np.ndarray, bi: np.ndarray) -> Complex:
    """(ar + i ai)(br + i bi) of complex doubles, exactly, as a complex double-double."""
    return (_add(_two_product(ar, br), _negated(_two_product(ai, bi))),
            _add(_two_product(ar, bi), _two_product(ai, br)))


def _complex_scaled(c: np.ndarray, z: Complex) -> Complex:
    """The complex double c times the complex double-double z."""
    cr, ci = np.real(c), np.imag(c)
    (zr, zi) = z
    real = _add(_multiply((cr, np.zeros_like(cr)), zr), _negated(_multiply((ci, np.zeros_like(ci)), zi)))
    imag = _add(_multiply((cr, np.zeros_like(cr)), zi), _multiply((ci, np.zeros_like(ci)), zr))
    return real, imag


def _complex_add(a: Complex, b: Complex) -> Complex:
    return _add(a[0], b[0]), _add(a[1], b[1])


def _complex_rounded(z: Complex) -> np.ndarray:
    return (z[0][0] + z[0][1]) + 1j * (z[1][0] + z[1][1])


def _sparse_terms(forms: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The nonzero terms of symmetric forms (E, W, W) as a padded table (E, K): for each form
    its K slots' variable pairs u <= v and coefficients (doubled off the diagonal, exactly),
    padding slots with coefficient 0."""
    upper = np.triu(np.ones(forms.shape[1:], dtype=bool))
    e, u, v = np.nonzero((forms != 0) & upper)
    coefficient = forms[e, u, v] * np.where(u == v, 1.0, 2.0)
    counts = np.bincount(e, minlength=len(forms))
    width = max(int(counts.max(initial=0)), 1)
    slot = np.arange(len(e)) - np.repeat(np.cumsum(counts) - counts, counts)
    table_u, table_v = np.zeros((len(forms), width), int), np.zeros((len(forms), width), int)
    table_c = np.zeros((len(forms), width), dtype=forms.dtype)
    table_u[e, slot], table_v[e, slot], table_c[e, slot] = u, v, coefficient
    return table_u, table_v, table_c, counts


def form_values(forms: np.ndarray, y: np.ndarray) -> Complex:
    """y^T Q_e y for every form Q_e (E, W, W) at every homogeneous point y (B, W), as complex
    double-doubles (B, E): every product exact, the sums to about 1e-32 of the terms (over the
    forms' nonzero terms only: a tenth of them)."""
    u, v, c, _ = _sparse_terms(forms)
    yr, yi = np.real(y), np.imag(y)
    products = _complex_product(yr[:, u], yi[:, u], yr[:, v], yi[:, v])  # y_u y_v (B, E, K), exactly
    terms = _complex_scaled(c[None], products)
    return _sum_last(terms[0]), _sum_last(terms[1])


def system_values(system: QuadraticSystem, y: np.ndarray, p: np.ndarray, taut: np.ndarray | None = None) -> Complex:
    """F(y; p) of ``system`` (as :meth:`QuadraticSystem.evaluate`: a taut cable's row
    y^T Q_e y - p_i h^2, a slack cable's t_i) at homogeneous points y (B, W) and squared lengths
    p (B, n), as complex double-doubles (B, m)."""
    taut = np.broadcast_to(system.taut_mask if taut is None else taut, p.shape)
    (vr, vi) = form_values(system.forms, y)
    h = y[:, -1]
    h2 = _complex_product(h.real, h.imag, h.real, h.imag)
    rows, cols = system.length_rows, system.tension_columns
    length = _complex_add(((vr[0][:, rows], vr[1][:, rows]), (vi[0][:, rows], vi[1][:, rows])),
                          _negated_complex(_complex_scaled(p, ((h2[0][0][:, None], h2[0][1][:, None]),
                                                               (h2[1][0][:, None], h2[1][1][:, None])))))
    zeros = np.zeros((len(y), len(rows)))
    slack = ((y[:, cols].real, zeros), (y[:, cols].imag, zeros))
    out = [[part.copy() for part in pair] for pair in (vr, vi)]
    for k in range(2):  # real and imaginary part
        for j in range(2):  # hi and lo
            out[k][j][:, rows] = np.where(taut, length[k][j], slack[k][j])
    return (out[0][0], out[0][1]), (out[1][0], out[1][1])


def _negated_complex(z: Complex) -> Complex:
    return _negated(z[0]), _negated(z[1])


def residuals(system: QuadraticSystem, y: np.ndarray, p: np.ndarray, taut: np.ndarray | None = None) -> np.ndarray:
    """F(y; p) computed in double-double and rounded to complex double (B, m): accurate to its
    own rounding where the double-precision evaluation is accurate only to 1e-16 of the terms."""
    return _complex_rounded(system_values(system, y, p, taut))


def _lagrange_weights(s: np.ndarray, count: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The Lagrange weights of ``count`` equally spaced nodes on [0, 1] at s (B,), each times
    the common denominator D = (count - 1)!, as double-doubles: D L_j(s) = (count-1)^(count-1)
    (-1)^(count-1-j) C(count-1, j) prod_{k != j} (s - k / (count-1)), with every factor exact
    for nodes spaced by a power of two."""
    degree = count - 1
    differences = [_two_sum(s, np.full_like(s, -k / degree)) for k in range(count)]
    weights = []
    for j in range(count):
        constant = float(degree**degree * (-1) ** (degree - j) * math.comb(degree, j))
        weight = (np.full_like(s, constant), np.zeros_like(s))
        for k in range(count):
            if k != j:
                weight = _multiply(weight, differences[k])
        weights.append(weight)
    return weights


class NodesHomotopy(Homotopy):
    """G(y, s) = sum_j L_j(s) F_j(y; p), the polynomial homotopy through the systems F_j at
    equally spaced nodes s_j of [0, 1] (its last node the target, reached exactly), with G in
    double-double (:func:`system_values`, the weights as exact products) and dG/dy, dG/ds in
    double from ``inner``, the same homotopy written otherwise (e.g. by its coefficients)."""

    def __init__(self, inner: Homotopy, nodes: list[QuadraticSystem], p: np.ndarray):
        self.inner, self.nodes, self.p = inner, nodes, p

    def evaluate(self, idx: np.ndarray, y: np.ndarray, s: np.ndarray,
                 derivative: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        _, jac, ds = self.inner.evaluate(idx, y, s, derivative)
        p = np.broadcast_to(self.p, (len(y), self.p.size))
        total = None
        for weight, system in zip(_lagrange_weights(s, len(self.nodes)), self.nodes, strict=True):
            (vr, vi) = system_values(system, y, p)
            w = (weight[0][:, None], weight[1][:, None])
            term = (_multiply(w, vr), _multiply(w, vi))
            total = term if total is None else _complex_add(total, term)
        return _complex_rounded(total) / math.factorial(len(self.nodes) - 1), jac, ds


class Segment(Homotopy):
    """``inner`` on the part [start, 1] of its parameter, per path: s in [0, 1] maps to
    start + s (1 - start), so a path stopped at ``start`` goes on from where it is."""

    def __init__(self, inner: Homotopy, start: np.ndarray):
        self.inner, self.start = inner, np.asarray(start, float)

    def evaluate(self, idx: np.ndarray, y: np.ndarray, s: np.ndarray,
                 derivative: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        length = 1.0 - self.start[idx]
        values, jac, ds = self.inner.evaluate(idx, y, self.start[idx] + s * length, derivative)
        return values, jac, (ds * length[:, None] if derivative else None)


class ParameterHomotopy(_ParameterHomotopy):
    """G(y, s) = F(y; p0 + s (p1 - p0)) per path, G in double-double, dG/dy and dG/ds in double."""

    def evaluate(self, idx: np.ndarray, y: np.ndarray, s: np.ndarray,
                 derivative: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        _, jac, ds = super().evaluate(idx, y, s, derivative)
        p = self.p0[idx] + s[:, None] * self.dp[idx]
        return residuals(self.system, y, p, self.taut[idx]), jac, ds


def track_precisely(system: QuadraticSystem, starts: np.ndarray, p0: np.ndarray, p1: np.ndarray,
                    settings: TrackSettings) -> PathEnds:
    """:func:`problem.equilibria.tracker.track` (numpy, one subset) with residuals in
    double-double: for the few paths of roots far out, where the compiled tracker's corrections
    are rounding noise."""
    count, n = len(starts), system.n_cables
    p0 = np.broadcast_to(np.asarray(p0, complex), (count, n))
    p1 = np.broadcast_to(np.asarray(p1, complex), (count, n))
    taut = np.broadcast_to(system.taut_mask, (count, n))
    return track_homotopy(ParameterHomotopy(system, p0, p1, taut), starts, settings)


def polish_precisely(system: QuadraticSystem, x: np.ndarray, p: np.ndarray,
                     iterations: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Newton's method on the affine system (h = 1) from the points x (B, m) at squared lengths p
    (n,), each residual in double-double and the Jacobian in double; returns the points and the
    size of each one's last correction relative to the point (a root: rounding, ~1e-16, however
    far out it lies; no root: no better than 1e-6 or so)."""
    x = np.array(x, dtype=complex)
    step = np.full(len(x), np.inf)
    if len(x) == 0:
        return x, step
    params = np.broadcast_to(np.asarray(p, complex), (len(x), system.n_cables))
    with np.errstate(all="ignore"):
        for _ in range(iterations):
            values = residuals(system, np.concatenate([x, np.ones((len(x), 1))], axis=1), params)
            _, jac = affine_evaluate(system, x, params)
            delta = batched_solve(jac, values[..., None])[..., 0]
            x = x - delta
            step = np.linalg.norm(delta, axis=1) / np.maximum(1.0, np.linalg.norm(x, axis=1))
    return x, step


#: roots larger than this (|h| below its inverse on the unit-norm point) are tracked and polished
#: in double-double by :func:`tracked` and :func:`polished`: below it double precision suffices
#: (the compiled tracker handles roots of size 1e4 with Jacobians of condition 1e10)
FAR = 1e4


def _far(x: np.ndarray) -> np.ndarray:
    return np.linalg.norm(x, axis=1) > FAR


def polished(system: QuadraticSystem, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Roots x (B, m) at squared lengths p polished by Newton's method: compiled, in double,
    except the roots beyond FAR, polished with residuals in double-double
    (:func:`polish_precisely`; a double-precision Newton step would move them by its noise)."""
    out = np.array(x, dtype=complex)
    far = _far(out)
    if not far.all():
        out[~far] = polish(system, out[~far], p)
    if far.any():
        out[far] = polish_precisely(system, out[far], p)[0]
    return out


def tracked(system: QuadraticSystem, roots: np.ndarray, p0: np.ndarray, p1: np.ndarray,
            settings: TrackSettings) -> PathEnds:
    """The roots (B, m) at p0 tracked to p1 (:func:`problem.equilibria.tracker.track`; p0, p1
    of shape (n,)), those beyond FAR with residuals in double-double (:func:`track_precisely`)
    only: each path is tracked once, by the arithmetic its size needs."""
    starts = np.concatenate([roots, np.ones((len(roots), 1))], axis=1)
    far = _far(roots)
    if not far.any():
        return track(system, starts, p0, p1, settings)
    parts = [(far, track_precisely(system, starts[far], p0, p1, settings))]
    if not far.all():
        parts.append((~far, track(system, starts[~far], p0, p1, settings)))
    fields = {}
    for field in ("points", "success", "steps", "reached"):
        values = getattr(parts[0][1], field)
        fields[field] = np.empty((len(roots), *values.shape[1:]), dtype=values.dtype)
        for rows, ends in parts:
            fields[field][rows] = getattr(ends, field)
    return PathEnds(**fields)

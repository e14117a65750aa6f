"""Residuals in double-double (problem.equilibria.precise) against exact rational arithmetic: on
points of size 1e5 whose length rows cancel to rounding (as at a root far out), the residual is
correct to its own rounding where the double-precision evaluation is noise; the homotopy through
a deformation's node systems equals the deformation's own homotopy (by its coefficients)."""

import dataclasses
from fractions import Fraction

import numpy as np

from problem.equilibria import precise
from problem.equilibria.deformation import PATH_DEGREE, _FormsHomotopy, _plain_forms
from problem.equilibria.polynomial import QuadraticSystem, quadratic_system
from problem.robot import load_robot


def _exact(value: complex) -> tuple[Fraction, Fraction]:
    return Fraction(value.real), Fraction(value.imag)


def _exact_residuals(system: QuadraticSystem, y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """F(y; p) of one point in exact rational arithmetic on the doubles' exact values, rounded once."""
    m = system.n_unknowns
    ey = [_exact(v) for v in y]

    def times(a, b):
        return a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0]

    out = np.zeros(m, complex)
    for e in range(m):
        real, imag = Fraction(0), Fraction(0)
        for u in range(m + 1):
            for v in range(m + 1):
                if system.forms[e, u, v] != 0:
                    term = times(_exact(complex(system.forms[e, u, v])), times(ey[u], ey[v]))
                    real, imag = real + term[0], imag + term[1]
        if e in system.length_rows:
            term = times(_exact(complex(p[list(system.length_rows).index(e)])), times(ey[m], ey[m]))
            real, imag = real - term[0], imag - term[1]
        out[e] = float(real) + 1j * float(imag)
    return out


def test_double_double_residuals_are_exact_where_double_precision_is_noise():
    robot = load_robot("camera4")  # spatial: every kind of row, complex forms on none
    system = quadratic_system(robot)
    rng = np.random.default_rng(3)
    m = system.n_unknowns
    y = (rng.normal(size=(3, m + 1)) + 1j * rng.normal(size=(3, m + 1))) * 1e5
    y[:, -1] = 1.0 + 0.5j
    # the squared lengths that put every length row on 0, in double: those rows then cancel to
    # their rounding, 1e-16 of terms of size 1e10, as at a root of size 1e5
    forms = np.einsum("bu,euv,bv->be", y, system.forms[system.length_rows], y)
    p = forms / (y[:, -1:] ** 2)
    ours = precise.residuals(system, y, p)
    plain, _ = system.evaluate(y, p)
    exact = np.array([_exact_residuals(system, y[b], p[b]) for b in range(len(y))])
    rows = system.length_rows
    assert np.max(np.abs(exact[:, rows])) < 1e-4 * np.max(np.abs(forms))  # the rows did cancel
    assert np.all(np.abs(ours - exact) <= 4e-16 * np.abs(exact) + 1e-300)
    assert np.max(np.abs(plain[:, rows] - exact[:, rows]) / np.abs(exact[:, rows])) > 1e-3  # double is noise there


def test_the_homotopy_through_node_systems_is_the_deformations_homotopy():
    """A path of geometries quadratic in sigma (paper's anchors moved on a complex curve):
    G through its PATH_DEGREE + 1 node systems by exact Lagrange weights equals G by the
    interpolated coefficients (numpy, double) to rounding, at random points and sigma."""
    paper = load_robot("paper")
    rng = np.random.default_rng(5)
    bend = rng.normal(size=paper.anchors.shape) + 1j * rng.normal(size=paper.anchors.shape)

    def system_at(sigma: float) -> QuadraticSystem:
        anchors = paper.anchors + sigma * (1 - sigma) * bend + sigma**2 * 0.3
        return quadratic_system(dataclasses.replace(paper, anchors=anchors))

    nodes = [system_at(float(s)) for s in np.linspace(0.0, 1.0, PATH_DEGREE + 1)]
    values = np.array([s.forms for s in nodes])
    coefficients = np.linalg.solve(np.vander(np.linspace(0.0, 1.0, len(nodes)), increasing=True),
                                   values.reshape(len(nodes), -1)).reshape(values.shape)
    target = nodes[-1]
    first = QuadraticSystem(coefficients[0], target.cables, target.n_cables, target.spatial)
    p = np.array([4.0, 5.0 + 1j, 6.0, 3.0 - 2j])
    inner = _FormsHomotopy(first, [_plain_forms(q, target) for q in coefficients[1:]], p)
    homotopy = precise.NodesHomotopy(inner, nodes, p)
    y = rng.normal(size=(6, target.n_unknowns + 1)) + 1j * rng.normal(size=(6, target.n_unknowns + 1))
    s = rng.uniform(size=6)
    idx = np.arange(6)
    ours, jac, _ = homotopy.evaluate(idx, y, s, derivative=False)
    theirs, inner_jac, _ = inner.evaluate(idx, y, s, derivative=False)
    assert np.max(np.abs(ours - theirs)) < 1e-10 * np.max(np.abs(theirs))
    assert np.array_equal(jac, inner_jac)
    at_target, _, _ = homotopy.evaluate(idx, y, np.ones(6), derivative=False)
    exact_target = np.array([_exact_residuals(target, y[b], p) for b in range(6)])
    assert np.max(np.abs(at_target - exact_target)) < 1e-14 * np.max(np.abs(exact_target))

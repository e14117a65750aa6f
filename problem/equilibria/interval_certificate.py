"""A proof per root: Krawczyk's test in outward-rounded interval arithmetic.

The oracle's count certificates (msolve's root count, the trace test) say that no root is
missing; they say nothing about a reported root itself. This module proves, for each reported
equilibrium, that a box around it holds exactly one exact real root of its cable subset's
polynomial system (:mod:`problem.equilibria.polynomial`), so every reported root is real and
isolated, and roots whose boxes are disjoint are distinct.

Krawczyk's operator for F(x) = 0 on a box X with centre m and a matrix Y ~ J(m)^-1 is

    K(X) = m - Y F(m) + (I - Y J(X)) (X - m),

where J(X) encloses the Jacobian over X. If K(X) lies strictly inside X, then F has exactly one
zero in X and J is nonsingular on X (Krawczyk 1969; uniqueness: Rump 1983). Every quantity is
enclosed in intervals whose ends are rounded outward (one step of :func:`numpy.nextafter` after
each rounded operation), so the test holds for the exact system, not only its floating-point
image.

The exact system: the forms are built by polynomial.py's own :func:`quadratic_system`, run on
the robot's numbers (its float coordinates, taken at their exact binary value) as exact
rationals (:class:`_Exact`), and each coefficient is then enclosed between the two nearest
floats; the squared lengths l_i^2 of the given (float) lengths are enclosed the same way. No
equation is written here a second time.

The box's centre is the reported equilibrium itself (x from its pose and tensions, as
:func:`problem.equilibria.polynomial.unknowns_from_z` maps it), so the exact root lies within
the box's radius of what a user reads; the radius starts at twice the Newton step from there
and is inflated a few times when the test fails.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from fractions import Fraction

import numpy as np

from ..robot import Robot
from .polynomial import QuadraticSystem, UnsupportedRobotError, quadratic_system, unknowns_from_z
from .solve import Equilibrium

#: the name of the test a certified root passed
KRAWCZYK = "krawczyk"
#: times a failed box is enlarged (to twice the extent of K(X) about the centre) and tested again
INFLATIONS = 6
#: a box whose half-width exceeds this times max(1, |x|) is not "small": the root is not certified
MAX_RELATIVE_RADIUS = 1e-6


def _down(values: np.ndarray) -> np.ndarray:
    """The next float below each value: a lower bound of the exact result a rounded operation approximated."""
    return np.nextafter(values, -np.inf)


def _up(values: np.ndarray) -> np.ndarray:
    """The next float above each value."""
    return np.nextafter(values, np.inf)


@dataclass(frozen=True)
class Interval:
    """Arrays of intervals [lo, hi] (same shape, broadcasting as numpy does) with outward-rounded
    arithmetic: every result encloses every exact result of its operands' points."""

    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def point(cls, values) -> Interval:
        """Degenerate intervals [v, v] of floats (exact)."""
        values = np.asarray(values, dtype=float)
        return cls(values, values)

    @property
    def is_point(self) -> bool:
        """Degenerate intervals (one array for both ends), multiplied with two products, not four."""
        return self.lo is self.hi

    def __getitem__(self, index) -> Interval:
        lo = self.lo[index]
        return Interval(lo, lo if self.is_point else self.hi[index])

    def __add__(self, other: Interval) -> Interval:
        return Interval(_down(self.lo + other.lo), _up(self.hi + other.hi))

    def __sub__(self, other: Interval) -> Interval:
        return Interval(_down(self.lo - other.hi), _up(self.hi - other.lo))

    def __mul__(self, other: Interval) -> Interval:
        if self.is_point and not other.is_point:
            return other * self
        products = [self.lo * other.lo, self.hi * other.lo]
        if not other.is_point:
            products += [self.lo * other.hi, self.hi * other.hi]
        return Interval(_down(functools.reduce(np.minimum, products)), _up(functools.reduce(np.maximum, products)))

    def sum(self, axis: int) -> Interval:
        """The sum along ``axis``, added one term at a time with each partial sum rounded outward
        (numpy's own sums reorder and round to nearest)."""
        lo, hi = np.moveaxis(self.lo, axis, 0), np.moveaxis(self.hi, axis, 0)
        total = Interval(lo[0], hi[0])
        for k in range(1, len(lo)):
            total = total + Interval(lo[k], hi[k])
        return total

    @property
    def magnitude(self) -> np.ndarray:
        """max |v| over each interval (exact)."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))


class _Exact(Fraction):
    """A rational that stays exact when mixed with floats (a float operand is taken at its exact
    binary value), so that polynomial.py's float code computes exact coefficients with it."""


def _exact_operation(name: str):
    """``Fraction``'s operator ``name`` with float operands made exact and the result kept an _Exact."""
    base = getattr(Fraction, name)

    def operation(self, other):
        if isinstance(other, float):
            other = Fraction(other)
        elif not isinstance(other, (int, Fraction)):
            return NotImplemented  # e.g. an array: numpy then applies the operator elementwise
        return _Exact(base(self, other))

    return operation


for _name in ("__add__", "__radd__", "__sub__", "__rsub__", "__mul__", "__rmul__", "__truediv__", "__rtruediv__"):
    setattr(_Exact, _name, _exact_operation(_name))
_Exact.__neg__ = lambda self: _Exact(-Fraction(self))
_Exact.__pos__ = lambda self: self
_Exact.__abs__ = lambda self: _Exact(abs(Fraction(self)))


def _exact_array(values: np.ndarray) -> np.ndarray:
    """An object array of the exact values of floats."""
    return np.array([_Exact(float(v)) for v in np.ravel(values)], dtype=object).reshape(np.shape(values))


def _enclose(exact: np.ndarray) -> Interval:
    """The tightest float intervals around exact rationals (object array)."""
    nearest = exact.astype(float)
    above = np.array([Fraction(float(a)) > b for a, b in zip(nearest.ravel(), exact.ravel(), strict=True)])
    below = np.array([Fraction(float(a)) < b for a, b in zip(nearest.ravel(), exact.ravel(), strict=True)])
    shape = exact.shape
    return Interval(np.where(above.reshape(shape), _down(nearest), nearest),
                    np.where(below.reshape(shape), _up(nearest), nearest))


@functools.lru_cache(maxsize=16)
def exact_forms(robot: Robot) -> tuple[QuadraticSystem, QuadraticSystem]:
    """The robot's all-taut system with its forms rounded down and rounded up: between them lie
    the exact coefficients of :func:`quadratic_system` on the robot's numbers (computed once per
    robot, in rational arithmetic, a fraction of a second)."""
    exact_robot = replace(robot, anchors=_exact_array(robot.anchors), attachments=_exact_array(robot.attachments),
                          center_of_gravity=_exact_array(robot.center_of_gravity))
    system = quadratic_system(exact_robot)
    bounds = _enclose(np.asarray(system.forms, dtype=object))
    return replace(system, forms=bounds.lo), replace(system, forms=bounds.hi)


def affine_forms(robot: Robot, cables: tuple[int, ...], lengths: np.ndarray) -> Interval:
    """Intervals around the affine system of ``cables`` taut at ``lengths`` (m, m + 1, m + 1): row
    e is F_e(x) = y^T A_e y with y = (x, 1), as :meth:`QuadraticSystem.affine_rows` forms it."""
    lower, upper = exact_forms(robot)
    squared = Interval.point(lengths) * Interval.point(lengths)
    lo = lower.with_cables(cables).affine_rows(squared.hi)
    hi = upper.with_cables(cables).affine_rows(squared.lo)
    return Interval(_down(lo), _up(hi))  # the rounded subtraction of p in the taut rows


def _values(forms: Interval, y: Interval) -> Interval:
    """F (B, m) of affine forms (B, m, m + 1, m + 1) at points or boxes y (B, m + 1)."""
    linear = (forms * y[:, None, None, :]).sum(-1)
    return (linear * y[:, None, :]).sum(-1)


def _jacobian(forms: Interval, y: Interval) -> Interval:
    """dF/dx (B, m, m) = 2 A_e[:m] y over points or boxes y (the forms are symmetric)."""
    m = forms.lo.shape[1]
    linear = (forms[:, :, :m, :] * y[:, None, None, :]).sum(-1)
    return linear * Interval.point(2.0)


def _homogeneous(box: Interval) -> Interval:
    """y = (x, 1) of boxes x (B, m)."""
    one = np.ones((len(box.lo), 1))
    return Interval(np.hstack([box.lo, one]), np.hstack([box.hi, one]))


def _inverses(matrices: np.ndarray) -> np.ndarray:
    """The inverse of each (B, m, m) matrix; NaN where one is singular or not finite."""
    out = np.full_like(matrices, np.nan)
    for k, matrix in enumerate(matrices):
        if np.all(np.isfinite(matrix)):
            try:
                out[k] = np.linalg.inv(matrix)
            except np.linalg.LinAlgError:
                pass
    return out


def krawczyk(forms: Interval, centres: np.ndarray, radii: np.ndarray,
             inverse: np.ndarray) -> tuple[np.ndarray, Interval, Interval]:
    """Krawczyk's test on the boxes centres +- radii (B, m) of the systems ``forms``.

    Parameters
    ----------
    forms
        Affine forms (B, m, m + 1, m + 1), as :func:`affine_forms`.
    centres, radii
        Each box's centre m and half-widths (>= 0).
    inverse
        Y (B, m, m), approximate inverses of the Jacobians at the centres (any matrix is sound:
        a poor one only makes the test fail).

    Returns
    -------
    passed
        (B,) True where K(X) lies strictly inside X: X holds exactly one zero of F.
    box, image
        The boxes X and K(X), rounded outward.
    """
    box = Interval(_down(centres - radii), _up(centres + radii))
    at_centre = _values(forms, _homogeneous(Interval.point(centres)))
    jacobian = _jacobian(forms, _homogeneous(box))
    y = Interval.point(inverse)
    newton = Interval.point(centres) - (y * at_centre[:, None, :]).sum(-1)
    contraction = Interval.point(np.eye(centres.shape[1])) - (y[:, :, :, None] * jacobian[:, None, :, :]).sum(2)
    offset = (box - Interval.point(centres)).magnitude
    spread = Interval.point(_up(contraction.magnitude * offset[:, None, :])).sum(-1).hi  # |I - Y J(X)| |X - m|
    image = Interval(_down(newton.lo - spread), _up(newton.hi + spread))
    with np.errstate(invalid="ignore"):
        passed = np.all((image.lo > box.lo) & (image.hi < box.hi), axis=1)
    return passed, box, image


@dataclass(frozen=True)
class RootCertificate:
    """What the interval test proved about one root.

    ``unique`` is True when ``test`` (KRAWCZYK) passed: the box [lo, hi] of the unknowns
    x = (X, r1, r2, [r3], t) holds exactly one exact root of the root's subset system, and
    ``radius`` is the box's largest half-width; otherwise ``test`` is None and ``reason`` says why.
    """

    test: str | None
    unique: bool
    radius: float
    lo: np.ndarray
    hi: np.ndarray
    reason: str = ""


def _midpoint_jacobians(forms: Interval, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """J(m) and F(m) in floating point (only to choose Y and the first radius)."""
    mid = 0.5 * (forms.lo + forms.hi)
    y = np.hstack([centres, np.ones((len(centres), 1))])
    linear = np.einsum("beuv,bv->beu", mid, y)
    return 2.0 * linear[:, :, :-1], np.einsum("beu,bu->be", linear, y)


def certify_points(forms: Interval, centres: np.ndarray) -> list[RootCertificate]:
    """Krawczyk's test around each centre (B, m), the box inflated up to INFLATIONS times.

    The first half-widths are twice the Newton step |Y F(m)| (plus a few ulps of m, so that a
    coordinate the step leaves alone still has room); after a failure the box becomes twice the
    extent of K(X) about m. A box larger than MAX_RELATIVE_RADIUS max(1, |m|) is given up.
    """
    jacobian, value = _midpoint_jacobians(forms, centres)
    inverse = _inverses(jacobian)
    step = np.abs(np.einsum("bij,bj->bi", inverse, value))
    radii = 2.0 * step + 8.0 * np.finfo(float).eps * np.abs(centres) + np.finfo(float).tiny
    limit = MAX_RELATIVE_RADIUS * np.maximum(1.0, np.max(np.abs(centres), axis=1))
    done = np.zeros(len(centres), dtype=bool) | ~np.all(np.isfinite(inverse), axis=(1, 2))
    found: dict[int, RootCertificate] = {}
    for _ in range(INFLATIONS + 1):
        todo = np.flatnonzero(~done)
        if not len(todo):
            break
        passed, box, image = krawczyk(forms[todo], centres[todo], radii[todo], inverse[todo])
        for k, index in enumerate(todo):
            if passed[k]:
                found[index] = RootCertificate(KRAWCZYK, True, float(np.max(box.hi[k] - box.lo[k]) / 2),
                                               box.lo[k], box.hi[k])
        extent = np.maximum(centres[todo] - image.lo, image.hi - centres[todo])
        with np.errstate(invalid="ignore"):
            radii[todo] = np.where(np.isfinite(extent), 2.0 * np.maximum(extent, radii[todo]), np.inf)
        done[todo] = passed | ~(np.max(radii[todo], axis=1) <= limit[todo])
    return [found.get(index) or _failure(inverse[index], radii[index], limit[index], centres[index])
            for index in range(len(centres))]


def _failure(inverse: np.ndarray, radii: np.ndarray, limit: float, centre: np.ndarray) -> RootCertificate:
    """The certificate of a root whose test did not pass, with the reason."""
    if not np.all(np.isfinite(inverse)):
        reason = "the Jacobian at the root is singular: the root is not isolated or is a multiple root"
    elif not np.max(radii) <= limit:
        reason = (f"K(X) not inside X before the box outgrew {limit:.1e}: the root is singular "
                  "(e.g. a double root) or too ill-conditioned for double precision")
    else:
        reason = f"K(X) not inside X after {INFLATIONS} inflations of the box"
    return RootCertificate(None, False, float("nan"), centre, centre, reason)


def centre_of(robot: Robot, root: Equilibrium, lengths: np.ndarray) -> tuple[tuple[int, ...], np.ndarray]:
    """The taut cables of an equilibrium and its unknowns x, the centre of its box."""
    cables = tuple(i for i, taut in enumerate(root.taut) if taut)
    lower, _ = exact_forms(robot)
    return cables, unknowns_from_z(lower, robot, root.z, lengths)


def certify_equilibria(robot: Robot, lengths: np.ndarray, roots: list[Equilibrium]) -> list[RootCertificate]:
    """One certificate per equilibrium of ``robot`` at ``lengths``, each for its own taut-cable subset.

    Parameters
    ----------
    robot
        A robot the oracle covers (:func:`problem.equilibria.polynomial.check_supported`).
    lengths
        The cable lengths (m) the equilibria are of.
    roots
        Equilibria, e.g. ``all_equilibria(robot, lengths).solutions``.

    Returns
    -------
    list of RootCertificate
        In the order of ``roots``.
    """
    if not roots:
        return []
    try:
        exact_forms(robot)
    except UnsupportedRobotError as exc:  # e.g. elastic cables or pulleys: not this polynomial system's roots
        reason = f"interval certificates cover the ideal-cable polynomial system only ({exc})"
        return [RootCertificate(None, False, float("nan"), np.zeros(0), np.zeros(0), reason) for _ in roots]
    lengths = np.asarray(lengths, dtype=float)
    subsets, centres = zip(*(centre_of(robot, root, lengths) for root in roots), strict=True)
    per_subset = {cables: affine_forms(robot, cables, lengths) for cables in set(subsets)}
    forms = Interval(np.stack([per_subset[c].lo for c in subsets]), np.stack([per_subset[c].hi for c in subsets]))
    return certify_points(forms, np.array(centres))


def distinct(roots: list[Equilibrium], certificates: list[RootCertificate]) -> bool:
    """Every certified root is a different exact root: the boxes of roots of one taut-cable
    subset (one system) are pairwise disjoint."""
    boxes: dict[tuple[bool, ...], list[RootCertificate]] = {}
    for root, certificate in zip(roots, certificates, strict=True):
        if certificate.unique:
            boxes.setdefault(root.taut, []).append(certificate)
    return all(
        np.any((a.hi < b.lo) | (b.hi < a.lo))
        for same in boxes.values() for i, a in enumerate(same) for b in same[i + 1:]
    )


def radii_record(robot: Robot, lengths: np.ndarray, certificate: RootCertificate) -> dict[str, object]:
    """A certificate as JSON: ``test``, ``unique``, ``radius`` (the box's largest half-width in the
    unknowns x), ``position_radius`` (m), ``rotation_radius`` (entries of R), ``tension_radius``
    (N, from t_i = f_i / (l_i m g)) and ``reason`` (why it failed, or "")."""
    if not certificate.unique:
        return dict(test=None, unique=False, radius=None, position_radius=None, rotation_radius=None,
                    tension_radius=None, reason=certificate.reason)
    half = (certificate.hi - certificate.lo) / 2
    n = robot.n_cables
    return dict(test=certificate.test, unique=True, radius=certificate.radius, position_radius=float(np.max(half[:3])),
                rotation_radius=float(np.max(half[3:-n])),
                tension_radius=float(np.max(half[-n:] * np.asarray(lengths) * robot.weight)), reason="")

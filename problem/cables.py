"""Real cables: swivel pulleys and elastic cables, written once against the ops namespace.

A robot without ``[cables]`` or ``[[pulleys]]`` has ideal cables to point anchors and never
reaches this module's geometry (its equations stay those of :mod:`problem.equations`, to the
bit). The models (docs/model.md, "Cable models"):

* **Swivel pulley** (one per cable, replacing its anchor): with x = reference, z = axis,
  y = z x x and p = (x.(A - D), y.(A - D), z.(A - D)) for the attachment A (world):
  sigma = atan2(p_y, p_x), rho = |(p_x, p_y)|, a = rho - r, b = p_z, free span
  l_f = sqrt(a^2 + b^2 - r^2), leave direction t = (r a - l_f b, l_f a + r b) / (a^2 + b^2),
  wrap beta = pi - atan2(t_1, t_0) in [0, 2 pi), paid-out length l = l_f + r beta; the cable
  pulls A towards the leave point T = D + r u + r (t_0 u + t_1 z), u = cos(sigma) x + sin(sigma) y.
  With r = 0, T = D and l = |A - D|: the point anchor.
* **Elastic**: the given (paid-out, unstrained) length is l_given = l_stretched / (1 + f / EA),
  l_stretched the geometric length above; EA = inf is the ideal cable.

Every function works on components (see :mod:`problem.ops`): a per-cable value is one entry per
candidate and cable, so numpy batches and CasADi graphs come from this one source.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

#: the cable models a robot file may name in ``[cables] model``
MODELS = ("ideal", "elastic")


@dataclass(frozen=True, eq=False)
class Pulleys:
    """One swivel pulley per cable, in cable order (docs/model.md).

    Parameters
    ----------
    points
        D, where each cable enters its groove, on the swivel axis (world), shape (n, 3), m.
    axes
        Unit swivel axes, the direction the cable runs in as it reaches D, shape (n, 3).
    references
        Unit vectors orthogonal to the axes, each swivel angle's zero direction, shape (n, 3).
    radii
        Pulley radii r, shape (n,), m.
    """

    points: np.ndarray
    axes: np.ndarray
    references: np.ndarray
    radii: np.ndarray

    @property
    def normals(self) -> np.ndarray:
        """y = axis x reference, the third axis of each pulley's frame, shape (n, 3)."""
        return np.cross(self.axes, self.references)


@dataclass(frozen=True, eq=False)
class CableModel:
    """The physics of a robot's cables: ``model`` ("ideal" or "elastic") and, for elastic
    cables, each cable's axial stiffness EA (N), shape (n,)."""

    model: str = "ideal"
    stiffness: np.ndarray | None = None

    @property
    def elastic(self) -> bool:
        """Whether the given lengths are unstrained lengths of stretching cables."""
        return self.model == "elastic"


IDEAL = CableModel()


def is_ideal(robot: Any) -> bool:
    """Whether ``robot`` has inextensible cables to point anchors (today's equations, bit for bit)."""
    return robot.pulleys is None and not robot.cables.elastic


def with_cables(cables: CableModel, pulleys: Pulleys | None, keep: list[int]) -> dict[str, Any]:
    """The ``cables`` and ``pulleys`` fields of a robot that keeps only the cables ``keep`` (a
    sub-robot of taut cables, :mod:`problem.slack`), for :func:`dataclasses.replace`."""
    stiffness = None if cables.stiffness is None else cables.stiffness[keep]
    kept = None if pulleys is None else Pulleys(
        pulleys.points[keep], pulleys.axes[keep], pulleys.references[keep], pulleys.radii[keep]
    )
    return dict(cables=CableModel(cables.model, stiffness), pulleys=kept)


def _dot(a: tuple, b: tuple) -> Any:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _frame(ops, pulleys: Pulleys) -> tuple[tuple, tuple, tuple, tuple, Any]:
    """D, x (reference), y (normal), z (axis) as per-cable component triples, and r."""
    def triple(values: np.ndarray) -> tuple:
        return tuple(ops.cables(values[:, k]) for k in range(3))

    return (triple(pulleys.points), triple(pulleys.references), triple(pulleys.normals), triple(pulleys.axes),
            ops.cables(pulleys.radii))


def pulley_geometry(ops, pulleys: Pulleys, attached: tuple) -> dict[str, Any]:
    """Swivel-pulley kinematics of every cable at attachment points ``attached`` (world components).

    Parameters
    ----------
    ops
        :class:`problem.ops.NumpyOps` or :class:`problem.ops.CasadiOps`.
    pulleys
        The robot's pulleys.
    attached
        A = X + R B per cable, a triple of per-cable components (world, m).

    Returns
    -------
    dict
        ``length`` (paid-out length l_f + r beta), ``span`` (l_f), ``swivel`` (sigma),
        ``wrap`` (beta), ``pull`` (T - A, the free span's vector from A to the leave point).
    """
    point, x, y, z, r = _frame(ops, pulleys)
    d = tuple(attached[k] - point[k] for k in range(3))
    px, py, pz = _dot(x, d), _dot(y, d), _dot(z, d)
    rho = ops.sqrt(px * px + py * py)
    a, b = rho - r, pz
    s2 = a * a + b * b
    span = ops.sqrt(s2 - r * r)
    t0, t1 = (r * a - span * b) / s2, (span * a + r * b) / s2
    wrap = math.pi - ops.atan2(t1, t0)
    cos_s, sin_s = px / rho, py / rho  # cos(sigma), sin(sigma) without the angle itself
    u = tuple(cos_s * x[k] + sin_s * y[k] for k in range(3))
    leave = tuple(point[k] + r * (1 + t0) * u[k] + r * t1 * z[k] for k in range(3))
    return dict(length=span + r * wrap, span=span, swivel=ops.atan2(py, px), wrap=wrap,
                pull=tuple(leave[k] - attached[k] for k in range(3)))


def pull_directions(ops, robot: Any, anchor_vectors: tuple, attached: tuple) -> tuple[Any, tuple]:
    """Geometric (stretched) length and unit pull direction of every cable.

    Parameters
    ----------
    ops
        The ops namespace.
    robot
        The robot (its ``pulleys`` may be None: point anchors).
    anchor_vectors
        P_i - A_i per cable (world components), used for point anchors.
    attached
        A_i = X + R B_i per cable (world components), used for pulleys.

    Returns
    -------
    length, unit
        The stretched length (pulley: arc plus free span) and the unit vector along which the
        cable pulls the platform at A.
    """
    if robot.pulleys is None:
        length = ops.sqrt(_dot(anchor_vectors, anchor_vectors))
        return length, tuple(anchor_vectors[k] / length for k in range(3))
    geometry = pulley_geometry(ops, robot.pulleys, attached)
    span = geometry["span"]
    return geometry["length"], tuple(geometry["pull"][k] / span for k in range(3))


def given_length(ops, robot: Any, stretched: Any, tensions: Any) -> Any:
    """The paid-out (unstrained) length a cable of tension f has at stretched length l:
    l / (1 + f / EA) for elastic cables, l itself for inextensible ones."""
    if not robot.cables.elastic:
        return stretched
    return stretched / (1 + tensions / ops.cables(robot.cables.stiffness))

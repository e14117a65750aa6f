"""Real cables: swivel pulleys, elastic and sagging cables, written once against the ops namespace.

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
* **Sagging** (Irvine's elastic catenary, point anchors): each cable carries a horizontal force
  H >= 0 and a vertical force V at its anchor end. With w the weight per unstrained metre (N/m),
  L0 the given (unstrained) length and (h, v) the anchor's horizontal distance and height above
  the attachment, h = H L0 / EA + (H / w) [asinh(V / H) - asinh((V - w L0) / H)] and
  v = (V L0 - w L0^2 / 2) / EA + (1 / w) [sqrt(H^2 + V^2) - sqrt(H^2 + (V - w L0)^2)]; the cable
  pulls the platform with H towards the anchor horizontally and V - w L0 upwards, so its tension
  at the attachment is sqrt(H^2 + (V - w L0)^2).

Every function works on components (see :mod:`problem.ops`): a per-cable value is one entry per
candidate and cable, so numpy batches and CasADi graphs come from this one source.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

#: the cable models a robot file may name in ``[cables] model``
MODELS = ("ideal", "elastic", "sagging")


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
    """The physics of a robot's cables: ``model`` ("ideal", "elastic" or "sagging"), each cable's
    axial stiffness EA (N), shape (n,), for elastic and sagging cables, and each cable's mass per
    unstrained metre (kg/m), shape (n,), for sagging ones."""

    model: str = "ideal"
    stiffness: np.ndarray | None = None
    weight: np.ndarray | None = None

    @property
    def elastic(self) -> bool:
        """Whether the given lengths are unstrained lengths of straight stretching cables."""
        return self.model == "elastic"

    @property
    def sagging(self) -> bool:
        """Whether the cables are elastic catenaries, with unknowns H and V per cable."""
        return self.model == "sagging"


IDEAL = CableModel()


def is_ideal(robot: Any) -> bool:
    """Whether ``robot`` has inextensible cables to point anchors (today's equations, bit for bit)."""
    return robot.pulleys is None and robot.cables.model == "ideal"


def with_cables(cables: CableModel, pulleys: Pulleys | None, keep: list[int]) -> dict[str, Any]:
    """The ``cables`` and ``pulleys`` fields of a robot that keeps only the cables ``keep`` (a
    sub-robot of taut cables, :mod:`problem.slack`), for :func:`dataclasses.replace`."""
    stiffness = None if cables.stiffness is None else cables.stiffness[keep]
    weight = None if cables.weight is None else cables.weight[keep]
    kept = None if pulleys is None else Pulleys(
        pulleys.points[keep], pulleys.axes[keep], pulleys.references[keep], pulleys.radii[keep]
    )
    return dict(cables=CableModel(cables.model, stiffness, weight), pulleys=kept)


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


def catenary_span(ops, horizontal: Any, vertical: Any, length: Any, stiffness: Any, weight: Any) -> tuple[Any, Any]:
    """Irvine's elastic catenary: where a cable's anchor end lies relative to its attachment.

    Parameters
    ----------
    ops
        The ops namespace.
    horizontal, vertical
        H > 0 and V, the force the anchor exerts on the cable (N), per cable.
    length
        L0, the unstrained length (m), per cable.
    stiffness
        EA (N), per cable.
    weight
        w, the weight per unstrained metre (N/m, > 0), per cable.

    Returns
    -------
    h, v
        The anchor's horizontal distance from the attachment and its height above it (m).
    """
    low = vertical - weight * length  # the vertical force at the attachment end
    h = horizontal * length / stiffness + horizontal / weight * (
        ops.asinh(vertical / horizontal) - ops.asinh(low / horizontal))
    top, bottom = ops.sqrt(horizontal * horizontal + vertical * vertical), ops.sqrt(horizontal * horizontal + low * low)
    v = (vertical * length - weight * length * length / 2) / stiffness + (top - bottom) / weight
    return h, v


def attachment_tension(ops, horizontal: Any, vertical: Any, length: Any, weight: Any) -> Any:
    """A sagging cable's tension at the attachment, sqrt(H^2 + (V - w L0)^2) (N)."""
    low = vertical - weight * length
    return ops.sqrt(horizontal * horizontal + low * low)

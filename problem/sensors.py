"""Sensors beyond the cable lengths: their measurement models, their noise, and the weighted
estimation problem they make (docs/sensors.md).

A sensor set names some of :data:`SENSORS`, always with ``lengths``; each sensor measures one or
more *quantities* (:data:`QUANTITIES`) of the unknowns z = [X, theta, phi, psi, f]:

* ``lengths``: the paid-out cable lengths, through the robot's cable model (m, one per cable);
* ``swivel``, ``wrap``: each pulley's swivel angle sigma and wrap angle beta
  (:func:`problem.cables.pulley_geometry`; rad, one per cable; robots with pulleys only);
* ``inclinometer``: ``roll`` and ``pitch``, ``yaw`` (an AHRS): the ZYX Tait-Bryan angles of the
  platform, R = Rz(yaw) Ry(pitch) Rx(roll) with R = Rx(theta) Ry(phi) Rz(psi) of the model, so
  roll = atan2(R21, R22), pitch = atan2(-R20, sqrt(R21^2 + R22^2)) (both from R's third row,
  the world's vertical in the platform frame: what an inclinometer senses of gravity) and
  yaw = atan2(R10, R00) (the heading of the platform's x axis from the world's X axis about the
  vertical); rad, continuous except at pitch = +-pi/2;
* ``loads``: the cable tensions at the attachments, the unknowns f (N, one per cable).

The estimation residual stacks every measured quantity's difference (model minus measurement,
an angle's wrapped into (-pi, pi] by atan2(sin d, cos d), so it is smooth across +-pi) divided by
its standard deviation, in the order of :data:`QUANTITY_ORDER`, then the 6 balance equations
weighted as exact: divided by BALANCE_TOLERANCE m g (N for the force, N m for the moment, about
the platform origin). It is written once against the ops namespace (:mod:`problem.ops`), so numpy
batches and CasADi graphs (and AD) come from this one source.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping, Sequence

import casadi as ca
import numpy as np

from . import cables, equations
from .errors import CdprError
from .input_files import read_text
from .keys import check_keys, did_you_mean, missing_key_message
from .ops import CasadiOps, NumpyOps
from .robot import Robot

#: the sensors a set may name, in the order a set's label lists them
SENSORS = ("lengths", "swivel", "wrap", "inclinometer", "yaw", "loads")
#: the quantities each sensor measures
QUANTITIES = {
    "lengths": ("lengths",), "swivel": ("swivel",), "wrap": ("wrap",),
    "inclinometer": ("roll", "pitch"), "yaw": ("yaw",), "loads": ("loads",),
}
#: the order of the quantities in a measurement vector and in the weighted residual
QUANTITY_ORDER = ("lengths", "swivel", "wrap", "roll", "pitch", "yaw", "loads")
#: quantities with one value per cable (the others have one per pose)
PER_CABLE = frozenset({"lengths", "swivel", "wrap", "loads"})
#: quantities that are angles (rad inside, degrees in a noise file; differences wrapped)
ANGLES = frozenset({"swivel", "wrap", "roll", "pitch", "yaw"})
#: sensors that need the robot's pulleys
PULLEY_SENSORS = frozenset({"swivel", "wrap"})
#: the balance rows' standard deviation, as a fraction of m g (N for the force, N m for the moment):
#: far below any sensor's effect on the balance (the estimate is an equilibrium to about 1e-4 m g), and
#: loose enough that scipy's trust-region solver still converges on the weighted problem (at 1e-5 m g it often
#: does not in 400 evaluations on irma4u; at 1e-4 it does in about 40)
BALANCE_TOLERANCE = 1e-4
#: the keys of a noise file's table (one table per sensor, named by the sensor)
NOISE_KEYS = ("sigma", "bias", "step")
#: each quantity's unit in a noise file
FILE_UNITS = {"lengths": "m", "loads": "N", **{q: "deg" for q in ANGLES}}


class SensorError(CdprError):
    """A sensor set, a noise file or a measurement is malformed; the message names it."""


def parse_sensors(text: str | Sequence[str]) -> tuple[str, ...]:
    """A sensor set from its comma-separated names (``lengths,swivel,inclinometer``).

    Parameters
    ----------
    text
        The names, comma-separated or as a sequence, in any order.

    Returns
    -------
    tuple of str
        The names in :data:`SENSORS` order.

    Raises
    ------
    SensorError
        An unknown name (the nearest known one named), a repeated name, or a set without ``lengths``.
    """
    names = [name.strip() for name in (text.split(",") if isinstance(text, str) else text)]
    for name in names:
        if name not in SENSORS:
            hint = did_you_mean(name, SENSORS) or f" (sensors: {', '.join(SENSORS)})"
            raise SensorError(f"unknown sensor {name!r}{hint}")
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise SensorError(f"sensor {repeated[0]!r} is named twice")
    if "lengths" not in names:
        raise SensorError("a sensor set must include 'lengths' (the direct kinematics starts from them)")
    return tuple(name for name in SENSORS if name in names)


def label(sensors: Sequence[str]) -> str:
    """The sensor set's name in a run row: its sensors joined by '+' (``lengths+swivel``)."""
    return "+".join(sensors)


def quantities(sensors: Sequence[str]) -> tuple[str, ...]:
    """The quantities a sensor set measures, in :data:`QUANTITY_ORDER`."""
    measured = {q for sensor in sensors for q in QUANTITIES[sensor]}
    return tuple(q for q in QUANTITY_ORDER if q in measured)


def check_robot(robot: Robot, sensors: Sequence[str]) -> None:
    """Refuse a sensor set the robot cannot carry (swivel or wrap angles without pulleys).

    Raises
    ------
    SensorError
        Naming the sensor and the robot (sagging cables: not covered yet).
    """
    if getattr(robot.cables, "sagging", False):
        raise SensorError(f"robot '{robot.name}' has sagging cables, which the sensor models do not cover yet")
    lacking = [s for s in sensors if s in PULLEY_SENSORS]
    if lacking and robot.pulleys is None:
        raise SensorError(f"robot '{robot.name}' has no pulleys, so no {lacking[0]} angles to measure")


def quantity_size(quantity: str, n_cables: int) -> int:
    """How many values a quantity has: n for a per-cable one, else 1."""
    return n_cables if quantity in PER_CABLE else 1


def _tait_bryan(ops, rot: Any) -> dict[str, Any]:
    """roll, pitch, yaw (ZYX Tait-Bryan) of a rotation given as components (module docstring)."""
    r20, r21, r22 = rot[2]
    return dict(
        roll=ops.atan2(r21, r22),
        pitch=ops.atan2(-r20, ops.sqrt(r21 * r21 + r22 * r22)),
        yaw=ops.atan2(rot[1][0], rot[0][0]),
    )


def predicted(ops, robot: Robot, pose: Sequence[Any], tensions: Any, measured: Sequence[str]) -> dict[str, Any]:
    """Each quantity's model value at (pose, tensions), as components (see :mod:`problem.ops`).

    Parameters
    ----------
    ops
        :class:`~problem.ops.NumpyOps` or :class:`~problem.ops.CasadiOps`.
    robot
        The robot (with pulleys when ``swivel`` or ``wrap`` is asked for).
    pose, tensions
        The pose components (X, Y, Z, theta, phi, psi) and the per-cable tensions.
    measured
        The quantities wanted (names of :data:`QUANTITY_ORDER`).

    Returns
    -------
    dict
        Quantity -> its value: per-cable components for lengths, swivel, wrap and loads, pose
        components for roll, pitch and yaw.
    """
    out: dict[str, Any] = {}
    if "lengths" in measured:
        out["lengths"] = equations.given_lengths(ops, robot, pose, tensions)
    if {"swivel", "wrap"} & set(measured):
        geometry = cables.pulley_geometry(ops, robot.pulleys, equations.attachment_points(ops, robot, pose))
        out.update({q: geometry[q] for q in ("swivel", "wrap") if q in measured})
    if {"roll", "pitch", "yaw"} & set(measured):
        angles = _tait_bryan(ops, equations.rotation(ops, *pose[3:6]))
        out.update({q: angles[q] for q in ("roll", "pitch", "yaw") if q in measured})
    if "loads" in measured:
        out["loads"] = tensions
    return out


def measure(robot: Robot, z: np.ndarray, sensors: Sequence[str]) -> dict[str, np.ndarray]:
    """The noise-free readings of a sensor set at z (one vector, shape (6 + n,)).

    Returns
    -------
    dict
        Quantity -> values in SI units (m, rad, N): shape (n,) per cable, () per pose.
    """
    check_robot(robot, sensors)
    z = np.asarray(z, dtype=float).reshape(1, -1)
    values = predicted(NumpyOps, robot, [z[:, k : k + 1] for k in range(6)], z[:, 6:], quantities(sensors))
    return {q: np.asarray(v, dtype=float).reshape(-1) if q in PER_CABLE else np.asarray(float(np.ravel(v)[0]))
            for q, v in values.items()}


@dataclass(frozen=True)
class Noise:
    """The noise of one sensor's readings, in SI units (m, rad, N).

    A reading is ``step * round((true + bias + e) / step)`` with e ~ N(0, sigma^2) (no rounding
    when ``step`` is 0). An estimator that does not know the bias weights the reading by
    :attr:`effective_sigma`, which adds the rounding's variance step^2 / 12.
    """

    sigma: float
    bias: float = 0.0
    step: float = 0.0

    @property
    def effective_sigma(self) -> float:
        """sqrt(sigma^2 + step^2 / 12): the reading's standard deviation about true + bias."""
        return math.sqrt(self.sigma**2 + self.step**2 / 12)


def _noise_table(table: Any, sensor: str, where: str) -> Noise:
    """One sensor's table of a noise file, converted to SI units."""
    where = f"{where} [{sensor}]"
    if not isinstance(table, Mapping):
        raise SensorError(f"{where} must be a table with {', '.join(NOISE_KEYS)}")
    check_keys(table, NOISE_KEYS, where, SensorError)
    if "sigma" not in table:
        raise SensorError(missing_key_message("sigma", table, NOISE_KEYS, where))
    unit = FILE_UNITS[QUANTITIES[sensor][0]]
    scale = math.pi / 180 if unit == "deg" else 1.0
    values = {}
    for key in NOISE_KEYS:
        value = table.get(key, 0.0)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise SensorError(f"{where}: {key} must be a finite number ({unit}), got {value!r}")
        if key != "bias" and value < 0:
            raise SensorError(f"{where}: {key} must not be negative, got {value!r}")
        values[key] = float(value) * scale
    noise = Noise(**values)
    if noise.effective_sigma == 0:
        raise SensorError(f"{where}: sigma and step are both 0, so its readings would weigh infinitely")
    return noise


def parse_noise(data: Mapping, sensors: Sequence[str], where: str = "noise file") -> dict[str, Noise]:
    """Each sensor's noise from a parsed noise file (one table per sensor, docs/sensors.md).

    Parameters
    ----------
    data
        The parsed TOML.
    sensors
        The sensor set; each of its sensors must have a table (others may be there, unused).
    where
        How messages name the file.

    Returns
    -------
    dict
        Sensor -> :class:`Noise` in SI units.

    Raises
    ------
    SensorError
        An unknown table or key (the nearest known named), a missing table or sigma, a bad number.
    """
    check_keys(data, SENSORS, where, SensorError, what="table")
    missing = [s for s in sensors if s not in data]
    if missing:
        raise SensorError(missing_key_message(missing[0], data, SENSORS, where, kind="table"))
    return {sensor: _noise_table(data[sensor], sensor, where) for sensor in sensors}


def read_noise(path: str | Path, sensors: Sequence[str]) -> dict[str, Noise]:
    """Read a noise file (TOML) for a sensor set: :func:`parse_noise` of its contents."""
    where = f"noise file '{path}'"
    text = read_text(path, where, SensorError, "; is it a noise file?")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SensorError(f"{where} is not valid TOML: {exc}") from None
    return parse_noise(data, sensors, where)


def sensor_of(quantity: str) -> str:
    """The sensor that measures a quantity (roll and pitch: the inclinometer)."""
    return next(s for s, measured in QUANTITIES.items() if quantity in measured)


def noisy_readings(
    values: Mapping[str, np.ndarray], noise: Mapping[str, Noise], rng: np.random.Generator
) -> dict[str, np.ndarray]:
    """Readings of noise-free ``values`` (quantity -> SI values) with each sensor's ``noise``.

    Draws, from ``rng``, one normal number per value in :data:`QUANTITY_ORDER` (so one seed gives
    the same readings), adds the bias and rounds to the step (see :class:`Noise`).
    """
    out = {}
    for q in (q for q in QUANTITY_ORDER if q in values):
        spec, true = noise[sensor_of(q)], np.asarray(values[q], dtype=float)
        reading = true + spec.bias + rng.normal(0.0, 1.0, true.shape) * spec.sigma
        out[q] = spec.step * np.round(reading / spec.step) if spec.step > 0 else reading
    return out


@dataclass(frozen=True, eq=False)
class Measurements:
    """What a case's sensors read, besides the lengths (which its DKProblem holds).

    Parameters
    ----------
    sensors
        The sensor set (:func:`parse_sensors` order, ``lengths`` first).
    values
        Quantity -> its reading (SI units) for every quantity of the set but ``lengths``:
        shape (n,) per cable, () per pose.
    sigmas
        Quantity -> the standard deviation each of its readings is weighted by (SI units), for
        every quantity of the set, ``lengths`` included.
    """

    sensors: tuple[str, ...]
    values: dict[str, np.ndarray]
    sigmas: dict[str, float]

    @property
    def quantities(self) -> tuple[str, ...]:
        return quantities(self.sensors)

    @property
    def label(self) -> str:
        return label(self.sensors)

    def size(self, n_cables: int) -> int:
        """M, the number of readings (lengths included)."""
        return sum(quantity_size(q, n_cables) for q in self.quantities)

    def dof(self, n_cables: int) -> int:
        """Degrees of freedom of the fit's chi-square: M readings less the n unknowns that the 6
        exact balance equations leave free."""
        return self.size(n_cables) - n_cables

    def vector(self, lengths: np.ndarray) -> np.ndarray:
        """The readings as one vector in :data:`QUANTITY_ORDER`, the given ``lengths`` first, shape (M,)."""
        return np.concatenate([np.reshape(lengths if q == "lengths" else self.values[q], -1) for q in self.quantities])

    def weights(self, robot: Robot) -> np.ndarray:
        """1 / sigma of every row of the weighted residual, balance rows last, shape (M + 6,)."""
        n = robot.n_cables
        rows = [np.full(quantity_size(q, n), 1.0 / self.sigmas[q]) for q in self.quantities]
        balance = np.full(6, 1.0 / (BALANCE_TOLERANCE * robot.weight))
        return np.concatenate([*rows, balance])


def make_measurements(
    robot: Robot, sensors: Sequence[str], values: Mapping[str, Any], sigmas: Mapping[str, float]
) -> Measurements:
    """Checked :class:`Measurements`: every quantity of the set read (right count, finite), every
    sigma positive and finite.

    Raises
    ------
    SensorError
        Naming the first problem.
    """
    sensors = parse_sensors(sensors)
    check_robot(robot, sensors)
    measured, read = quantities(sensors), {}
    for q in measured:
        sigma = sigmas.get(q)
        if sigma is None or not (isinstance(sigma, (int, float)) and math.isfinite(sigma) and sigma > 0):
            raise SensorError(f"the sigma of {q} must be a positive number, got {sigma!r}")
        if q == "lengths":
            continue
        value = np.asarray(values.get(q, np.nan), dtype=float).reshape(-1)
        if value.size != quantity_size(q, robot.n_cables) or not np.all(np.isfinite(value)):
            raise SensorError(f"the {q} reading needs {quantity_size(q, robot.n_cables)} finite values, got {value}")
        read[q] = value if q in PER_CABLE else value.reshape(())
    return Measurements(sensors, read, {q: float(sigmas[q]) for q in measured})


def _wrapped(ops, difference: Any) -> Any:
    """An angle difference wrapped into (-pi, pi], smoothly: atan2(sin d, cos d)."""
    return ops.atan2(ops.sin(difference), ops.cos(difference))


def _stack(ops, blocks: list[Any]) -> Any:
    """Stack per-cable and pose components, and residual columns, into rows: numpy (N, k), CasADi (k, 1)."""
    if ops is CasadiOps:
        return ca.vertcat(*(b.T if b.shape[0] == 1 else b for b in blocks))
    rows = max(np.shape(b)[0] for b in blocks)
    return np.concatenate([np.broadcast_to(b, (rows, np.shape(b)[1])) for b in blocks], axis=-1)


def weighted_residual(
    ops, robot: Robot, pose: Sequence[Any], tensions: Any, readings: Mapping[str, Any], weights: Any,
    measured: Sequence[str],
) -> Any:
    """The estimation residual (module docstring) for the given components.

    Parameters
    ----------
    ops
        The ops namespace.
    robot
        The robot.
    pose, tensions
        Components of the unknowns.
    readings
        Quantity -> its readings as components (lengths included).
    weights
        1 / sigma per row (:meth:`Measurements.weights`): numpy (M + 6,), CasADi (M + 6, 1).
    measured
        The quantities, in :data:`QUANTITY_ORDER`.

    Returns
    -------
    Any
        numpy (N, M + 6) or CasADi (M + 6, 1).
    """
    dk = equations.residual(ops, robot, pose, tensions, readings["lengths"])
    n = robot.n_cables
    lengths_part, balance = (dk[:n], dk[n:]) if ops is CasadiOps else (dk[:, :n], dk[:, n:])
    model = predicted(ops, robot, pose, tensions, [q for q in measured if q != "lengths"])
    blocks = [lengths_part]
    for q in measured[1:]:
        difference = model[q] - readings[q]
        blocks.append(_wrapped(ops, difference) if q in ANGLES else difference)
    return _stack(ops, [*blocks, balance]) * weights


def _numpy_readings(measurements: Measurements, lengths: np.ndarray) -> dict[str, np.ndarray]:
    """The readings as numpy components: (n,) per cable, (1,) per pose."""
    values = {q: np.reshape(v, -1) for q, v in measurements.values.items()}
    return {"lengths": np.asarray(lengths, dtype=float), **values}


def weighted_residuals(robot: Robot, z: np.ndarray, lengths: np.ndarray, measurements: Measurements) -> np.ndarray:
    """The weighted residual at z, shape (M + 6,) for one z (6 + n,) or (N, M + 6) for a batch."""
    arr = np.asarray(z, dtype=float)
    batch = arr.reshape(-1, robot.n_unknowns)
    r = weighted_residual(
        NumpyOps, robot, [batch[:, k : k + 1] for k in range(6)], batch[:, 6:],
        _numpy_readings(measurements, lengths), measurements.weights(robot), measurements.quantities,
    )
    return r[0] if arr.ndim == 1 else r


@lru_cache(maxsize=64)
def casadi_functions(robot: Robot, measured: tuple[str, ...]) -> tuple[ca.Function, ca.Function]:
    """The weighted residual r(z, y, w) and its AD Jacobian dr/dz(z, y, w) as CasADi Functions,
    with y the readings (:meth:`Measurements.vector`) and w the weights, built once per robot
    and quantity set."""
    n = robot.n_cables
    z = ca.SX.sym("z", robot.n_unknowns)
    sizes = [quantity_size(q, n) for q in measured]
    y = ca.SX.sym("y", sum(sizes))
    w = ca.SX.sym("w", sum(sizes) + 6)
    offsets = np.cumsum([0, *sizes])
    readings = {q: y[int(offsets[k]) : int(offsets[k + 1])].T for k, q in enumerate(measured)}
    r = weighted_residual(CasadiOps, robot, [z[k] for k in range(6)], z[6:].T, readings, w, measured)
    residual = ca.Function("weighted_residual", [z, y, w], [r])
    return residual, ca.Function("weighted_jacobian", [z, y, w], [ca.densify(ca.jacobian(r, z))])


def weighted_jacobian(robot: Robot, z: np.ndarray, lengths: np.ndarray, measurements: Measurements) -> np.ndarray:
    """d r_w / d z at one z (6 + n,) by CasADi's AD, shape (M + 6, 6 + n)."""
    _, jacobian = casadi_functions(robot, measurements.quantities)
    y, w = measurements.vector(lengths), measurements.weights(robot)
    return np.asarray(jacobian(np.asarray(z, dtype=float), y, w))


@dataclass(frozen=True)
class Consistency:
    """The statistics of an estimate z of a weighted problem.

    ``chi_square`` is r_w . r_w at z, ``dof`` its degrees of freedom (:meth:`Measurements.dof`),
    ``covariance`` (J^T J)^-1 of the weighted Jacobian J (the estimate's covariance to first
    order), ``position_sd`` sqrt(trace) of its position block (m: the predicted RMS position
    error) and ``orientation_sd`` the same of the rotation vector's covariance E C E^T (rad, E
    the map from Euler-angle rates to angular velocity), NaN where J^T J is singular.
    """

    chi_square: float
    dof: int
    covariance: np.ndarray
    position_sd: float
    orientation_sd: float


def angular_velocity_map(angles: np.ndarray) -> np.ndarray:
    """E(theta, phi, psi), omega = E d(angles)/dt for R = Rx Ry Rz (world frame), shape (3, 3)."""
    theta, phi = float(angles[0]), float(angles[1])
    ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(phi), math.sin(phi)
    return np.array([[1.0, 0.0, sp], [0.0, ct, -st * cp], [0.0, st, ct * cp]])


def consistency(robot: Robot, z: np.ndarray, lengths: np.ndarray, measurements: Measurements) -> Consistency:
    """Chi-square, its degrees of freedom and the predicted covariance of the estimate z."""
    z = np.asarray(z, dtype=float)
    r = weighted_residuals(robot, z, lengths, measurements)
    jac = weighted_jacobian(robot, z, lengths, measurements)
    try:
        cov = np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov = np.full((robot.n_unknowns, robot.n_unknowns), np.nan)
    e = angular_velocity_map(z[3:6])
    position_sd = math.sqrt(max(float(np.trace(cov[:3, :3])), 0.0)) if np.all(np.isfinite(cov)) else math.nan
    rotation = e @ cov[3:6, 3:6] @ e.T
    orientation_sd = math.sqrt(max(float(np.trace(rotation)), 0.0)) if np.all(np.isfinite(cov)) else math.nan
    return Consistency(float(r @ r), measurements.dof(robot.n_cables), cov, position_sd, orientation_sd)


def gauss_newton_decrease(jac: np.ndarray, r: np.ndarray, blocked: np.ndarray | None = None) -> float:
    """|P r|^2, P the projection on the range of the columns of ``jac`` not ``blocked``: what a full
    Gauss-Newton step in the free unknowns would take off r . r to first order.

    Parameters
    ----------
    jac, r
        The Jacobian (m, k) and the residual (m,) at a point.
    blocked
        Unknowns held at a bound that the step may not move (:func:`blocked_unknowns`), shape (k,).
    """
    free = jac if blocked is None else jac[:, ~blocked]
    if free.shape[1] == 0:
        return 0.0
    projected = free @ np.linalg.lstsq(free, r, rcond=None)[0]
    return float(projected @ projected)


def blocked_unknowns(jac: np.ndarray, r: np.ndarray, z: np.ndarray, bounds: Any, tol: float = 1e-9) -> np.ndarray:
    """The unknowns at a bound of ``bounds`` (within ``tol``) whose steepest descent -J^T r leads out
    of the box: a tension at 0 that the readings would make negative. A least-squares optimum on a
    bound leaves r . r decreasing only through them, so they are left out of the decrease."""
    gradient = jac.T @ r
    at_lower, at_upper = z <= bounds.lower + tol, z >= bounds.upper - tol
    return (at_lower & (gradient > 0)) | (at_upper & (gradient < 0))


def first_order_decrease(robot: Robot, z: np.ndarray, lengths: np.ndarray, measurements: Measurements,
                         bounds: Any = None) -> float:
    """The share of the chi-square a Gauss-Newton step from z within ``bounds`` (default: the
    robot's) could still remove: d / max(1, r . r - d), d the :func:`gauss_newton_decrease`
    without the unknowns the bounds block. 0 at a least-squares optimum (on a bound too); where
    the problem is square, d = r . r, so it is about Delta near a root. The judged residual of a
    weighted problem, relative so that readings that disagree (a large chi-square, rounding in
    proportion) are judged alike."""
    r = weighted_residuals(robot, z, lengths, measurements)
    jac = weighted_jacobian(robot, z, lengths, measurements)
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(jac))):
        return math.inf
    blocked = blocked_unknowns(jac, r, np.asarray(z, dtype=float), robot.bounds if bounds is None else bounds)
    decrease = gauss_newton_decrease(jac, r, blocked)
    return decrease / max(1.0, float(r @ r) - decrease)

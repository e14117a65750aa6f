"""The robot model: geometry, mass, bounds, and its TOML file format.

Schema of a robot file (all lengths in m, angles in rad, forces in N; see ``robots/paper.toml``)::

    name = "paper"                       # required, string
    description = "..."                  # optional, string
    mass = 0.3                           # required, in [1e-6, 1e6] (kg)
    gravity = 9.8                        # optional, in [1e-6, 1e6] (m/s^2, along -Z); default 9.81
    center_of_gravity = [0, 0, 0]        # optional, platform frame; default the origin
    anchors = [[x, y, z], ...]           # required, n rows (3 <= n <= 6), world frame
    attachments = [[x, y, z], ...]       # required, n rows, platform frame

    [bounds]                             # required
    position_min = [x, y, z]             # box of the platform origin X
    position_max = [x, y, z]
    angle_min = [theta, phi, psi]        # Euler angles, R = Rx(theta) Ry(phi) Rz(psi)
    angle_max = [theta, phi, psi]
    tension_min = 0.0                    # >= 0, the same for every cable
    tension_max = 10.0

    [sampling]                           # optional: where random test poses are drawn
    position_min = [x, y, z]             # default: the middle 60 % of the position box
    position_max = [x, y, z]
    theta_min, theta_max, phi_min, ...   # default: half the angle bounds

    [cables]                             # optional; without it the cables are ideal
    model = "elastic"                    # "ideal" | "elastic" | "sagging" (problem/cables.py, docs/model.md)
    stiffness = 2.0e5                    # elastic, sagging: axial stiffness EA > 0 (N), one number or n
    weight = 0.006                       # sagging: mass per unstrained metre > 0 (kg/m), one number or n

    [[pulleys]]                          # optional, n tables in cable order; then leave out 'anchors'
    point = [x, y, z]                    # D, where the cable enters the groove (world)
    axis = [x, y, z]                     # unit (to 1e-9): the direction the cable runs in reaching D
    reference = [x, y, z]                # unit, orthogonal to axis: the swivel angle's zero
    radius = 0.03                        # >= 0, below half the smallest gap between two points D

The pulleys' points D are the robot's ``anchors`` (the geometry checks below apply to them).
Sagging cables run to point anchors: a sagging robot has ``anchors`` and no ``[[pulleys]]``.

Every other number must be finite with magnitude at most ``MAX_MAGNITUDE`` (1e6: m, N), so
that squares and products stay finite. The geometry must not be degenerate: the n anchors are
n distinct points (no two closer than ``MIN_SEPARATION``, 1e-6 m), and so are the n
attachments, and neither set lies on one line (every point within ``MIN_SEPARATION`` of a
common line), because a platform hung from collinear attachments, or from collinear anchors,
is free to turn about that line. Coplanar points (the bundled robots' attachments) are fine.
A file must be UTF-8 text of at most 1 MiB (:mod:`problem.input_files`). A key the schema does not name
(``centre_of_gravity``, ``psi_mn``) is refused, naming the nearest known key, never ignored: the
default it would leave in place changes the physics.

The unknown vector of the direct kinematics is ``z = [X, Y, Z, theta, phi, psi, f_1 .. f_n]``,
or for sagging cables ``z = [X, Y, Z, theta, phi, psi, H_1 .. H_n, V_1 .. V_n]`` (each cable's
horizontal and vertical force at its anchor, :mod:`problem.cables`); ``Bounds.lower``/``Bounds.upper``
are its box.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .cables import IDEAL, MODELS, CableModel, Pulleys, is_ideal
from .errors import RobotFileError
from .input_files import read_text
from .keys import check_keys, did_you_mean, missing_key_message

MIN_CABLES = 3
MAX_CABLES = 6
ANGLE_NAMES = ("theta", "phi", "psi")
#: largest magnitude of any number of a robot (m, kg, m/s^2, N): keeps squares and m g finite
MAX_MAGNITUDE = 1e6
#: smallest mass (kg) and gravity (m/s^2)
MIN_MASS_OR_GRAVITY = 1e-6
#: two anchors (or attachments) closer than this (m) are one point; points this close to a
#: common line are collinear
MIN_SEPARATION = 1e-6
#: the keys of each table of a robot file (schema: module docstring), the required ones first
TOP_REQUIRED = ("name", "mass", "anchors", "attachments", "bounds")
TOP_KEYS = (*TOP_REQUIRED, "description", "gravity", "center_of_gravity", "sampling", "cables", "pulleys")
CABLES_KEYS = ("model", "stiffness", "weight")
PULLEY_KEYS = ("point", "axis", "reference", "radius")
#: a sagging cable's horizontal force H is at least this fraction of tension_max (H = 0 is singular)
MIN_HORIZONTAL_FORCE = 1e-6
#: how far from unit length a pulley's axis or reference, and from orthogonal the pair, may be
UNIT_TOLERANCE = 1e-9
BOUNDS_KEYS = ("position_min", "position_max", "angle_min", "angle_max", "tension_max", "tension_min")
BOUNDS_REQUIRED = BOUNDS_KEYS[:5]
SAMPLING_KEYS = ("position_min", "position_max", *(f"{a}_{end}" for a in ANGLE_NAMES for end in ("min", "max")))


@dataclass(frozen=True, eq=False)
class Bounds:
    """Box bounds of the unknown vector z = [X(3), angles(3), tensions(n)].

    Parameters
    ----------
    lower, upper
        The box's corners, shape (6 + n,).
    """

    lower: np.ndarray
    upper: np.ndarray

    def contains(self, z: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether ``z`` lies in the box.

        Parameters
        ----------
        z
            A point, shape (6 + n,).
        tol
            How far outside the box a component may lie.

        Returns
        -------
        bool
            True when every component is within [lower - tol, upper + tol].
        """
        return bool(self.contains_each(np.asarray(z, dtype=float)[None], tol)[0])

    def contains_each(self, z: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """:meth:`contains` of every row of a batch z, shape (B, 6 + n): a boolean array (B,)."""
        z = np.asarray(z, dtype=float)
        return np.all((z >= self.lower - tol) & (z <= self.upper + tol), axis=1)

    @property
    def width(self) -> np.ndarray:
        """``upper - lower``, the box's extent per unknown."""
        return self.upper - self.lower


@dataclass(frozen=True, eq=False)
class Robot:
    """A suspended cable robot with ``n`` cables (3 <= n <= 6); build it with :func:`load_robot`.

    Parameters
    ----------
    name, description
        Its name (as in results) and one line about it.
    anchors
        Cable anchors P_i in the world frame, shape (n, 3), m.
    attachments
        Attachment points B_i in the platform frame, shape (n, 3), m.
    mass, gravity
        Platform mass (kg) and gravity (m/s^2, along -Z).
    center_of_gravity
        Centre of gravity c in the platform frame, shape (3,), m.
    cables, pulleys
        The cable model (:mod:`problem.cables`; ideal by default) and the swivel pulleys, or None
        for point anchors.
    bounds
        Box of the unknowns z.
    sampling_position_min, sampling_position_max, sampling_angles
        Where random test poses are drawn (:mod:`problem.poses`): position box and the
        interval of each Euler angle by name.
    """

    name: str
    anchors: np.ndarray  # (n, 3) world frame
    attachments: np.ndarray  # (n, 3) platform frame
    mass: float
    gravity: float
    center_of_gravity: np.ndarray  # (3,) platform frame
    bounds: Bounds
    sampling_position_min: np.ndarray
    sampling_position_max: np.ndarray
    sampling_angles: dict[str, tuple[float, float]] = field(default_factory=dict)
    description: str = ""
    cables: CableModel = IDEAL
    pulleys: Pulleys | None = None

    @property
    def n_cables(self) -> int:
        """Number of cables n."""
        return int(self.anchors.shape[0])

    @property
    def n_unknowns(self) -> int:
        """Length of the unknown vector z: 6 + n, or 6 + 2n for sagging cables (H and V each)."""
        return 6 + (2 if self.cables.sagging else 1) * self.n_cables

    @property
    def cable_weights(self) -> np.ndarray:
        """Sagging cables' weight per unstrained metre w = mass per metre x g (N/m), shape (n,)."""
        return self.cables.weight * self.gravity

    @property
    def weight(self) -> float:
        """Magnitude m g of the gravity force (N)."""
        return self.mass * self.gravity

    @property
    def tension_min(self) -> float:
        """Lowest admissible tension of every cable (N); for sagging cables the lower end of H's box,
        at least MIN_HORIZONTAL_FORCE tension_max."""
        return float(self.bounds.lower[6])

    @property
    def tension_max(self) -> float:
        """Highest admissible tension of every cable (N)."""
        return float(self.bounds.upper[6])


def _field_vector(data: dict, key: str, where: str, length: int = 3, default: Any = None) -> np.ndarray:
    value = data.get(key, default)
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != length:
        raise RobotFileError(f"{where}: field '{key}' must be a list of {length} numbers, got {_shown(value)}")
    return np.array([_checked(v, f"{where}: field '{key}': each entry") for v in value])


def _field_number(data: dict, key: str, where: str, default: float | None = None, positive: bool = False) -> float:
    number = _checked(data.get(key, default), f"{where}: field '{key}'")
    if positive and number <= 0:
        raise RobotFileError(f"{where}: field '{key}' must be > 0, got {_shown(data.get(key, default))}")
    return number


def _shown(value: Any) -> str:
    """A value for an error message, cut to a readable length."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _checked(value: Any, what: str) -> float:
    """``value`` as a float, refusing anything but a finite number of magnitude <= MAX_MAGNITUDE."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise RobotFileError(f"{what} must be a finite number, got {_shown(value)}")
    if isinstance(value, (int, np.integer)) and abs(int(value)) > MAX_MAGNITUDE:
        number = math.inf  # a TOML integer can be too large for a float
    else:
        number = float(value)
    if not math.isfinite(number) or abs(number) > MAX_MAGNITUDE:
        limit = f"{MAX_MAGNITUDE:g}"
        raise RobotFileError(f"{what} must be a finite number of magnitude at most {limit}, got {_shown(value)}")
    return number


def _field_rows(data: dict, key: str, where: str) -> np.ndarray:
    value = data.get(key)
    if not isinstance(value, list) or not all(isinstance(row, list) for row in value):
        raise RobotFileError(f"{where}: field '{key}' must be a list of [x, y, z] rows")
    if not MIN_CABLES <= len(value) <= MAX_CABLES:
        raise RobotFileError(
            f"{where}: field '{key}' has {len(value)} rows; "
            f"a suspended robot here has {MIN_CABLES} to {MAX_CABLES} cables"
        )
    for i, row in enumerate(value, start=1):
        if len(row) != 3:
            raise RobotFileError(f"{where}: field '{key}' row {i} must be 3 numbers, got {_shown(row)}")
    arr = np.array([
        [_checked(v, f"{where}: field '{key}' row {i}: each entry") for v in row]
        for i, row in enumerate(value, start=1)
    ])
    _check_points(arr, key, where)
    return arr


def _check_points(points: np.ndarray, key: str, where: str) -> None:
    """Refuse repeated points and points that all lie on one line (see the module docstring)."""
    gaps = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
    close = np.argwhere(np.triu(gaps < MIN_SEPARATION, k=1))
    if len(close):
        i, j = close[0] + 1
        raise RobotFileError(f"{where}: field '{key}' rows {i} and {j} are the same point; every cable needs its own")
    # distance of every point from the line through the two farthest apart
    i, j = np.unravel_index(np.argmax(gaps), gaps.shape)
    direction = (points[j] - points[i]) / gaps[i, j]
    offsets = points - points[i]
    off_line = np.linalg.norm(offsets - np.outer(offsets @ direction, direction), axis=1)
    if np.all(off_line < MIN_SEPARATION):
        raise RobotFileError(f"{where}: field '{key}' has all its points on one line; the platform could turn about it")


def _check_table(data: dict, known: tuple[str, ...], required: tuple[str, ...], where: str) -> None:
    """Refuse a table that lacks a required key (naming the unknown keys beside it) or holds a key
    ``known`` does not name (naming the nearest known one)."""
    for key in required:
        if key not in data:
            kind = "table" if key == "bounds" else "field"
            raise RobotFileError(missing_key_message(key, data, known, where, kind))
    check_keys(data, known, where, RobotFileError)


def _pulleys(data: dict, n: int, where: str) -> Pulleys | None:
    """The ``[[pulleys]]`` tables (schema: module docstring), or None when there are none."""
    if "pulleys" not in data:
        return None
    tables = data["pulleys"]
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise RobotFileError(f"{where}: 'pulleys' must be [[pulleys]] tables, one per cable")
    if len(tables) != n:
        raise RobotFileError(f"{where}: {len(tables)} [[pulleys]] tables for {n} cables; give one per cable")
    rows = []
    for i, table in enumerate(tables, start=1):
        pw = f"{where} [[pulleys]] {i}"
        _check_table(table, PULLEY_KEYS, PULLEY_KEYS, pw)
        axis, reference = _field_vector(table, "axis", pw), _field_vector(table, "reference", pw)
        for key, vector in (("axis", axis), ("reference", reference)):
            if abs(np.linalg.norm(vector) - 1) > UNIT_TOLERANCE:
                raise RobotFileError(f"{pw}: field '{key}' must be a unit vector (to 1e-9), has length "
                                     f"{np.linalg.norm(vector):.12g}")
        if abs(axis @ reference) > UNIT_TOLERANCE:
            raise RobotFileError(f"{pw}: field 'reference' must be orthogonal to 'axis' (to 1e-9), "
                                 f"their dot product is {axis @ reference:.3g}")
        radius = _field_number(table, "radius", pw)
        if radius < 0:
            raise RobotFileError(f"{pw}: field 'radius' must be >= 0, got {radius!r}")
        rows.append((_field_vector(table, "point", pw), axis, reference, radius))
    points = np.array([row[0] for row in rows])
    _check_points(points, "point", f"{where} [[pulleys]]")
    radii = np.array([row[3] for row in rows])
    frame = np.min(np.linalg.norm(points[:, None] - points[None], axis=2)[np.triu_indices(n, 1)])
    if np.any(radii >= frame / 2):
        i = int(np.argmax(radii >= frame / 2))
        raise RobotFileError(f"{where} [[pulleys]] {i + 1}: field 'radius' {float(radii[i])!r} reaches beyond the "
                             f"frame (it must be below half the smallest gap between two pulleys, {frame / 2:.6g} m)")
    return Pulleys(points, np.array([row[1] for row in rows]), np.array([row[2] for row in rows]), radii)


def _cable_model(data: dict, n: int, where: str) -> CableModel:
    """The ``[cables]`` table (schema: module docstring); ideal cables when it is absent."""
    table = data.get("cables", {})
    if not isinstance(table, dict):
        raise RobotFileError(f"{where}: 'cables' must be a table")
    cw = f"{where} [cables]"
    _check_table(table, CABLES_KEYS, (), cw)
    name = table.get("model", "ideal")
    if name not in MODELS:
        hint = did_you_mean(name, MODELS) if isinstance(name, str) else ""
        raise RobotFileError(f"{cw}: field 'model' must be one of {', '.join(MODELS)}, got {_shown(name)}{hint}")
    if "weight" in table and name != "sagging":
        raise RobotFileError(f"{cw}: field 'weight' needs model = \"sagging\" (only sagging cables have weight)")
    if name == "ideal":
        if "stiffness" in table:
            raise RobotFileError(f"{cw}: field 'stiffness' needs model = \"elastic\" (ideal cables do not stretch)")
        return IDEAL
    stiffness = _per_cable(table, "stiffness", n, cw, "an axial stiffness EA in N")
    if name == "elastic":
        return CableModel("elastic", stiffness)
    return CableModel("sagging", stiffness, _per_cable(table, "weight", n, cw, "a mass per metre in kg/m"))


def _per_cable(table: dict, key: str, n: int, where: str, meaning: str) -> np.ndarray:
    """A required positive field of ``[cables]`` given as one number or one per cable."""
    if key not in table:
        raise RobotFileError(missing_key_message(key, table, CABLES_KEYS, where))
    value = table[key]
    values = _field_vector(table, key, where, length=n) if isinstance(value, list) else \
        np.full(n, _field_number(table, key, where))
    if np.any(values <= 0):
        raise RobotFileError(f"{where}: field '{key}' must be > 0 ({meaning}), got {_shown(value)}")
    return values


def _farthest_span(anchors: np.ndarray, attachments: np.ndarray, pmin: np.ndarray, pmax: np.ndarray) -> np.ndarray:
    """Each cable's longest straight run from its anchor to its attachment over the position box (m)."""
    corners = np.array(np.meshgrid(*zip(pmin, pmax, strict=True))).reshape(3, -1).T
    run = np.max(np.linalg.norm(corners[None] - anchors[:, None], axis=2), axis=1)
    return run + np.linalg.norm(attachments, axis=1)


def _unknowns_box(pose_lo: np.ndarray, pose_hi: np.ndarray, tensions: tuple[float, float], cables: CableModel,
                  farthest: np.ndarray, gravity: float) -> Bounds:
    """The box of z: the pose, then per cable its tension f in [f_min, f_max] or, for sagging
    cables, H in [f_min, f_max] (H <= the attachment tension) and V in [-(f_max + w L), f_max + w L],
    with L twice the cable's farthest straight run: the anchor's vertical force is the attachment's
    plus the cable's weight, and a cable sagging twice its run is beyond any taut equilibrium.
    H's lower end is at least MIN_HORIZONTAL_FORCE f_max, since h and v divide by H."""
    fmin, fmax = tensions
    n = len(farthest)
    if not cables.sagging:
        return Bounds(np.concatenate([pose_lo, np.full(n, fmin)]), np.concatenate([pose_hi, np.full(n, fmax)]))
    vmax = fmax + cables.weight * gravity * 2 * farthest
    h_min = max(fmin, MIN_HORIZONTAL_FORCE * fmax)  # the catenary is singular at H = 0
    return Bounds(np.concatenate([pose_lo, np.full(n, h_min), -vmax]),
                  np.concatenate([pose_hi, np.full(n, fmax), vmax]))


def _anchor_rows(data: dict, where: str) -> tuple[np.ndarray, Pulleys | None]:
    """The anchors, from ``anchors`` or from the pulleys' points (exactly one of them given)."""
    if "pulleys" not in data:
        return _field_rows(data, "anchors", where), None
    if "anchors" in data:
        raise RobotFileError(f"{where}: give either 'anchors' or [[pulleys]] (a pulley replaces its cable's anchor)")
    n = len(data["attachments"]) if isinstance(data.get("attachments"), list) else 0
    pulleys = _pulleys(data, n, where)
    return pulleys.points, pulleys


def robot_from_dict(data: dict, where: str = "robot") -> Robot:
    """Build and validate a :class:`Robot` from parsed TOML data (schema: module docstring).

    Parameters
    ----------
    data
        The parsed document.
    where
        How error messages name the document (e.g. "robot file 'x.toml'").

    Returns
    -------
    Robot
        The robot, every rule of the schema checked.

    Raises
    ------
    RobotFileError
        Naming the first bad field, or a missing or unknown key (with the nearest known one).
    """
    if not isinstance(data, dict):
        raise RobotFileError(f"{where}: expected a table of fields")
    required = tuple(k for k in TOP_REQUIRED if k != "anchors" or "pulleys" not in data)
    _check_table(data, TOP_KEYS, required, where)
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise RobotFileError(f"{where}: field 'name' must be a non-empty string")
    attachments = _field_rows(data, "attachments", where)
    anchors, pulleys = _anchor_rows(data, where)
    if attachments.shape != anchors.shape:
        raise RobotFileError(
            f"{where}: field 'attachments' has {len(attachments)} rows but 'anchors' has {len(anchors)}"
        )
    mass = _field_number(data, "mass", where, positive=True)
    gravity = _field_number(data, "gravity", where, default=9.81, positive=True)
    for key, value in (("mass", mass), ("gravity", gravity)):
        if value < MIN_MASS_OR_GRAVITY:
            raise RobotFileError(f"{where}: field '{key}' must be at least {MIN_MASS_OR_GRAVITY:g}, got {value!r}")
    cog = _field_vector(data, "center_of_gravity", where, default=[0.0, 0.0, 0.0])

    bounds_data = data["bounds"]
    if not isinstance(bounds_data, dict):
        raise RobotFileError(f"{where}: 'bounds' must be a table")
    bw = f"{where} [bounds]"
    _check_table(bounds_data, BOUNDS_KEYS, BOUNDS_REQUIRED, bw)
    pmin = _field_vector(bounds_data, "position_min", bw)
    pmax = _field_vector(bounds_data, "position_max", bw)
    amin = _field_vector(bounds_data, "angle_min", bw)
    amax = _field_vector(bounds_data, "angle_max", bw)
    fmin = _field_number(bounds_data, "tension_min", bw, default=0.0)
    fmax = _field_number(bounds_data, "tension_max", bw, positive=True)
    for lo, hi, key in ((pmin, pmax, "position"), (amin, amax, "angle")):
        if np.any(lo >= hi):
            raise RobotFileError(f"{bw}: field '{key}_min' must be below '{key}_max' in every component")
    if np.any(amin < -math.pi - 1e-6) or np.any(amax > math.pi + 1e-6):
        raise RobotFileError(f"{bw}: fields 'angle_min'/'angle_max' must lie within [-pi, pi]")
    if fmin < 0:
        raise RobotFileError(f"{bw}: field 'tension_min' must be >= 0 (cables cannot push), got {fmin}")
    if fmin >= fmax:
        raise RobotFileError(f"{bw}: field 'tension_min' must be below 'tension_max'")
    n = len(anchors)
    cable_model = _cable_model(data, n, where)
    if cable_model.sagging and pulleys is not None:
        raise RobotFileError(f"{where} [cables]: field 'model': sagging cables run to point anchors; "
                             "give 'anchors' instead of [[pulleys]]")
    bounds = _unknowns_box(np.concatenate([pmin, amin]), np.concatenate([pmax, amax]), (fmin, fmax), cable_model,
                           _farthest_span(anchors, attachments, pmin, pmax), gravity)

    sampling = data.get("sampling", {})
    if not isinstance(sampling, dict):
        raise RobotFileError(f"{where}: 'sampling' must be a table")
    sw = f"{where} [sampling]"
    _check_table(sampling, SAMPLING_KEYS, (), sw)
    centre, half = (pmin + pmax) / 2, (pmax - pmin) / 2
    smin = _field_vector(sampling, "position_min", sw, default=centre - 0.6 * half)
    smax = _field_vector(sampling, "position_max", sw, default=centre + 0.6 * half)
    if np.any(smin >= smax) or np.any(smin < pmin) or np.any(smax > pmax):
        raise RobotFileError(f"{sw}: the sampling box must be a non-empty box inside the position bounds")
    angles = {}
    for k, angle in enumerate(ANGLE_NAMES):
        lo = _field_number(sampling, f"{angle}_min", sw, default=amin[k] / 2)
        hi = _field_number(sampling, f"{angle}_max", sw, default=amax[k] / 2)
        if not amin[k] <= lo < hi <= amax[k]:
            fields = f"'{angle}_min'/'{angle}_max'"
            raise RobotFileError(f"{sw}: fields {fields} must be an interval inside the angle bounds")
        angles[angle] = (lo, hi)

    description = data.get("description", "")
    if not isinstance(description, str):
        raise RobotFileError(f"{where}: field 'description' must be a string")
    return Robot(
        name=name,
        anchors=anchors,
        attachments=attachments,
        mass=mass,
        gravity=gravity,
        center_of_gravity=cog,
        bounds=bounds,
        sampling_position_min=smin,
        sampling_position_max=smax,
        sampling_angles=angles,
        description=description,
        cables=cable_model,
        pulleys=pulleys,
    )


def load_robot(source: str | Path | None = None) -> Robot:
    """Load a bundled robot or a robot file.

    Parameters
    ----------
    source
        ``None`` (the paper's robot), a bundled name (:func:`bundled_robot_names`) or the path
        of a TOML file.

    Returns
    -------
    Robot
        The validated robot.

    Raises
    ------
    RobotFileError
        The file is missing, unreadable, not UTF-8, larger than 1 MiB, not TOML, or
        breaks a rule of the schema; the message names the field.
    """
    if source is None:
        source = "paper"
    source_str = str(source)
    if source_str in bundled_robot_names():
        text = resources.files(__package__).joinpath("robots").joinpath(f"{source_str}.toml").read_text()
        where = f"bundled robot '{source_str}'"
    else:
        text, where = _read_robot_file(source_str), f"robot file '{source_str}'"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RobotFileError(f"{where}: not valid TOML ({exc})") from None
    except RecursionError:
        raise RobotFileError(f"{where}: not valid TOML (nested too deeply)") from None
    return robot_from_dict(data, where)


def _read_robot_file(source: str) -> str:
    """The text of a robot file, refusing a missing, unreadable, oversized or non-UTF-8 one."""
    path = Path(source)
    try:
        exists = path.is_file()
    except (OSError, ValueError):  # ValueError: a NUL byte in the path
        exists = False
    if not exists:
        bundled = ", ".join(bundled_robot_names())
        raise RobotFileError(f"robot file '{source}' does not exist (bundled robots: {bundled})")
    return read_text(path, f"robot file '{source}'", RobotFileError, "; is it a robot file?")


def bundled_robot_names() -> list[str]:
    """The bundled robots.

    Returns
    -------
    list of str
        Names of the robot files shipped in ``problem/robots``, sorted.
    """
    folder = resources.files(__package__).joinpath("robots")
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


def ideal_robot_names() -> list[str]:
    """The bundled robots with ideal cables to point anchors, sorted.

    The all-solutions oracle, its shipped start systems and the standard suite cover these only
    (the real prototypes' pulley and elastic variants are the others, :mod:`problem.cables`).

    Returns
    -------
    list of str
        Those of :func:`bundled_robot_names` whose robot has no ``[cables]`` model but ideal and no
        ``[[pulleys]]``.
    """
    return [name for name in bundled_robot_names() if is_ideal(load_robot(name))]


def robot_digest(robot: Robot) -> str:
    """SHA-256 of a robot's content: every number of the model, its bounds and sampling, and its name.

    Two robot files with the same content hash define the same robot (the description is not
    part of it); a changed mass, anchor or bound changes the hash.

    Parameters
    ----------
    robot
        A loaded robot.

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    content = dict(
        name=robot.name,
        anchors=robot.anchors.tolist(),
        attachments=robot.attachments.tolist(),
        mass=float(robot.mass),
        gravity=float(robot.gravity),
        center_of_gravity=robot.center_of_gravity.tolist(),
        bounds=[robot.bounds.lower.tolist(), robot.bounds.upper.tolist()],
        sampling=[robot.sampling_position_min.tolist(), robot.sampling_position_max.tolist()],
        angles={k: list(v) for k, v in sorted(robot.sampling_angles.items())},
    )
    # only real cables add keys, so an ideal robot's hash is what it always was
    if robot.cables.elastic:
        content["stiffness"] = robot.cables.stiffness.tolist()
    if robot.cables.sagging:
        content["sagging"] = [robot.cables.stiffness.tolist(), robot.cables.weight.tolist()]
    if robot.pulleys is not None:
        p = robot.pulleys
        content["pulleys"] = [p.axes.tolist(), p.references.tolist(), p.radii.tolist()]
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()

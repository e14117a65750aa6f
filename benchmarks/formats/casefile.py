"""The case CSV format shared by ``cdpr-bench poses`` and the suites.

Columns: ``case_id, l1..ln, x, y, z, theta, phi, psi, f1..fn`` (SI units, radians); extra
columns are allowed and ignored. Floats are written in Python's shortest round-trip form so a
file reproduces byte for byte and reads back to the same doubles. Reading validates everything
before any run starts: errors name the file, row and column. A number is written in ASCII
decimal or scientific notation (:func:`parse_number`; not ``1_0`` nor digits of other scripts).
A file must be UTF-8 text, its column names distinct, no field longer than the csv module's
limit (128 KiB), and every row's truth must solve the equations at its own lengths to
``TRUTH_TOLERANCE`` (:mod:`problem.truth`): each cable's distance at the true pose matches its length within 1e-6 m (a
cable with zero true tension may be slack: its distance at most its length plus 1e-6 m), and the
force and moment balance holds within 1e-6 m g (N, N m). Files written by ``cdpr-bench poses``
meet this to rounding error.

A file names the robot of its cases in an optional ``robot`` column: a bundled robot's name or
the path of a robot TOML file (relative to the case file's folder, or absolute), with its content
hash in ``robot_hash`` (:func:`problem.robot.robot_digest`); a file whose robot changed since is refused. Rows
may name different robots (a mixed-robot suite): the header then has the length and tension
columns of the robot with the most cables, and a row leaves the cells its robot lacks empty. An
optional ``scenario`` column names the generator of each case (``cdpr-bench poses --scenario``).
A file without a ``robot`` column holds cases of the robot the reader is given.

A case of a sagging robot (``[cables] model = "sagging"``, problem/cables.py), whose unknowns are
each cable's forces H and V at its anchor, keeps the columns above, ``f1..fn`` being each cable's
tension at the attachment, and adds ``h1..hn, v1..vn``: the forces H and V (N), its truth; a
reader checks that the ``f`` cells are those tensions (within 1e-6 of m g).

Optional columns of special cases (a row leaves them empty when it is an ordinary case):

* ``nominal_x .. nominal_psi, noise_sigma`` (``poses --scenario noisy``): the noise-free pose of
  a case whose lengths carry encoder noise of standard deviation ``noise_sigma`` (m); such a row
  reads as a :class:`~problem.scenarios.NoisyCase` whose ``nominal`` is that pose.
* ``sensors`` and the sensor columns (``poses --sensors ... --noise FILE``, docs/sensors.md): the
  row's sensor set (``lengths+swivel+inclinometer``), its readings ``swivel1..n, wrap1..n, roll,
  pitch, yaw, load1..n`` (rad, N), the noise-free values ``nominal_l1..n, nominal_swivel1..n, ...``
  and each quantity's standard deviation ``sigma_lengths, sigma_swivel, ...`` (m, rad, N). Its
  ``l1..ln`` are then the measured lengths and its truth, the generating equilibrium, is checked
  against ``nominal_l1..n``; such a row reads as a :class:`~problem.sensor_cases.SensorCase`.
* ``trajectory, trajectory_hash``: the row starts a trajectory file (``cdpr-bench trajectory``;
  its path relative to the case file's folder, or absolute, and the SHA-256 of its bytes), and its
  lengths and truth are the trajectory's step 0. It reads as a :class:`TrackingCase`: one run of
  it tracks every step (:mod:`benchmarks.harness.tracking`). The trajectory must have its true path, fit
  the row's robot (every step's truth solves the equations at its lengths, as a row's must) and
  start at the row's case (:func:`benchmarks.formats.trajectory_file.read_trajectory`); a trajectory whose bytes
  changed since is refused.
* ``sensors, noise_file, noise_hash, noise_seed`` on a row that starts a trajectory: its run reads
  every step by the sensor set (``lengths+swivel+inclinometer+yaw``) at the step's true
  equilibrium, with the noise file's noise (relative to the case file's folder, or absolute; the
  SHA-256 of its bytes) seeded by ``noise_seed``, as ``cdpr-bench track --sensors SET --noise FILE
  --seed S`` does (docs/sensors.md, "Tracking with sensors"). The row itself holds step 0's true
  lengths, not readings; its trajectory reads as a :class:`SensorTrajectory`.
"""

from __future__ import annotations

import csv
import hashlib
import io
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks.formats.atomic import write_atomic
from benchmarks.formats.cells import (
    POSE_COLUMNS,
    ROBOT_COLUMN,
    ROBOT_HASH_COLUMN,
    CaseFileError,
    check_robot,
    named_robot,
    parse_number,
    robot_reference,
    robot_target,
)
from benchmarks.formats.trajectory_file import read_trajectory
from problem import model
from problem.dk import validate_lengths
from problem.errors import CdprError
from problem.poses import Case
from problem.robot import Robot, load_robot, robot_digest
from problem.scenarios import NoisyCase
from problem.sensor_cases import NOMINAL_PREFIX, SENSORS_COLUMN, SIGMA_PREFIX, SensorCase, quantity_columns
from problem.sensors import Noise, SensorError, make_measurements, parse_sensors, quantities, read_noise
from problem.sensors import check_robot as check_sensors
from problem.sensors import label as sensor_label
from problem.trajectory import Trajectory
from problem.truth import TRUTH_TOLERANCE, truth_mismatch

#: optional last column written when cases carry the ambiguity flag (``poses --mark-ambiguous``):
#: true / false, more than one stable feasible in-bounds equilibrium (problem.equilibria)
AMBIGUOUS_COLUMN = "ambiguous"
#: optional column naming the scenario (generator) of each case
SCENARIO_COLUMN = "scenario"
#: optional columns of a noisy case: its noise-free pose and the noise's standard deviation (m)
NOMINAL_COLUMNS = tuple(f"nominal_{name}" for name in POSE_COLUMNS)
NOISE_SIGMA_COLUMN = "noise_sigma"
#: optional columns of a row that starts a trajectory: its file and the SHA-256 of its bytes
TRAJECTORY_COLUMN = "trajectory"
TRAJECTORY_HASH_COLUMN = "trajectory_hash"
#: optional columns of a row that starts a trajectory read by sensors: the noise file, its SHA-256, the seed
NOISE_FILE_COLUMN = "noise_file"
NOISE_HASH_COLUMN = "noise_hash"
NOISE_SEED_COLUMN = "noise_seed"


@dataclass(frozen=True)
class SuiteCase:
    """A case as a suite file holds it: the case, its robot and the scenario that generated it.

    Parameters
    ----------
    case
        Lengths and truth.
    robot
        The robot the case is for.
    scenario
        The ``scenario`` column's value, "" when the file has none.
    """

    case: Case
    robot: Robot
    scenario: str = ""


@dataclass(frozen=True)
class SensorTrajectory(Trajectory):
    """A trajectory whose tracking reads every step by a sensor set with seeded noise.

    Parameters
    ----------
    sensor_set
        The sensors (:func:`problem.sensors.parse_sensors`).
    noise
        Each sensor's noise, in SI units.
    seed
        The seed of the readings' noise (:func:`benchmarks.harness.tracking.step_readings`).
    source, digest
        The noise file as the case file names it, and the SHA-256 of its bytes.
    """

    sensor_set: tuple[str, ...] = ()
    noise: dict[str, Noise] | None = None
    seed: int = 0
    source: str = ""
    digest: str = ""

    @property
    def label(self) -> str:
        """The sensor set as run rows' ``sensors`` column names it."""
        return sensor_label(self.sensor_set)

    def columns(self) -> dict[str, str]:
        """The cells a case file writes for the sensors: ``sensors, noise_file, noise_hash, noise_seed``."""
        return {SENSORS_COLUMN: self.label, NOISE_FILE_COLUMN: self.source, NOISE_HASH_COLUMN: self.digest,
                NOISE_SEED_COLUMN: str(self.seed)}


@dataclass(frozen=True)
class TrackingCase(Case):
    """A case that starts a trajectory: its lengths and truth are the trajectory's step 0.

    Parameters
    ----------
    trajectory
        The trajectory with its true path (one run tracks every step of it).
    source
        The ``trajectory`` cell: where the file lies, relative to the case file's folder.
    digest
        SHA-256 of the trajectory file's bytes.
    """

    trajectory: Trajectory | None = None
    source: str = ""
    digest: str = ""

    @property
    def extra_columns(self) -> dict[str, str]:
        """The columns a case file writes for it: ``trajectory`` and ``trajectory_hash``, and with
        sensors (:class:`SensorTrajectory`) their columns."""
        sensed = self.trajectory.columns() if isinstance(self.trajectory, SensorTrajectory) else {}
        return {TRAJECTORY_COLUMN: self.source, TRAJECTORY_HASH_COLUMN: self.digest, **sensed}


def case_columns(n_cables: int) -> list[str]:
    """The required header for a robot with ``n_cables`` cables.

    Parameters
    ----------
    n_cables
        The robot's number of cables n.

    Returns
    -------
    list of str
        ``case_id, l1..ln, x, y, z, theta, phi, psi, f1..fn``.
    """
    return (
        ["case_id"]
        + [f"l{i}" for i in range(1, n_cables + 1)]
        + list(POSE_COLUMNS)
        + [f"f{i}" for i in range(1, n_cables + 1)]
    )


def write_cases(
    cases: list[Case],
    path: str | Path,
    robot: Robot | list[Robot] | None = None,
    robot_source: str | Path | None | list[str | Path | None] = None,
    scenario: str | list[str] | None = None,
) -> Path:
    """Write ``cases`` to ``path`` in the case CSV format.

    Parameters
    ----------
    cases
        The cases. A case type may offer ``extra_columns`` (name -> number or text), written
        after the standard columns (and ``ambiguous``) in the order first met; a case without
        one of them leaves its cell empty.
    path
        The CSV file; its folder is created if missing. It is replaced in one step, so a
        failure leaves no partial file.
    robot
        Their robot, or each case's (a mixed-robot file: the header has the length and tension
        columns of the robot with the most cables, a case of fewer cables leaves the rest
        empty): given, the file names it in columns ``robot`` and ``robot_hash`` (after the
        standard columns; then ``scenario``, ``ambiguous`` and the extra columns).
    robot_source
        Where ``robot`` was loaded from (bundled name or TOML path; None: the paper robot), see
        :func:`robot_reference`; a list when ``robot`` is one.
    scenario
        Given, a last column ``scenario``: this value in every row, or each case's from a list.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OutputError
        The file cannot be written (full disk, read-only, not a folder, not a regular file).
    """
    n = max((len(case.lengths) for case in cases), default=0)
    flagged = any(case.ambiguous is not None for case in cases)
    extra = list(dict.fromkeys(name for case in cases for name in getattr(case, "extra_columns", {})))
    robots = robot if isinstance(robot, list) else [robot] * len(cases)
    sources = robot_source if isinstance(robot_source, list) else [robot_source] * len(cases)
    digests = {id(r): robot_digest(r) for r in robots if r is not None}
    scenarios = [scenario] * len(cases) if isinstance(scenario, str) else scenario
    tag_names = [ROBOT_COLUMN, ROBOT_HASH_COLUMN] if robot is not None else []
    tag_names += [SCENARIO_COLUMN] if scenarios is not None else []
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    sagging = [_sagging_cells(case, r) for case, r in zip(cases, robots, strict=True)]
    extra = list(dict.fromkeys([*(name for cells in sagging for name in cells), *extra]))
    standard = case_columns(n) if cases else ["case_id"]
    writer.writerow(standard + tag_names + ([AMBIGUOUS_COLUMN] if flagged else []) + extra)
    for k, case in enumerate(cases):
        flag = [str(case.ambiguous).lower()] if flagged else []
        values = {**sagging[k], **getattr(case, "extra_columns", {})}
        truth = case.truth[: 6 + len(case.lengths)] if not sagging[k] else np.concatenate([
            case.truth[:6], model.attachment_tensions(robots[k], case.truth, case.lengths)])
        spare = [""] * (n - len(case.lengths))
        named = [robot_reference(sources[k], path), digests[id(robots[k])]] if robot is not None else []
        writer.writerow([
            case.case_id, *map(repr, map(float, case.lengths)), *spare, *map(repr, map(float, truth)), *spare,
            *named, *([scenarios[k]] if scenarios is not None else []), *flag,
            *(_extra_cell(values.get(name)) for name in extra),
        ])
    return write_atomic(path, buffer.getvalue(), make_folder=True)


def sagging_columns(n_cables: int) -> list[str]:
    """The columns a sagging robot's case adds: ``h1..hn, v1..vn``, its forces H and V (N)."""
    return [f"{axis}{i}" for axis in "hv" for i in range(1, n_cables + 1)]


def _sagging_cells(case: Case, robot: Robot | None) -> dict[str, float]:
    """The ``h``, ``v`` cells of a sagging robot's case (its H and V), none for other robots."""
    if robot is None or not robot.cables.sagging:
        return {}
    return dict(zip(sagging_columns(robot.n_cables), map(float, case.truth[6:]), strict=True))


def _extra_cell(value: float | str | None) -> str:
    """An extra column's cell: text as it is, a number in its shortest round-trip form, None empty."""
    if value is None:
        return ""
    return value if isinstance(value, str) else repr(float(value))


def _read_rows(path: Path) -> list[list[str]]:
    """The CSV records of a case file; a missing, unreadable, non-UTF-8 or malformed file is refused."""
    try:
        exists = path.is_file()
    except (OSError, ValueError):  # ValueError: a NUL byte in the path
        exists = False
    if not exists:
        raise CaseFileError(f"case file '{path}' does not exist")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise CaseFileError(f"case file '{path}' cannot be read: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise CaseFileError(f"case file '{path}' line {line} is not UTF-8 text; is it a case file?") from None
    reader = csv.reader(text.splitlines(keepends=True))
    rows = []
    while True:
        first_line = reader.line_num + 1
        try:
            row = next(reader)
        except StopIteration:
            return rows
        except csv.Error as exc:
            raise CaseFileError(f"case file '{path}' line {first_line}: {exc}") from None
        rows.append(row)


def read_cases(path: str | Path, robot: Robot) -> list[Case]:
    """Read and validate a case CSV for ``robot`` (see the module docstring for the rules).

    Parameters
    ----------
    path
        The case file.
    robot
        The robot its cases are for (its cable count fixes the columns); a file whose ``robot``
        column names another robot is refused.

    Returns
    -------
    list of Case
        Its cases in file order, at least one.

    Raises
    ------
    CaseFileError
        Naming the row (1 = first data row) or line and the column of the first problem.
    """
    return [entry.case for entry in read_suite_cases(path, robot)]


def robot_source(path: str | Path, case_id: str) -> str | None:
    """Where a case file, already validated, loads the robot of one case from.

    Parameters
    ----------
    path
        The case file.
    case_id
        One of its cases.

    Returns
    -------
    str or None
        :func:`robot_target` of the case's ``robot`` cell (a bundled name or a TOML path that
        opens from here), None when the file names no robot or holds no such case.
    """
    path = Path(path)
    rows = _read_rows(path)
    header = [h.strip() for h in rows[0]] if rows else []
    if ROBOT_COLUMN not in header or "case_id" not in header:
        return None
    at, id_at = header.index(ROBOT_COLUMN), header.index("case_id")
    for row in rows[1:]:
        if len(row) == len(header) and row[id_at].strip() == case_id:
            return robot_target(path, row[at].strip())
    return None


def read_suite_cases(path: str | Path, robot: Robot | None = None) -> list[SuiteCase]:
    """Read and validate a case CSV, each case with its robot (see the module docstring for the rules).

    Parameters
    ----------
    path
        The case file.
    robot
        The robot given by the user (``--robot``), or None. A file without a ``robot`` column
        holds cases of this robot (None: the paper robot); in a file with one, every row's
        robot must have this robot's content hash.

    Returns
    -------
    list of SuiteCase
        Its cases in file order, at least one.

    Raises
    ------
    CaseFileError
        Naming the row (1 = first data row) or line and the column of the first problem.
    """
    path = Path(path)
    rows = _read_rows(path)
    if not rows:
        raise CaseFileError(f"case file '{path}' is empty")
    header = [h.strip() for h in rows[0]]
    repeated = sorted({h for h in header if header.count(h) > 1})
    if repeated:
        raise CaseFileError(f"case file '{path}' has column(s) {', '.join(map(repr, repeated))} more than once")
    n_lengths = sum(1 for h in header if re.fullmatch(r"l\d+", h))
    named = ROBOT_COLUMN in header
    fixed = robot if robot is not None or named else load_robot(None)
    if not named and n_lengths and n_lengths != fixed.n_cables:
        raise CaseFileError(
            f"case file '{path}' has {n_lengths} length columns but robot '{fixed.name}' has {fixed.n_cables} cables"
        )
    column = {name: i for i, name in enumerate(header)}
    lacking = [name for name in (*NOMINAL_COLUMNS, NOISE_SIGMA_COLUMN) if name not in column]
    if lacking and any(name in column for name in NOMINAL_COLUMNS):
        raise CaseFileError(f"case file '{path}' lacks column(s) {', '.join(lacking)} of its noisy cases")
    known: dict[str, tuple[Robot, str]] = {}
    names: dict[str, str] = {}
    cases, seen = [], set()
    for number, row in enumerate(rows[1:], start=1):
        if not any(cell.strip() for cell in row):
            continue
        where = f"case file '{path}' row {number}"
        if len(row) != len(header):
            raise CaseFileError(f"{where}: {len(row)} fields, header has {len(header)}")
        cell = {name: row[i].strip() for name, i in column.items()}
        if named:
            case_robot, digest = named_robot(path, cell[ROBOT_COLUMN], known, where)
            check_robot(case_robot, digest, cell.get(ROBOT_HASH_COLUMN), robot, where)
            if names.setdefault(case_robot.name, digest) != digest:
                raise CaseFileError(f"{where}: two different robots are named '{case_robot.name}'")
        else:
            case_robot = fixed
        case = _read_case(path, header, cell, case_robot, number, seen)
        if cell.get(TRAJECTORY_COLUMN):
            case = _tracking_case(path, cell, _noisy_case(cell, case, where), case_robot, where)
        else:
            case = _sensor_case(cell, _noisy_case(cell, case, where), case_robot, where)
        cases.append(SuiteCase(case, case_robot, cell.get(SCENARIO_COLUMN, "")))
    if not cases:
        raise CaseFileError(f"case file '{path}' has no cases")
    return cases


def _read_case(path: Path, header: list[str], cell: dict[str, str], robot: Robot, number: int, seen: set) -> Case:
    """One row's case, validated for its robot; cells of cables the robot lacks must be empty."""
    where = f"case file '{path}' row {number}"
    required = case_columns(robot.n_cables)
    n_lengths = sum(1 for h in header if re.fullmatch(r"l\d+", h))
    if n_lengths < robot.n_cables:
        raise CaseFileError(
            f"case file '{path}' has {n_lengths} length columns but robot '{robot.name}' has {robot.n_cables} cables"
        )
    missing = [c for c in required if c not in cell]
    if missing:
        raise CaseFileError(f"case file '{path}' lacks column(s) {', '.join(missing)} for robot '{robot.name}'")
    spare = [h for h in header if re.fullmatch(r"[lf]\d+", h) and h not in required and cell[h]]
    if spare:
        raise CaseFileError(
            f"{where}, column '{spare[0]}': robot '{robot.name}' has {robot.n_cables} cables, the cell must be empty"
        )
    case_id = cell["case_id"]
    if not case_id:
        raise CaseFileError(f"{where}, column 'case_id': empty")
    if case_id in seen:
        raise CaseFileError(f"{where}, column 'case_id': duplicate id {case_id!r}")
    seen.add(case_id)
    values = {c: parse_number(cell[c], f"{where}, column '{c}'") for c in required[1:]}
    lengths = np.array([values[f"l{i}"] for i in range(1, robot.n_cables + 1)])
    try:
        validate_lengths(robot, lengths)
    except CdprError as exc:
        raise CaseFileError(f"{where}: {exc}") from None
    truth = np.array([values[c] for c in required[1 + robot.n_cables :]])
    if robot.cables.sagging:
        truth = _sagging_truth(cell, truth, robot, lengths, where)
    mismatch = truth_mismatch(robot, _truth_lengths(cell, lengths, robot, where), truth)
    if mismatch:
        raise CaseFileError(f"{where} (case {case_id!r}): {mismatch}")
    return Case(case_id, lengths, truth, ambiguous=_ambiguity(cell.get(AMBIGUOUS_COLUMN, ""), where))


def _sagging_truth(cell: dict[str, str], written: np.ndarray, robot: Robot, lengths: np.ndarray,
                   where: str) -> np.ndarray:
    """A sagging robot's truth [pose, H, V] from the ``h``, ``v`` cells; the ``f`` cells (``written``'s
    last n) must be its tensions at the attachment."""
    columns = sagging_columns(robot.n_cables)
    missing = [c for c in columns if not cell.get(c)]
    if missing:
        raise CaseFileError(f"{where}, column '{missing[0]}': robot '{robot.name}' has sagging cables, whose "
                            f"cases give their forces H and V in columns {columns[0]}..{columns[-1]}")
    truth = np.concatenate([written[:6], [parse_number(cell[c], f"{where}, column '{c}'") for c in columns]])
    tensions = model.attachment_tensions(robot, truth, lengths)
    off = np.flatnonzero(~(np.abs(tensions - written[6:]) <= TRUTH_TOLERANCE * robot.weight))
    if off.size:
        i = int(off[0])
        raise CaseFileError(f"{where}, column 'f{i + 1}': {written[6 + i]!r} is not cable {i + 1}'s tension at the "
                            f"attachment, {tensions[i]:.9g} N by its H, V and length")
    return truth


def _ambiguity(text: str, where: str) -> bool | None:
    """The ``ambiguous`` cell: true / false, or None when not checked (empty or ``none``)."""
    flags = {"true": True, "false": False, "none": None, "": None}
    if text.lower() not in flags:
        raise CaseFileError(f"{where}, column '{AMBIGUOUS_COLUMN}': {text!r} is not true, false or none")
    return flags[text.lower()]


def _noisy_case(cell: dict[str, str], case: Case, where: str) -> Case:
    """The row's case as a NoisyCase when it fills the noise-free pose and sigma, else as it is."""
    names = (*NOMINAL_COLUMNS, NOISE_SIGMA_COLUMN)
    if NOMINAL_COLUMNS[0] not in cell or not any(cell[name] for name in names):
        return case  # no noisy cases in the file (a lone noise_sigma is an ignored extra column), or not this row
    empty = [name for name in names if not cell[name]]
    if empty:
        raise CaseFileError(f"{where}, column '{empty[0]}': empty (a noisy case fills {', '.join(names)})")
    values = [parse_number(cell[name], f"{where}, column '{name}'") for name in names]
    if values[-1] < 0:
        raise CaseFileError(f"{where}, column '{NOISE_SIGMA_COLUMN}': {values[-1]!r} is not a standard deviation")
    return NoisyCase(case.case_id, case.lengths, case.truth, case.ambiguous, nominal=np.array(values[:-1]),
                     sigma=values[-1])


def _numbers(cell: dict[str, str], columns: list[str], where: str) -> np.ndarray:
    """The numbers of a row's ``columns``, each present and filled."""
    missing = [c for c in columns if not cell.get(c)]
    if missing:
        raise CaseFileError(f"{where}, column '{missing[0]}': missing or empty (the row's sensors read it)")
    return np.array([parse_number(cell[c], f"{where}, column '{c}'") for c in columns])


def _truth_lengths(cell: dict[str, str], lengths: np.ndarray, robot: Robot, where: str) -> np.ndarray:
    """The lengths a row's truth must solve: a sensor row's noise-free ``nominal_l1..n`` when it
    has them (its ``l`` cells are measured), else its lengths."""
    columns = [NOMINAL_PREFIX + c for c in quantity_columns("lengths", robot.n_cables)]
    if not cell.get(SENSORS_COLUMN) or not cell.get(columns[0]):
        return lengths
    return _numbers(cell, columns, where)


def _sensor_case(cell: dict[str, str], case: Case, robot: Robot, where: str) -> Case:
    """The row's case as a SensorCase when it names a sensor set (readings and sigmas checked),
    else as it is."""
    label = cell.get(SENSORS_COLUMN, "")
    if not label:
        return case
    if isinstance(case, NoisyCase):
        raise CaseFileError(f"{where}, column '{SENSORS_COLUMN}': a row is a noisy case or has sensors, not both")
    try:
        sensor_set = parse_sensors(label.split("+"))
        measured = quantities(sensor_set)
        values = {q: _numbers(cell, quantity_columns(q, robot.n_cables), where) for q in measured[1:]}
        sigmas = {q: float(_numbers(cell, [SIGMA_PREFIX + q], where)[0]) for q in measured}
        measurements = make_measurements(robot, sensor_set, values, sigmas)
    except SensorError as exc:
        raise CaseFileError(f"{where}, column '{SENSORS_COLUMN}': {exc}") from None
    nominal_columns = {q: [NOMINAL_PREFIX + c for c in quantity_columns(q, robot.n_cables)] for q in measured}
    nominal = {q: _numbers(cell, columns, where) for q, columns in nominal_columns.items() if cell.get(columns[0])}
    return SensorCase(case.case_id, case.lengths, case.truth, case.ambiguous, measurements=measurements,
                      noise_free=nominal)


def _tracking_case(path: Path, cell: dict[str, str], case: Case, robot: Robot, where: str) -> Case:
    """The row's case as a TrackingCase when it names a trajectory (validated), else as it is."""
    source = cell.get(TRAJECTORY_COLUMN, "")
    if not source:
        return case
    row, where = where, f"{where}, column '{TRAJECTORY_COLUMN}'"
    if isinstance(case, NoisyCase):
        raise CaseFileError(f"{where}: a row is a noisy case or starts a trajectory, not both")
    file, digest = _file_digest(path, source, cell.get(TRAJECTORY_HASH_COLUMN), "trajectory file", where)
    try:
        trajectory = read_trajectory(file, robot)
    except CdprError as exc:
        raise CaseFileError(f"{where}: {exc}") from None
    if trajectory.truth is None:
        raise CaseFileError(f"{where}: trajectory file '{file}' has no true path, which tracking is scored against")
    starts_here = np.allclose(trajectory.lengths[0], case.lengths, rtol=0, atol=TRUTH_TOLERANCE) and np.allclose(
        trajectory.truth[0], case.truth, rtol=0, atol=TRUTH_TOLERANCE
    )
    if not starts_here:
        raise CaseFileError(f"{where}: trajectory file '{file}' does not start at the lengths and truth of the row")
    if cell.get(SENSORS_COLUMN):
        trajectory = _sensor_trajectory(path, cell, trajectory, robot, row)
    return TrackingCase(case.case_id, case.lengths, case.truth, case.ambiguous, trajectory=trajectory, source=source,
                        digest=digest)


def _file_digest(path: Path, source: str, recorded: str | None, what: str, where: str) -> tuple[Path, str]:
    """The file a row's cell ``source`` names (relative to the case file's folder) and its SHA-256,
    refused when unreadable or changed since the row recorded ``recorded``."""
    file = Path(source) if Path(source).is_absolute() else path.parent / source
    try:
        digest = hashlib.sha256(file.read_bytes()).hexdigest()
    except OSError as exc:
        raise CaseFileError(f"{where}: {what} '{file}' cannot be read ({exc.strerror or exc})") from None
    if recorded and recorded != digest:
        raise CaseFileError(
            f"{where}: {what} '{file}' changed since the case file was written "
            f"(content hash {digest[:12]}, the file records {recorded[:12]})"
        )
    return file, digest


def _sensor_trajectory(path: Path, cell: dict[str, str], trajectory: Trajectory, robot: Robot,
                       where: str) -> SensorTrajectory:
    """A tracking row's trajectory read by the row's sensors (module docstring), validated."""
    source = cell.get(NOISE_FILE_COLUMN, "")
    if not source:
        raise CaseFileError(f"{where}, column '{NOISE_FILE_COLUMN}': empty or missing (a trajectory tracked with "
                            f"sensors names the noise file of its readings)")
    file, digest = _file_digest(path, source, cell.get(NOISE_HASH_COLUMN), "noise file",
                                f"{where}, column '{NOISE_FILE_COLUMN}'")
    seed_text = cell.get(NOISE_SEED_COLUMN, "")
    if not re.fullmatch(r"[0-9]+", seed_text):
        raise CaseFileError(f"{where}, column '{NOISE_SEED_COLUMN}': {seed_text!r} is not a seed (an integer >= 0)")
    try:
        sensor_set = parse_sensors(cell[SENSORS_COLUMN].split("+"))
        noise = read_noise(file, sensor_set)
        check_sensors(robot, sensor_set)
    except SensorError as exc:
        raise CaseFileError(f"{where}, column '{SENSORS_COLUMN}': {exc}") from None
    return SensorTrajectory(trajectory.t, trajectory.lengths, trajectory.truth, sensor_set=sensor_set, noise=noise,
                            seed=int(seed_text), source=source, digest=digest)

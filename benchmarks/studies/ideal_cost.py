"""What the ideal cable model costs a real robot (``cdpr-bench model-cost``, issue 23 item 6).

For each real-cable robot (swivel pulleys, elastic cables) and each load (its mass scaled), seeded
equilibria are generated with the robot's full model (:func:`problem.poses.generate_poses`) and
solved with the ideal model: the *ideal twin*, the same robot with point anchors at the pulley
points D and inextensible cables. The solver is scipy-lsq's Levenberg-Marquardt (it ignores the
bounds, so the ideal model's own equilibrium is found even where it leaves the box), warm-started at
the true unknowns, so that the error measured is the model's and not a start's. The pose error of
each answer is its position error (mm) and the angle of the rotation between the true and the
answered orientation (mrad).

Two sets of lengths are solved per case:

* ``raw``: the lengths the full model pays out, given as they are to the ideal model;
* ``home``: the lengths with per-cable offsets calibrated at a home pose, as a real robot zeroes its
  encoders there: the home is the full model's equilibrium at the centre of the robot's sampling
  box (its remaining Euler angles started level), and each cable's offset is its full-model length
  minus the ideal twin's length at that same pose, subtracted from every case's lengths.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.formats.atomic import write_atomic
from methods.core.registry import method_class
from problem import model
from problem.cables import IDEAL, Pulleys, is_ideal
from problem.errors import CdprError
from problem.poses import _solved_indices, equilibrium_at, generate_poses
from problem.robot import Robot, bundled_robot_names, load_robot

#: the loads of the study: factors on each robot's published platform mass
LOADS = (0.5, 1.0, 2.0)
#: the two sets of lengths solved per case (see the module docstring)
CALIBRATIONS = ("raw", "home")
#: an ideal answer counts as an equilibrium of the ideal model when its residual is below this
ROOT_TOLERANCE = 1e-9
#: the columns of the study's CSV, one row per case and calibration
COLUMNS = (
    "robot", "model", "load", "case", "mean_length_m", "calibration",
    "position_error_mm", "orientation_error_mrad", "residual", "in_bounds",
)


def real_robot_names() -> list[str]:
    """The bundled robots whose cables are not ideal and whose unknowns are the ideal twin's (pulleys,
    elastic cables; see :func:`check_comparable`)."""
    robots = [load_robot(name) for name in bundled_robot_names()]
    return [robot.name for robot in robots if not is_ideal(robot) and robot.n_unknowns == ideal_twin(robot).n_unknowns]


def check_comparable(robot: Robot, twin: Robot) -> None:
    """Refuse, in one line, a robot whose unknowns are not its twin's pose and tensions.

    The ideal solve starts at the true pose and tensions; sagging cables' unknowns are each
    cable's horizontal and vertical force instead of its tension, which this study does not map yet.
    """
    if robot.n_unknowns != twin.n_unknowns:
        raise CdprError(f"model-cost: robot '{robot.name}' has {robot.n_unknowns} unknowns, not the ideal model's "
                        f"{twin.n_unknowns} (sagging cables are not compared yet)")


def cable_model_name(robot: Robot) -> str:
    """A short name of the robot's cable model: 'pulleys', 'pulleys+elastic', 'elastic', ... or 'ideal'."""
    parts = (["pulleys"] if robot.pulleys is not None else []) + ([robot.cables.model] if robot.cables.model != "ideal"
                                                                 else [])
    return "+".join(parts) or "ideal"


def ideal_twin(robot: Robot) -> Robot:
    """The same robot with point anchors at its pulley points D (its anchors without pulleys) and ideal cables."""
    anchors = robot.anchors if robot.pulleys is None else robot.pulleys.points
    return dataclasses.replace(robot, name=f"{robot.name}-ideal", anchors=np.array(anchors, dtype=float),
                               pulleys=None, cables=IDEAL)


def with_radius(robot: Robot, radius: float) -> Robot:
    """``robot`` with every pulley's radius set to ``radius`` (m); it must have pulleys."""
    pulleys = robot.pulleys
    radii = np.full(robot.n_cables, float(radius))
    return dataclasses.replace(robot, pulleys=Pulleys(pulleys.points, pulleys.axes, pulleys.references, radii))


def with_load(robot: Robot, load: float) -> Robot:
    """``robot`` carrying ``load`` times its platform mass (the same name: its cases' ids stay readable)."""
    if not (math.isfinite(load) and load > 0):
        raise CdprError(f"model-cost: a load must be a positive factor on the robot's mass, got {load!r}")
    return dataclasses.replace(robot, mass=robot.mass * load)


def home_pose(robot: Robot) -> np.ndarray:
    """The full model's equilibrium z at the centre of the sampling box, the other angles started level.

    Its position and (four or five cables) its last Euler angles are held, as the pose generator
    holds a sampled pose; the remaining angles and the tensions solve the balance.
    """
    n = robot.n_cables
    _, solved = _solved_indices(n)
    start = np.concatenate([(robot.sampling_position_min + robot.sampling_position_max) / 2, np.zeros(3),
                            np.full(n, robot.weight / n)])
    return equilibrium_at(robot, start, solved)


def describe_homes(names: list[str]) -> str:
    """Each named robot's home pose at load 1, as 'name (X, Y, Z m; theta, phi, psi rad)' items."""
    homes = {name: home_pose(load_robot(name))[:6] for name in names}
    return "; ".join(f"{name} ({', '.join(f'{v:.4g}' for v in pose[:3])} m; {', '.join(f'{v:.3g}' for v in pose[3:])}"
                     " rad)" for name, pose in homes.items())


def home_offsets(robot: Robot, twin: Robot, home: np.ndarray) -> np.ndarray:
    """Per-cable offsets calibrated at ``home``: the full model's lengths minus the ideal twin's, at that pose."""
    return model.given_lengths(robot, home) - model.inverse_kinematics(twin, home[:6])


def pose_error(truth: np.ndarray, answer: np.ndarray) -> tuple[float, float]:
    """(position error in mm, rotation angle between the two orientations in mrad).

    The angle comes from the Frobenius distance of the rotation matrices,
    ||R1 - R2|| = 2 sqrt(2) sin(angle / 2), which keeps its precision at small angles (an arccos
    of the trace would not).
    """
    rotations = model.rotation_matrix(np.vstack([truth[3:6], answer[3:6]]))
    chord = np.linalg.norm(rotations[0] - rotations[1]) / (2 * math.sqrt(2))
    angle = 2 * math.asin(min(1.0, float(chord)))
    return float(np.linalg.norm(answer[:3] - truth[:3]) * 1e3), angle * 1e3


def _row(robot: Robot, load: float, case_id: str, lengths: np.ndarray, calibration: str, truth: np.ndarray,
         answer: np.ndarray, twin: Robot, given: np.ndarray) -> dict[str, Any]:
    """One CSV row: the ideal answer to ``given`` lengths of the case with full-model ``lengths`` and ``truth``."""
    position, orientation = pose_error(truth, answer)
    residual = float(np.max(np.abs(model.residual_at(twin, answer, given))))
    return dict(robot=robot.name, model=cable_model_name(robot), load=load, case=case_id,
                mean_length_m=float(np.mean(lengths)), calibration=calibration, position_error_mm=position,
                orientation_error_mrad=orientation, residual=residual, in_bounds=bool(twin.bounds.contains(answer)))


def robot_rows(robot: Robot, count: int, seed: int, load: float = 1.0) -> list[dict[str, Any]]:
    """The study's rows of one robot at one load: ``count`` seeded cases, each raw and home-calibrated.

    Parameters
    ----------
    robot
        A robot (its full cable model generates the cases).
    count, seed
        Number of cases and the pose generator's seed.
    load
        Factor on the robot's platform mass.

    Returns
    -------
    list of dict
        Rows with the keys :data:`COLUMNS`, the home pose's own two rows first (case ``home``).
    """
    loaded = with_load(robot, load)
    twin = ideal_twin(loaded)
    check_comparable(loaded, twin)
    step = method_class("scipy-lsq")(algorithm="lm").stepper(twin)
    home = home_pose(loaded)
    offsets = home_offsets(loaded, twin, home)
    cases = [("home", model.given_lengths(loaded, home), home)]
    cases += [(case.case_id, case.lengths, case.truth) for case in generate_poses(loaded, count, seed)]
    rows = []
    for case_id, lengths, truth in cases:
        for calibration, given in zip(CALIBRATIONS, (lengths, lengths - offsets), strict=True):
            answer, _ = step(given, truth)
            rows.append(_row(robot, load, case_id, lengths, calibration, truth, answer, twin, given))
    return rows


def study_rows(names: list[str], count: int, seed: int, loads: tuple[float, ...] = LOADS) -> list[dict[str, Any]]:
    """The rows of every robot named and every load (see :func:`robot_rows`)."""
    robots = [load_robot(name) for name in names]
    return [row for robot in robots for load in loads for row in robot_rows(robot, count, seed, load)]


def _usable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows whose ideal answer is an equilibrium of the ideal model inside the bounds.

    The others are roots with a negative tension (or beyond an angle's bound): near such a case the
    ideal model with every cable taut has no admissible equilibrium (it would slacken a cable), so
    their pose errors are not the ideal model's answer and are counted apart.
    """
    return [row for row in rows if row["in_bounds"] and row["residual"] < ROOT_TOLERANCE]


def _stats(rows: list[dict[str, Any]]) -> str:
    """'median | max' of the position (mm) and orientation (mrad) errors of ``rows``, as table cells."""
    if not rows:
        return "- | - | - | -"
    mm = np.array([row["position_error_mm"] for row in rows])
    mrad = np.array([row["orientation_error_mrad"] for row in rows])
    return f"{np.median(mm):.3g} | {mm.max():.3g} | {np.median(mrad):.3g} | {mrad.max():.3g}"


def _groups(rows: list[dict[str, Any]], keys: tuple[str, ...]) -> dict[tuple, list[dict[str, Any]]]:
    """The random cases' rows (not the home's) grouped by ``keys``, in their first appearance's order."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for row in rows:
        if row["case"] != "home":
            groups.setdefault(tuple(row[key] for key in keys), []).append(row)
    return groups


def load_table(rows: list[dict[str, Any]]) -> list[str]:
    """Markdown lines: the errors per robot, load and calibration, with the home pose's own error."""
    home = {(r["robot"], r["load"], r["calibration"]): r for r in rows if r["case"] == "home"}
    lines = ["| robot | model | load | lengths | cases | ideal roots | in bounds | median mm | max mm | median mrad "
             "| max mrad | at home mm / mrad |", "|" + "---|" * 12]
    for (robot, cables, load, calibration), group in _groups(rows, ("robot", "model", "load", "calibration")).items():
        roots = sum(row["residual"] < ROOT_TOLERANCE for row in group)
        at_home = home[(robot, load, calibration)]
        usable = _usable(group)
        lines.append(f"| {robot} | {cables} | {load:g} | {calibration} | {len(group)} | {roots} | {len(usable)} | "
                     f"{_stats(usable)} | "
                     f"{at_home['position_error_mm']:.3g} / {at_home['orientation_error_mrad']:.3g} |")
    return lines


def length_table(rows: list[dict[str, Any]], bins: int = 3) -> list[str]:
    """Markdown lines: the errors at load 1 per robot and calibration, in ``bins`` equal-count bins of
    the case's mean cable length (shortest first)."""
    lines = ["| robot | lengths | mean length (m) | cases | in bounds | median mm | max mm | median mrad | max mrad |",
             "|" + "---|" * 9]
    for (robot, calibration), group in _groups([r for r in rows if r["load"] == 1.0], ("robot", "calibration")).items():
        ordered = sorted(group, key=lambda row: row["mean_length_m"])
        for part in np.array_split(np.arange(len(ordered)), bins):
            chunk = [ordered[i] for i in part]
            if chunk:
                span = f"{chunk[0]['mean_length_m']:.2f}-{chunk[-1]['mean_length_m']:.2f}"
                usable = _usable(chunk)
                lines.append(f"| {robot} | {calibration} | {span} | {len(chunk)} | {len(usable)} | {_stats(usable)} |")
    return lines


def write_results(rows: list[dict[str, Any]], folder: Path, facts: dict[str, str]) -> tuple[Path, Path]:
    """Write ``ideal-cost.csv`` (the rows) and ``ideal-cost.md`` (the tables, headed by ``facts``:
    command, commit, machine, load, time) into ``folder``; returns both paths."""
    folder.mkdir(parents=True, exist_ok=True)
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    table = folder / "ideal-cost.csv"
    write_atomic(table, text.getvalue())
    header = ["# What the ideal cable model costs a real robot", ""]
    header += [f"* {key}: {value}" for key, value in facts.items()]
    notes = ["", "Errors of the ideal model's answers (scipy-lsq 'lm', warm-started at the truth) against the full "
             "model's true poses: position (mm) and rotation angle (mrad). `raw`: the full model's lengths as they "
             "are; `home`: with per-cable offsets calibrated at the home pose (the full model's equilibrium at the "
             "centre of the robot's sampling box). 'ideal roots': answers whose ideal residual is below "
             f"{ROOT_TOLERANCE:g}; 'in bounds': those roots inside the bounds (tensions >= 0), over which the "
             "errors are taken: the other roots have a negative tension, where the ideal model with every cable "
             "taut has no admissible equilibrium near the truth (it would slacken a cable).",
             "", "## By load (factor on the platform mass)", ""]
    body = load_table(rows) + ["", "## By mean cable length (load 1)", ""] + length_table(rows)
    summary = folder / "ideal-cost.md"
    write_atomic(summary, "\n".join(header + notes + body) + "\n")
    return table, summary

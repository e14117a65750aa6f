"""``cdpr-bench lengths``: the inverse kinematics of one pose in the robot's own cable model.

``--json`` prints ``{"lengths": [...], "swivel": [...], "wrap": [...]}``: the paid-out lengths
(m; for pulleys the arc on the pulley plus the free span, for elastic cables unstrained) and each
pulley's swivel and wrap angle (rad; ``null`` without pulleys). Elastic lengths depend on the
tensions: ``--tensions`` gives them, else the pose's static tensions (:mod:`problem.statics`) are
used, refused in one line when the pose is no equilibrium within the tension limits.

Sagging cables (problem/sagging.py): ``--tensions`` are each cable's tension at the attachment,
and each cable's H, V and unstrained length solve its catenary across its chord with that
tension; without them the pose's static forces are solved in the catenary model itself (the
lengths too, least squares over the balance and the spans, started from the straight cables'
static tensions), refused in one line when they leave the pose unbalanced by more than 1e-7
(N, N m, m). The object then adds ``horizontal`` and ``vertical``: each cable's H and V (N).
"""

from __future__ import annotations

import argparse
import json
import math

NAME = "lengths"
HELP = "inverse kinematics: the cable lengths (and pulley angles) of one pose in the robot's cable model"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", default=None, help="robot TOML file or bundled name (default: paper)")
    parser.add_argument(
        "--pose", type=float, nargs=6, required=True, metavar=("X", "Y", "Z", "THETA", "PHI", "PSI"),
        help="platform position (m) and Euler angles (rad)",
    )
    parser.add_argument(
        "--tensions", type=float, nargs="+", default=None, metavar="F",
        help="cable tensions f1 .. fn (N; default: the pose's static tensions)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")


def _checked_tensions(robot, tensions: list[float]) -> list[float]:
    """``tensions`` when they are n finite, non-negative numbers; else a one-line PoseError."""
    from problem.errors import PoseError

    if len(tensions) != robot.n_cables:
        raise PoseError(f"--tensions: {len(tensions)} values for a robot of {robot.n_cables} cables")
    if not all(math.isfinite(f) and f >= 0 for f in tensions):
        raise PoseError(f"--tensions must be finite and >= 0 (cables cannot push), got {tensions}")
    return tensions


def _static_tensions(robot, pose) -> list[float]:
    """The tensions that hold ``pose`` in equilibrium within the limits, or a one-line PoseError."""
    from problem.errors import PoseError
    from problem.statics import TensionSolver

    found = TensionSolver(robot).solve(pose)
    if not found.certified:
        raise PoseError(
            f"--pose is no equilibrium of robot '{robot.name}' within its tension limits (unbalanced "
            f"wrench {found.residual:.3g}); give --tensions"
        )
    return found.tensions.tolist()


def _sagging_record(robot, pose, tensions: list[float] | None) -> dict[str, object]:
    """:func:`lengths_record` of sagging cables (module docstring)."""
    import numpy as np

    from problem import sagging
    from problem.errors import PoseError

    n = robot.n_cables
    if tensions is not None:
        if not all(f > 0 for f in _checked_tensions(robot, tensions)):
            raise PoseError(f"--tensions must be > 0 for sagging cables (H = 0 is singular), got {tensions}")
        with np.errstate(all="ignore"):
            forces, lengths = sagging.forces_from_tensions(robot, pose, tensions)
        if not (np.all(np.isfinite(lengths)) and np.all(lengths > 0) and np.all(forces[:n] > 0)):
            raise PoseError(f"--tensions {tensions} cannot hold the sagging cables of robot '{robot.name}' across "
                            "their chords at --pose")
    else:
        forces, lengths, imbalance = sagging.static_forces(robot, pose)
        if not imbalance <= sagging.STATIC_TOLERANCE * max(1.0, robot.weight):
            raise PoseError(f"--pose is no equilibrium of robot '{robot.name}' with sagging cables (unbalanced by "
                            f"{imbalance:.3g}); give --tensions")
    return {"lengths": lengths.tolist(), "swivel": None, "wrap": None, "horizontal": forces[:n].tolist(),
            "vertical": forces[n:].tolist()}


def lengths_record(robot, pose, tensions: list[float] | None) -> dict[str, object]:
    """The JSON object of the public contract: lengths, swivel and wrap angles (None without pulleys)."""
    import numpy as np

    from problem import model

    pose = np.asarray(pose, dtype=float)
    if robot.cables.sagging:
        return _sagging_record(robot, pose, tensions)
    if tensions is not None:
        tensions = _checked_tensions(robot, tensions)
    elif robot.cables.elastic:
        tensions = _static_tensions(robot, pose)
    z = np.concatenate([pose, tensions if tensions is not None else np.zeros(robot.n_cables)])
    with np.errstate(invalid="ignore", divide="ignore"):  # a NaN length is refused below, in one line
        angles = model.pulley_angles(robot, pose)
        lengths = model.given_lengths(robot, z)
    if not np.all(np.isfinite(lengths)):
        from problem.errors import PoseError

        i = int(np.flatnonzero(~np.isfinite(lengths))[0])
        raise PoseError(f"--pose puts attachment {i + 1} inside its pulley's roller (no free span)")
    return {
        "lengths": lengths.tolist(),
        "swivel": None if angles is None else angles[0].tolist(),
        "wrap": None if angles is None else angles[1].tolist(),
    }


def run(args: argparse.Namespace) -> int:
    from problem.errors import PoseError
    from problem.robot import load_robot

    if not all(math.isfinite(v) for v in args.pose):
        raise PoseError(f"--pose must be 6 finite numbers, got {args.pose}")
    record = lengths_record(load_robot(args.robot), args.pose, args.tensions)
    if args.json:
        print(json.dumps(record))
        return 0
    print("lengths " + " ".join(f"{v:.12g}" for v in record["lengths"]) + " m")
    for key in ("swivel", "wrap"):
        if record[key] is not None:
            print(f"{key} " + " ".join(f"{v:.9g}" for v in record[key]) + " rad")
    return 0

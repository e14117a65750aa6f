"""``cdpr-bench solve``: solve one direct-kinematics case with one method and print the answer.

``--json`` prints one JSON object with (at least) the keys ``method, status, success, position,
euler, tensions, delta, iterations, nfev, njev, wall_time_s, stable``; ``stable`` is the verdict
of :func:`problem.scoring.stability` on the answer. On a sagging robot ``tensions`` are each
cable's tension at the attachment, and the keys ``horizontal`` and ``vertical`` add the answer's
forces H and V at the anchors (its unknowns, docs/model.md).
"""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING

from benchmarks.commands._options import add_method_file_argument, register_method_files

if TYPE_CHECKING:
    from methods.core.base import Solution

NAME = "solve"
HELP = "solve the direct kinematics for given cable lengths with one method"
DEFAULT_METHOD = "scipy-lsq"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    given = parser.add_mutually_exclusive_group(required=True)
    given.add_argument("--lengths", type=float, nargs="+", metavar="L", help="cable lengths l1 .. ln (m)")
    given.add_argument(
        "--case", metavar="FILE", help="a case file's row instead: its robot, lengths and sensors (docs/sensors.md)"
    )
    parser.add_argument("--case-id", default=None, help="the row of --case (default: its first case)")
    parser.add_argument(
        "--method", default=DEFAULT_METHOD, help=f"method name (default {DEFAULT_METHOD}; see 'cdpr-bench methods')"
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed of the run (default 0)")
    parser.add_argument("--robot", default=None, help="robot TOML file or bundled name (default: paper)")
    parser.add_argument(
        "--param", action="append", default=[], metavar="KEY=VALUE", help="method parameter (repeatable)"
    )
    parser.add_argument("--max-iterations", type=int, default=None, help="iteration cap (generations for GAs)")
    parser.add_argument("--time-limit", type=float, default=None, help="wall-time limit in seconds")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    add_method_file_argument(parser)


def solution_record(solution: Solution, stable: bool) -> dict[str, object]:
    """The JSON object of the public contract (extra keys may be added, never renamed)."""
    return {
        "method": solution.method,
        "status": solution.status,
        "success": solution.converged,  # no truth here: kept equal to "converged" for compatibility
        "converged": solution.converged,
        "position": solution.position.tolist(),
        "euler": solution.euler.tolist(),
        "tensions": solution.tensions.tolist(),
        "delta": solution.delta,
        "iterations": solution.iterations,
        "nfev": solution.nfev,
        "njev": solution.njev,
        "wall_time_s": solution.wall_time,
        "stable": stable,
        "setup_time_s": solution.setup_time,
        "in_bounds": solution.in_bounds,
        "message": solution.message,
        "params": solution.params,
    }


def sagging_forces(robot, z, lengths) -> dict[str, object]:
    """A sagging robot's answer in the record: attachment tensions, and H and V (empty for others)."""
    if not robot.cables.sagging:
        return {}
    from problem import model

    n = robot.n_cables
    return {"tensions": model.attachment_tensions(robot, z, lengths).tolist(), "horizontal": z[6 : 6 + n].tolist(),
            "vertical": z[6 + n :].tolist()}


def case_problem(args: argparse.Namespace):
    """The DKProblem of a case file's row (``--case``, ``--case-id``): its robot, lengths and any
    sensor readings; an unknown id is refused in one line naming the file's first ids."""
    from benchmarks.formats.casefile import read_suite_cases
    from benchmarks.formats.cells import CaseFileError
    from problem.dk import DKProblem
    from problem.robot import load_robot

    entries = read_suite_cases(args.case, load_robot(args.robot) if args.robot else None)
    chosen = [e for e in entries if args.case_id in (None, e.case.case_id)]
    if not chosen:
        ids = ", ".join(e.case.case_id for e in entries[:3])
        raise CaseFileError(f"case file '{args.case}' has no case {args.case_id!r} (its first: {ids})")
    case = chosen[0].case
    return DKProblem(chosen[0].robot, case.lengths, measurements=getattr(case, "measurements", None))


def sensor_figures(problem, z) -> dict[str, object]:
    """The sensor set of the answer's problem and, with sensors, its consistency (docs/sensors.md)."""
    import numpy as np

    from problem.sensors import consistency

    m = problem.measurements
    if m is None:
        return {"sensors": "lengths"}
    if not np.all(np.isfinite(z)):
        return {"sensors": m.label}
    stats = consistency(problem.robot, z, problem.lengths, m)
    return {"sensors": m.label, "chi_square": stats.chi_square, "chi_square_dof": stats.dof,
            "predicted_position_sd": stats.position_sd, "predicted_orientation_sd": stats.orientation_sd}


def _summary(record: dict[str, object]) -> str:
    numbers = lambda values: ", ".join(f"{v:.6g}" for v in values)  # noqa: E731
    return "\n".join(
        [
            f"method {record['method']}: {record['status']} (success: {record['success']}; {record['message']})",
            f"position [{numbers(record['position'])}] m",
            f"euler    [{numbers(record['euler'])}] rad",
            f"tensions [{numbers(record['tensions'])}] N",
            f"Delta {record['delta']:.3g}, stable {record['stable']}, {record['iterations']} iterations, "
            f"nfev {record['nfev']}, njev {record['njev']}, {record['wall_time_s']:.4g} s",
        ]
    )


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from methods.core.base import Budget
    from methods.core.registry import make_method, parse_params
    from problem.dk import DKProblem
    from problem.robot import load_robot
    from problem.scoring import stability

    register_method_files(args)
    method = make_method(args.method, **parse_params(args.param))
    problem = DKProblem(load_robot(args.robot), args.lengths) if args.case is None else case_problem(args)
    budget = Budget(max_iterations=args.max_iterations, time_limit=args.time_limit)
    solution = method.solve(problem, seed=args.seed, budget=budget)
    finite = bool(np.all(np.isfinite(solution.z)))
    stable = finite and stability(problem.robot, solution.z, lengths=problem.lengths).stable
    record = solution_record(solution, stable)
    if finite:
        record.update(sagging_forces(problem.robot, solution.z, problem.lengths))
    record.update(sensor_figures(problem, solution.z))
    print(json.dumps(record) if args.json else _summary(record))
    return 0

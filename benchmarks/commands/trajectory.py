"""``cdpr-bench trajectory``: a smooth move between two cases of a case file, with its verified
equilibrium path, as a trajectory CSV (``step, t, l1..ln``, the true pose and tensions, then the
robot's name or TOML path and content hash, so that ``cdpr-bench track`` needs no ``--robot``)."""

from __future__ import annotations

import argparse

NAME = "trajectory"
HELP = "write a trajectory: smooth cable lengths from one case to another, with the true equilibrium path"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--from-case", required=True, metavar="ID", help="case_id where the move starts")
    parser.add_argument("--to-case", required=True, metavar="ID", help="case_id where the move ends")
    parser.add_argument("--cases", default="quick", help="suite name or case CSV holding both cases (default: quick)")
    parser.add_argument("--robot", default=None, help="robot TOML file or bundled name (default: paper)")
    parser.add_argument("--rate", type=float, default=1000.0, help="steps per second (default 1000)")
    parser.add_argument("--seconds", type=float, default=2.0, help="duration of the move (default 2)")
    parser.add_argument(
        "--profile", choices=("pose", "lengths"), default="pose",
        help="blend the two true poses (default; lengths by inverse kinematics) or the two cases' lengths",
    )
    parser.add_argument("--out", required=True, help="output CSV path")


def run(args: argparse.Namespace) -> int:
    from benchmarks.formats.casefile import robot_source
    from benchmarks.formats.trajectory_file import write_trajectory
    from benchmarks.suites.loading import load_suite, named_suites, suites_folder
    from problem.trajectory import TrajectoryError, case_to_case

    suite = load_suite(args.cases, args.robot)
    cases = {case.case_id: case for case in suite.cases}
    for case_id in (args.from_case, args.to_case):
        if case_id not in cases:
            known = ", ".join(list(cases)[:5])
            raise TrajectoryError(f"case '{case_id}' is not in suite '{args.cases}' (its cases: {known}, ...)")
    robot, other = suite.robot_of(args.from_case), suite.robot_of(args.to_case)
    if robot.name != other.name:  # names are unique within a suite file
        raise TrajectoryError(
            f"case '{args.from_case}' is for robot '{robot.name}' and '{args.to_case}' for '{other.name}': "
            "a move stays on one robot"
        )
    path = case_to_case(robot, cases[args.from_case], cases[args.to_case], args.rate, args.seconds, args.profile)
    suite_file = suites_folder() / f"{args.cases}.csv" if args.cases in named_suites() else args.cases
    source = args.robot if args.robot is not None else robot_source(suite_file, args.from_case)
    out = write_trajectory(path, args.out, robot, source)
    move = f"from '{args.from_case}' to '{args.to_case}' (robot '{robot.name}')"
    print(f"wrote {len(path.t)} steps {move} to {out}")
    return 0

"""``cdpr-bench poses``: write random feasible poses (lengths + ground truth) to a CSV."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from problem.robot import Robot

NAME = "poses"
HELP = "generate random feasible, stable equilibria (lengths and ground truth) as a case CSV"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--count", type=int, required=True, help="number of poses")
    parser.add_argument("--seed", type=int, required=True, help="random seed (same seed, same file)")
    parser.add_argument("--robot", default=None, help="robot TOML file or bundled name (default: paper)")
    parser.add_argument("--out", required=True, help="output CSV path")
    parser.add_argument(
        "--tension-margin", type=float, default=0.01, help="fraction of the tension range kept clear of the limits"
    )
    parser.add_argument(
        "--slack",
        action="store_true",
        help="cases whose equilibrium has one slack cable (f = 0), cycling through the cables (problem/slack.py)",
    )
    parser.add_argument(
        "--mark-ambiguous",
        action="store_true",
        help="add a column 'ambiguous': more than one stable, feasible, in-bounds equilibrium (all-solutions oracle)",
    )
    parser.add_argument(
        "--scenario",
        default="random",
        help="random (default), edge, ill-conditioned, ambiguous, slack or noisy (see problem/scenarios.py)",
    )
    parser.add_argument(
        "--sensors",
        default=None,
        help="read each case by these sensors at its truth, e.g. lengths,swivel,inclinometer,yaw,loads "
        "(docs/sensors.md)",
    )
    parser.add_argument("--noise", default=None, help="noise file (TOML) of --sensors: sigma, bias, step per sensor")


def _check_sagging_options(robot, args: argparse.Namespace) -> None:
    """Refuse, in one line, slack cases of a sagging robot (a catenary hangs and still pulls);
    its scenarios are refused or made by :func:`problem.scenarios.generate_scenario`."""
    from problem.errors import PoseGenerationError
    from problem.scenarios import NOT_SAGGING

    if robot.cables.sagging and args.slack:
        raise PoseGenerationError(f"--slack: robot '{robot.name}' has sagging cables: {NOT_SAGGING['slack']}")


def run(args: argparse.Namespace) -> int:
    from benchmarks.formats.casefile import write_cases
    from problem.poses import check_tension_margin, generate_poses, mark_ambiguity
    from problem.robot import load_robot
    from problem.slack import generate_slack_cases

    check_tension_margin(args.tension_margin)  # refused even where unused (--slack), never ignored silently
    robot = load_robot(args.robot)
    read_by = _sensor_reading(args, robot)
    _check_sagging_options(robot, args)
    if args.slack:
        cases = generate_slack_cases(robot, args.count, args.seed)
    elif args.scenario != "random":
        from problem.scenarios import generate_scenario

        cases = generate_scenario(robot, args.scenario, args.count, args.seed, tension_margin=args.tension_margin)
    else:
        cases = generate_poses(robot, args.count, args.seed, tension_margin=args.tension_margin)
    if args.mark_ambiguous:
        cases = mark_ambiguity(robot, cases)
    if read_by is not None:
        from problem.sensor_cases import sensor_cases

        cases = sensor_cases(robot, cases, *read_by, seed=args.seed)
    # the file names its robot (and its content hash) and scenario, so a run of it needs no --robot
    scenario = "slack" if args.slack else args.scenario
    path = write_cases(cases, args.out, robot, args.robot, scenario=scenario)
    print(f"wrote {len(cases)} poses of robot '{robot.name}' to {path}")
    return 0


def _sensor_reading(args: argparse.Namespace, robot: Robot) -> tuple[tuple[str, ...], dict] | None:
    """The sensor set and its noise (``--sensors``, ``--noise``), None without ``--sensors``;
    refused (SensorError, one line) without a noise file, with one but no sensors, with sensors
    the robot lacks, or with cases whose truth is not the pose the sensors read (``--slack``,
    ``--scenario slack`` or ``noisy``)."""
    from problem.sensors import SensorError, check_robot, parse_sensors, read_noise

    if args.sensors is None:
        if args.noise is not None:
            raise SensorError("--noise needs --sensors (the sensors whose noise it gives)")
        return None
    sensor_set = parse_sensors(args.sensors)
    check_robot(robot, sensor_set)
    if args.noise is None:
        raise SensorError("--sensors needs --noise FILE.toml (each sensor's sigma; docs/sensors.md)")
    if args.slack or args.scenario in ("slack", "noisy"):
        scenario = "slack" if args.slack else args.scenario
        raise SensorError(f"--sensors reads taut, noise-free cases, not those of the {scenario} scenario")
    return sensor_set, read_noise(args.noise, sensor_set)

"""``cdpr-bench track``: solve every step of a trajectory with one method, each warm-started from
the previous answer; per-step wall time, errors against the true path and jumps to another branch.

``--json`` prints one object with exactly the keys ``steps, median_step_s, p99_step_s,
within_budget, max_position_error, max_orientation_error, jumps`` (benchmarks/harness/tracking.py says
what each means); ``--out FILE`` writes the per-step records. The robot is the one the trajectory
file names (``--robot`` then must be that robot), else ``--robot`` (default: paper).

``--sensors SET --noise FILE.toml [--seed S]`` reads every step at its true equilibrium by the
sensor set with the noise file's seeded noise and tracks the weighted estimation problem
(docs/sensors.md, "Tracking with sensors"); the JSON keys are the same.
"""

from __future__ import annotations

import argparse
import json

from benchmarks.commands._options import add_method_file_argument, register_method_files

NAME = "track"
HELP = "track a trajectory with one method, each step warm-started from the previous answer"
DEFAULT_METHOD = "newton"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--trajectory", required=True, help="trajectory CSV written by 'cdpr-bench trajectory'")
    parser.add_argument("--method", default=DEFAULT_METHOD, help=f"local method name (default {DEFAULT_METHOD})")
    parser.add_argument(
        "--robot", default=None,
        help="robot TOML file or bundled name (default: the robot the trajectory file names, else paper)",
    )
    parser.add_argument(
        "--param", action="append", default=[], metavar="KEY=VALUE", help="method parameter (repeatable)"
    )
    parser.add_argument(
        "--budget-us", dest="deadline_us", type=float, default=1000.0,
        help="deadline of one step in microseconds (default 1000)"
    )
    parser.add_argument(
        "--sensors", default=None,
        help="read every step by this sensor set (comma-separated, with lengths, e.g. lengths,inclinometer,yaw)",
    )
    parser.add_argument("--noise", default=None, help="noise file (TOML) of the sensor set; needed with --sensors")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sensors' noise (default 0)")
    parser.add_argument("--out", default=None, help="also write the per-step records to this CSV")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    add_method_file_argument(parser)


def run(args: argparse.Namespace) -> int:
    from benchmarks.formats.trajectory_file import load_trajectory
    from benchmarks.harness.tracking import step_readings, summary, track, write_steps
    from methods.core.registry import make_method, parse_params
    from problem.robot import load_robot
    from problem.sensors import SensorError, parse_sensors, read_noise
    from problem.trajectory import TrajectoryError

    if not args.deadline_us > 0:
        raise TrajectoryError(f"--budget-us must be positive, got {args.deadline_us}")
    register_method_files(args)
    given = load_robot(args.robot) if args.robot is not None else None
    method = make_method(args.method, **parse_params(args.param))
    if (args.sensors is None) != (args.noise is None):
        raise SensorError("--sensors and --noise go together: the sensor set and the noise file of its readings")
    sensor_set = parse_sensors(args.sensors) if args.sensors is not None else None
    noise = read_noise(args.noise, sensor_set) if sensor_set is not None else None
    robot, path = load_trajectory(args.trajectory, given)
    readings = step_readings(robot, path, sensor_set, noise, args.seed) if sensor_set is not None else None
    records = track(robot, path, method, readings=readings)
    result = summary(records, args.deadline_us * 1e-6)
    if args.out:
        write_steps(records, args.out)
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{args.method}: {result['steps']} steps, median {result['median_step_s'] * 1e6:.1f} us, "
            f"p99 {result['p99_step_s'] * 1e6:.1f} us, "
            f"{100 * result['within_budget']:.1f} % within {args.deadline_us:g} us; "
            f"max errors {result['max_position_error']} m, {result['max_orientation_error']} rad; "
            f"jumps {result['jumps']}"
        )
    return 0

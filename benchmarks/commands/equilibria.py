"""``cdpr-bench equilibria``: every equilibrium for given cable lengths (problem.equilibria).

``--json`` prints one object with ``solutions`` (each with ``position, euler, tensions,
feasible, in_bounds, stable, taut``, plus ``stability, residual, condition_number``),
``complex_count``, ``real_count`` (both of the all-taut system) and the certificate data:
``paths_tracked, paths_failed, paths_at_infinity, duplicate_endpoints, max_residual,
max_condition_number, complete, degenerate, message`` and one entry per taut-cable subset in
``subsets`` (with its start system's trace-test verdict and, for a degenerate subset or one not
certified complete, why: ``degenerate_reason``, ``incomplete_reason``). ``certified`` is
``complete`` and ``uncertified_reason`` says why a set is not certified (a pulley robot never is:
its equilibria are the point-anchor model's followed by continuation, :mod:`problem.equilibria.pulleys`;
nor a sagging one: straight inextensible cables' equilibria followed to the cables' weight,
:mod:`problem.equilibria.sagging`; the subsets are then that model's). A sagging robot's
``tensions`` are the attachment tensions, and ``horizontal`` and ``vertical`` add H and V.
``taut`` has one flag per cable. ``--certify`` adds to each solution its interval certificate
(``certificate``: ``test``, ``unique``, ``radius``, ``position_radius``, ``rotation_radius``,
``tension_radius``, ``reason``; :mod:`problem.equilibria.interval_certificate`) and to the object
``roots_certified`` and ``roots_distinct``. Degenerate lengths (equilibria not isolated, e.g.
perfectly symmetric ones) are reported with a message and exit code 1.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from benchmarks.commands.solve import sagging_forces
from problem.dk import validate_lengths
from problem.equilibria import Certificate, Equilibrium, EquilibriumSet, all_equilibria
from problem.equilibria.cable_models import (
    ensure_oracle_start_systems,
    has_oracle_start_system,
    oracle_start_system,
    polynomial_model,
)
from problem.equilibria.interval_certificate import certify_equilibria, distinct, radii_record
from problem.equilibria.polynomial import check_supported
from problem.equilibria.startdata import MAX_SLACK, cable_subsets, cache_dir, degenerate_reason
from problem.robot import Robot, load_robot

NAME = "equilibria"
HELP = "list every equilibrium (all real roots, slack cases, stability) for given cable lengths"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--lengths", type=float, nargs="+", required=True, metavar="L", help="cable lengths l1 .. ln (m)"
    )
    parser.add_argument("--robot", default=None, help="robot TOML file or bundled name (default: paper)")
    parser.add_argument("--no-slack", action="store_true", help="only the all-taut system (skip 1 or 2 slack cables)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.add_argument("--certify", action="store_true",
                        help="prove each root by Krawczyk's interval test: a small box holding exactly one exact root")


def solution_record(root: Equilibrium) -> dict[str, object]:
    """One equilibrium as the JSON object of ``solutions`` (also in an instance line, ``cdpr-bench instances``)."""
    return {
        "position": root.position.tolist(),
        "euler": root.euler.tolist(),
        "tensions": root.tensions.tolist(),
        "feasible": root.feasible,
        "in_bounds": root.in_bounds,
        "stable": root.stable,
        "taut": list(root.taut),
        "stability": root.stability,
        "residual": root.residual,
        "condition_number": root.condition,
    }


def _subset(robot: Robot, cert: Certificate, source: str) -> dict[str, object]:
    start = oracle_start_system(polynomial_model(robot), cert.cables)
    return {
        "taut_cables": [c + 1 for c in cert.cables],
        "paths_tracked": cert.paths_tracked,
        "paths_failed": cert.paths_failed,
        "paths_at_infinity": cert.paths_at_infinity,
        "duplicate_endpoints": cert.duplicate_endpoints,
        "complex_count": cert.complex_count,
        "real_count": cert.real_count,
        "max_condition_number": cert.max_condition,
        "degenerate_system": cert.degenerate_system,
        "start_roots_verified": cert.start_roots_verified,
        "trace_test_passed": cert.trace_test_passed,
        "trace_deviation": start.trace if math.isfinite(start.trace) else None,  # None: not run
        "trace_escaping_coordinates": list(start.escaping),
        "degenerate_reason": degenerate_reason(robot, cert.cables) if cert.degenerate_system else "",
        "incomplete_reason": _incomplete_reason(cert, source, robot.cables.sagging),
    }


def _incomplete_reason(cert: Certificate, source: str = "ROBOT", sagging: bool = False) -> str:
    """Why a subset's start system is not certified complete and what to run about it, in words
    ("" when it is); ``source`` is the robot as given on the command line. A sagging robot's start
    systems are those of its straight cables, which the command completes for a robot file of
    the same anchors, attachments and centre of gravity with ideal cables (its start systems are
    filed under that geometry)."""
    if cert.start_complete:
        return ""
    known, counted = cert.paths_tracked, cert.start_roots_verified
    target = "IDEAL.toml` (a robot file of its geometry with ideal cables)" if sagging else f"{source}`"
    remedy = (f"; `python3 -m problem.equilibria.regenerate --continue {target} searches further "
              "(minutes, longer each rerun)")
    if counted > known:
        return (f"msolve counts {counted} start roots and {known} are known: up to {counted - known} "
                "roots of these lengths may be missing" + remedy)
    return "the start roots did not pass the trace test, so some may be missing" + remedy


def interval_certificates(robot: Robot, result: EquilibriumSet, solutions: list[dict]) -> dict[str, object]:
    """Put each root's interval certificate into its JSON object (``solutions``, in the order of
    ``result.solutions``) and return the set's keys: how many roots are certified, and whether
    they are distinct (disjoint boxes within each taut-cable subset)."""
    found = certify_equilibria(robot, result.lengths, result.solutions)
    for solution, certificate in zip(solutions, found, strict=True):
        solution["certificate"] = radii_record(robot, result.lengths, certificate)
    return {"roots_certified": sum(c.unique for c in found), "roots_distinct": distinct(result.solutions, found)}


def record(robot: Robot, result: EquilibriumSet, source: str | None = None,
           certify: bool = False) -> dict[str, object]:
    """The JSON object of the public contract (extra keys may be added, never renamed); ``source``
    is the robot as given on the command line (default: its name), for the remedies it names;
    ``certify`` adds the interval certificates (:func:`interval_certificates`)."""
    taut = result.taut_certificate
    solutions = [solution_record(s) | sagging_forces(robot, s.z, result.lengths) for s in result.solutions]
    certified = interval_certificates(robot, result, solutions) if certify else {}
    return {
        "solutions": solutions,
        "complex_count": result.complex_count,
        "real_count": result.real_count,
        "paths_tracked": taut.paths_tracked,
        "paths_failed": taut.paths_failed,
        "paths_at_infinity": taut.paths_at_infinity,
        "duplicate_endpoints": taut.duplicate_endpoints,
        "max_residual": result.max_residual,
        "max_condition_number": taut.max_condition,
        "complete": result.complete,
        "degenerate": result.degenerate,
        "message": result.message,
        "subsets": [_subset(robot, c, source or robot.name) for c in result.certificates],
        "certified": result.complete,
        "uncertified_reason": _uncertified_reason(result),
    } | certified


def _uncertified_reason(result: EquilibriumSet) -> str:
    """Why the set is not certified complete, in one line ("" when it is)."""
    if result.complete:
        return ""
    if result.uncertified_reason:
        return result.uncertified_reason
    if result.degenerate:
        return result.message
    return "a start system is not certified complete or a path failed (see the subsets)"


def _certificate_text(certificate: dict[str, object] | None) -> str:
    """A root's interval certificate in words ('' without --certify)."""
    if certificate is None:
        return ""
    if not certificate["unique"]:
        return f"; not certified: {certificate['reason']}"
    return (f"; certified ({certificate['test']}): one exact root within {certificate['position_radius']:.1e} m, "
            f"{certificate['rotation_radius']:.1e} in R, {certificate['tension_radius']:.1e} N")


def _table(result: EquilibriumSet, source: str, data: dict[str, object]) -> str:
    """The text answer; ``data`` is the JSON object, whose interval certificates (--certify) it shows."""
    numbers = lambda values: " ".join(f"{v:8.4f}" for v in values)  # noqa: E731
    lines = [
        f"{result.complex_count} finite complex roots, {result.real_count} real (all cables taut); "
        f"{len(result.physical)} stable, feasible and in bounds",
        f"{'position (m)':>26}  {'euler (rad)':>26}  tensions (N)",
    ]
    for s, solution in zip(result.solutions, data["solutions"], strict=True):
        flags = ", ".join(
            name for name, on in (("feasible", s.feasible), ("in bounds", s.in_bounds), (s.stability, True)) if on
        )
        slack = [i + 1 for i, t in enumerate(s.taut) if not t]
        lines.append(f"{numbers(s.position)}  {numbers(s.euler)}  {numbers(solution['tensions'])}  {flags}"
                     + (f", slack {slack}" if slack else "") + _certificate_text(solution.get("certificate")))
    failed = sum(c.paths_failed for c in result.certificates)
    lines.append(f"paths failed: {failed}; max residual {result.max_residual:.2g}; complete: {result.complete}")
    if result.uncertified_reason:
        lines.append(f"not certified: {result.uncertified_reason}")
    lines += [
        f"cables {subset['taut_cables']} taut: {subset['incomplete_reason']}"
        for c, subset in zip(result.certificates, data["subsets"], strict=True)
        if not c.start_complete
    ]
    if "roots_certified" in data:
        lines.append(f"interval certificates (Krawczyk): {data['roots_certified']} of {len(result.solutions)} roots "
                     f"proven real and isolated; distinct: {data['roots_distinct']}")
    return "\n".join(lines)


def _compute_if_uncached(robot: Robot, slack: bool) -> None:
    """Compute the start systems a robot lacks (minutes, once), with a progress bar, and say
    where they are cached."""
    subsets = cable_subsets(robot, MAX_SLACK if slack else 0)
    missing = [c for c in subsets if not has_oracle_start_system(robot, c)]
    if missing:
        print(f"cdpr-bench equilibria: robot '{robot.name}' has no stored start roots for {len(missing)} cable "
              f"subset(s); computing them by monodromy once (minutes), cached in {cache_dir()}", file=sys.stderr)
        ensure_oracle_start_systems(robot, missing)


def run(args: argparse.Namespace) -> int:
    robot = load_robot(args.robot)
    check_supported(polynomial_model(robot))
    lengths = validate_lengths(robot, args.lengths)
    _compute_if_uncached(robot, not args.no_slack)
    result = all_equilibria(robot, lengths, slack=not args.no_slack)
    data = record(robot, result, args.robot, certify=args.certify)
    print(json.dumps(data) if args.json else _table(result, args.robot or robot.name, data))
    if result.degenerate:
        print(f"cdpr-bench equilibria: {result.message}", file=sys.stderr)
        return 1
    return 0

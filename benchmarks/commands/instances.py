"""``cdpr-bench instances --suite standard|FILE --out DIR``: the suite's certified instance set.

Writes DIR/instances.jsonl (one JSON line per case: robot, lengths, scenario, generating pose and
every equilibrium of the oracle with its certificates, :mod:`benchmarks.formats.instances`),
DIR/instances.schema.json and DIR/README.md (the format).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from benchmarks.formats.instances import INSTANCES_FILE

if TYPE_CHECKING:
    from problem.equilibria import Equilibrium, EquilibriumSet
    from problem.poses import Case
    from problem.robot import Robot

NAME = "instances"
HELP = "write a suite's certified instance set: every equilibrium of each case, one JSON line per case"

README = """# The certified instance set of suite {suite}

`{file}` holds {count} lines, one per case of suite `{suite}` (sha256 {digest}), written by
`cdpr-bench instances --suite {suite}{compress}`. Each line is one JSON object (schema: `{schema}`,
JSON Schema 2020-12; format `{format}`):

* `case_id`, `scenario`, `lengths` (m), `truth`: the generating pose and tensions
  z = [X, Y, Z, theta, phi, psi, f1..fn] (R = Rx(theta) Ry(phi) Rz(psi));
* `robot`: `name`, `hash` (its content hash, `problem.robot.robot_digest`) and `toml`, the full
  text of the bundled robot file (null for a robot that is not bundled);
* `equilibria`: every equilibrium the oracle found for the lengths: the all-taut real roots (any
  sign of tension) and the feasible ones with one or two slack cables, each with `position`,
  `euler`, `rotation_matrix`, `tensions`, `slack_cables` (1-based), `stability`, `stable`,
  `feasible`, `in_bounds`, `energy` (m g times the height of the centre of gravity, J),
  `residual`, `condition_number`, `label` (`generating`: the root the generating pose is;
  otherwise another stable-feasible or an infeasible root) and `certificate`, its interval
  certificate: `test` (`krawczyk`) and `unique` true when Krawczyk's test in outward-rounded
  interval arithmetic proved that a box around the root holds exactly one exact root of its
  taut-cable subset's polynomial system, with the box's half-widths `radius` (largest, in the
  unknowns X, r1, r2, [r3], t_i = f_i / (l_i m g)), `position_radius` (m), `rotation_radius`
  (entries of R) and `tension_radius` (N); otherwise `test` null and `reason` says why;
* `certificates`: what `cdpr-bench equilibria --json` prints besides the solutions: the counts
  of the all-taut system, `complete`, `degenerate`, and per taut-cable subset in `subsets` the
  msolve count of its start roots (`start_roots_verified`) and the trace test
  (`trace_test_passed`, `trace_deviation`), which together certify the count complete;
  `roots_certified` (roots whose interval certificate passed) and `roots_distinct` (their boxes
  are disjoint within each subset, so they are distinct roots).

{complete} of the {count} cases have a count certified complete (`certificates.complete`); for the others
each uncertified subset's `incomplete_reason` says why.
{certified} of the {roots} equilibria carry an interval certificate (`certificate.unique`){uncertified};
the largest certified box has `position_radius` {position:.1e} m and `tension_radius` {tension:.1e} N.

Read it with `benchmarks.formats.instances.read_instances(folder)` (one dict per case; a
`.gz` file is read as it is).
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--suite", default="standard", help="standard (default), another bundled suite, or a case CSV")
    parser.add_argument("--robot", default=None, help="robot of a case CSV without a robot column (default: paper)")
    parser.add_argument("--out", required=True, metavar="DIR", help="folder the instance set is written to")
    parser.add_argument("--compress", action="store_true", help=f"write {INSTANCES_FILE}.gz (gzip) instead")


def robot_record(robot: Robot) -> dict[str, Any]:
    """Name, content hash and, when it is the bundled robot of that name, its file's full text."""
    from importlib import resources

    from problem.robot import bundled_robot_names, load_robot, robot_digest

    digest = robot_digest(robot)
    bundled = robot.name in bundled_robot_names() and robot_digest(load_robot(robot.name)) == digest
    text = resources.files("problem").joinpath("robots", f"{robot.name}.toml").read_text() if bundled else None
    return dict(name=robot.name, hash=digest, toml=text)


def equilibrium_record(robot: Robot, root: Equilibrium, found: EquilibriumSet, case: Case,
                       solution: dict[str, Any]) -> dict[str, Any]:
    """One equilibrium of a case: its object of ``cdpr-bench equilibria --certify --json``
    (``solution``), with what an instance line adds."""
    from problem.energy import potential_energy
    from problem.equilibria.classify import classify_answer
    from problem.model import rotation_matrix

    return solution | dict(
        rotation_matrix=rotation_matrix(root.z[3:6]).reshape(3, 3).tolist(),
        slack_cables=[i + 1 for i, taut in enumerate(root.taut) if not taut],
        energy=potential_energy(robot, root.z),
        label=classify_answer(found, root.z, case.truth),
    )


def case_record(robot: Robot, case: Case, scenario: str) -> dict[str, Any]:
    """The instance line of one case: its robot, lengths, truth, equilibria and certificates."""
    from benchmarks.commands.equilibria import record
    from benchmarks.formats.instances import FORMAT
    from problem.equilibria import all_equilibria

    found = all_equilibria(robot, case.lengths)
    certificates = record(robot, found, certify=True)
    solutions = certificates.pop("solutions")
    return dict(
        format=FORMAT,
        case_id=case.case_id,
        scenario=scenario,
        lengths=[float(v) for v in case.lengths],
        truth=[float(v) for v in case.truth],
        robot=robot_record(robot),
        equilibria=[equilibrium_record(robot, root, found, case, solution)
                    for root, solution in zip(found.solutions, solutions, strict=True)],
        certificates=certificates,
    )


def certificate_summary(records: list[dict[str, Any]]) -> dict[str, Any]:
    """What the README says of the interval certificates of all lines: how many roots are
    certified, why the others are not (case ids), and the largest certified box."""
    from benchmarks.harness.labels import named_few

    roots = [(line["case_id"], root["certificate"]) for line in records for root in line["equilibria"]]
    passed = [c for _, c in roots if c["unique"]]
    by_reason: dict[str, list[str]] = {}
    for case, c in roots:
        if not c["unique"]:
            by_reason.setdefault(c["reason"], []).append(case)
    failed = [f"{len(cases)} roots of {named_few(list(dict.fromkeys(cases)))}: {reason}"
              for reason, cases in by_reason.items()]
    return dict(
        certified=len(passed),
        roots=len(roots),
        uncertified=f" (not certified: {'; '.join(failed)})" if failed else "",
        position=max((c["position_radius"] for c in passed), default=0.0),
        tension=max((c["tension_radius"] for c in passed), default=0.0),
    )


def run(args: argparse.Namespace) -> int:
    import gzip
    import json
    from pathlib import Path

    from benchmarks.formats.atomic import write_atomic, writing
    from benchmarks.formats.instances import FORMAT, SCHEMA, SCHEMA_FILE
    from benchmarks.harness.records import UNKNOWN_SCENARIO
    from benchmarks.suites.loading import load_suite

    suite = load_suite(args.suite, args.robot)
    records = [
        case_record(suite.robot_of(case.case_id), case, suite.scenarios.get(case.case_id, UNKNOWN_SCENARIO))
        for case in suite.cases
    ]
    lines = [json.dumps(line) for line in records]
    complete = sum(bool(line["certificates"]["complete"]) for line in records)
    out = Path(args.out)
    with writing(out):
        out.mkdir(parents=True, exist_ok=True)
    text = ("\n".join(lines) + "\n").encode()
    name = f"{INSTANCES_FILE}.gz" if args.compress else INSTANCES_FILE
    write_atomic(out / name, gzip.compress(text, mtime=0) if args.compress else text)  # mtime 0: the same bytes
    write_atomic(out / SCHEMA_FILE, json.dumps(SCHEMA, indent=2) + "\n")
    readme = README.format(
        suite=suite.name,
        file=name,
        count=len(lines),
        digest=suite.digest,
        schema=SCHEMA_FILE,
        format=FORMAT,
        complete=complete,
        compress=" --compress" if args.compress else "",
        **certificate_summary(records),
    )
    write_atomic(out / "README.md", readme)
    print(f"wrote {len(lines)} cases to {out / name}")
    return 0

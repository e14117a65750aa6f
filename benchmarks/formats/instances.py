"""The certified instance set: one JSON line per case (``cdpr-bench instances``), its schema and a reader.

A line holds the case (its id, scenario, lengths, generating pose ``truth``), its robot (name,
content hash, and the full TOML text of a bundled robot), and every equilibrium the oracle found
for its lengths (pose, rotation matrix, tensions, slack cables, stability, feasibility, in-bounds,
potential energy, residual, its label against the generating pose) with the oracle's
certificates: per taut-cable subset, the msolve count of its start roots and the trace test; and
per equilibrium its interval certificate (``certificate``: a box holding exactly one exact root,
:mod:`problem.equilibria.interval_certificate`). Lines written before the interval certificates
have no ``certificate``; :func:`certified_roots` tells them apart.
"""

from __future__ import annotations

import gzip
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from problem.errors import CdprError

#: the file of the lines, in the output folder
INSTANCES_FILE = "instances.jsonl"
SCHEMA_FILE = "instances.schema.json"
FORMAT = "cdpr-bench-instances-v1"

_NUMBERS = {"type": "array", "items": {"type": "number"}}
_RADIUS = {"type": ["number", "null"], "minimum": 0}
#: a root's interval certificate (problem.equilibria.interval_certificate.radii_record)
_CERTIFICATE = {
    "type": "object",
    "required": ["test", "unique", "radius", "position_radius", "rotation_radius", "tension_radius", "reason"],
    "properties": {
        "test": {"enum": ["krawczyk", None], "description": "the interval test that passed (null: none did)"},
        "unique": {"type": "boolean", "description": "the box holds exactly one exact root of the subset's system"},
        "radius": _RADIUS | {"description": "the box's largest half-width in the unknowns X, r1, r2, [r3], t"},
        "position_radius": _RADIUS | {"description": "half-width of the box in X, Y, Z (m)"},
        "rotation_radius": _RADIUS | {"description": "half-width of the box in the entries of R"},
        "tension_radius": _RADIUS | {"description": "half-width of the box in the tensions (N)"},
        "reason": {"type": "string", "description": "why the test failed ('' when it passed)"},
    },
}
_EQUILIBRIUM = {
    "type": "object",
    "required": [
        "position",
        "euler",
        "rotation_matrix",
        "tensions",
        "slack_cables",
        "stability",
        "stable",
        "feasible",
        "in_bounds",
        "energy",
        "residual",
        "label",
    ],
    "properties": {
        "position": _NUMBERS | {"description": "X, Y, Z of the platform's reference point (m)"},
        "euler": _NUMBERS | {"description": "theta, phi, psi (rad), R = Rx(theta) Ry(phi) Rz(psi)"},
        "rotation_matrix": {"type": "array", "items": _NUMBERS, "description": "R, 3 rows of 3"},
        "tensions": _NUMBERS | {"description": "cable tensions (N), 0 on a slack cable"},
        "slack_cables": {"type": "array", "items": {"type": "integer"}, "description": "1-based"},
        "stability": {"type": "string"},
        "energy": {"type": "number", "description": "m g times the height of the centre of gravity (J)"},
        "residual": {"type": "number"},
        "label": {"type": "string", "description": "generating (the generating pose's root), or another label"},
        "certificate": _CERTIFICATE,
    },
}
#: the JSON schema (draft 2020-12) of one line
SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "One case of the cdpr-bench certified instance set",
    "type": "object",
    "required": ["format", "case_id", "scenario", "lengths", "truth", "robot", "equilibria", "certificates"],
    "properties": {
        "format": {"const": FORMAT},
        "case_id": {"type": "string"},
        "scenario": {"type": "string"},
        "lengths": _NUMBERS | {"description": "given cable lengths l1..ln (m)"},
        "truth": _NUMBERS | {"description": "generating pose and tensions z = [X, Y, Z, theta, phi, psi, f1..fn]"},
        "robot": {
            "type": "object",
            "required": ["name", "hash", "toml"],
            "properties": {
                "name": {"type": "string"},
                "hash": {"type": "string", "description": "problem.robot.robot_digest, sha256"},
                "toml": {"type": ["string", "null"], "description": "the robot file's text (null: not bundled)"},
            },
        },
        "equilibria": {"type": "array", "items": _EQUILIBRIUM},
        "certificates": {
            "type": "object",
            "description": "as `cdpr-bench equilibria --json` prints them: counts, complete, and one entry per "
            "taut-cable subset in `subsets` (start_roots_verified: the msolve count; trace_test_passed)",
        },
    },
}


class InstanceFileError(CdprError):
    """An instance file that cannot be read; the message names the file and line."""


def instance_file(path: Path) -> Path:
    """The instance file a path names: itself, or in a folder its INSTANCES_FILE or the gzip-compressed one."""
    if path.is_dir():
        plain, packed = path / INSTANCES_FILE, path / f"{INSTANCES_FILE}.gz"
        path = packed if packed.is_file() and not plain.is_file() else plain
    if not path.is_file():
        raise InstanceFileError(f"'{path}' does not exist: give an {INSTANCES_FILE}(.gz) or its folder")
    return path


def read_instances(path: str | Path) -> Iterator[dict[str, Any]]:
    """The cases of an instance file (or of the INSTANCES_FILE in a folder), one dict per line.

    Parameters
    ----------
    path
        ``instances.jsonl``, ``instances.jsonl.gz`` or the folder that holds one.

    Yields
    ------
    dict
        One case, as :data:`SCHEMA` describes it.

    Raises
    ------
    InstanceFileError
        The file is missing, or a line is not JSON or not of this format (naming the line).
    """
    path = instance_file(Path(path))
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt", encoding="utf-8") as lines:
        for number, line in enumerate(lines, start=1):
            try:
                case = json.loads(line)
            except ValueError as exc:
                raise InstanceFileError(f"'{path}' line {number}: not JSON ({exc})") from None
            if not isinstance(case, dict) or case.get("format") != FORMAT:
                raise InstanceFileError(f"'{path}' line {number}: not a line of format {FORMAT}")
            yield case


def certified_roots(case: dict[str, Any]) -> int | None:
    """How many of a line's equilibria carry a passed interval certificate; None for a line
    written before the certificates (no equilibrium has a ``certificate``)."""
    roots = case["equilibria"]
    if roots and not any("certificate" in root for root in roots):
        return None
    return sum(bool(root.get("certificate", {}).get("unique")) for root in roots)

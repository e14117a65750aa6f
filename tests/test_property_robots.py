"""Property: mutations of the bundled robot files (of the parsed document and of the raw bytes)
load as a usable robot or are refused with a RobotFileError; an accepted robot is never
degenerate (repeated or collinear anchors or attachments, non-finite m g) and the lengths of a
pose inside its box are accepted and give finite residuals. A misspelled key in any table is
never ignored: the file is refused, naming it."""

from __future__ import annotations

import math
import tempfile
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from problem import model
from problem.dk import validate_lengths
from problem.keys import shown
from problem.robot import BOUNDS_KEYS, SAMPLING_KEYS, TOP_KEYS, Robot, bundled_robot_names, load_robot
from tests.property_kit import bounded, examples, outcome

ROBOT_FILES = resources.files("problem").joinpath("robots")
TEXTS = {name: ROBOT_FILES.joinpath(f"{name}.toml").read_text() for name in bundled_robot_names()}
FOLDER = Path(tempfile.mkdtemp(prefix="cdpr-property-robots-"))

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(),
    st.integers(min_value=10**15, max_value=10**400),
    st.sampled_from([0, -1, 1e-300, 1e300, 1e6, 1e7, 3.0]),
)
values = st.recursive(
    st.one_of(numbers, st.text(max_size=5), st.booleans()),
    lambda inner: st.lists(inner, max_size=7) | st.dictionaries(st.sampled_from(["a", "mass", "x"]), inner, max_size=2),
    max_leaves=12,
)


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.encode("unicode_escape").decode().replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(map(_toml_value, value)) + "]"
    return "{" + ", ".join(f'"{k}" = {_toml_value(v)}' for k, v in value.items()) + "}"


def to_toml(document: dict) -> str:
    """TOML text of a document (tables last, as TOML requires)."""
    plain = [f'"{k}" = {_toml_value(v)}' for k, v in document.items() if not isinstance(v, dict)]
    tables = [f'\n["{k}"]\n' + "\n".join(f'"{kk}" = {_toml_value(vv)}' for kk, vv in v.items())
              for k, v in document.items() if isinstance(v, dict)]
    return "\n".join(plain) + "\n" + "\n".join(tables) + "\n"


@st.composite
def mutated_document(draw) -> str:
    document = tomllib.loads(TEXTS[draw(st.sampled_from(sorted(TEXTS)))])
    for _ in range(draw(st.integers(1, 3))):
        table = draw(st.sampled_from(["top", "bounds", "sampling"]))
        target = document if table == "top" else document.setdefault(table, {})
        if not isinstance(target, dict):
            continue
        kind = draw(st.sampled_from(["delete", "set", "rows", "rows", "scale"]))
        keys = sorted(target)
        if kind == "delete" and keys:
            target.pop(draw(st.sampled_from(keys)))
        elif kind == "set":
            key = draw(st.sampled_from(keys + ["mass", "gravity", "extra"]) if keys else st.just("mass"))
            target[key] = draw(values)
        elif kind == "rows":
            key = draw(st.sampled_from(["anchors", "attachments"]))
            rows = document.get(key)
            if not isinstance(rows, list) or not rows:
                continue
            op = draw(st.sampled_from(["repeat", "all same", "collinear", "drop", "add", "nearly repeat"]))
            i, j = draw(st.integers(0, len(rows) - 1)), draw(st.integers(0, len(rows) - 1))
            if op == "repeat":
                rows[i] = rows[j]
            elif op == "all same":
                document[key] = [rows[i]] * len(rows)
            elif op == "collinear" and all(isinstance(c, (int, float)) for c in rows[0]):
                step = draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3))
                line = [[float(c) + k * d for c, d in zip(rows[0], step, strict=False)] for k in range(len(rows))]
                document[key] = line
            elif op == "drop":
                rows.pop(i)
            elif op == "add":
                rows.append(draw(st.lists(numbers, min_size=3, max_size=3)))
            elif isinstance(rows[j], list):
                nudgeable = (int, float) if all(abs(c) < 1e300 for c in rows[j] if isinstance(c, (int, float))) else ()
                rows[i] = [c + draw(st.floats(-1e-5, 1e-5)) if isinstance(c, nudgeable) else c for c in rows[j]]
        elif keys:
            key = draw(st.sampled_from(keys))
            factor = draw(st.sampled_from([10.0**k for k in (-300, -12, -6, -1, 1, 6, 12, 300)]))
            value = target[key]
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                target[key] = value * factor
    return to_toml(document)


@st.composite
def mutated_bytes(draw) -> bytes:
    data = TEXTS[draw(st.sampled_from(sorted(TEXTS)))].encode()
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, len(data)))
        end = draw(st.integers(at, min(len(data), at + 40)))
        kind = draw(st.sampled_from(["delete", "insert", "insert bytes", "digits", "truncate", "repeat line"]))
        if kind == "delete":
            data = data[:at] + data[end:]
        elif kind == "insert":
            data = data[:at] + draw(st.text(max_size=20)).encode() + data[at:]
        elif kind == "insert bytes":
            data = data[:at] + draw(st.binary(max_size=20)) + data[at:]
        elif kind == "digits":
            literal = draw(st.sampled_from([b"9" * 400, b"1e400", b"-0", b"nan", b"0.0", b"1e-320"]))
            data = data[:at] + literal + data[end:]
        elif kind == "truncate":
            data = data[:at]
        else:
            lines = data.split(b"\n")
            k = draw(st.integers(0, len(lines) - 1))
            data = b"\n".join(lines[: k + 1] + lines[k:])
    return data


@st.composite
def misspelled_document(draw) -> tuple[str, str]:
    """A bundled robot's document with one key of one table misspelled: a letter dropped, doubled,
    swapped with the next or changed, and the misspelled key."""
    document = tomllib.loads(TEXTS[draw(st.sampled_from(sorted(TEXTS)))])
    table, known = draw(st.sampled_from([("top", TOP_KEYS), ("bounds", BOUNDS_KEYS), ("sampling", SAMPLING_KEYS)]))
    target = document if table == "top" else document.get(table, {})
    assume(target)
    key = draw(st.sampled_from(sorted(target)))
    at = draw(st.integers(0, len(key) - 1))
    edit = draw(st.sampled_from(["drop", "double", "swap", "change"]))
    if edit == "drop":
        typo = key[:at] + key[at + 1 :]
    elif edit == "double":
        typo = key[:at] + key[at] + key[at:]
    elif edit == "swap":
        typo = key[:at] + key[at + 1 : at + 2] + key[at] + key[at + 2 :]
    else:
        typo = key[:at] + draw(st.sampled_from("aeiourst_")) + key[at + 1 :]
    assume(typo and typo not in known and typo not in target)
    target[typo] = target.pop(key)
    return to_toml(document), typo


def _check_usable(robot: Robot) -> None:
    """An accepted robot: finite positive m g, distinct non-collinear points, a pose whose
    lengths are accepted and whose residual is finite."""
    assert math.isfinite(robot.weight) and robot.weight > 0
    for points in (robot.anchors, robot.attachments):
        gaps = np.linalg.norm(points[:, None] - points[None], axis=-1) + np.eye(len(points))
        assert gaps.min() > 0, "repeated points accepted"
        assert np.linalg.matrix_rank(points - points.mean(axis=0), tol=1e-7) >= 2, "collinear points accepted"
    pose = np.concatenate([(robot.sampling_position_min + robot.sampling_position_max) / 2, np.zeros(3)])
    z = np.concatenate([pose, np.full(robot.n_unknowns - 6, robot.weight / robot.n_cables)])  # sagging: H and V
    lengths = model.inverse_kinematics(robot, pose)
    if np.all(lengths > 0):
        validate_lengths(robot, lengths)
    assert np.all(np.isfinite(model.residuals(robot, z, lengths)))


def _load(data: bytes, name: str) -> object:
    path = FOLDER / name
    path.write_bytes(data)
    with bounded(10):
        return outcome("robot files", lambda: load_robot(path))


@settings(max_examples=examples(450))
@given(mutated_document())
def test_mutated_robot_documents_load_or_are_refused_cleanly(text):
    robot = _load(text.encode(), "document.toml")
    if isinstance(robot, Robot):
        _check_usable(robot)


@settings(max_examples=examples(350))
@given(mutated_bytes())
def test_mutated_robot_bytes_load_or_are_refused_cleanly(data):
    robot = _load(data, "bytes.toml")
    if isinstance(robot, Robot):
        _check_usable(robot)


@settings(max_examples=examples(60))
@given(misspelled_document())
def test_a_misspelled_key_of_any_table_is_refused_naming_it(document):
    text, typo = document
    refused = _load(text.encode(), "misspelled.toml")
    assert not isinstance(refused, Robot), f"'{typo}' was ignored"
    assert shown(typo) in str(refused)

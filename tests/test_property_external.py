"""Property: what an external method's files and programs hand the benchmark is checked at the door.

Two surfaces, each with arbitrary input: a method file (any TOML table, keys misspelled or not,
any ``[params]`` default) is a :class:`~methods.core.method_files.MethodFile` whose ``tol`` the
judge can trust, or a one-line MethodError; a program's answer (any JSON value in any field) is
a set of fields the results store can hold (finite counters within their caps, a one-line
message of bounded length, a history no longer than the iterations), or a ProgramFailure of
status ``error``. Nothing else may come out: no OverflowError, TypeError or RecursionError.
"""

from __future__ import annotations

import json
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from methods.core.base import MAX_TOLERANCE
from methods.core.external_method import MAX_MESSAGE_CHARS, MAX_NFEV, parse_answer
from methods.core.method_files import FIELDS, read_method_file
from tests.property_kit import examples, outcome

N_UNKNOWNS = 10
CAP = 60
#: the note a trimmed message gets may add this much to MAX_MESSAGE_CHARS
NOTE_CHARS = 80
#: the value a misspelled method-file key gets
MISSPELLED = '"x"'

json_scalars = (
    st.none() | st.booleans() | st.integers(-(10**400), 10**400)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=20)
)
json_values = st.recursive(json_scalars, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(
    st.text(max_size=5), inner, max_size=3), max_leaves=12)
numbers = st.integers(-5, 10**6) | st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([3.0, 1e999])


def _answer_fields() -> st.SearchStrategy:
    """Answers that are mostly well-formed, each field sometimes replaced by anything."""
    good_z = st.lists(st.floats(-10, 10) | st.none(), min_size=N_UNKNOWNS, max_size=N_UNKNOWNS)
    return st.fixed_dictionaries(
        {
            "z": good_z | good_z | json_values,
            "status": st.sampled_from(["converged", "failed", "max-iterations"]) | json_values,
            "iterations": st.integers(0, CAP) | numbers | json_values,
        },
        optional={
            "nfev": st.integers(0, 10**4) | numbers | st.just(MAX_NFEV + 1) | json_values,
            "history": st.lists(st.floats(0, 1), max_size=8) | st.lists(numbers, max_size=3) | json_values,
            "message": st.text(max_size=40) | st.text(min_size=MAX_MESSAGE_CHARS + 1, max_size=MAX_MESSAGE_CHARS + 50)
            | json_values,
            "solve_time": st.floats(0, 10) | numbers | json_values,
        },
    )


@settings(max_examples=examples(400))
@given(answer=_answer_fields())
def test_an_answer_is_stored_as_sane_fields_or_refused_as_an_error(answer):
    result = outcome("program answers", lambda: parse_answer(answer, N_UNKNOWNS, CAP))
    if isinstance(result, Exception):
        assert result.status == "error"
        return
    assert isinstance(result["iterations"], int) and 0 <= result["iterations"] <= CAP
    assert isinstance(result["nfev"], int) and 0 <= result["nfev"] <= MAX_NFEV
    assert len(result["history"]) <= result["iterations"]
    assert all(math.isfinite(v) and v >= 0 for v in result["history"])
    assert result["z"].shape == (N_UNKNOWNS,) and result["z"].dtype == np.float64
    assert "\n" not in result["message"] and len(result["message"]) <= MAX_MESSAGE_CHARS + NOTE_CHARS
    assert math.isnan(result["solve_time"]) or 0 <= result["solve_time"] < math.inf
    json.dumps({**result, "z": result["z"].tolist()}, allow_nan=True)  # what the store writes


def _spelled(key: str) -> st.SearchStrategy:
    """A method-file key as written: right most of the time, else misspelled or left out (None)."""
    return st.sampled_from([*[key] * 8, key[:-1], key + "s", key.replace("_", ""), key.upper(), None])


toml_values = (
    st.booleans() | st.integers(-(2**63), 2**63 - 1) | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=10)
)


def _toml(value) -> str:
    """One TOML value (strings and floats as TOML spells them)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    return str(value)


@settings(max_examples=examples(200))
@given(
    spelled=st.tuples(*(_spelled(key) for key in FIELDS if key != "params")),
    params=st.dictionaries(st.sampled_from(["tol", "tl", "damping", "max_steps"]), toml_values, max_size=3),
)
def test_a_method_file_is_a_declaration_the_judge_can_trust_or_one_line(tmp_path_factory, spelled, params):
    folder = tmp_path_factory.mktemp("files")
    fields = {"name": '"mine"', "summary": '"s"', "iteration_meaning": '"steps"', "command": '["python3", "x.py"]'}
    keys = [key for key in dict.fromkeys(spelled) if key is not None]
    lines = [f"{key} = {fields.get(key, MISSPELLED)}" for key in keys]
    lines += ["[params]", *(f"{key} = {_toml(value)}" for key, value in params.items())]
    path = folder / "mine.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    declaration = outcome("method files", lambda: read_method_file(path))
    if isinstance(declaration, Exception):
        return
    assert set(keys) >= {"name", "summary", "iteration_meaning", "command"}
    tol = dict(declaration.params).get("tol")
    assert tol is None or (isinstance(tol, float) and 0 <= tol <= MAX_TOLERANCE)

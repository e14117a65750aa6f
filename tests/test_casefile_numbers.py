"""Number cells of case and trajectory files: what the writers emit reads back to the same double,
and only ASCII decimal or scientific notation is a number (``float`` alone also takes ``1_0`` and
digits of other scripts, which a case file must not)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.formats.casefile import read_cases, write_cases
from benchmarks.formats.cells import CaseFileError, parse_number
from problem.poses import generate_poses
from tests.property_kit import examples


@settings(max_examples=examples(200))
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_every_finite_double_as_the_writers_emit_it_reads_back_exactly(value):
    assert parse_number(repr(value), "cell") == value


@pytest.mark.parametrize("text", ["1.5", "-2", "+.5", "5.", "2e-3", "1E+16", "-0.0", " 3.25 "])
def test_ascii_decimal_and_scientific_notation_are_numbers(text):
    assert parse_number(text, "cell") == float(text)


@pytest.mark.parametrize(
    "text", ["1_0", "0.00_1", "1e1_0", "\u0661", "\u0663.\u0665", "\uff11.5", "0x10", "1.5.2", "e5", ".", ""]
)
def test_underscores_other_scripts_digits_and_non_numbers_are_refused(text):
    with pytest.raises(CaseFileError, match="row 3, column 'l2': .* is not a number"):
        parse_number(text, "row 3, column 'l2'")


@pytest.mark.parametrize("text", ["inf", "-Infinity", "nan", "1e400"])
def test_non_finite_values_are_refused_as_such(text):
    with pytest.raises(CaseFileError, match="is not a finite number"):
        parse_number(text, "cell")


def _arabic_indic(digits: str) -> str:
    """ASCII digits written in Arabic-Indic script (U+0660..U+0669), which float() reads as the same."""
    return "".join(chr(0x660 + int(d)) for d in digits)


@pytest.mark.parametrize(
    "respell",
    [lambda whole, frac: f"{whole}.{frac[:3]}_{frac[3:]}", lambda whole, frac: f"{_arabic_indic(whole)}.{frac}"],
    ids=["underscore", "arabic-indic"],
)
def test_a_case_file_refuses_a_length_that_only_float_reads(paper, tmp_path, respell):
    path = write_cases(generate_poses(paper, 2, seed=5), tmp_path / "cases.csv", paper, "paper")
    lines = path.read_text().splitlines()
    cells = lines[2].split(",")
    whole, frac = cells[2].split(".")  # l2 of the second case, e.g. 2.7533578503748464
    cells[2] = respell(whole, frac)
    assert float(cells[2]) == float(f"{whole}.{frac}")  # float() takes it for the same length
    path.write_text("\n".join([*lines[:2], ",".join(cells), *lines[3:]]) + "\n")
    with pytest.raises(CaseFileError, match="row 2, column 'l2': .* is not a number"):
        read_cases(path, paper)

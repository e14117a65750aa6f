"""The harness's ``equilibrium`` column and its report table (benchmarks.equilibrium_labels)."""

import json

import numpy as np
import pandas as pd

from benchmarks.equilibrium_labels import NOT_AVAILABLE, with_equilibrium
from benchmarks.report.equilibria import equilibrium_table
from problem.equilibria.classify import GENERATING, INFEASIBLE_ROOT, NONE
from problem.poses import Case
from problem.robot import load_robot
from tests.paper_reference import EXACT_EQUILIBRIUM, PAPER_LENGTHS

PAPER_CASE = Case("paper", PAPER_LENGTHS, EXACT_EQUILIBRIUM)
#: the platform hung upside down at the same position: a root with tensions >= 0 outside the angle bounds
FLIPPED = np.array([0.46482, 1.01635, 1.83943, 2.84755, -0.86329, 0.00343, 2.08092, 0.29679, 0.79883, 2.41549])


def _row(z) -> dict:
    return {"case_id": "paper", "method": "m", "z": json.dumps(list(map(float, z)))}


def test_rows_are_labelled_against_every_equilibrium(paper):
    assert with_equilibrium(_row(EXACT_EQUILIBRIUM), paper, PAPER_CASE)["equilibrium"] == GENERATING
    assert with_equilibrium(_row(FLIPPED), paper, PAPER_CASE)["equilibrium"] == INFEASIBLE_ROOT
    assert with_equilibrium(_row(np.r_[1.5, 1.5, 1.0, np.zeros(3), np.ones(4)]), paper, PAPER_CASE)["equilibrium"] == NONE
    assert with_equilibrium({"case_id": "paper", "z": "[]"}, paper, PAPER_CASE)["equilibrium"] == NONE


def test_robot_without_start_roots_is_not_judged(tmp_path, monkeypatch):
    monkeypatch.setenv("CDPR_BENCH_CACHE", str(tmp_path))  # empty cache: hall6 ships only its all-taut roots
    hall6 = load_robot("hall6")
    case = Case("h", np.full(6, 2.5), np.zeros(12))
    assert with_equilibrium({"case_id": "h", "z": json.dumps([0.0] * 12)}, hall6, case)["equilibrium"] == NOT_AVAILABLE


def test_report_table_shares_per_method():
    runs = pd.DataFrame({"method": ["a", "a", "a", "b"], "equilibrium": [GENERATING, GENERATING, NONE, INFEASIBLE_ROOT]})
    table = equilibrium_table(runs).set_index("method")
    assert table.loc["a", "runs"] == 3 and table.loc["a", GENERATING] == "67%" and table.loc["a", NONE] == "33%"
    assert table.loc["b", INFEASIBLE_ROOT] == "100%" and table.loc["b", GENERATING] == "0%"

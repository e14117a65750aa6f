"""The report's "Why methods fail" section on hand-made runs whose causes are known: each method
below 50 % success on a job gets its status mix, the cause its rows show, a better variant of the
same method in the job, and the jobs where it is the recommended method (issue 22)."""

import json

import numpy as np
import pandas as pd
import pytest

from benchmarks.report import SECTIONS
from benchmarks.report.groups import with_groups
from benchmarks.report.sections import failures
from benchmarks.report.sections.failures import CAUSES, base_method, cause_of, failures_table
from methods.core.status import TIMEOUT

CENTRE = json.dumps({"start": "centre", "restarts": 0})
RANDOM = json.dumps({"start": "random", "restarts": 0})


def _run(method, scenario, success, status="converged", message="", params="{}", feasible=True, error=0.0,
         equilibrium="generating", k=0):
    return dict(
        method=method, case_id=f"{scenario}-{k}", robot="paper", scenario=scenario, success=success,
        converged=status == "converged", status=status, message=message, params=params, feasible=feasible,
        position_error=error, equilibrium=equilibrium, wall_time=0.01 * (k + 1),
    )  # fmt: skip


def _runs():
    """random: newton from the centre fails 3 of 4 (no root), from random starts solves all; paper-ga stops at its
    cap on all; a method whose claims are refused. edge: paper-ga solves both, newton reaches another equilibrium."""
    rows = [_run("newton", "random", k == 0, "converged" if k == 0 else "failed", "no root", CENTRE, error=0.1, k=k)
            for k in range(4)]
    rows += [_run("newton", "random", True, params=RANDOM, k=k) for k in range(4)]
    rows += [_run("paper-ga", "random", False, "max-iterations", error=0.02, k=k) for k in range(4)]
    rows += [_run("mine", "random", False, "failed", "solver claimed convergence but Delta 0.0002 >= tolerance 0.0001",
                  error=0.01, k=k) for k in range(4)]
    rows += [_run("paper-ga", "edge", True, k=k) for k in range(2)]
    rows += [_run("newton", "edge", False, params=CENTRE, error=0.3, equilibrium="other-stable-feasible", k=k)
             for k in range(2)]
    rows += [_run("newton", "edge", False, params=RANDOM, error=0.3, equilibrium="other-stable-feasible", k=k)
             for k in range(2)]
    return with_groups(pd.DataFrame(rows), {})


@pytest.fixture(scope="module")
def table():
    found = failures_table(_runs())
    return {(row["scenario"], row["method"]): row for _, row in found.iterrows()}


def test_only_methods_below_half_success_get_a_row(table):
    # all cases: newton 1/6, paper-ga 2/6, mine 0/4 (newton from random starts: 4/6, above half)
    assert set(table) == {
        ("all cases", "newton"), ("all cases", "paper-ga"), ("all cases", "mine"),
        ("random", "newton"), ("random", "paper-ga"), ("random", "mine"),
        ("edge", "newton"), ("edge", "newton (start=random)"),
    }  # fmt: skip


def test_the_start_policy_is_named_with_a_better_variant(table):
    row = table[("random", "newton")]
    assert row["success"] == "1/4 (25%)" and row["statuses"] == "3 failed"
    assert row["likely cause"] == f"{CAUSES['no-root']} (3 of 3): start=centre, restarts=0"
    assert row["better variant"] == "newton (start=random) (100%)"
    assert table[("edge", "newton")]["better variant"] == "-"  # its variant did no better there


def test_a_cap_a_refused_claim_and_another_equilibrium_are_told_apart(table):
    assert table[("random", "paper-ga")]["likely cause"] == f"{CAUSES['max-iterations']} (4 of 4)"
    assert table[("random", "paper-ga")]["statuses"] == "4 max-iterations"
    assert table[("random", "mine")]["likely cause"] == f"{CAUSES['refused']} (4 of 4)"
    assert table[("edge", "newton")]["likely cause"] == f"{CAUSES['elsewhere']} (2 of 2)"
    assert table[("edge", "newton")]["statuses"] == "2 converged"


def test_a_winner_on_one_job_failing_on_another_is_named(table):
    assert table[("random", "paper-ga")]["recommended for"] == "paper/edge"
    assert table[("edge", "newton (start=random)")]["recommended for"] == "paper/random"
    assert table[("random", "newton")]["recommended for"] == "-"


@pytest.mark.parametrize(
    "row, cause",
    [(dict(status="timeout"), TIMEOUT), (dict(status="time-limit"), "time-limit"),
     (dict(status="failed", position_error=np.nan), "no-answer"),
     (dict(status="failed", feasible=False), "outside"), (dict(status="failed"), "gave-up"),
     (dict(status="failed", params=CENTRE), "no-root"), (dict(status="converged"), "missed")],
)  # fmt: skip
def test_each_cause_is_read_from_the_row(row, cause):
    base = dict(message="", params="{}", feasible=True, position_error=0.05, equilibrium="none")
    assert cause_of(pd.Series(base | row)) == cause


def test_a_variant_label_names_its_method():
    assert base_method("newton[start=random]") == base_method("newton (start=random)") == "newton"


def test_the_section_is_in_the_report_and_absent_when_every_method_succeeds():
    assert failures in SECTIONS
    good = pd.DataFrame([_run("newton", "random", True, k=k) for k in range(3)])
    assert failures.build(good, {}) is None
    assert failures.build(_runs(), {}).table is not None

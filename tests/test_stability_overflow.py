"""Stability of an answer whose derivatives overflow (issue 27 item 15): a method may return a
pose of size 1e308, finite but so large that the length Jacobian and the Hessian overflow to
inf/NaN, on which LAPACK's SVD raised LinAlgError (seen as a traceback of the ``solve``
command). No stability can be judged there: the verdict is degenerate, never a crash, and an
answer judged so is not counted as stable."""

import numpy as np
import pytest

from problem import scoring


@pytest.mark.parametrize("size", [1e308, 1e200, np.inf, np.nan])
def test_an_answer_whose_derivatives_overflow_is_degenerate_not_a_crash(paper, size):
    z = np.full(6 + paper.n_cables, size)
    verdict = scoring.stability(paper, z)
    assert verdict.classification == scoring.DEGENERATE and not verdict.stable
    assert np.isnan(verdict.min_eigenvalue)


def test_scoring_an_overflowing_answer_records_it_as_not_stable(paper, the_paper_case):
    z = np.full(6 + paper.n_cables, 1e308)
    figures = scoring.score(paper, z, the_paper_case.truth, the_paper_case.lengths)
    assert figures["stability"] == scoring.DEGENERATE and not figures["stable"] and not figures["feasible"]


def test_a_large_but_well_defined_pose_is_still_judged(paper, the_paper_case):
    """The guard is for derivatives that overflow, not for large numbers: the paper's equilibrium
    (stable, its Hessian finite) keeps its verdict."""
    assert scoring.stability(paper, the_paper_case.truth).classification == scoring.STABLE

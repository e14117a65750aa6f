"""The ``homotopy`` method against independent truth: the paper's exact equilibrium, the
generating poses of slack-cable cases, and the lowest-energy rule among several equilibria."""

import numpy as np

from methods.core.base import Budget
from methods.core.registry import make_method
from problem.dk import DKProblem
from problem.energy import potential_energy
from problem.equilibria import all_equilibria
from problem.equilibria.startdata import cable_subsets, start_system
from problem.scoring import orientation_error
from problem.slack import generate_slack_cases
from tests.paper_reference import EXACT_EQUILIBRIUM, PAPER_LENGTHS


def test_homotopy_returns_the_papers_equilibrium_and_counts_paths(paper):
    solution = make_method("homotopy").solve(DKProblem(paper, PAPER_LENGTHS), seed=0)
    assert solution.converged and np.allclose(solution.z, EXACT_EQUILIBRIUM, atol=2e-7)
    assert solution.iterations == sum(len(start_system(paper, c).solutions) for c in cable_subsets(paper))
    taut_only = make_method("homotopy", slack=False).solve(DKProblem(paper, PAPER_LENGTHS), seed=0)
    assert taut_only.iterations == len(start_system(paper, tuple(range(4))).solutions)
    assert "0 other(s)" in solution.message


def test_homotopy_finds_slack_cable_equilibria(paper):
    for case in generate_slack_cases(paper, 2, seed=5):
        solution = make_method("homotopy").solve(DKProblem(paper, case.lengths), seed=0, budget=Budget())
        found = all_equilibria(paper, case.lengths)
        valid = [s for s in found.solutions if s.physical]
        lowest = min(valid, key=lambda s: potential_energy(paper, s.z))
        assert solution.converged and np.allclose(solution.z, lowest.z)
        assert f"{len(valid) - 1} other(s)" in solution.message
        if len(valid) == 1:  # the generator's pose is then the only answer
            assert np.linalg.norm(solution.z[:3] - case.truth[:3]) < 1e-7
            assert orientation_error(solution.z, case.truth) < 1e-7

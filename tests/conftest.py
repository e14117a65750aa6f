"""Shared fixtures: the bundled robots and the paper case."""

import os

# Same-seed results must agree to the last bit within one test process; once an earlier test has
# woken multithreaded OpenBLAS, summation orders change (seen: pose generation after the
# equilibria oracle). Set before numpy is first imported.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest  # noqa: E402

from problem.poses import paper_case
from problem.robot import bundled_robot_names, load_robot


@pytest.fixture(scope="session")
def paper():
    return load_robot("paper")


@pytest.fixture(scope="session", params=bundled_robot_names())
def any_robot(request):
    """Every bundled robot in turn (3, 4 and 6 cables)."""
    return load_robot(request.param)


@pytest.fixture(scope="session")
def the_paper_case(paper):
    return paper_case(paper)

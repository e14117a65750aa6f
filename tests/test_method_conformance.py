"""The conformance kit run over every registered method (methods/ and the entry points): adding
a method file gets it tested here without writing a test. The checks live in tests/conformance.py."""

import pytest

from methods.registry import available_methods
from tests import conformance
from tests.paper_reference import PAPER_LENGTHS

METHODS = sorted(available_methods())


@pytest.mark.parametrize("check", conformance.ALL_CHECKS, ids=lambda check: check.__name__)
@pytest.mark.parametrize("name", METHODS)
def test_method_conforms_on_the_paper_case(name, check, paper):
    check(name, paper, PAPER_LENGTHS)


def test_the_kit_sees_the_papers_methods():
    assert {"paper-ga", "pygad", "casadi-ipopt", "scipy-lsq"} <= set(METHODS)

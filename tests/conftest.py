"""Shared fixtures (the bundled robots and the paper case) and the hypothesis profiles.

Profiles: ``default`` runs the property tests' own example counts (about 3,800 in total,
tests/test_property_*.py) inside the normal test command; ``long`` runs 16 times as many (about
60,000; see tests/property_kit.py), selected with ``HYPOTHESIS_PROFILE=long python3 -m pytest
tests/test_property_*.py`` or ``--hypothesis-profile long``. Both are derandomized (the examples
follow from the test, so a failure reproduces) and keep no example database in the working tree;
``--hypothesis-seed`` chooses other examples.
"""

import os

# Same-seed results must agree to the last bit within one test process; once an earlier test has
# woken multithreaded OpenBLAS, summation orders change (seen: pose generation after the
# equilibria oracle). Set before numpy is first imported.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402

from problem.poses import paper_case  # noqa: E402
from problem.robot import ideal_robot_names, load_robot  # noqa: E402
from tests.property_kit import DEFAULT_MAX_EXAMPLES, OUTCOMES  # noqa: E402

_PROFILE = dict(deadline=None, derandomize=True, database=None, print_blob=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("default", max_examples=DEFAULT_MAX_EXAMPLES, **_PROFILE)
settings.register_profile("long", max_examples=16 * DEFAULT_MAX_EXAMPLES, **_PROFILE)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


def pytest_terminal_summary(terminalreporter):
    """How many examples of each property surface gave a result or a clean error."""
    if not OUTCOMES:
        return
    terminalreporter.section("property outcomes")
    for surface in sorted({s for s, _ in OUTCOMES}):
        counts = {kind: n for (s, kind), n in OUTCOMES.items() if s == surface}
        terminalreporter.write_line(f"{surface}: " + ", ".join(f"{n} {kind}" for kind, n in sorted(counts.items())))
    terminalreporter.write_line(f"total: {sum(OUTCOMES.values())} examples")


@pytest.fixture(scope="session")
def paper():
    return load_robot("paper")


@pytest.fixture(scope="session", params=ideal_robot_names())
def any_robot(request):
    """Every bundled robot with ideal cables to point anchors in turn (3, 4, 5 and 6 cables): the
    tests using it check the ideal model's analytic Jacobian, the oracle and energy-ipopt's start,
    which the pulley and elastic robots do not have yet (their tests: tests/test_cables.py)."""
    return load_robot(request.param)


@pytest.fixture(scope="session")
def the_paper_case(paper):
    return paper_case(paper)

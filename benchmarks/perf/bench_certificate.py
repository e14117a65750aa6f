"""Cost of the interval certificates per root (problem.equilibria.interval_certificate) side by side
with the oracle whose roots they prove: every equilibrium of the paper case and of seeded random
cases of the paper robot (slack subsets included), then Krawczyk's test on each of them. The issue's
target: the certificates cost at most the oracle's own time again (``ratio`` <= 1, median CPU over
the cases). Each figure records its wall clock (pytest-benchmark) and its median CPU time over the
cases (``cpu_median``); the exact forms, built once per robot, are timed apart (``exact_forms_cpu``)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from benchmarks.perf.bench_newton import cpu_median
from problem.equilibria import all_equilibria
from problem.equilibria import interval_certificate as ic
from problem.poses import PAPER_LENGTHS, generate_poses

#: seeded random cases besides the paper's
CASES = 4
#: the certificates may cost at most this times the oracle (CPU, median over the cases)
RATIO_TARGET = 1.0


@pytest.fixture(scope="module")
def solved(paper) -> list:
    """The cases' lengths and equilibrium sets (start systems, kernels and exact forms loaded)."""
    lengths = [np.asarray(PAPER_LENGTHS)] + [c.lengths for c in generate_poses(paper, CASES, seed=2026)]
    return [all_equilibria(paper, case) for case in lengths]


def _oracle(paper, found):
    return all_equilibria(paper, found.lengths)


def _certificates(paper, found):
    return ic.certify_equilibria(paper, found.lengths, found.solutions)


@pytest.mark.parametrize("what", ["oracle", "certificates"])
def test_oracle_and_certificates(benchmark, paper, solved, what):
    """One case's oracle, or the certificates of all its roots (the cases one after the other)."""
    call = _oracle if what == "oracle" else _certificates
    counter = iter(range(10**9))
    benchmark.extra_info.update(figure="certificate", what=what, cases=len(solved),
                                roots=sum(len(found.solutions) for found in solved))
    benchmark(lambda: call(paper, solved[next(counter) % len(solved)]))
    benchmark.extra_info["cpu_median"] = float(np.median(
        [cpu_median(lambda found=found: call(paper, found)) for found in solved]
    ))


def test_certificate_cost_ratio(benchmark, paper, solved):
    """Median CPU of the certificates over that of the oracle, case by case, and the once-per-robot
    exact forms; every root must be certified."""
    ic.exact_forms.cache_clear()
    began = time.process_time()
    ic.exact_forms(paper)
    exact_forms_cpu = time.process_time() - began
    oracle = [cpu_median(lambda found=found: _oracle(paper, found)) for found in solved]
    certificates = [cpu_median(lambda found=found: _certificates(paper, found)) for found in solved]
    ratio = float(np.median(np.array(certificates) / np.array(oracle)))
    certified = sum(c.unique for found in solved for c in _certificates(paper, found))
    benchmark.extra_info.update(figure="certificate-ratio", ratio=ratio, target=RATIO_TARGET,
                                oracle_cpu=float(np.median(oracle)), certificates_cpu=float(np.median(certificates)),
                                exact_forms_cpu=exact_forms_cpu, certified=certified,
                                roots=sum(len(found.solutions) for found in solved))
    benchmark.pedantic(lambda: _certificates(paper, solved[0]), rounds=3, iterations=1)
    print(f"\ncertificates / oracle CPU: {ratio:.2f} (oracle {np.median(oracle) * 1e3:.1f} ms, certificates "
          f"{np.median(certificates) * 1e3:.1f} ms per case; exact forms once {exact_forms_cpu:.2f} s; "
          f"{certified} roots certified)")
    assert certified == sum(len(found.solutions) for found in solved)
    assert ratio <= RATIO_TARGET

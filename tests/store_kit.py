"""What the tests of the results store and of resuming share: an executor that runs each spec in
the test's own process (the store, not the workers, is under test), a small suite of the toy
method, and one call that runs or resumes it into a folder."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

from benchmarks.formats.columns import KEY_COLUMNS
from benchmarks.formats.storage import load_runs
from benchmarks.harness.plan import MethodEntry, method_entries
from benchmarks.harness.runner import run_benchmark
from benchmarks.harness.worker import execute
from benchmarks.suites.loading import Suite, load_suite
from tests.toy_methods import Midpoint


class InlineExecutor:
    """Runs each spec in this process, one after the other."""

    def run(self, specs):
        for spec in specs:
            yield execute(spec)

    def describe(self):
        return {"kind": "inline"}


def small_suite(cases: int = 3) -> Suite:
    """The first ``cases`` cases of the quick suite (its digest kept, as a resume compares it)."""
    suite = load_suite("quick")
    return dataclasses.replace(suite, cases=suite.cases[:cases])


def toy_entries(suite: Suite, methods: Sequence = (Midpoint,), repeats: int = 2) -> list[MethodEntry]:
    """Entries of the toy methods on ``suite``, ``repeats`` runs per case."""
    return method_entries(suite, list(methods), repeats=repeats)


def bench(suite: Suite, entries: Sequence[MethodEntry], out: Path, resume: bool = False, **options) -> Path:
    """Run (or resume) ``entries`` on ``suite`` into ``out`` inline, without labels or progress bar."""
    return run_benchmark(suite, entries, out, executor=InlineExecutor(), resume=resume, progress=False,
                         command=["test"], label_equilibria=False, **options)


def keys_of(folder: Path) -> list[tuple[str, str, int]]:
    """The (case_id, method, repeat) of every stored row of ``folder``, in file order."""
    return [(str(c), str(m), int(r)) for c, m, r in load_runs(folder)[list(KEY_COLUMNS)].itertuples(index=False)]

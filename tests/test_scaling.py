"""The scaling measurement and its report section."""

from __future__ import annotations

import shutil

from benchmarks.formats.storage import read_meta
from benchmarks.report import build_report
from benchmarks.studies.harness_scaling import measure_scaling, record_scaling

#: the shared session fixtures (small_suite, broken_run), run once per test session
pytest_plugins = ["tests.harness_fixtures"]


def test_measure_scaling_times_each_configuration():
    rows = measure_scaling("scipy-lsq", 5, cases=(1, 2), workers=(1,), executors=("local",))
    assert [(r["executor"], r["workers"], r["cases"]) for r in rows] == [("local", 1, 1), ("local", 1, 2)]
    assert all(r["wall_time"] > 0 for r in rows)


def test_the_scaling_section_shows_the_stored_measurement(broken_run, tmp_path):
    folder = tmp_path / "copy"
    shutil.copytree(broken_run[0], folder)
    rows = [
        dict(executor="local", workers=1, cases=10, runs=10, wall_time=10.0),
        dict(executor="local", workers=2, cases=10, runs=10, wall_time=6.25),
    ]
    record_scaling(folder, rows, "paper-ga", 100)
    assert read_meta(folder)["scaling"]["rows"] == rows
    markdown = build_report(folder)["markdown"].read_text()
    assert "## Scaling" in markdown and "| local | 10 | 10.0 | 6.25 | 80% |" in markdown
    assert (folder / "figures" / "scaling.png").is_file()

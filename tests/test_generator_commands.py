"""The suites' generators rewrite committed files: --help and unknown arguments must write nothing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks.suites.loading import suites_folder

ROOT = Path(__file__).resolve().parents[1]
GENERATORS = ["benchmarks.suites", "benchmarks.suites.generate_standard", "benchmarks.suites.generate_tracking"]


def _suite_files() -> dict[Path, bytes]:
    folder = suites_folder()
    return {path: path.read_bytes() for path in [*folder.glob("*.csv"), *folder.glob("tracking/*.csv")]}


@pytest.mark.parametrize("module", GENERATORS)
def test_help_and_a_bad_argument_write_nothing(module):
    before = _suite_files()
    shown = subprocess.run([sys.executable, "-m", module, "--help"], cwd=ROOT, capture_output=True, text=True)
    refused = subprocess.run([sys.executable, "-m", module, "--bogus"], cwd=ROOT, capture_output=True, text=True)
    assert shown.returncode == 0 and "usage:" in shown.stdout and "wrote" not in shown.stdout
    assert refused.returncode == 2 and "--bogus" in refused.stderr and "wrote" not in refused.stdout
    assert _suite_files() == before

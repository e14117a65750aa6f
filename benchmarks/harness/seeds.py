"""Per-run seeds derived from (case, method, repeat) alone.

A run's seed never depends on which other runs are in the benchmark, on their order or on the
executor, so any single run reproduces on its own: ``run_seed("pose-007", "paper-ga", 3)`` is the
same number on every machine and in every Python process (``hash()`` is salted per process, so
the key is hashed with SHA-256 and spread by numpy's SeedSequence).
"""

from __future__ import annotations

import hashlib

import numpy as np


def run_seed(case_id: str, method: str, repeat: int) -> int:
    """A 32-bit seed for one run, stable across processes, machines and versions of the suite."""
    key = f"{case_id}\x1f{method}\x1f{int(repeat)}".encode()
    entropy = int.from_bytes(hashlib.sha256(key).digest()[:16], "little")
    return int(np.random.SeedSequence(entropy).generate_state(1, dtype=np.uint32)[0])

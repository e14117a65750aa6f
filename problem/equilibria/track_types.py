"""What a path tracking takes and gives: :class:`TrackSettings` and :class:`PathEnds`.

Kept apart from :mod:`problem.equilibria.tracker` so that the compiled tracker
(:mod:`problem.equilibria.compiled_tracker`), which the tracker calls, can read the settings
without importing the tracker back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TrackSettings:
    """Step-size and accuracy controls of :func:`track`."""

    initial_step: float = 0.05
    max_step: float = 1.0
    min_step: float = 1e-9
    #: largest accepted first Newton correction, relative to |y| (callers re-track with a
    #: tighter one when endpoints coincide, the sign of a path jump)
    predictor_tolerance: float = 3e-3
    #: a second correction below this (or below ``contraction`` x the first) counts as converged
    corrector_tolerance: float = 1e-9
    contraction: float = 0.05
    final_iterations: int = 3
    max_iterations: int = 5000
    #: a path that has taken this many accepted steps fails at its next rejected step (it is
    #: crawling near a singularity); the count is checked only when a step is rejected, so a path
    #: whose steps keep being accepted goes on (within ``max_iterations``)
    max_steps: int = 2000


@dataclass(frozen=True)
class PathEnds:
    """Endpoints y (B, m + 1) on the patch, success flags, accepted steps and the s reached."""

    points: np.ndarray
    success: np.ndarray
    steps: np.ndarray
    reached: np.ndarray

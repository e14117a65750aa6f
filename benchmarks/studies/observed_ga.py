"""paper-ga observed: the population's best and mean fitness at one generation of a run.

The crossover study of the paper's Section IV judges "variety" by the population's best and
average fitness after 4000 iterations; a run's row does not hold its population, so
:class:`ObservedGA` appends what it observed to the run's message, in the fixed form of
OBSERVATION, and :func:`read_observation` reads it back for the study tables.
"""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Any

import numpy as np

from methods.core.base import Solution
from methods.paper_ga import PaperGA
from problem.dk import DKProblem

#: how ObservedGA writes its observation at the end of a run's message
OBSERVATION = "observed at generation {generation}: best fitness {best!r}, mean fitness {mean!r}"
_OBSERVATION = re.compile(r"observed at generation (\d+): best fitness (\S+), mean fitness (\S+)$")


class ObservedGA(PaperGA):
    """paper-ga unchanged, remembering its population's best and mean fitness at one generation
    (the last one reached if the run ends earlier) and appending them to the run's message.

    Parameters
    ----------
    observe_at
        The generation whose population is observed (0: the initial population).
    **params
        paper-ga's parameters.
    """

    def __init__(self, observe_at: int, **params: Any):
        super().__init__(**params)
        self.observe_at = int(observe_at)
        self.observed: tuple[int, float, float] = (0, math.nan, math.nan)

    def after_evaluation(self, problem, population, delta, generation, rng):
        if generation <= self.observe_at:
            with np.errstate(divide="ignore"):
                fitness = 1.0 / delta
            self.observed = (generation, float(np.max(fitness)), float(np.mean(fitness)))
        return population, delta

    def solve(self, problem: DKProblem, *args: Any, **kwargs: Any) -> Solution:
        self.observed = (0, math.nan, math.nan)
        solution = super().solve(problem, *args, **kwargs)
        generation, best, mean = self.observed
        note = OBSERVATION.format(generation=generation, best=best, mean=mean)
        return dataclasses.replace(solution, message=f"{solution.message}; {note}")


def read_observation(message: str) -> tuple[float, float, float]:
    """(generation, best fitness, mean fitness) that :class:`ObservedGA` wrote at the end of a
    run's message; NaNs for a run that left none (e.g. killed)."""
    found = _OBSERVATION.search(message or "")
    if found is None:
        return math.nan, math.nan, math.nan
    return float(found.group(1)), float(found.group(2)), float(found.group(3))

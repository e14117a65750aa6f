"""``memetic-ga``: the paper's GA plus a Levenberg-Marquardt polish of its best chromosomes.

The plain GA finds the basin of the equilibrium quickly but then creeps: mutation redraws genes
uniformly, so refining the last millimetres is left to chance and Delta < 1e-4 can take tens of
thousands of generations, or never come. Here every ``polish_every``
generations the ``polish_count`` best chromosomes take ``polish_steps`` projected
Levenberg-Marquardt steps on the problem's own residual and analytic Jacobian, and the polished
chromosomes replace their originals in the population (Lamarckian). The GA supplies the global
search (its starts land in the right basin), the polish the local convergence, so the stop rule
can be the exact equilibrium, Delta < ``tol`` = 1e-20, instead of the paper's 1e-4.

Everything else is :class:`methods.paper_ga.PaperGA` unchanged (same parameters and defaults);
the polish hooks into its :meth:`~methods.paper_ga.PaperGA.after_evaluation`. The time limit is
honoured inside the polish too: no LM step starts after the run's deadline.
"""

from __future__ import annotations

import numpy as np

from problem.dk import DKProblem

from .core.base import MAX_TOLERANCE, Outcome, Param, Progress
from .paper_ga import MAX_POPULATION, PaperGA

#: the memetic stop rule: the exact equilibrium to rounding error
EXACT_TOLERANCE = 1e-20
#: initial Marquardt damping, and how it shrinks after a good step and grows after a bad one
DAMPING, SHRINK, GROW = 1e-3, 1 / 3, 4.0
#: a polish that lowers the best Delta by less than 1 % sits at a local minimum of Delta in the
#: box, not at the equilibrium (Delta = 0, where LM converges quadratically): the population has
#: converged into a wrong basin and is redrawn (the run keeps the best answer seen)
STALL = 0.99


def levenberg_marquardt(
    problem: DKProblem, rows: np.ndarray, steps: int, progress: Progress | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Projected Levenberg-Marquardt steps on many chromosomes at once.

    A step is kept only if it lowers that row's Delta; the damping adapts per row (Marquardt's
    diagonal scaling). Residuals and Jacobians go through the problem's counted batch calls.

    Parameters
    ----------
    problem : DKProblem
        The equations, bounds and counters.
    rows : numpy.ndarray
        The chromosomes, shape (k, 6 + n) (clipped to the bounds first).
    steps : int
        LM steps per row.
    progress : Progress, optional
        The run's meter: no further step is taken once its deadline has passed (a large polish
        would otherwise overrun the time limit by many seconds).

    Returns
    -------
    tuple of numpy.ndarray
        The polished rows and their Delta.
    """
    lower, upper = problem.bounds.lower, problem.bounds.upper
    z = np.clip(np.array(rows, dtype=float), lower, upper)
    r = problem.batch_residual(z)
    delta = np.einsum("ij,ij->i", r, r)
    damping = np.full(len(z), DAMPING)
    for _ in range(steps):
        if progress is not None and progress.out_of_time():
            break
        jac = problem.batch_jacobian(z)
        normal = np.einsum("kij,kil->kjl", jac, jac)
        gradient = np.einsum("kij,ki->kj", jac, r)
        scale = np.einsum("kjj->kj", normal) + 1e-12
        lhs = normal + damping[:, None, None] * np.einsum("kj,jl->kjl", scale, np.eye(z.shape[1]))
        trial = np.clip(z - np.linalg.solve(lhs, gradient[..., None])[..., 0], lower, upper)
        r_trial = problem.batch_residual(trial)
        d_trial = np.einsum("ij,ij->i", r_trial, r_trial)
        better = d_trial < delta
        z[better], r[better], delta[better] = trial[better], r_trial[better], d_trial[better]
        damping = np.where(better, damping * SHRINK, damping * GROW)
    return z, delta


class MemeticGA(PaperGA):
    name = "memetic-ga"
    summary = "the paper's GA with a Levenberg-Marquardt polish of its best chromosomes (Lamarckian), to Delta < 1e-20"
    tolerance = EXACT_TOLERANCE
    params = {
        **PaperGA.params,
        "polish_every": Param(10, "generations between two polishes (generation 0 is polished)", low=1, high=1_000_000),
        "polish_count": Param(4, "best chromosomes polished each time", low=1, high=MAX_POPULATION),
        "polish_steps": Param(8, "Levenberg-Marquardt steps per polish", low=1, high=1000),
        "tol": Param(EXACT_TOLERANCE, "stop when the best Delta is below this", low=0.0, high=MAX_TOLERANCE),
    }

    def run(self, problem: DKProblem, rng: np.random.Generator, progress: Progress) -> Outcome:
        self._progress: Progress = progress  # the polish, inside a generation, honours the run's deadline
        return super().run(problem, rng, progress)

    def after_evaluation(
        self, problem: DKProblem, population: np.ndarray, delta: np.ndarray, generation: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        progress = self._progress
        if generation % self.config["polish_every"] or progress.out_of_time():
            return population, delta
        best = np.argsort(delta)[: self.config["polish_count"]]
        population, delta = population.copy(), delta.copy()
        polished, polished_delta = levenberg_marquardt(problem, population[best], self.config["polish_steps"], progress)
        stalled = polished_delta[0] >= self.tol and polished_delta[0] > STALL * delta[best[0]]
        if stalled and not progress.out_of_time():
            fresh = problem.bounds.lower + rng.random(population.shape) * problem.bounds.width
            return fresh, problem.batch_delta(fresh)
        population[best], delta[best] = polished, polished_delta
        return population, np.where(np.isfinite(delta), delta, np.inf)

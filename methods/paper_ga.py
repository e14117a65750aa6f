"""``paper-ga``: the genetic algorithm of Job & Biju, as the paper describes it.

What the paper fixes (Section III):

* a chromosome is z itself: 6 + n real genes in the paper's ranges (the problem's bounds);
* the initial population is uniform random in those ranges;
* fitness 1 / Delta; roulette-wheel selection proportional to fitness fills the mating pool;
* each pair of the pool crosses over with probability ``pc`` by the two-site scheme: the
  orientation block (genes 4-6) is exchanged between the mates, the rest stays ("genes 1 to 3 and
  7 to 10 of one chromosome with the genes 4 to 6 of the mating pair"); ``crossover =
  "split-after-6"`` is Section IV.B's alternative (first six genes of one mate with the last n of
  the other, i.e. the tensions are exchanged);
* every gene mutates with probability ``pm`` to a value inside its range;
* stop when the best Delta < 1e-4 (``tol``) or after ``max_generations`` (or the budget's cap).

Where the paper is silent, the choices (all parameters) are:

* ``elitism`` (default 0, the paper mentions none): how many best chromosomes pass unchanged to
  the next generation. Whatever its value, the answer is the best chromosome ever evaluated;
* ``mutation`` (default "uniform"): the mutated gene is redrawn uniformly in its range;
  "gaussian" adds N(0, (``mutation_scale`` x range)^2) and clips to the range;
* ``pairing`` (default "any"): mates are consecutive roulette draws, so a chromosome may mate
  with a copy of itself; "distinct" redraws the second mate while it is the same chromosome
  (at most a few times, array-wise);
* mutation is applied to every offspring, crossed or not, and never to the elite.

A generation is array code over the whole population (one ``problem.batch_delta`` call); there
is no per-chromosome Python loop. One iteration is one generation; generation 0 (the initial
population) is evaluated before the first one.
"""

from __future__ import annotations

import numpy as np

from problem.dk import DKProblem

from .core.base import MAX_TOLERANCE, Method, Outcome, Param, Progress
from .core.local import random_starts

#: the paper's stop rule Delta < 1e-4
PAPER_TOLERANCE = MAX_TOLERANCE
#: the largest population (and elite) a run accepts: a generation of 10,000 chromosomes takes
#: ~0.02 s of array code here, so a time limit is still honoured within a generation
MAX_POPULATION = 10_000
#: the paper's GA settings, shared with the pygad method
PAPER_SETTINGS = {
    "population": Param(200, "chromosomes per generation", low=2, high=MAX_POPULATION),
    "pc": Param(0.7, "crossover probability", low=0.0, high=1.0),
    "pm": Param(0.1, "mutation probability of each gene", low=0.0, high=1.0),
}
#: how often "distinct" pairing redraws a mate that is the same chromosome
_REDRAWS = 3


def crossover_mask(n_genes: int, scheme: str) -> np.ndarray:
    """Boolean mask of the genes exchanged between mates (0-based columns)."""
    mask = np.zeros(n_genes, dtype=bool)
    if scheme == "orientation-block":
        mask[3:6] = True
    else:  # "split-after-6": the genes after the sixth are exchanged
        mask[6:] = True
    return mask


class PaperGA(Method):
    name = "paper-ga"
    summary = "the paper's GA: roulette on 1/Delta, two-site crossover of the orientation genes, per-gene mutation"
    iteration_meaning = "generations"
    tolerance = PAPER_TOLERANCE
    default_max_iterations = 20000
    cap_param = "max_generations"
    params = {
        **PAPER_SETTINGS,
        "crossover": Param("orientation-block", "genes exchanged by crossover", ("orientation-block", "split-after-6")),
        "elitism": Param(
            0, "best chromosomes copied unchanged into the next generation (paper: silent)", low=0, high=MAX_POPULATION
        ),
        "mutation": Param(
            "uniform", "mutated gene: redrawn uniformly in its range, or Gaussian step clipped", ("uniform", "gaussian")
        ),
        "mutation_scale": Param(
            0.1, "Gaussian mutation: standard deviation as a fraction of the gene's range", low=0.0, high=10.0
        ),
        "pairing": Param(
            "any",
            "mates: consecutive roulette draws ('any') or redrawn when identical ('distinct')",
            ("any", "distinct"),
        ),
        "tol": Param(PAPER_TOLERANCE, "stop when the best Delta is below this", low=0.0, high=MAX_TOLERANCE),
    }

    def run(self, problem: DKProblem, rng: np.random.Generator, progress: Progress) -> Outcome:
        cfg = self.config
        size, elite = cfg["population"], min(cfg["elitism"], cfg["population"])
        lower, width = problem.bounds.lower, problem.bounds.width
        mask = crossover_mask(problem.n_unknowns, cfg["crossover"])

        population = random_starts(problem, rng, size)
        delta = problem.batch_delta(population)
        population, delta = self.after_evaluation(problem, population, delta, 0, rng)
        progress.offer_batch(population, delta)
        while not progress.should_stop(solved=progress.best_delta < self.tol):
            elite_rows = population[np.argsort(delta)[:elite]]
            children = self._breed(population, delta, size - elite, mask, rng)
            population = np.vstack([elite_rows, self._mutate(children, lower, width, rng)])
            delta = problem.batch_delta(population)
            population, delta = self.after_evaluation(problem, population, delta, progress.iterations + 1, rng)
            progress.offer_batch(population, delta)
            progress.iteration_done()
        return progress.outcome(f"best Delta {progress.best_delta:.3g} after {progress.iterations} generations")

    def after_evaluation(
        self, problem: DKProblem, population: np.ndarray, delta: np.ndarray, generation: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """Called once the population of ``generation`` is evaluated; returns the population and
        its Delta as the GA continues with them (``rng``: the run's generator). The paper's GA
        changes nothing here; a subclass may improve chromosomes (methods/memetic_ga.py) or
        observe the population (benchmarks/studies/parameter_studies.py)."""
        return population, delta

    def _select(self, delta: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
        """Roulette wheel: ``count`` indices drawn with probability proportional to 1 / Delta."""
        with np.errstate(divide="ignore"):
            fitness = 1.0 / delta
        wheel = np.cumsum(fitness)
        picks = np.searchsorted(wheel, rng.random(count) * wheel[-1], side="right")
        return np.minimum(picks, len(delta) - 1)

    def _breed(
        self, population: np.ndarray, delta: np.ndarray, count: int, mask: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """``count`` offspring: roulette pairs crossed over with probability pc."""
        pairs = (count + 1) // 2
        first, second = np.split(self._select(delta, 2 * pairs, rng), 2)
        if self.config["pairing"] == "distinct":
            for _ in range(_REDRAWS):
                same = np.flatnonzero(first == second)
                if same.size == 0:
                    break
                second[same] = self._select(delta, same.size, rng)
        mum, dad = population[first], population[second]
        swap = (rng.random(pairs) < self.config["pc"])[:, None] & mask
        children = np.concatenate([np.where(swap, dad, mum), np.where(swap, mum, dad)])
        return children[:count]

    def _mutate(
        self, children: np.ndarray, lower: np.ndarray, width: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """Each gene mutates with probability pm to a value inside its range (in place)."""
        rows, cols = np.nonzero(rng.random(children.shape) < self.config["pm"])
        if self.config["mutation"] == "uniform":
            children[rows, cols] = lower[cols] + rng.random(cols.size) * width[cols]
        else:
            step = rng.standard_normal(cols.size) * (self.config["mutation_scale"] * width[cols])
            children[rows, cols] = np.clip(children[rows, cols] + step, lower[cols], lower[cols] + width[cols])
        return children

"""Running a benchmark: the plan, the run loop, the isolated worker, a run's row, equilibrium labels,
seeds, the lifeline that ends orphaned workers, the environment record and the executors. Imports
``formats`` and ``suites`` below it, nothing above (docs/layout.md)."""

"""The files cdpr-bench reads and writes: case files, trajectory files, the results store, atomic writes
and the column lists of a run's row. The bottom layer of ``benchmarks/``: it imports only ``problem`` and
``methods`` (docs/layout.md)."""

"""Benchmark suites: loading a suite and its per-method budgets (:mod:`benchmarks.suites.loading`), the
bundled suites' data (the CSV and TOML files of this folder) and their generators (``generate_*``).
Imports only ``formats`` below it (docs/layout.md)."""

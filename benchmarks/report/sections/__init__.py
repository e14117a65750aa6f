"""The report's sections, one module per table or plot, each with ``build(runs, meta) -> Section | None``;
their order is ``benchmarks.report.SECTIONS``. A section imports the report's helpers
(``benchmarks.report.base``, ``render``, ...), never another section."""

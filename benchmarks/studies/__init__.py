"""The paper's studies built on the harness and the report: parameter studies and their tables, GA
reliability, equal budget, harness scaling and the workspace slice. Imported only by the command line
(docs/layout.md)."""

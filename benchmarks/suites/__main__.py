"""``python3 -m benchmarks.suites``: regenerate the generated named suites (quick.csv, standard-v1.csv)."""

from benchmarks.suites.generator_command import run_generator
from benchmarks.suites.loading import regenerate_named_suites

run_generator("python3 -m benchmarks.suites", "Rewrite the generated named suites quick.csv and standard-v1.csv.",
              regenerate_named_suites)

"""``python3 -m benchmarks.suites``: regenerate the generated named suites (quick.csv, standard-v1.csv)."""

from benchmarks.suites.loading import regenerate_named_suites

for written_path in regenerate_named_suites():
    print(f"wrote {written_path}")

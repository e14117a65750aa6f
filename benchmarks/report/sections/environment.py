"""The environment section: what ran, on what, from which code (from meta.json)."""

from __future__ import annotations

import json

import pandas as pd

from benchmarks.report.base import Section


def environment_table(meta: dict) -> pd.DataFrame:
    env = meta.get("environment", {})
    suite = meta.get("suite", {})
    items = [
        ("command", " ".join(meta.get("command", []))),
        (
            "suite",
            f"{suite.get('name')} ({suite.get('cases')} cases, robot {suite.get('robot')}, "
            f"sha256 {suite.get('hash', '')[:16]})",
        ),
        ("executor", json.dumps(meta.get("executor"))),
        ("started", meta.get("started")),
        ("finished", meta.get("finished")),
        ("resumed", ", ".join(r["at"] for r in meta.get("resumed", [])) or "never"),
        ("git commit", env.get("git_commit")),
        ("CPU", f"{env.get('cpu')} ({env.get('cores')} cores)"),
        ("OS", env.get("os")),
        ("host", env.get("host")),
    ]
    items += [
        (f"budget: {name}", json.dumps(budget, sort_keys=True)) for name, budget in meta.get("methods", {}).items()
    ]
    items += [(f"package: {name}", version) for name, version in env.get("packages", {}).items()]
    return pd.DataFrame(items, columns=["item", "value"])


def build(runs: pd.DataFrame, meta: dict) -> Section:
    text = "Budgets are per run: `repeats` seeds per case, `max_iterations` and `time_limit` (s)."
    return Section("environment", "Environment and budgets", text, table=environment_table(meta))

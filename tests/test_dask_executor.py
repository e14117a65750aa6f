"""The Dask executor on a 2-worker loopback LocalCluster gives the same rows as the local
executor for the same runs (apart from timings and host names), broken methods included."""

from __future__ import annotations

import pandas as pd
import pytest

from benchmarks.formats.storage import load_runs
from benchmarks.harness.plan import method_entries
from benchmarks.harness.runner import run_benchmark
from tests.toy_methods import BROKEN_RUN_METHODS, KILL_GRACE, TIME_LIMIT, comparable_rows

pytest.importorskip("distributed")

from benchmarks.harness.executors.dask import DaskExecutor  # noqa: E402 (after the optional import check)

#: the shared session fixtures (small_suite, broken_run), run once per test session
pytest_plugins = ["tests.harness_fixtures"]


def test_dask_rows_equal_local_rows(broken_run, small_suite, tmp_path):
    _, local = broken_run
    entries = method_entries(small_suite, BROKEN_RUN_METHODS, time_limit=TIME_LIMIT)
    executor = DaskExecutor(workers=2, kill_grace=KILL_GRACE)
    run_benchmark(small_suite, entries, tmp_path / "dask", executor=executor, progress=False)
    dask_rows = load_runs(tmp_path / "dask")
    assert set(dask_rows["status"]) == {"max-iterations", "error", "failed", "timeout", "crashed"}
    pd.testing.assert_frame_equal(comparable_rows(dask_rows), comparable_rows(local))


def test_a_tls_scheduler_is_reached_with_a_security_file(small_suite, tmp_path):
    """A scheduler that requires TLS refuses a plain client and runs the benchmark for one given
    distributed's security configuration in a --security file."""
    import dask
    import yaml
    from distributed import LocalCluster
    from distributed.security import Security

    from benchmarks.harness.executors import make_executor
    from problem.errors import CdprError
    from tests.toy_methods import Midpoint

    security = Security.temporary()  # a self-signed CA and certificates, in memory
    config = {
        "distributed": {
            "comm": {
                "require-encryption": True,
                "tls": {
                    "ca-file": security.tls_ca_file,
                    "client": {"cert": security.tls_client_cert, "key": security.tls_client_key},
                },
            }
        }
    }
    settings = tmp_path / "tls.yaml"
    settings.write_text(yaml.safe_dump(config))
    with dask.config.set({"distributed.worker.daemon": False}):
        cluster = LocalCluster(
            n_workers=1,
            threads_per_worker=1,
            processes=False,
            protocol="tls://",
            host="127.0.0.1",
            security=security,
            dashboard_address=None,
        )
    try:
        address = cluster.scheduler_address
        assert address.startswith("tls://")
        with pytest.raises(CdprError, match="cannot reach the Dask scheduler"):
            make_executor("dask", scheduler=address)._client()
        executor = make_executor("dask", scheduler=address, security=settings)
        assert executor.describe()["security_config"] is True
        entries = method_entries(small_suite, [Midpoint])
        run_benchmark(small_suite, entries, tmp_path / "out", executor=executor, progress=False, label_equilibria=False)
        assert list(load_runs(tmp_path / "out")["status"]) == ["max-iterations"] * len(small_suite.cases)
    finally:
        cluster.close()

"""A FIFO (or any file that is not a regular one) under a cached file's name is not data: reading
the cache must neither block on it nor trust it. Before the fix, opening a FIFO for reading
waited for a writer for ever, so ``solve`` hung on a FIFO planted under a kernel's name."""

import os
import threading

import casadi as ca
import numpy as np
import pytest

from problem import compiled
from problem.cache import CACHE_ENV, read_verified, write_verified
from problem.compiled import CacheWarning, Kernel

#: seconds a read may take before the test calls it hung (a regular file's read takes microseconds)
HANG = 10.0


@pytest.fixture
def private_cache(tmp_path, monkeypatch):
    """A fresh cache and key of the test's own, and no kernel kept from earlier tests."""
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.setenv(compiled.KEY_ENV, str(tmp_path / "config" / "kernel.key"))
    monkeypatch.setattr(compiled, "_per_thread", type("Fresh", (), {})())
    return tmp_path


def _without_hanging(call, fifos):
    """``call()`` in a thread; if it is still waiting after HANG seconds, each FIFO of ``fifos``
    is opened for writing (which lets a blocked reader go on) and the test fails."""
    result = {}
    thread = threading.Thread(target=lambda: result.setdefault("value", call()), daemon=True)
    thread.start()
    thread.join(HANG)
    if thread.is_alive():
        for fifo in fifos:
            os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        thread.join(HANG)
        pytest.fail(f"reading the cache blocked on a FIFO ({', '.join(map(str, fifos))})")
    return result.get("value")


def _doubler() -> ca.Function:
    x = ca.SX.sym("x", 2)
    return ca.Function("fifo_test_double", [x], [2 * x])


def test_a_fifo_under_a_kernels_name_is_not_trusted_and_the_kernel_is_rebuilt(private_cache):
    Kernel(_doubler())
    (library,) = compiled.cache_dir().glob("fifo_test_double-*.so")
    library.unlink()
    os.mkfifo(library, 0o600)
    compiled._per_thread.__dict__.clear()
    with pytest.warns(CacheWarning, match="not trusted"):
        kernel = _without_hanging(lambda: Kernel(_doubler()), [library])
    kernel.inputs[0][:] = [1.5, -2.0]
    kernel.call()
    np.testing.assert_array_equal(kernel.outputs[0], [3.0, -4.0])
    assert library.is_file()  # the FIFO was replaced by the rebuilt library


@pytest.mark.parametrize("which", ["data", "digest"])
def test_a_fifo_in_the_data_cache_reads_as_missing(private_cache, which):
    path = private_cache / "cache" / "equilibria" / "start.npz"
    write_verified(path, b"roots")
    fifo = path if which == "data" else path.with_name(path.name + ".sha256")
    fifo.unlink()
    os.mkfifo(fifo, 0o600)
    assert _without_hanging(lambda: read_verified(path), [fifo]) is None


def test_a_verified_file_reads_back(private_cache):
    path = private_cache / "cache" / "equilibria" / "start.npz"
    write_verified(path, b"roots")
    assert read_verified(path) == b"roots"
    path.write_bytes(b"other")
    assert read_verified(path) is None

"""The kernel cache never runs a library it did not compile and sign, and is used only when the
folder is the user's alone (problem.compiled): planted libraries, foreign or open folders."""

import ctypes
import os
import stat
from concurrent.futures import ThreadPoolExecutor

import casadi as ca
import numpy as np
import pytest

from methods.core import newton_loop
from methods.core.local import deterministic_start
from methods.newton import NewtonSolver
from problem import compiled
from problem.cache import CACHE_ENV
from problem.compiled import CacheWarning, Kernel
from problem.dk import DKProblem
from tests.paper_reference import PAPER_LENGTHS

#: a library whose constructor leaves a marker file: proof that its code ran
PLANTED_SOURCE = r"""
#include <stdio.h>
#include <stdlib.h>
__attribute__((constructor)) static void planted(void) {
    FILE *marker = fopen(getenv("CDPR_TEST_MARKER"), "w");
    if (marker) { fputs("ran", marker); fclose(marker); }
}
"""


@pytest.fixture
def private_cache(tmp_path, monkeypatch):
    """A fresh cache and key of the test's own, and no kernel kept from earlier tests."""
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.setenv(compiled.KEY_ENV, str(tmp_path / "config" / "kernel.key"))
    monkeypatch.setenv("CDPR_TEST_MARKER", str(tmp_path / "marker"))
    monkeypatch.setattr(compiled, "_per_thread", type("Fresh", (), {})())
    monkeypatch.setattr(newton_loop, "_loops", {})
    return tmp_path


def _doubler() -> ca.Function:
    x = ca.SX.sym("x", 2)
    return ca.Function("cache_test_double", [x], [2 * x])


def _plant(target, tmp_path):
    """Compile the constructor library and put it where the cache looks for ``target``."""
    source = tmp_path / "planted.c"
    source.write_text(PLANTED_SOURCE)
    os.system(f"cc -shared -fPIC {source} -o {target}")
    assert target.exists()


def test_a_planted_library_never_runs_and_the_solve_still_works(private_cache, paper):
    marker = private_cache / "marker"
    NewtonSolver(paper)  # the genuine one-call solver, compiled and signed into the cache
    (library,) = compiled.cache_dir().glob("newton_loop_paper-*.so")
    genuine_signature = library.with_name(library.name + ".sig").read_text()
    _plant(private_cache / "control.so", private_cache)
    ctypes.CDLL(str(private_cache / "control.so"))  # the control: loading the planted library runs its constructor
    assert marker.read_text() == "ran"
    marker.unlink()
    _plant(library, private_cache)  # under the expected name, the genuine signature still beside it
    assert library.with_name(library.name + ".sig").read_text() == genuine_signature
    newton_loop._loops.clear()
    with pytest.warns(CacheWarning, match="does not match its signature"):
        solver = NewtonSolver(paper)
    found = solver.solve(PAPER_LENGTHS, deterministic_start(DKProblem(paper, PAPER_LENGTHS)))
    assert not marker.exists()
    assert found.root and solver.loop is not None
    # the planted file was replaced by the genuine library again (gcc's output is deterministic)
    assert compiled.signature(library.name, library.read_bytes(), compiled.signing_key()) == genuine_signature


def test_a_library_without_a_signature_or_with_a_forged_one_is_not_loaded(private_cache):
    kernel = Kernel(_doubler())
    (library,) = compiled.cache_dir().glob("cache_test_double-*.so")
    sig = library.with_name(library.name + ".sig")
    def sign_with_a_wrong_key():
        sig.write_text(compiled.signature(library.name, library.read_bytes(), b"k" * compiled.KEY_BYTES))

    for forge in (sig.unlink, sign_with_a_wrong_key):
        _plant(library, private_cache)
        forge()
        compiled._per_thread.__dict__.clear()
        with pytest.warns(CacheWarning, match="not trusted"):
            kernel = Kernel(_doubler())
        kernel.inputs[0][:] = [1.5, -2.0]
        kernel.call()
        np.testing.assert_array_equal(kernel.outputs[0], [3.0, -4.0])
        assert not (private_cache / "marker").exists()


def test_a_verified_library_is_loaded_without_rebuilding(private_cache, recwarn):
    Kernel(_doubler())
    (library,) = compiled.cache_dir().glob("cache_test_double-*.so")
    stamp = library.stat().st_mtime_ns
    assert Kernel(_doubler()).compiled
    assert library.stat().st_mtime_ns == stamp
    assert not [w for w in recwarn if issubclass(w.category, CacheWarning)]


def test_created_folders_and_the_key_are_private(private_cache):
    Kernel(_doubler())
    for folder in (private_cache / "cache", compiled.cache_dir(), private_cache / "config"):
        assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    assert stat.S_IMODE((private_cache / "config" / "kernel.key").stat().st_mode) == 0o600


@pytest.mark.parametrize("how", ["group-writable", "other-writable", "foreign-owner"])
def test_a_cache_folder_open_to_others_is_not_used(private_cache, monkeypatch, how):
    shared = compiled.cache_dir()
    shared.mkdir(mode=0o700, parents=True)
    if how == "foreign-owner":
        real = os.geteuid()
        monkeypatch.setattr(compiled.os, "geteuid", lambda: real + 1)
        monkeypatch.setenv(compiled.KEY_ENV, str(private_cache / "no-key" / "kernel.key"))
    else:
        shared.chmod(0o770 if how == "group-writable" else 0o707)
    with pytest.warns(CacheWarning, match=f"kernel folder {shared}"):
        kernel = Kernel(_doubler())
    assert kernel.compiled
    assert list(shared.iterdir()) == []  # nothing written to, or read from, the refused folder
    kernel.inputs[0][:] = [1.0, 2.0]
    kernel.call()
    np.testing.assert_array_equal(kernel.outputs[0], [2.0, 4.0])


def test_a_key_open_to_others_is_replaced_by_a_private_one(private_cache):
    key = private_cache / "config" / "kernel.key"
    key.parent.mkdir(mode=0o700)
    key.write_bytes(b"x" * compiled.KEY_BYTES)
    key.chmod(0o644)
    with pytest.warns(CacheWarning, match="key of this process only"):
        assert compiled.signing_key() != b"x" * compiled.KEY_BYTES


#: a program with a part compiled only against Python.h: a function that returns a Python object
PYTHON_PROGRAM = r"""
#ifdef CDPR_PYTHON
#include <Python.h>
PyObject *cache_test_answer(void) { return PyLong_FromLong(42); }
#endif
int cache_test_plain(void) { return 7; }
"""


def test_a_build_against_python_h_is_cached_apart_signed_and_reproducible(private_cache):
    if compiled.python_flags() is None:
        pytest.skip("Python.h is not installed")
    with_python = compiled.compile_program("cache_test_python", PYTHON_PROGRAM, "no test", python=True)
    plain = compiled.compile_program("cache_test_python", PYTHON_PROGRAM, "no test")
    answer = ctypes.PYFUNCTYPE(ctypes.py_object)(("cache_test_answer", with_python))
    assert answer() == 42 and plain.cache_test_plain() == 7 and not hasattr(plain, "cache_test_answer")
    libraries = sorted(compiled.cache_dir().glob("cache_test_python-*.so"))
    assert len(libraries) == 2  # the flags are part of the name
    built = []
    for library in libraries:
        built.append(library.read_bytes())
        assert compiled.signature(library.name, built[-1], compiled.signing_key()) == library.with_name(
            library.name + ".sig").read_text()
        library.unlink()
    compiled.compile_program("cache_test_python", PYTHON_PROGRAM, "no test", python=True)
    compiled.compile_program("cache_test_python", PYTHON_PROGRAM, "no test")
    # compiled again in other temporary folders, byte for byte the same: no path inside
    assert [library.read_bytes() for library in libraries] == built


def test_a_signature_file_with_a_non_ascii_byte_is_not_trusted_and_the_library_rebuilt(private_cache):
    Kernel(_doubler())
    (library,) = compiled.cache_dir().glob("cache_test_double-*.so")
    sig = library.with_name(library.name + ".sig")
    genuine = sig.read_bytes()
    sig.write_bytes(b"\xe9" + genuine[1:])  # a damaged signature, not even ASCII
    compiled._per_thread.__dict__.clear()
    with pytest.warns(CacheWarning, match="does not match its signature"):
        kernel = Kernel(_doubler())
    assert kernel.compiled and sig.read_bytes() == genuine
    kernel.inputs[0][:] = [0.5, 3.0]
    kernel.call()
    np.testing.assert_array_equal(kernel.outputs[0], [1.0, 6.0])


def test_under_a_group_writable_umask_the_cached_library_is_private_and_trusted_again(private_cache, recwarn):
    old = os.umask(0o002)
    try:
        Kernel(_doubler())
        (library,) = compiled.cache_dir().glob("cache_test_double-*.so")
        stamp = library.stat().st_mtime_ns
        compiled._per_thread.__dict__.clear()  # as a new process would: from the disk cache
        assert Kernel(_doubler()).compiled
    finally:
        os.umask(old)
    assert stat.S_IMODE(library.stat().st_mode) == 0o700
    assert stat.S_IMODE(library.with_name(library.name + ".sig").stat().st_mode) == 0o600
    assert library.stat().st_mtime_ns == stamp  # loaded, not compiled again
    assert not [w for w in recwarn if issubclass(w.category, CacheWarning)]


def test_a_hung_compiler_is_stopped_and_the_kernel_falls_back_to_the_virtual_machine(private_cache, monkeypatch):
    hung = private_cache / "hung-cc"
    hung.write_text("#!/bin/sh\nsleep 600\n")  # sleep is a child: the whole process group must go
    hung.chmod(0o700)
    monkeypatch.setenv(compiled.COMPILER_ENV, str(hung))
    monkeypatch.setattr(compiled, "COMPILE_TIMEOUT", 0.5)
    with pytest.warns(compiled.CompilerWarning, match="timed out"):
        kernel = Kernel(_doubler())
    assert not kernel.compiled and not list(compiled.cache_dir().glob("cache_test_double-*"))
    kernel.inputs[0][:] = [4.0, -1.0]
    kernel.call()
    np.testing.assert_array_equal(kernel.outputs[0], [8.0, -2.0])


#: two programs with one function name and different answers
SEVEN, EIGHT = "int cache_test_value(void) { return 7; }\n", "int cache_test_value(void) { return 8; }\n"


@pytest.mark.skipif(not hasattr(os, "memfd_create"), reason="no in-memory files on this system")
def test_verified_libraries_are_loaded_from_memory_never_from_a_file_another_process_could_swap(
        private_cache, monkeypatch):
    def no_file(*_args, **_kwargs):
        raise AssertionError("a library was written to a file to be loaded")

    monkeypatch.setattr(compiled.tempfile, "mkstemp", no_file)
    seven = compiled.compile_program("cache_test_seven", SEVEN, "no test")
    eight = compiled.compile_program("cache_test_eight", EIGHT, "no test")
    # each load is its own library (no descriptor number reused under a name the loader knows)
    assert (seven.cache_test_value(), eight.cache_test_value()) == (7, 8)
    again = compiled.compile_program("cache_test_seven", SEVEN, "no test")  # from the cache, verified
    assert again.cache_test_value() == 7


def test_threads_that_need_one_new_kernel_compile_it_once(private_cache, monkeypatch):
    builds = []
    real = compiled._run_compiler

    def counted(*args, **kwargs):
        builds.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(compiled, "_run_compiler", counted)
    with ThreadPoolExecutor(max_workers=4) as pool:
        libraries = list(pool.map(lambda _: compiled.compile_program("cache_test_threads", SEVEN, "no test"), range(4)))
    assert [library.cache_test_value() for library in libraries] == [7] * 4
    assert len(builds) == 1


def test_the_loops_c_file_is_compiled_and_its_bytes_are_in_the_cache_key(private_cache, paper, tmp_path, monkeypatch):
    """Issue 25: the loop's C lives in a .c file (no doubled braces of a Python format string); a
    changed byte of that file is another library, not a stale one from the cache."""
    from methods.newton import MIN_STEP, loop_functions

    text = newton_loop.LOOP_FILE.read_text()
    assert "{{" not in text and "cdpr_solve" in text
    assert NewtonSolver(paper).loop is not None  # the shipped file compiles
    functions = loop_functions(paper)
    source = newton_loop.program_source(functions, paper.n_cables, MIN_STEP)
    edited = tmp_path / "newton_loop.c"
    edited.write_text(text + "/* one more byte */\n")
    monkeypatch.setattr(newton_loop, "LOOP_FILE", edited)
    changed = newton_loop.program_source(functions, paper.n_cables, MIN_STEP)
    assert changed.endswith(edited.read_text()) and source.endswith(text)
    assert compiled.library_path("x", changed) != compiled.library_path("x", source)

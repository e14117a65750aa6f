"""Turn a CasADi Function into a kernel callable from Python at the cost of one ctypes call.

The C code is CasADi's own code generation of the Function (so the physics stays the one in
:mod:`problem.model`); gcc builds it into a shared library, cached under a cache directory by
the hash of the generated source, so a robot is compiled once per machine and concurrent
workers share the library. Without a C compiler the kernel falls back to CasADi's SX virtual
machine (correct, slower) and says so with a :class:`CompilerWarning`. A kernel built with
``compile=False`` runs on the virtual machine on purpose: through CasADi's FunctionBuffer that
costs ~1 us a call for small functions (against ~35 us for ``Function.__call__`` with numpy
arguments) and needs no compiler, so :mod:`problem.model` evaluates single points that way.

A :class:`Kernel` owns one numpy buffer per input and output; callers write the inputs in
place, call :meth:`Kernel.call` and read the outputs in place, so nothing is allocated per call.
Buffers are state, and ctypes releases the GIL during the call, so :func:`thread_kernel` keeps
one kernel per thread (threaded Dask workers must not share buffers).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import re
import shutil
import subprocess
import tempfile
import threading
import warnings
from pathlib import Path
from typing import Callable, Hashable

import casadi as ca
import numpy as np

#: environment variable naming the cache directory of compiled kernels
CACHE_ENV = "CDPR_BENCH_CACHE"
#: environment variable naming the C compiler (default: ``cc``, then ``gcc``)
COMPILER_ENV = "CC"
COMPILE_FLAGS = ("-O3", "-shared", "-fPIC")  # no -march=native: a shared cache may serve other CPUs


class CompilerWarning(UserWarning):
    """No usable C compiler: the kernel runs on CasADi's (slower) SX virtual machine."""


def cache_dir() -> Path:
    """Where compiled kernels live: ``$CDPR_BENCH_CACHE`` or ``~/.cache/cdpr-bench/kernels``."""
    root = os.environ.get(CACHE_ENV)
    return Path(root) if root else Path.home() / ".cache" / "cdpr-bench" / "kernels"


def find_compiler() -> str | None:
    """The C compiler to use, or None when there is none on the PATH."""
    for name in (os.environ.get(COMPILER_ENV), "cc", "gcc"):
        if name and shutil.which(name):
            return name
    return None


def c_name(*parts: str) -> str:
    """A C identifier made of ``parts`` (robot names may hold characters C forbids)."""
    return re.sub(r"\W", "_", "_".join(parts))


def _generate_source(function: ca.Function) -> str:
    """CasADi's C code of ``function``, written in a private temporary folder (never the working
    directory, which concurrent workers share)."""
    with tempfile.TemporaryDirectory() as tmp:
        generator = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False, "casadi_real": "double", "casadi_int": "long long int"})
        generator.add(function)
        return Path(generator.generate(f"{tmp}{os.sep}")).read_text()


def build_library(function: ca.Function, compiler: str) -> Path:
    """Generate, compile (once per source hash) and return the path of the shared library."""
    source = _generate_source(function)
    digest = hashlib.sha256((source + " ".join(COMPILE_FLAGS)).encode()).hexdigest()[:16]
    target = cache_dir() / f"{function.name()}-{digest}.so"
    if target.exists():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        src, lib = Path(tmp) / "kernel.c", Path(tmp) / "kernel.so"
        src.write_text(source)
        subprocess.run([compiler, *COMPILE_FLAGS, str(src), "-o", str(lib), "-lm"], check=True, capture_output=True, text=True)
        os.replace(lib, target)  # atomic: concurrent builders of the same kernel agree
    return target


class Kernel:
    """One CasADi Function with preallocated dense input/output buffers.

    ``inputs[k]`` / ``outputs[k]`` are flat float64 arrays (column-major, CasADi's order).
    ``call()`` evaluates the Function from ``inputs`` into ``outputs``; ``compiled`` tells
    whether it runs generated C code or CasADi's virtual machine.
    """

    call: Callable[[], None]

    def __init__(self, function: ca.Function, compile: bool = True):
        for k in range(function.n_in()):
            if not function.sparsity_in(k).is_dense():
                raise ValueError(f"kernel input {function.name_in(k)} must be dense")
        self.function = function
        self.inputs = [np.zeros(function.nnz_in(k)) for k in range(function.n_in())]
        self.outputs = [np.zeros(function.nnz_out(k)) for k in range(function.n_out())]
        self.compiled = False
        compiler = find_compiler() if compile else None
        if compiler is None:
            if compile:
                warnings.warn(f"no C compiler found: kernel '{function.name()}' runs on CasADi's SX virtual machine", CompilerWarning, stacklevel=2)
            self._bind_virtual_machine()
            return
        try:
            self._bind(build_library(function, compiler))
        except (OSError, subprocess.CalledProcessError) as exc:
            detail = getattr(exc, "stderr", "") or str(exc)
            warnings.warn(f"compiling kernel '{function.name()}' failed ({detail.strip()[:200]}); using CasADi's SX virtual machine", CompilerWarning, stacklevel=2)
            self._bind_virtual_machine()

    def _bind(self, library: Path) -> None:
        lib = ctypes.CDLL(str(library))
        name = self.function.name()
        sizes = [ctypes.c_longlong() for _ in range(4)]
        getattr(lib, f"{name}_work")(*(ctypes.byref(s) for s in sizes))
        n_arg, n_res, n_iw, n_w = (max(int(s.value), 1) for s in sizes)
        double_p = ctypes.POINTER(ctypes.c_double)
        self._arg = (double_p * n_arg)(*(b.ctypes.data_as(double_p) for b in self.inputs))
        self._res = (double_p * n_res)(*(b.ctypes.data_as(double_p) for b in self.outputs))
        self._iw = (ctypes.c_longlong * n_iw)()
        self._w = (ctypes.c_double * n_w)()
        entry = getattr(lib, name)
        entry.restype = ctypes.c_int
        self._library = lib  # keep the library loaded as long as the kernel lives
        self._entry, self.compiled = entry, True
        self.call = self._call_compiled

    def _call_compiled(self) -> None:
        if self._entry(self._arg, self._res, self._iw, self._w, 0):
            raise RuntimeError(f"compiled kernel '{self.function.name()}' reported an error")

    def _bind_virtual_machine(self) -> None:
        """Point CasADi's FunctionBuffer at the numpy buffers (the buffers must stay alive and
        in place, which they do: they are never reassigned)."""
        self._buffer, self._evaluate = self.function.buffer()
        for k, data in enumerate(self.inputs):
            self._buffer.set_arg(k, memoryview(data))
        for k, data in enumerate(self.outputs):
            self._buffer.set_res(k, memoryview(data))
        self.call = self._call_virtual_machine

    def _call_virtual_machine(self) -> None:
        self._evaluate()
        if self._buffer.ret():
            raise RuntimeError(f"kernel '{self.function.name()}' reported an error on CasADi's virtual machine")


_per_thread = threading.local()


def thread_kernel(key: Hashable, build: Callable[[], ca.Function], compile: bool = True) -> Kernel:
    """The calling thread's kernel for ``key``, made from ``build()`` on first use (the shared
    library itself comes from the on-disk cache, so only the first thread compiles);
    ``compile=False`` makes a virtual-machine kernel (see the module docstring)."""
    kernels = _per_thread.__dict__.setdefault("kernels", {})
    kernel = kernels.get((key, compile))
    if kernel is None:
        kernel = kernels[(key, compile)] = Kernel(build(), compile=compile)
    return kernel

"""Turn a CasADi Function into a kernel callable from Python at the cost of one ctypes call.

The C code is CasADi's own code generation of the Function (so the physics stays the one in
:mod:`problem.model`); gcc builds it into a shared library, cached by the hash of the generated
source, so a robot is compiled once per machine and concurrent workers share the library. Without
a C compiler the kernel falls back to CasADi's SX virtual machine (correct, slower) and says so
with a :class:`CompilerWarning`. A kernel built with ``compile=False`` runs on the virtual
machine on purpose: through CasADi's FunctionBuffer that costs ~1 us a call for small functions
(against ~35 us for ``Function.__call__`` with numpy arguments) and needs no compiler, so
:mod:`problem.model` evaluates single points that way.

Loading a shared library runs its code (constructors), so the cache trusts nothing by its name:

* the cache folder (``kernels/`` in the user's cdpr-bench cache, :func:`problem.cache.cache_root`) is used only
  if it is the user's own and not writable by group or others; folders it creates are 0700.
  Otherwise a private temporary folder serves this process and a :class:`CacheWarning` says why;
* every library is compiled in a private temporary folder, signed with an HMAC-SHA256 of its
  name and bytes under a per-user secret key, and renamed into place beside its signature. The
  key lives apart from the cache (``$CDPR_BENCH_KEY``, default ``~/.config/cdpr-bench/kernel.key``,
  a 0600 file of the user's, in a folder with the same rule), so whoever can write the cache
  cannot sign a library; a key that cannot be kept safely is replaced by one for this process;
* before loading, the library's bytes are read once, checked against the signature, and the very
  bytes checked are loaded (from a fresh private copy), so nothing swapped in after the check
  runs. A library that fails the check is never loaded: it is compiled again (with a warning).

:func:`compile_program` with ``python=True`` also compiles against this interpreter's Python.h
(:func:`python_flags`), so a program may hand Python objects back (methods.newton_loop's door);
that library goes through the same cache, under a name that holds the flags.

A :class:`Kernel` owns one numpy buffer per input and output; callers write the inputs in
place, call :meth:`Kernel.call` and read the outputs in place, so nothing is allocated per call.
Buffers are state, and ctypes releases the GIL during the call, so :func:`thread_kernel` keeps
one kernel per thread (threaded Dask workers must not share buffers).
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import hashlib
import hmac
import os
import re
import shutil
import signal
import stat
import subprocess
import sysconfig
import tempfile
import threading
import warnings
from pathlib import Path
from typing import Callable, Hashable

import casadi as ca
import numpy as np

from .cache import cache_root, open_regular

#: environment variable naming the file of the per-user key that signs compiled kernels
KEY_ENV = "CDPR_BENCH_KEY"
KEY_BYTES = 32
#: environment variable naming the C compiler (default: ``cc``, then ``gcc``)
COMPILER_ENV = "CC"
#: -fno-semantic-interposition lets a library's own calls into its generated functions be inlined
#: (with -fPIC alone another library could interpose them, so each call goes through the symbol
#: table and none is inlined, a large overhead for functions this small). No -march=native: this
#: scalar code has little to gain from wider instructions, a shared cache may serve other CPUs,
#: and it would let the compiler fuse multiply-adds, which rounds differently from the answers
#: the tests pin. -ffp-contract=off forbids that fusion where the baseline instruction set has
#: it (aarch64, for one), so a kernel rounds as numpy does on every machine.
COMPILE_FLAGS = ("-O3", "-shared", "-fPIC", "-fno-semantic-interposition", "-ffp-contract=off")
#: seconds a compiler may run before it counts as hung (a kernel takes a few seconds; a build
#: that fails this way falls back like a failed build, see :func:`compile_program`)
COMPILE_TIMEOUT = 300.0
#: defined when a program is compiled against this Python's C API (:func:`python_flags`)
PYTHON_MACRO = "CDPR_PYTHON"


def python_flags() -> tuple[str, ...] | None:
    """The extra flags that compile a program against this interpreter's C API (its Python.h,
    ``-DCDPR_PYTHON`` for the program's ``#ifdef``, and ``-DNDEBUG`` as for CPython's own
    extensions), or None when Python.h is not installed.
    The include folder names the Python version, so a library built for one interpreter is never
    served to another: the flags are part of the cache key."""
    include = sysconfig.get_paths().get("include")
    if not include or not (Path(include) / "Python.h").is_file():
        return None
    return (f"-I{include}", f"-D{PYTHON_MACRO}", "-DNDEBUG")  # NDEBUG: the C API's release inline code


class CompilerWarning(UserWarning):
    """No usable C compiler: the kernel runs on CasADi's (slower) SX virtual machine."""


class CacheWarning(UserWarning):
    """The kernel cache, its key or a library in it is not trustworthy: something private is used instead."""


def cache_dir() -> Path:
    """Where compiled kernels should live: ``kernels/`` in :func:`problem.cache.cache_root`
    (used only if private, see :func:`private_folder`)."""
    return cache_root() / "kernels"


def key_path() -> Path:
    """The per-user signing key: ``$CDPR_BENCH_KEY`` or ``~/.config/cdpr-bench/kernel.key``."""
    path = os.environ.get(KEY_ENV)
    return Path(path) if path else Path.home() / ".config" / "cdpr-bench" / "kernel.key"


def _not_private(info: os.stat_result, kind: str, mask: int = 0o022) -> str | None:
    """Why a file or folder with status ``info`` is not the user's alone (None if it is):
    another owner, another kind, or a permission bit of ``mask`` (default: group/other write)."""
    is_kind = stat.S_ISDIR(info.st_mode) if kind == "folder" else stat.S_ISREG(info.st_mode)
    if not is_kind:
        return f"is not a {kind}"
    if info.st_uid != os.geteuid():
        return f"is owned by uid {info.st_uid}, not by you (uid {os.geteuid()})"
    if info.st_mode & mask:
        return f"has mode {stat.S_IMODE(info.st_mode):o}: open to group or others"
    return None


def _make_folders(path: Path) -> None:
    """Create ``path`` and its missing parents, each with mode 0700 (``os.makedirs`` would give
    the parents the umask's mode)."""
    for folder in [*reversed(path.parents), path]:
        if not folder.exists():
            try:
                os.mkdir(folder, 0o700)
            except FileExistsError:  # made by a concurrent process meanwhile
                pass


#: refused folder -> the private temporary folder standing in for it in this process
_stand_ins: dict[Path, Path] = {}


def private_folder(path: Path) -> Path:
    """``path`` (created 0700 if missing) if it is the user's own and not writable by group or
    others; otherwise, with a :class:`CacheWarning`, a private temporary folder removed at exit."""
    try:
        _make_folders(path)
        problem = _not_private(os.stat(path), "folder")
    except OSError as exc:
        problem = f"cannot be used ({exc.strerror})"
    if problem is None:
        return path
    if path not in _stand_ins:
        _stand_ins[path] = Path(tempfile.mkdtemp(prefix="cdpr-bench-kernels-"))
        atexit.register(shutil.rmtree, _stand_ins[path], ignore_errors=True)
        message = f"kernel folder {path} {problem}: using the private folder {_stand_ins[path]} instead"
        warnings.warn(message, CacheWarning, stacklevel=3)
    return _stand_ins[path]


def _read_private(path: Path, limit: int, mask: int = 0o022) -> bytes:
    """At most ``limit`` bytes of ``path``, read through one descriptor that refuses symbolic
    links, if the file is the user's regular file without the permission bits ``mask``
    (OSError otherwise)."""
    fd = open_regular(path)  # never blocks: a FIFO under the name would hang a plain open
    try:
        problem = _not_private(os.fstat(fd), "file", mask)
        if problem:
            raise PermissionError(f"{path} {problem}")
        with os.fdopen(os.dup(fd), "rb") as stream:
            return stream.read(limit + 1)[:limit]
    finally:
        os.close(fd)


def _create_key(path: Path) -> None:
    """Write a fresh random key to ``path`` (mode 0600 from the start) unless one exists; linking
    a finished file into place is atomic, so concurrent first users agree on one key."""
    spare = path.with_name(f".{path.name}-{os.getpid()}-{threading.get_ident()}")
    fd = os.open(spare, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        with os.fdopen(fd, "wb") as stream:
            stream.write(os.urandom(KEY_BYTES))
        os.link(spare, path)
    except FileExistsError:
        pass
    finally:
        spare.unlink()


#: key file -> its key (read once per process)
_keys: dict[Path, bytes] = {}


def signing_key() -> bytes:
    """The user's secret key for signing kernels (:func:`key_path`, made on first use). A key
    that cannot be kept private (its folder or file open to others, or unusable) is replaced by a
    random key of this process alone, with a :class:`CacheWarning`: libraries cached before are
    then compiled again, never trusted."""
    path = key_path()
    if path not in _keys:
        try:
            if private_folder(path.parent) != path.parent:
                raise PermissionError(f"folder {path.parent} is not private")
            if not path.exists():
                _create_key(path)
            key = _read_private(path, KEY_BYTES, mask=0o077)
            if len(key) != KEY_BYTES:
                raise OSError(f"{path} does not hold a {KEY_BYTES}-byte key")
        except OSError as exc:
            message = f"kernel signing key: {exc}; signing with a key of this process only"
            warnings.warn(message, CacheWarning, stacklevel=2)
            key = os.urandom(KEY_BYTES)
        _keys[path] = key
    return _keys[path]


def signature(name: str, data: bytes, key: bytes) -> str:
    """HMAC-SHA256 of a library's file name and bytes under ``key`` (hex)."""
    return hmac.new(key, name.encode() + b"\0" + data, hashlib.sha256).hexdigest()


def find_compiler() -> str | None:
    """The C compiler to use, or None when there is none on the PATH."""
    for name in (os.environ.get(COMPILER_ENV), "cc", "gcc"):
        if name and shutil.which(name):
            return name
    return None


def c_name(*parts: str) -> str:
    """A C identifier made of ``parts`` (robot names may hold characters C forbids): every
    character but an ASCII letter, digit or underscore becomes an underscore (``\\W`` would keep
    non-ASCII letters), and runs of underscores become one, as CasADi's Function names require.
    The first part is one of our fixed prefixes, so the name never starts with a digit."""
    return re.sub(r"_+", "_", re.sub(r"[^0-9A-Za-z_]", "_", "_".join(parts)))


def generate_source(*functions: ca.Function) -> str:
    """CasADi's C code of ``functions`` (one translation unit), written in a private temporary
    folder (never the working directory, which concurrent workers share)."""
    with tempfile.TemporaryDirectory() as tmp:
        options = {"with_header": False, "casadi_real": "double", "casadi_int": "long long int"}
        generator = ca.CodeGenerator(f"{functions[0].name()}.c", options)
        for function in functions:
            generator.add(function)
        return Path(generator.generate(f"{tmp}{os.sep}")).read_text()


#: largest library the cache reads (a kernel is ~100 kB; anything much larger is not one of ours)
MAX_LIBRARY_BYTES = 64 << 20


def library_path(name: str, source: str, flags: tuple[str, ...] = COMPILE_FLAGS) -> Path:
    """Where the library compiled from ``source`` with ``flags`` is cached: named by the hash of
    the source and the flags (the name says which source it claims to be; the signature says it is)."""
    digest = hashlib.sha256((source + " ".join(flags)).encode()).hexdigest()[:16]
    return private_folder(cache_dir()) / f"{name}-{digest}.so"


def _verified_bytes(target: Path, key: bytes) -> bytes | None:
    """The bytes of the cached library ``target`` if its signature file vouches for exactly
    them; None when there is no library yet or it fails the check (then with a warning)."""
    if not target.exists():
        return None
    try:
        data = _read_private(target, MAX_LIBRARY_BYTES)
        recorded = _read_private(target.with_name(target.name + ".sig"), 64)
    except OSError as exc:
        problem = str(exc)
    else:  # compared as bytes: a damaged signature file (any byte at all) is merely not a match
        if hmac.compare_digest(recorded, signature(target.name, data, key).encode()):
            return data
        problem = "does not match its signature"
    message = f"cached kernel {target.name} is not trusted ({problem}): compiling it again"
    warnings.warn(message, CacheWarning, stacklevel=4)
    return None


def _run_compiler(command: list[str], folder: str) -> None:
    """Run ``command`` in ``folder``: CalledProcessError (with its stderr) if it fails,
    TimeoutExpired if it runs longer than :data:`COMPILE_TIMEOUT`. The compiler runs in a
    session of its own, killed as a whole on timeout (or interrupt), so that none of its children
    (cc1, as) is left running."""
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          cwd=folder, start_new_session=True) as process:
        try:
            output, errors = process.communicate(timeout=COMPILE_TIMEOUT)
        except BaseException as exc:
            with contextlib.suppress(ProcessLookupError):  # the whole group ended meanwhile
                os.killpg(process.pid, signal.SIGKILL)
            process.wait()
            if isinstance(exc, subprocess.TimeoutExpired):
                raise subprocess.TimeoutExpired(command, COMPILE_TIMEOUT) from None
            raise
    if process.returncode:
        raise subprocess.CalledProcessError(process.returncode, command, output, errors)


def _compile(source: str, compiler: str, target: Path, key: bytes, flags: tuple[str, ...]) -> bytes:
    """Compile ``source`` with ``flags`` in a private temporary folder beside ``target``, sign it
    and rename library and signature into place (atomic: concurrent builders each leave a
    consistent pair or a mismatch that the next load rebuilds); return the bytes this call compiled."""
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        src, lib, sig = Path(tmp) / "kernel.c", Path(tmp) / "kernel.so", Path(tmp) / "kernel.sig"
        src.write_text(source)
        # relative names, so that no temporary path ends up in the library (__FILE__ in assertions)
        _run_compiler([compiler, *flags, src.name, "-o", lib.name, "-lm"], tmp)
        data = lib.read_bytes()
        sig.write_text(signature(target.name, data, key))
        # private modes whatever the umask: the reader (_read_private) refuses group/other write
        os.chmod(lib, 0o700)
        os.chmod(sig, 0o600)
        os.replace(sig, target.with_name(target.name + ".sig"))
        os.replace(lib, target)
    return data


#: paths this process has dlopen-ed (the loader would hand back the old library for a reused name)
_loaded_paths: set[str] = set()
#: the in-memory files of the libraries loaded from memory, kept open for the life of the process:
#: a closed descriptor's number would be reused, and the loader hands back the library it already
#: mapped under that /proc/self/fd name
_memory_files: list[int] = []


def _load_from_memory(data: bytes) -> ctypes.CDLL | None:
    """dlopen ``data`` from an anonymous in-memory file (Linux memfd): no other process can reach
    it, so nothing can swap the bytes between their check and the load, whatever the folders
    above the cache; None where the system has no memfd, no /proc or refuses to map it."""
    if not hasattr(os, "memfd_create") or not os.path.isdir("/proc/self/fd"):
        return None
    fd = os.memfd_create("cdpr-bench-kernel", os.MFD_CLOEXEC)
    try:
        with memoryview(data) as view:
            written = 0
            while written < len(view):
                written += os.write(fd, view[written:])
        library = ctypes.CDLL(f"/proc/self/fd/{fd}")
    except OSError:
        os.close(fd)
        return None
    _memory_files.append(fd)
    return library


def _load_bytes(data: bytes, folder: Path) -> ctypes.CDLL:
    """dlopen exactly ``data``: from memory (:func:`_load_from_memory`) where possible, else from a
    fresh private file in ``folder`` removed once mapped (a folder of ours rather than /tmp, which
    may be mounted noexec)."""
    library = _load_from_memory(data)
    if library is not None:
        return library
    while True:
        fd, path = tempfile.mkstemp(suffix=".so", dir=folder)
        if path not in _loaded_paths:
            break
        os.close(fd)
    _loaded_paths.add(path)
    try:
        with os.fdopen(fd, "wb") as stream:
            stream.write(data)
        return ctypes.CDLL(path)
    finally:
        os.unlink(path)


#: one lock per library file, so that threads of one process needing the same kernel compile it once
_library_locks: dict[Path, threading.Lock] = {}
_library_locks_guard = threading.Lock()


def _library_lock(target: Path) -> threading.Lock:
    with _library_locks_guard:
        return _library_locks.setdefault(target, threading.Lock())


def load_library(source: str, name: str, compiler: str, flags: tuple[str, ...] = COMPILE_FLAGS) -> ctypes.CDLL:
    """The shared library of the C ``source`` compiled with ``flags``, cached under ``name`` and
    the hash of source and flags: the cached one if its signature verifies, else compiled now;
    loaded only after the check."""
    target = library_path(name, source, flags)
    key = signing_key()
    with _library_lock(target):
        data = _verified_bytes(target, key)
        if data is None:
            data = _compile(source, compiler, target, key, flags)
    return _load_bytes(data, target.parent)


def compile_program(name: str, source: str, purpose: str, python: bool = False) -> ctypes.CDLL | None:
    """The verified library of the C ``source`` (cached under ``name``), or None with a
    :class:`CompilerWarning` naming ``purpose``'s fallback when there is no C compiler or the
    build fails (an error, or no result within :data:`COMPILE_TIMEOUT`).

    ``python=True`` compiles the source against this interpreter's C API as well (with
    :func:`python_flags`; the source's ``#ifdef CDPR_PYTHON`` parts may then create Python
    objects) when Python.h is installed, and without it otherwise or when that build fails, so the
    caller checks for its Python entry points. Both builds go through the same signed cache."""
    compiler = find_compiler()
    if compiler is None:
        warnings.warn(f"no C compiler found: {purpose}", CompilerWarning, stacklevel=3)
        return None
    extra = python_flags() if python else None
    builds = ([COMPILE_FLAGS + extra] if extra else []) + [COMPILE_FLAGS]
    for flags in builds:
        try:
            return load_library(source, name, compiler, flags)
        except subprocess.TimeoutExpired:
            failure = f"compiling '{name}' timed out after {COMPILE_TIMEOUT:g} s"
        except (OSError, subprocess.CalledProcessError) as exc:
            detail = (getattr(exc, "stderr", "") or str(exc)).strip()[:200]
            failure = f"compiling '{name}' failed ({detail})"
    warnings.warn(f"{failure}: {purpose}", CompilerWarning, stacklevel=3)
    return None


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
        purpose = f"kernel '{function.name()}' runs on CasADi's SX virtual machine"
        library = compile_program(function.name(), generate_source(function), purpose) if compile else None
        if library is None:
            self._bind_virtual_machine()
        else:
            self._bind(library)

    def _bind(self, lib: ctypes.CDLL) -> None:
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

"""The user's cdpr-bench cache folder, one rule for everything cached: compiled kernels
(``kernels/``, signed, see :mod:`problem.compiled`), the oracle's start systems, the benchmark's
equilibrium labels and the isolated msolve environment; and the integrity rule of cached data
files: every one has its SHA-256 beside it and is ignored (recomputed) when they disagree."""

from __future__ import annotations

import hashlib
import os
import stat
import tempfile
from pathlib import Path

#: environment variable naming the cache folder
CACHE_ENV = "CDPR_BENCH_CACHE"


def cache_root() -> Path:
    """``$CDPR_BENCH_CACHE``, else ``$XDG_CACHE_HOME/cdpr-bench``, else ``~/.cache/cdpr-bench``."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cdpr-bench"


def write_verified(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` and its SHA-256 to ``path.sha256``, each atomically (a
    temporary file renamed) and readable by the owner only, in a folder of mode 0700."""
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    os.chmod(path.parent, 0o700)
    digest = hashlib.sha256(data).hexdigest().encode()
    for target, content in ((path, data), (_digest_path(path), digest)):
        handle, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")  # mode 0600
        with os.fdopen(handle, "wb") as out:
            out.write(content)
        os.replace(tmp, target)


def read_verified(path: Path) -> bytes | None:
    """The content of ``path`` if it matches the digest written beside it, else None (missing,
    truncated or altered: the caller recomputes it)."""
    try:
        data = read_regular(path)
        expected = read_regular(_digest_path(path)).decode(errors="replace").strip()
    except OSError:
        return None
    return data if hashlib.sha256(data).hexdigest() == expected else None


def open_regular(path: Path) -> int:
    """A read-only descriptor of ``path`` if it is a regular file (OSError otherwise). A FIFO
    or device under a cached file's name would block ``open`` or ``read`` for ever, and a
    symbolic link could point anywhere: the name is checked with ``lstat`` before opening, the
    open neither follows links nor waits for a writer, and the opened file is checked again
    (the name may have been replaced in between)."""
    if not stat.S_ISREG(os.lstat(path).st_mode):
        raise OSError(f"{path} is not a regular file")
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise OSError(f"{path} is not a regular file")
    return fd


def read_regular(path: Path, limit: int = -1) -> bytes:
    """The bytes of the regular file ``path`` (at most ``limit``; all when negative), opened by
    :func:`open_regular`."""
    with os.fdopen(open_regular(path), "rb") as stream:
        return stream.read(limit)


def _digest_path(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")

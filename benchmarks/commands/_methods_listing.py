"""The text ``cdpr-bench methods`` prints, kept in the cache folder so that a repeated listing
imports no method (building it imports every method module, hence numpy, CasADi and most of the
project; docs/performance.md has the times).

The cached text is printed only when a SHA-256 digest of everything it was built from, computed
anew without importing numpy or any method, equals the digest stored with it:

- the interpreter (version, executable, prefix), ``sys.path`` and the folders the packages
  ``benchmarks``, ``methods`` and ``problem`` load from;
- the installed distributions: the names of their ``*.dist-info``/``*.egg-info`` folders on
  ``sys.path`` (which carry their versions), the folders' times (a reinstall makes new ones) and
  their ``entry_points.txt`` (where installed packages announce methods);
- the file names in ``methods/`` (where discovery looks for method modules) and the bytes of every
  module file the process had loaded when the list was built, except those of the standard
  library and of installed distributions (covered above) other than this project: the project's
  own modules, wherever installed, and editable plugins;
- the method files: those given with ``--method-file`` and the ``*.toml`` files of the folders
  named by ``CDPR_BENCH_METHODS_PATH``, paths and bytes.

Anything else (no entry, unreadable, altered, another layout, not the user's own file) is a miss:
the list is built by importing the methods, as without a cache, and stored again atomically
(mode 0600 in a folder of mode 0700). A list that fails (a bad method file) is never stored,
nor one built while a file it was built from was changing (SETTLED_NS).
A process that has imported the registry already (and may have changed it: an added package
folder, a patched entry point) builds the list from it and neither reads nor stores the cache.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
import sys
import time
from collections.abc import Iterator, Sequence
from importlib.util import find_spec
from pathlib import Path
from typing import Any

from problem.cache import cache_root, read_verified, write_verified

#: layout of a cache entry; an entry of another layout is a miss
FORMAT = 1
#: the variable :mod:`methods.core.method_files` reads (named here so that the key imports no method)
METHODS_PATH_VARIABLE = "CDPR_BENCH_METHODS_PATH"
PACKAGES = ("benchmarks", "methods", "problem")
#: a list is not stored when a file it was built from changed later than this before the build
#: began (ns): the build may have read either version of it
SETTLED_NS = 1_000_000_000
ENTRY_KEYS = {"format", "context", "sources", "digest", "listing"}


def method_listing(method_files: Sequence[str | Path] = ()) -> str:
    """The lines of ``cdpr-bench methods`` (one per method, each ending in a newline), from the
    cache when nothing they are built from has changed, else built (and cached when this
    process has not imported the registry before).

    Parameters
    ----------
    method_files
        The ``--method-file`` arguments, registered before listing.

    Returns
    -------
    str
        The same text as :func:`build_listing`.

    Raises
    ------
    MethodError
        From building the list: a method file is unreadable or malformed, or its name is taken.
    """
    if "methods.core.registry" in sys.modules:  # built at no import cost, from this process's registry
        return build_listing(method_files)
    started = time.time_ns()
    context = _context(method_files)
    path = cache_root() / "listing" / f"methods-{_sha256(json.dumps(context).encode())[:24]}.json"
    text = _cached(path, context)
    if text is None:
        text = build_listing(method_files)
        _store(path, context, text, started)
    return text


def build_listing(method_files: Sequence[str | Path] = ()) -> str:
    """The lines of ``cdpr-bench methods``, built by importing every method.

    Parameters
    ----------
    method_files
        Method files to register first (``--method-file``).

    Returns
    -------
    str
        ``Method.describe()`` of every available method, in discovery order, one per line.
    """
    from methods.core.registry import available_methods, register_method_files

    register_method_files(method_files)
    return "".join(f"{cls.describe()}\n" for cls in available_methods().values())


def _context(method_files: Sequence[str | Path]) -> dict[str, Any]:
    """What the cache entry's name is derived from: cheap to compute, JSON round-trip safe."""
    return {
        "format": FORMAT,
        "python": [sys.version, sys.executable, sys.prefix],
        "path": _search_path(),
        "packages": {name: _origin(name) for name in PACKAGES},
        "method_files": [str(Path(p).expanduser().resolve()) for p in method_files],
        "methods_path": os.environ.get(METHODS_PATH_VARIABLE, ""),
    }


def _search_path() -> list[str]:
    """``sys.path``, its empty entry (the working folder) spelled out."""
    return [entry or os.getcwd() for entry in sys.path]


def _origin(package: str) -> str | None:
    """The ``__init__.py`` of a top-level package, without importing it."""
    module = sys.modules.get(package)
    if module is not None:
        return getattr(module, "__file__", None)
    spec = find_spec(package)
    return spec.origin if spec else None


def _digest(context: dict[str, Any], sources: list[str]) -> str | None:
    """The SHA-256 of ``context``, the installed distributions, the names in ``methods/`` and the
    bytes of ``sources`` and of the method files; None when one cannot be read (then the build
    runs, and reports a method file's problem)."""
    digest = hashlib.sha256(json.dumps(context, sort_keys=True).encode())
    try:
        for item in _installed(context["path"]):
            digest.update(item + b"\0")
        if context["packages"]["methods"]:
            names = sorted(os.listdir(Path(context["packages"]["methods"]).parent))
            digest.update("\0".join(names).encode() + b"\0")
        for path in [*sources, *_method_files(context)]:
            digest.update(f"{path}\0{_sha256(Path(path).read_bytes())}\0".encode())
    except OSError:
        return None
    return digest.hexdigest()


def _installed(search_path: list[str]) -> Iterator[bytes]:
    """Name (with the version), time of installation (the folder's modification time: a
    reinstalled distribution has a new folder) and entry points of every distribution installed
    in the folders of ``search_path``."""
    for entry in search_path:
        try:
            names = sorted(os.listdir(entry))
        except OSError:  # a zip file, a path hook, a missing folder
            continue
        for name in names:
            if name.endswith((".dist-info", ".egg-info")):
                folder = Path(entry, name)
                try:
                    points = (folder / "entry_points.txt").read_bytes()
                except OSError:  # a distribution without entry points
                    points = b""
                yield f"{folder}\0{folder.stat().st_mtime_ns}\0".encode() + points


def _method_files(context: dict[str, Any]) -> list[str]:
    """The ``--method-file`` files and the ``*.toml`` files of the METHODS_PATH_VARIABLE folders
    (OSError for a missing folder, as the build refuses it)."""
    found = list(context["method_files"])
    for folder in filter(None, context["methods_path"].split(os.pathsep)):
        folder = os.path.expanduser(folder)
        found += [os.path.join(folder, name) for name in sorted(os.listdir(folder)) if name.endswith(".toml")]
    return found


def _loaded_sources() -> list[str]:
    """The files of the loaded modules, but those of the standard library and of installed
    distributions other than this project (whose modules count wherever they are installed)."""
    import site
    import sysconfig

    paths = sysconfig.get_paths()
    installed = {paths[key] for key in ("stdlib", "platstdlib", "purelib", "platlib")}
    installed |= {site.getusersitepackages(), *site.getsitepackages()}
    prefixes = tuple(os.path.join(os.path.realpath(p), "") for p in installed)
    files = set()
    for name, module in list(sys.modules.items()):
        file = getattr(module, "__file__", None)
        if isinstance(file, str):
            file = os.path.realpath(file)
            if name.partition(".")[0] in PACKAGES or not file.startswith(prefixes):
                files.add(file)
    return sorted(files)


def _cached(path: Path, context: dict[str, Any]) -> str | None:
    """The listing stored at ``path`` if it is the user's own, well formed and still current."""
    try:
        for owned in (path.parent, path):
            info = os.stat(owned)
            if info.st_uid != os.getuid() or stat.S_IMODE(info.st_mode) & 0o077:
                return None
    except OSError:
        return None
    data = read_verified(path)
    try:
        entry = json.loads(data) if data is not None else None
    except ValueError:
        return None
    if not (
        isinstance(entry, dict)
        and set(entry) == ENTRY_KEYS
        and entry["format"] == FORMAT
        and entry["context"] == context
        and isinstance(entry["sources"], list)
        and all(isinstance(source, str) for source in entry["sources"])
        and isinstance(entry["listing"], str)
        and isinstance(entry["digest"], str)
    ):
        return None
    return entry["listing"] if entry["digest"] == _digest(context, entry["sources"]) else None


def _store(path: Path, context: dict[str, Any], text: str, started: int) -> None:
    """Cache ``text`` unless a source changed around the build or the cache cannot be written
    (the listing is printed either way)."""
    sources = _loaded_sources()
    try:
        if any(os.stat(f).st_mtime_ns >= started - SETTLED_NS for f in [*sources, *_method_files(context)]):
            return
        digest = _digest(context, sources)
        if digest is not None:
            entry = {"format": FORMAT, "context": context, "sources": sources, "digest": digest, "listing": text}
            write_verified(path, json.dumps(entry).encode())
    except OSError:
        return


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()

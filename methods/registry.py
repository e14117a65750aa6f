"""Method discovery: every :class:`~methods.base.Method` subclass in a module of ``methods/``,
those installed packages announce in the entry-point group ``cdpr_bench.methods``, and external
methods declared by method files (:mod:`methods.method_files`): the files given to
:func:`register_method_files` (``--method-file``) and those in the folders named by the
environment variable ``CDPR_BENCH_METHODS_PATH``. A name is one method: a method file whose
name is taken is refused."""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
from collections.abc import Iterable
from functools import lru_cache
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from . import external_method
from .base import Method, MethodError
from .local import START_PARAMS
from .method_files import METHODS_PATH_VARIABLE, files_in, read_method_file

ENTRY_POINT_GROUP = "cdpr_bench.methods"
_INFRASTRUCTURE = {"base", "registry", "local", "external_method", "external_protocol", "method_files"}
#: external methods registered by register_method_files, by name
_from_files: dict[str, type[Method]] = {}


def _classes_in(module: Any) -> list[type[Method]]:
    return [
        obj
        for _, obj in inspect.getmembers(module, inspect.isclass)
        if issubclass(obj, Method) and obj.name and obj.__module__ == module.__name__
    ]


@lru_cache(maxsize=1)
def available_methods() -> dict[str, type[Method]]:
    """Name -> Method class, in discovery order (package modules, then entry points)."""
    found: dict[str, type[Method]] = {}
    package = importlib.import_module(__package__)
    for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
        if info.name in _INFRASTRUCTURE or info.name.startswith("_"):
            continue
        for cls in _classes_in(importlib.import_module(f"{__package__}.{info.name}")):
            found.setdefault(cls.name, cls)
    for entry in entry_points(group=ENTRY_POINT_GROUP):
        cls = entry.load()
        if inspect.isclass(cls) and issubclass(cls, Method) and cls.name:
            found.setdefault(cls.name, cls)
    for path in files_in(os.environ.get(METHODS_PATH_VARIABLE, "")):
        _add_file_method(found, _file_method(path))
    for cls in _from_files.values():
        _add_file_method(found, cls)
    return found


def _file_method(path: str | Path) -> type[Method]:
    return external_method.method_class(read_method_file(path, reserved=tuple(START_PARAMS)))


def _add_file_method(found: dict[str, type[Method]], cls: type[Method]) -> None:
    """Add the class of a method file to ``found``, refusing a name another method has."""
    taken = found.setdefault(cls.name, cls)
    if taken is not cls:
        owner = getattr(taken, "method_file", None)
        by = f"method file {owner.path}" if owner is not None else f"module {taken.__module__}"
        raise MethodError(f"method file {cls.method_file.path}: name '{cls.name}' is already taken by {by}")


def register_method_files(paths: Iterable[str | Path]) -> None:
    """Register the external methods declared by method files (``--method-file``).

    They then appear in :func:`available_methods` like any method, in this process and, because
    their classes pickle as the files' content, in the benchmark's worker processes.

    Parameters
    ----------
    paths
        TOML method files (schema: :mod:`methods.method_files`).

    Raises
    ------
    MethodError
        A file is unreadable or malformed (the message names the file and the field), or its
        method's name is taken by another method.
    """
    for path in paths:
        cls = _file_method(path)
        _add_file_method(dict(available_methods()), cls)
        _from_files[cls.name] = cls
        available_methods.cache_clear()


def method_class(name: str) -> type[Method]:
    """The class registered as ``name``, or MethodError listing the known names."""
    methods = available_methods()
    if name not in methods:
        raise MethodError(f"unknown method '{name}'; known methods: {', '.join(methods)}")
    return methods[name]


def make_method(name: str, **params: Any) -> Method:
    """Instantiate the method ``name`` with validated parameters."""
    return method_class(name)(**params)


def parse_params(pairs: list[str] | None) -> dict[str, str]:
    """Parse CLI ``key=value`` strings (values are converted later by the method's Params)."""
    params: dict[str, str] = {}
    for pair in pairs or []:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise MethodError(f"parameter '{pair}' must look like key=value")
        params[key.strip()] = value.strip()
    return params

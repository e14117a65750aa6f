"""Method discovery: every :class:`~methods.core.base.Method` subclass in a module directly in ``methods/``
(its sub-packages, ``core/`` included, hold the infrastructure, not methods),
those installed packages announce in the entry-point group ``cdpr_bench.methods``, and external
methods declared by method files (:mod:`methods.core.method_files`): the files given to
:func:`register_method_files` (``--method-file``) and those in the folders named by the
environment variable ``CDPR_BENCH_METHODS_PATH``. A name is one method: a method file whose
name is taken is refused. An unknown name, or parameter, is refused naming the nearest known one.

A method list on the command line (``--methods``) may give a method variants of its parameters,
``name[key=value,...]`` (:func:`parse_method_list`): each is a run entry of its own, labelled as
the suites' ``variants`` are (:class:`benchmarks.harness.plan.MethodEntry`)."""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import re
from collections.abc import Iterable, Mapping
from functools import lru_cache
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from problem.keys import check_keys, did_you_mean, shown

from . import external_method
from .base import Method, MethodError
from .local import START_PARAMS
from .method_files import METHODS_PATH_VARIABLE, files_in, read_method_file

ENTRY_POINT_GROUP = "cdpr_bench.methods"
#: the package whose modules are the solvers, one each (its sub-packages, core/ included, hold none)
SOLVERS_PACKAGE = __package__.rpartition(".")[0]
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
    package = importlib.import_module(SOLVERS_PACKAGE)
    for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
        if info.ispkg or info.name.startswith("_"):
            continue
        for cls in _classes_in(importlib.import_module(f"{SOLVERS_PACKAGE}.{info.name}")):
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
        TOML method files (schema: :mod:`methods.core.method_files`).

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
    """The class registered as ``name``, or MethodError naming the nearest and listing the known names."""
    methods = available_methods()
    if name not in methods:
        hint = did_you_mean(name, methods)
        raise MethodError(f"unknown method {shown(name)}{hint}; known methods: {', '.join(methods)}")
    return methods[name]


def checked_params(cls: type[Method], given: Mapping[str, Any], where: str) -> dict[str, Any]:
    """Parameter values converted and checked by a method's ``params``, before anything runs.

    Parameters
    ----------
    cls
        The method.
    given
        Parameter name -> value (a command-line string or a TOML value).
    where
        How messages name the values' source (``"--methods 'newton[start=rand]'"``).

    Returns
    -------
    dict
        The given parameters only, each converted to its type (``"10"`` -> 10).

    Raises
    ------
    MethodError
        An unknown parameter (with the nearest known one) or a bad value, after ``where``.
    """
    check_keys(given, cls.params, f"{where}: method '{cls.name}'", MethodError, what="parameter")
    try:
        return {key: cls.params[key].convert(key, value) for key, value in given.items()}
    except MethodError as exc:
        raise MethodError(f"{where}: {exc}") from None


#: one item of a --methods list: a name, optionally followed by [key=value,...]
_METHOD_ITEM = re.compile(r"\s*([^\[\],\s]+)\s*(?:\[([^\[\]]*)\])?\s*")


def _split_items(text: str) -> list[str]:
    """``text`` cut at the commas outside brackets, refusing unbalanced or nested brackets."""
    items, depth, begin = [], 0, 0
    for at, char in enumerate(text):
        depth += {"[": 1, "]": -1}.get(char, 0)
        if depth not in (0, 1):
            raise MethodError(f"--methods {shown(text)}: brackets must enclose one list of key=value, unnested")
        if char == "," and depth == 0:
            items.append(text[begin:at])
            begin = at + 1
    if depth:
        raise MethodError(f"--methods {shown(text)}: a '[' is not closed")
    return [*items, text[begin:]]


def parse_method_list(text: str) -> list[tuple[type[Method], dict[str, Any] | None]]:
    """The methods of a ``--methods`` list, each with its variant's parameters, all checked.

    Parameters
    ----------
    text
        Comma-separated items ``name`` or ``name[key=value,...]``, e.g.
        ``"scipy-lsq,newton[start=random,restarts=10]"``.

    Returns
    -------
    list of (class, variant)
        In the given order; ``variant`` is None for a plain name, else the parameters converted
        by the method's ``params`` (so the label shows ``restarts=10`` however it was typed).

    Raises
    ------
    MethodError
        A list without a name, a malformed item, an unknown method or parameter (naming the
        nearest known one), a bad value, a key given twice, or an item listed twice.
    """
    chosen: list[tuple[type[Method], dict[str, Any] | None]] = []
    for item in filter(str.strip, _split_items(text)):
        match = _METHOD_ITEM.fullmatch(item)
        if match is None:
            raise MethodError(f"--methods: {shown(item.strip())} must look like name or name[key=value,...]")
        cls, body = method_class(match[1]), match[2]
        variant = None if body is None else _variant(cls, body, f"--methods {shown(item.strip())}")
        if (cls, variant) in chosen:
            raise MethodError(f"--methods lists {shown(item.strip())} twice")
        chosen.append((cls, variant))
    if not chosen:
        raise MethodError("--methods needs at least one method name")
    return chosen


def _variant(cls: type[Method], body: str, where: str) -> dict[str, Any]:
    """The checked parameters of the ``key=value,...`` between an item's brackets."""
    pairs = [pair for pair in body.split(",") if pair.strip()]
    if not pairs:
        raise MethodError(f"{where}: the brackets hold no key=value")
    keys = [pair.partition("=")[0].strip() for pair in pairs]
    repeated = sorted({key for key in keys if keys.count(key) > 1})
    if repeated:
        raise MethodError(f"{where}: parameter {shown(repeated[0])} is given twice")
    try:
        given = parse_params(pairs)
    except MethodError as exc:
        raise MethodError(f"{where}: {exc}") from None
    return checked_params(cls, given, where)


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

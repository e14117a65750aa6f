"""Method discovery: every :class:`~methods.base.Method` subclass in a module of ``methods/``,
plus those installed packages announce in the entry-point group ``cdpr_bench.methods``."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from functools import lru_cache
from importlib.metadata import entry_points
from typing import Any

from .base import Method, MethodError

ENTRY_POINT_GROUP = "cdpr_bench.methods"
_INFRASTRUCTURE = {"base", "registry", "local", "starts"}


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
    return found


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

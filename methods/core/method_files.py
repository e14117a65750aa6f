"""Method files: the TOML declaration of an external method (a program in any language).

Schema (see ``methods/external/octave_lm.toml``)::

    name = "octave-lm"                      # required: the registry key (letters, digits, - _ .)
    summary = "..."                         # required: one line for 'cdpr-bench methods'
    iteration_meaning = "solver iterations" # required: what one iteration of the program is
    command = ["octave-cli", "--no-gui", "--quiet", "octave_lm.m"]   # required: no shell
    [params]                                # optional: defaults, overridable by --param
    tol = 1e-10                             # a number, boolean or string each

A default is checked as a ``--param`` value would be (:func:`file_param`): a finite number, an
integer of at most 64 bits, and ``tol`` (the Delta below which an answer counts as solved) a
number in [0, ``MAX_TOLERANCE``], the range the bundled methods accept, so that no file loosens
the judge. A key the schema does not name is refused with the nearest known one, and a file
larger than 1 MiB is refused (:mod:`problem.input_files`).

An element of ``command`` that names an existing file or folder relative to the method file's
folder is replaced by its absolute path, the rest (``octave-cli``: found on PATH) is kept; the
program runs in the method file's folder. Every problem is a :class:`MethodError` naming the
file and the field.
"""

from __future__ import annotations

import os
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from problem.input_files import read_text
from problem.keys import check_keys, missing_key_message

from .base import MAX_TOLERANCE, MethodError, Param

#: environment variable naming folders whose method files are registered too
METHODS_PATH_VARIABLE = "CDPR_BENCH_METHODS_PATH"
REQUIRED = ("name", "summary", "iteration_meaning", "command")
FIELDS = (*REQUIRED, "params")
#: what a method name may look like (it is typed on the command line, in --methods a,b lists)
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


@dataclass(frozen=True)
class MethodFile:
    """A validated method file.

    Attributes
    ----------
    path
        The file, absolute.
    name, summary, iteration_meaning
        As in the file.
    command
        The program and its arguments, relative paths resolved against the file's folder.
    params
        (name, default) pairs of the ``[params]`` table, in file order (hashable, so that the
        method class built from a file can be cached by the file's content).
    """

    path: Path
    name: str
    summary: str
    iteration_meaning: str
    command: tuple[str, ...]
    params: tuple[tuple[str, Any], ...]

    @property
    def folder(self) -> Path:
        return self.path.parent


def _text(data: dict[str, Any], key: str, where: str) -> str:
    value = data[key]
    if not isinstance(value, str) or not value.strip():
        raise MethodError(f"{where}: field '{key}' must be a non-empty string, got {value!r}")
    return value.strip()


def _command(data: dict[str, Any], folder: Path, where: str) -> tuple[str, ...]:
    value = data["command"]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
        raise MethodError(f"{where}: field 'command' must be a non-empty list of non-empty strings, got {value!r}")
    return tuple(_resolved(v, folder) for v in value)


def _resolved(argument: str, folder: Path) -> str:
    """``argument`` as an absolute path when it names something in ``folder``, else unchanged."""
    local = not Path(argument).is_absolute() and (folder / argument).exists()
    return str((folder / argument).resolve()) if local else argument


def file_param(key: str, default: Any) -> Param:
    """The :class:`~methods.core.base.Param` of one ``[params]`` default, the default checked by it.

    Parameters
    ----------
    key
        The parameter's name; ``tol`` is :attr:`Method.tol`, the Delta below which the judge
        counts an answer solved.
    default
        The file's value.

    Returns
    -------
    Param
        ``tol``: a float in [0, MAX_TOLERANCE], as the bundled methods' tolerances; any other: of
        its default's type, passed to the program.

    Raises
    ------
    MethodError
        The default is not what a ``--param`` value for it may be (``tol = 1e10``, ``inf``,
        ``true`` or ``"abc"``; a number that is not finite).
    """
    if key == "tol":
        spec = Param(MAX_TOLERANCE, "passed to the program; an answer is solved below it", low=0.0, high=MAX_TOLERANCE)
    else:
        spec = Param(default, "passed to the program")
    return Param(spec.convert(key, default), spec.help, spec.choices, spec.low, spec.high)


def _params(data: dict[str, Any], where: str, reserved: tuple[str, ...]) -> tuple[tuple[str, Any], ...]:
    table = data.get("params", {})
    if not isinstance(table, dict):
        raise MethodError(f"{where}: field 'params' must be a table of defaults, got {table!r}")
    for key, value in table.items():
        if key in reserved:
            raise MethodError(f"{where}: field 'params.{key}' is reserved (every external method has it)")
        if not isinstance(value, (bool, int, float, str)):
            raise MethodError(f"{where}: field 'params.{key}' must be a number, boolean or string, got {value!r}")
    try:
        return tuple((key, file_param(key, value).default) for key, value in table.items())
    except MethodError as exc:
        raise MethodError(f"{where}: [params] {exc}") from None


def read_method_file(path: str | Path, reserved: tuple[str, ...] = ()) -> MethodFile:
    """Read and validate a method file.

    Parameters
    ----------
    path
        The TOML file.
    reserved
        Parameter names the file's ``[params]`` may not use (those every external method has).

    Returns
    -------
    MethodFile
        The declaration, ``command`` resolved (see the module docs).

    Raises
    ------
    MethodError
        Naming the file and the field: unreadable, larger than 1 MiB, not TOML, a missing field
        (with the unknown keys beside it), an unknown key (with the nearest known one), an
        ill-typed field or a default no ``--param`` could give.
    """
    path = Path(path).expanduser().resolve()
    where = f"method file {path}"
    try:
        data = tomllib.loads(read_text(path, where, MethodError))
    except (tomllib.TOMLDecodeError, RecursionError) as exc:
        raise MethodError(f"{where}: not valid TOML ({exc})") from None
    for key in REQUIRED:
        if key not in data:
            raise MethodError(missing_key_message(key, data, FIELDS, where))
    check_keys(data, FIELDS, where, MethodError)
    name = _text(data, "name", where)
    if not NAME_PATTERN.fullmatch(name):
        raise MethodError(f"{where}: field 'name' may hold only letters, digits, '-', '_' and '.', got {name!r}")
    return MethodFile(
        path=path,
        name=name,
        summary=_text(data, "summary", where),
        iteration_meaning=_text(data, "iteration_meaning", where),
        command=_command(data, path.parent, where),
        params=_params(data, where, reserved),
    )


def files_in(folders: str) -> list[Path]:
    """The ``*.toml`` files of the folders listed in ``folders`` (separated by ``os.pathsep``,
    like PATH; the value of METHODS_PATH_VARIABLE), sorted within each folder.

    Raises
    ------
    MethodError
        When a listed folder does not exist.
    """
    found: list[Path] = []
    for entry in filter(None, folders.split(os.pathsep)):
        folder = Path(entry).expanduser()
        if not folder.is_dir():
            raise MethodError(f"{METHODS_PATH_VARIABLE}: '{entry}' is not a folder")
        found += sorted(folder.glob("*.toml"))
    return found

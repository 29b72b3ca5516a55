"""One typed loader for every config dataclass: mapping (YAML, JSON) -> frozen dataclass.

Each value is checked against the field's annotation (bool, int, float, str, ``None`` unions,
``Literal``, ``tuple[X, ...]``, fixed tuples, paths and nested dataclasses); an unknown key or a
wrong type raises :class:`ConfigError` naming the key path (e.g. ``glove.bogus``) and what is valid.
Range checks stay in each dataclass's ``__post_init__``; their errors are given the path too. A dataclass whose
layout changed reads its older mappings through its static ``migrate_fields(values) -> values``.
"""

from __future__ import annotations

import dataclasses
import functools
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar, Union

from exoglove.errors import UserError

T = TypeVar("T")


class ConfigError(UserError):
    """A config value that does not fit its field."""


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _describe(annotation: Any) -> str:
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is Literal:
        return " | ".join(repr(a) for a in args)
    if origin in (Union, types.UnionType):
        return " | ".join(_describe(a) for a in args)
    if origin is tuple:
        return f"a list of {_describe(args[0])}" if len(args) == 2 and args[1] is Ellipsis else \
            f"a list [{', '.join(_describe(a) for a in args)}]"
    if annotation is type(None):
        return "null"
    if dataclasses.is_dataclass(annotation):
        return f"a mapping of {annotation.__name__} fields"
    return getattr(annotation, "__name__", str(annotation))


def _convert(annotation: Any, value: Any, where: str, base: Any = None) -> Any:
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin in (Union, types.UnionType):
        for option in sorted(args, key=lambda a: a is not type(None)):  # None first: null is unambiguous
            try:
                return _convert(option, value, where, base)
            except ConfigError:
                continue
        raise _wrong(where, annotation, value)
    if origin is Literal:
        if value in args:
            return value
        raise _wrong(where, annotation, value)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise _wrong(where, annotation, value)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], item, f"{where}[{i}]") for i, item in enumerate(value))
        if len(value) != len(args):
            raise _wrong(where, annotation, value)
        return tuple(_convert(a, item, f"{where}[{i}]") for i, (a, item) in enumerate(zip(args, value)))
    if dataclasses.is_dataclass(annotation):
        if isinstance(value, annotation):
            return value
        return _from_dict(annotation, value, where, base if isinstance(base, annotation) else None)
    return _scalar(annotation, value, where)


def _scalar(annotation: Any, value: Any, where: str) -> Any:
    if annotation is type(None):
        if value is None:
            return None
    elif annotation is bool:
        if isinstance(value, bool):
            return value
    elif annotation is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif annotation is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif annotation is str:
        if isinstance(value, str):
            return value
    elif annotation is Path:
        if isinstance(value, (str, Path)):
            return Path(value)
    elif annotation is Any:
        return value
    else:
        raise TypeError(f"{where}: the config loader does not handle annotation {annotation!r}")
    raise _wrong(where, annotation, value)


def _wrong(where: str, annotation: Any, value: Any) -> ConfigError:
    return ConfigError(f"{where}: {value!r} is not valid; expected {_describe(annotation)}")


def from_dict(cls: type[T], values: Any, where: str = "", base: T | None = None, source: str = "") -> T:
    """An instance of the dataclass ``cls`` from ``values``; missing keys take ``base``'s values
    (nested dataclasses too), else the defaults.

    Args:
        cls: A dataclass type.
        values: A mapping of its field names to values (nested dataclasses as mappings).
        where: The key path of ``values`` in the file (``""``: the top level), used in error messages.
        base: The instance the values are laid over (default: the class defaults).
        source: The file the values come from; errors start with it.
    """
    try:
        return _from_dict(cls, values, where, base)
    except ConfigError as error:
        raise ConfigError(f"{source}: {error}" if source else str(error)) from None


def _key(where: str, name: str) -> str:
    return f"{where}.{name}" if where else name


def _from_dict(cls: type[T], values: Any, where: str, base: T | None) -> T:
    label = where or f"the {cls.__name__} mapping"
    if not isinstance(values, Mapping):
        raise ConfigError(f"{label}: expected a mapping of {cls.__name__} fields, got {values!r}")
    if hasattr(cls, "migrate_fields"):  # a layout the class once had, read into today's
        values = cls.migrate_fields(values)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ConfigError(f"{_key(where, unknown[0])}: unknown key; valid keys here: {', '.join(fields)}")
    hints = _hints(cls)
    converted = {name: _convert(hints[name], value, _key(where, name), getattr(base, name, None))
                 for name, value in values.items()}
    try:
        return dataclasses.replace(base, **converted) if base is not None else cls(**converted)
    except UserError as error:
        raise ConfigError(f"{label}: {error}") from None
    except TypeError as error:  # a required field without a value
        raise ConfigError(f"{label}: {error}") from None


def to_dict(config: Any) -> dict:
    """The plain mapping of a config dataclass (what :func:`from_dict` reads back)."""
    return dataclasses.asdict(config)

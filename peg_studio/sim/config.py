"""Strict construction of frozen env config dataclasses from TOML-like mappings."""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, TypeVar

from peg_studio.errors import ConfigError

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

__all__ = ["config_from_mapping"]

ConfigT = TypeVar("ConfigT", bound="DataclassInstance")


def config_from_mapping(cls: type[ConfigT], values: Mapping[str, Any], where: str = "") -> ConfigT:
    """Build `cls(**values)` checking every key and value type.

    An unknown key is a ConfigError listing the valid ones; a value of the
    wrong type names the field and the expected type. Ints are accepted for
    float fields and lists for tuple fields (TOML has no tuples). `where`
    prefixes messages (e.g. "grid-8x8.toml: env_config").
    """
    prefix = f"{where}: " if where else ""
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise ConfigError(f"{prefix}unknown key {unknown[0]!r}; valid keys: {', '.join(names)}")
    converted = {
        key: _convert(value, hints[key], f"{prefix}{key}") for key, value in values.items()
    }
    config = cls(**converted)
    check = getattr(config, "validate", None)
    if check is not None:
        check(prefix)
    return config


def _convert(value: Any, hint: Any, where: str) -> Any:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(hint)
        if value is None and type(None) in options:
            return None
        for option in options:
            if option is type(None):
                continue
            try:
                return _convert(value, option, where)
            except ConfigError:
                continue
        raise ConfigError(f"{where}: {value!r} is not a valid {_describe(hint)}")
    if origin is tuple:
        if isinstance(value, str) or not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        (item_hint, *_) = typing.get_args(hint)
        return tuple(_convert(item, item_hint, where) for item in value)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    raise ConfigError(f"{where}: unsupported config type {hint!r}")


def _describe(hint: Any) -> str:
    return " or ".join(getattr(option, "__name__", str(option)) for option in typing.get_args(hint))

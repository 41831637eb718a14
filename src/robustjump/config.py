"""TOML input/output and sectioned configurations, as pure data.

A configuration is a frozen dataclass whose fields are *sections*, one frozen dataclass
per TOML table (``[robot]``, ``[jump]``, ...).  Each section checks its own fields in
``__post_init__`` with the validators of :mod:`robustjump.core.checks` and names every
bad field ``section.key``.  :class:`SectionedConfig` supplies what every such
configuration needs: reading and writing TOML, refusing unknown sections and keys,
``from_dict``/``to_dict``/``to_toml`` and ``replace``.  It knows nothing of any robot.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from collections.abc import Mapping
from dataclasses import fields
from pathlib import Path
from typing import Any, ClassVar, Self, cast

from robustjump.core.io import read_text_file
from robustjump.errors import ConfigError, shorten

__all__ = [
    "SectionedConfig",
    "read_toml",
    "read_text_file",
    "check_shape",
    "parse_toml",
    "dump_toml",
    "toml_value",
    "to_plain",
    "section_from_dict",
    "section_to_dict",
    "set_field",
    "MAX_CONFIG_BYTES",
    "MAX_NESTING",
    "MAX_STRING",
]

#: Largest configuration file read, bytes.
MAX_CONFIG_BYTES = 1 << 20
#: Deepest nesting of tables and arrays in a configuration.
MAX_NESTING = 16
#: Longest string (value or key) in a configuration, characters.
MAX_STRING = 1024


# --------------------------------------------------------------------------- TOML text
def check_shape(data: Any, source: str) -> None:
    """Refuse nesting deeper than :data:`MAX_NESTING` and strings over :data:`MAX_STRING`."""
    todo: list[tuple[Any, str, int]] = [(data, "", 0)]
    while todo:
        value, where, depth = todo.pop()
        if depth > MAX_NESTING:
            raise ConfigError(f"config {source!r}: {shorten(where) or 'the document'} is "
                              f"nested more than {MAX_NESTING} levels deep")
        if isinstance(value, str):
            if len(value) > MAX_STRING:
                raise ConfigError(f"config {source!r}: {shorten(where)} is a string of "
                                  f"{len(value)} characters (at most {MAX_STRING})")
        elif isinstance(value, Mapping):
            for key, item in value.items():
                if len(str(key)) > MAX_STRING:
                    raise ConfigError(f"config {source!r}: a key of {len(str(key))} "
                                      f"characters (at most {MAX_STRING}) in "
                                      f"{shorten(where) or 'the document'}")
                todo.append((item, f"{where}.{key}" if where else str(key), depth + 1))
        elif isinstance(value, list):
            for i, item in enumerate(value):
                todo.append((item, f"{where}[{i}]", depth + 1))


def parse_toml(text: str, source: str = "<string>") -> dict[str, Any]:
    """Parse TOML text, with nesting and string lengths capped.

    Parameters
    ----------
    text : str
        The TOML document.
    source : str
        What to call it in the error message (a file name).

    Raises
    ------
    ConfigError
        If the text is not a string of valid TOML, is longer than
        :data:`MAX_CONFIG_BYTES`, nests deeper than :data:`MAX_NESTING` or holds a string
        longer than :data:`MAX_STRING`.
    """
    source = shorten(str(source))
    if not isinstance(text, str):
        raise ConfigError(f"config {source!r} must be TOML text, got {type(text).__name__}")
    if len(text) > MAX_CONFIG_BYTES:
        raise ConfigError(f"config {source!r} holds {len(text)} characters (at most "
                          f"{MAX_CONFIG_BYTES})")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(
            f"config file {source!r} is not valid TOML: {shorten(str(err), 200)}"
        ) from err
    except RecursionError:
        raise ConfigError(f"config {source!r} is nested too deeply (at most "
                          f"{MAX_NESTING} levels)") from None
    check_shape(data, source)
    return data


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read and parse a TOML file (a bounded UTF-8 regular file).

    Raises
    ------
    ConfigError
        If the file cannot be read, is not a regular UTF-8 file of at most
        :data:`MAX_CONFIG_BYTES` bytes, or is not valid TOML; the message names the file.
    """
    text = read_text_file(path, "config file", MAX_CONFIG_BYTES)
    return parse_toml(text, os.fspath(path))


def to_plain(value: Any) -> Any:
    """``value`` with every tuple turned into a list, recursively (JSON/TOML ready)."""
    if isinstance(value, tuple | list):
        return [to_plain(v) for v in value]
    return value


def toml_value(value: Any) -> str:
    """One value (string, bool, number or nested list) as TOML text."""
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def dump_toml(data: Mapping[str, Mapping[str, Any]]) -> str:
    """Tables of plain values as TOML text (one ``[name]`` table per entry)."""
    if not isinstance(data, Mapping) or not all(isinstance(v, Mapping) for v in data.values()):
        raise ConfigError(f"data must be a mapping of tables, got {type(data).__name__}")
    lines: list[str] = []
    for name, values in data.items():
        lines.append(f"[{name}]")
        for key, val in values.items():
            lines.append(f"{key} = {toml_value(val)}")
        lines.append("")
    return "\n".join(lines)


# --------------------------------------------------------------------------- sections
def _dataclass(value: Any, name: str) -> None:
    if not dataclasses.is_dataclass(value):
        raise ConfigError(f"{name} must be a dataclass, got {type(value).__name__}")


def set_field(obj: Any, name: str, value: Any) -> None:
    """Set a field of a frozen dataclass (for ``__post_init__`` normalisation)."""
    _dataclass(obj, "obj")
    if not isinstance(name, str) or name not in {f.name for f in fields(obj)}:
        raise ConfigError(f"name must be a field of {type(obj).__name__}, got "
                          f"{shorten(repr(name))}")
    object.__setattr__(obj, name, value)


def section_from_dict(name: str, cls: type, raw: Any) -> Any:
    """Build section ``[name]`` of class ``cls`` from a mapping of its keys.

    Keys missing from ``raw`` take the class's defaults.

    Raises
    ------
    ConfigError
        If ``raw`` is not a table, holds a key ``cls`` does not have (the message names it
        ``name.key``), or a value is invalid.
    """
    if not isinstance(cls, type):
        raise ConfigError(f"cls must be a dataclass type, got {type(cls).__name__}")
    _dataclass(cls, "cls")
    if not isinstance(raw, Mapping):
        raise ConfigError(f"[{name}] must be a table, got {type(raw).__name__}")
    known = {f.name for f in fields(cls)}
    bad = sorted(set(raw) - known)
    if bad:
        raise ConfigError(
            f"unknown key {name}.{shorten(str(bad[0]))}; expected one of {sorted(known)}"
        )
    try:
        return cls(**raw)
    except ConfigError:
        raise
    except (TypeError, ValueError, ArithmeticError) as err:
        raise ConfigError(f"[{name}]: {shorten(str(err), 200)}") from err


def section_to_dict(section: Any) -> dict[str, Any]:
    """A section's fields as a plain dict (tuples become lists)."""
    _dataclass(section, "section")
    return {f.name: to_plain(getattr(section, f.name)) for f in fields(section)}


class SectionedConfig:
    """Mixin for a frozen dataclass whose fields are sections, listed in ``SECTIONS``.

    Subclasses are ``@dataclass(frozen=True)`` with one field per entry of ``SECTIONS``
    (section name -> section class), in the same order.
    """

    SECTIONS: ClassVar[dict[str, type]] = {}
    #: Value of the optional top-level key ``system`` this configuration accepts (``None``:
    #: no such key).
    SYSTEM: ClassVar[str | None] = None

    def check_sections(self) -> None:
        """Raise :class:`~robustjump.errors.ConfigError` unless every section has its class."""
        for name, cls in self.SECTIONS.items():
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(f"{name} must be a {cls.__name__}")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self:
        """Build from nested mappings (the TOML structure); missing keys take defaults.

        Raises
        ------
        ConfigError
            On an unknown section or key (named ``[section]`` or ``section.key``) or any
            invalid value.
        """
        if not isinstance(data, Mapping):
            raise ConfigError(f"scenario must be a table, got {type(data).__name__}")
        if "system" in data and cls.SYSTEM is not None:
            if data["system"] != cls.SYSTEM:
                raise ConfigError(
                    f"system must be {cls.SYSTEM!r} for this scenario, got {data['system']!r}"
                )
            data = {k: v for k, v in data.items() if k != "system"}
        unknown = sorted(set(data) - set(cls.SECTIONS))
        if unknown:
            raise ConfigError(
                f"unknown section [{shorten(str(unknown[0]))}]; expected one of "
                f"{sorted(cls.SECTIONS)}"
            )
        sections = {
            name: section_from_dict(name, sec_cls, data.get(name, {}))
            for name, sec_cls in cls.SECTIONS.items()
        }
        return cls(**sections)

    @classmethod
    def from_toml(cls, path: str | Path) -> Self:
        """Read a TOML file; missing keys take their defaults.

        Raises
        ------
        ConfigError
            If the file cannot be read or parsed, or any value is invalid.
        """
        return cls.from_dict(read_toml(path))

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Plain nested dict (JSON and TOML serialisable) of every parameter."""
        return {name: section_to_dict(getattr(self, name)) for name in self.SECTIONS}

    def to_toml(self) -> str:
        """TOML text that :meth:`from_toml` reads back identically."""
        return dump_toml(self.to_dict())

    def replace(self, **changes: Mapping[str, Any]) -> Self:
        """A copy with ``section={key: value, ...}`` changes merged into the named sections.

        Raises
        ------
        ConfigError
            On an unknown section or key, or an invalid value.
        """
        data = self.to_dict()
        for name, upd in changes.items():
            if name not in self.SECTIONS:
                raise ConfigError(f"unknown section [{shorten(name)}]")
            if not isinstance(upd, Mapping):
                raise ConfigError(f"[{name}] changes must be a mapping of keys, got "
                                  f"{type(upd).__name__}")
            data[name].update(upd)
        return type(self).from_dict(data)

    def with_sections(self, **sections: Any) -> Self:
        """A copy with whole section objects replaced."""
        out: Self = dataclasses.replace(cast(Any, self), **sections)
        return out

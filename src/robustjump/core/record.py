"""Saving and loading results: one convention for every result type.

Every result of the package (and its settings objects) is a plain value with
``to_dict()`` (JSON-ready: numbers, strings, lists, dicts) and the exact inverse
``from_dict(data)``.  The :class:`Record` mixin adds, from those two methods alone,

* ``save(path)``: writes the record to ``path``; the suffix picks the format, JSON
  (``.json``, any other suffix is refused unless the class names it, see below);
* ``load(path)`` (classmethod): reads a file written by ``save`` back into the same value,
  so ``X.load(p).to_dict() == x.to_dict()`` after ``x.save(p)``.

Files
-----
JSON
    ``{"format": "robustjump.<kind>", ...to_dict()}``, indented by two spaces, one trailing
    newline.  ``<kind>`` is the class name in snake case (``PlanResult`` ->
    ``robustjump.plan_result``) unless the class sets ``RECORD_FORMAT``.  Floats
    are written with :func:`json.dumps`, i.e. by their shortest ``repr``, so they read back
    bit for bit; a non-finite float is written ``NaN``/``Infinity``/``-Infinity``, which
    :func:`json.loads` reads back (strict JSON readers do not).  ``load`` also reads files
    without the tag (written before it existed) and the older tags a class lists in
    ``RECORD_LEGACY_FORMATS``.
Other suffixes
    A class that stores arrays more compactly lists the suffix in
    ``RECORD_SUFFIXES`` and defines ``to_<ext>(path)`` and classmethod
    ``from_<ext>(path)`` (``.npz`` for a preimage grid, ``.csv`` for a plan).

Every file is written atomically: the content is produced first (a failing ``to_dict``
writes nothing), then written to a temporary file in the target's folder, which
:func:`os.replace` moves over the target; a failed write leaves no half file and an
existing file untouched.  ``load`` raises :class:`~robustjump.errors.ConfigError` naming the
file when it cannot be read, is not valid JSON, carries another record's tag or does not
describe a valid record.
"""

from __future__ import annotations

import functools
import json
import os
import re
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar, cast

from robustjump.core import checks
from robustjump.core.io import read_json_file, to_jsonable
from robustjump.errors import ConfigError, RobustJumpError, data_error

__all__ = ["Record", "atomic_write", "record_format"]

R = TypeVar("R", bound="Record")


def _path(path: Any) -> Path:
    """``path`` as a Path; anything but a str or an os.PathLike is a ConfigError."""
    if isinstance(path, bytes):
        path = os.fsdecode(path)
    if not isinstance(path, (str, os.PathLike)):
        raise ConfigError(f"path must be a str or an os.PathLike, got {type(path).__name__}")
    return Path(path)


def record_format(cls: type) -> str:
    """The ``format`` tag of ``cls``'s JSON files (``"robustjump.<snake_case_name>"``)."""
    if not isinstance(cls, type):
        raise ConfigError(f"cls must be a class, got {type(cls).__name__}")
    explicit = cls.__dict__.get("RECORD_FORMAT")
    if explicit:
        return str(explicit)
    return "robustjump." + re.sub(r"(?<!^)(?=[A-Z])", "_", cls.__name__).lower()


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then move it onto ``path``.

    Parameters
    ----------
    path : str or Path
        The target; its folder must exist.
    write : callable
        Writes the whole file to the path it is given.

    Returns
    -------
    Path
        ``path``.  If ``write`` raises, the temporary file is removed and ``path`` is left
        as it was.
    """
    checks.path(path, "path")
    checks.callback(write, "write", optional=False)
    target = Path(path)
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".partial",
                                dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


def _guarded_from_dict(func: Callable[..., Any]) -> Callable[..., Any]:
    """``func`` (a ``from_dict``) with foreign exceptions on bad data as ConfigError."""

    @functools.wraps(func)
    def from_dict(cls: type, data: Any, *args: Any, **kwargs: Any) -> Any:
        if not isinstance(data, Mapping):
            raise ConfigError(f"{cls.__name__}.from_dict: expected a mapping, got "
                              f"{type(data).__name__}")
        try:
            return func(cls, data, *args, **kwargs)
        except RobustJumpError:
            raise
        except (KeyError, TypeError, ValueError, IndexError, AttributeError,
                ArithmeticError) as err:
            raise data_error(f"{cls.__name__}.from_dict: not a valid record", err) from err

    from_dict.__dict__["_guarded"] = True
    return from_dict


class Record:
    """Mixin: ``save(path)`` / ``load(path)`` from ``to_dict()`` / ``from_dict()``.

    See the module docstring for the files.  A class customises them with class attributes:

    Attributes
    ----------
    RECORD_FORMAT : str
        The JSON ``format`` tag (default ``"robustjump.<snake_case_name>"``).
    RECORD_LEGACY_FORMATS : tuple of str
        Older tags ``load`` accepts; such data is passed to ``from_dict`` with its tag.
    RECORD_SUFFIXES : tuple of str
        File suffixes ``save``/``load`` accept besides ``.json`` (each needs the methods
        ``to_<ext>(path)`` and classmethod ``from_<ext>(path)``).
    RECORD_TAGGED : bool
        False: the JSON carries no ``format`` tag (for files whose layout predates it).
    RECORD_SORT_KEYS : bool
        Sort the JSON keys.
    RECORD_STRICT_JSON : bool
        Write non-finite floats as ``null`` (strict JSON) instead of ``NaN``/``Infinity``.
    """

    RECORD_FORMAT: ClassVar[str] = ""
    RECORD_LEGACY_FORMATS: ClassVar[tuple[str, ...]] = ()
    RECORD_SUFFIXES: ClassVar[tuple[str, ...]] = ()
    RECORD_TAGGED: ClassVar[bool] = True
    RECORD_SORT_KEYS: ClassVar[bool] = False
    RECORD_STRICT_JSON: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Make a subclass's ``from_dict`` raise only the package's errors on bad data."""
        super().__init_subclass__(**kwargs)
        raw = cls.__dict__.get("from_dict")
        if isinstance(raw, classmethod) and not getattr(raw.__func__, "_guarded", False):
            guarded: Any = classmethod(_guarded_from_dict(raw.__func__))
            type.__setattr__(cls, "from_dict", guarded)

    if TYPE_CHECKING:  # every record defines both; declared here for the type checker only

        def to_dict(self) -> dict[str, Any]: ...

        @classmethod
        def from_dict(cls, data: dict[str, Any]) -> Any: ...

    # ------------------------------------------------------------------ JSON text
    def record_dict(self) -> dict[str, Any]:
        """``to_dict()`` with the ``format`` tag first (what the JSON file holds)."""
        data = to_jsonable(self.to_dict(), strict=self.RECORD_STRICT_JSON)
        if not isinstance(data, dict):
            raise TypeError(f"{type(self).__name__}.to_dict() must return a dict")
        if not self.RECORD_TAGGED:
            return data
        fmt = record_format(type(self))
        if data.get("format", fmt) != fmt:
            raise ValueError(f"{type(self).__name__}.to_dict() carries the format "
                             f"{data['format']!r}, not {fmt!r}")
        return {"format": fmt, **data}

    def to_json_text(self) -> str:
        """The JSON file's text (deterministic bytes)."""
        return json.dumps(self.record_dict(), indent=2, sort_keys=self.RECORD_SORT_KEYS,
                          allow_nan=not self.RECORD_STRICT_JSON) + "\n"

    @classmethod
    def from_record_dict(cls: type[R], data: Any, where: str = "") -> R:
        """Inverse of :meth:`record_dict`: check the tag, then ``from_dict``.

        Raises
        ------
        ConfigError
            If ``data`` is not an object, carries another tag or is not a valid record;
            the message starts with ``where`` (e.g. the file name).
        """
        where = where or f"{cls.__name__} record"
        fmt = record_format(cls)
        if not isinstance(data, dict):
            raise ConfigError(f"{where}: expected a JSON object ({fmt}), "
                              f"got {type(data).__name__}")
        tag = data.get("format")
        if tag is not None and tag != fmt and tag not in cls.RECORD_LEGACY_FORMATS:
            raise ConfigError(f"{where}: format {tag!r} is not {fmt!r}")
        if tag == fmt:
            data = {k: v for k, v in data.items() if k != "format"}
        try:
            return cast(R, cls.from_dict(data))
        except (KeyError, TypeError, ValueError, IndexError, RobustJumpError) as err:
            raise data_error(f"{where}: not a valid {fmt} record", err, limit=None) from err

    # ------------------------------------------------------------------ files
    @classmethod
    def _suffix(cls, path: Path) -> str:
        suffix = path.suffix.lower()
        if suffix != ".json" and suffix not in cls.RECORD_SUFFIXES:
            allowed = " or ".join((".json", *cls.RECORD_SUFFIXES))
            raise ConfigError(f"{cls.__name__} file {str(path)!r}: the suffix must be {allowed}")
        return suffix

    def save(self, path: str | Path) -> Path:
        """Write the record to ``path`` (format by suffix), atomically; returns the path."""
        p = _path(path)
        suffix = self._suffix(p)
        if suffix == ".json":
            text = self.to_json_text()
            return atomic_write(p, lambda tmp: tmp.write_text(text, "utf-8"))
        return atomic_write(p, getattr(self, f"to_{suffix[1:]}"))

    @classmethod
    def load(cls: type[R], path: str | Path) -> R:
        """Read a file written by :meth:`save` (format by suffix).

        Raises
        ------
        ConfigError
            The file cannot be read, is not valid JSON, carries another record's ``format``
            tag or does not describe a valid record; the message names the file.
        """
        p = _path(path)
        suffix = cls._suffix(p)
        if suffix != ".json":
            return cast(R, getattr(cls, f"from_{suffix[1:]}")(p))
        where = f"{record_format(cls).partition('.')[2].replace('_', ' ')} file {str(p)!r}"
        data = read_json_file(p, where)
        return cls.from_record_dict(data, where)

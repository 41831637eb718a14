"""Output helpers: write a command's files so that a failure loses nothing already there."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["staged_output", "to_jsonable", "write_json"]


@contextmanager
def staged_output(out_dir: str | Path) -> Iterator[Path]:
    """Stage a command's output files in a temporary folder beside ``out_dir``.

    Yields the staging folder.  When the block finishes without error, every file and
    folder written there is moved into ``out_dir`` (created if needed), replacing files
    of the same name one by one with :func:`os.replace`; other files in ``out_dir`` are
    kept.  When the block raises, the staging folder is removed and ``out_dir`` is left
    exactly as it was.
    """
    out = Path(out_dir)
    parent = out.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=parent))
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    try:
        out.mkdir(parents=True, exist_ok=True)
        for item in sorted(stage.iterdir()):
            target = out / item.name
            if item.is_dir():
                if target.exists():
                    shutil.rmtree(target)
                os.replace(item, target)
            else:
                os.replace(item, target)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def to_jsonable(obj: Any, strict: bool = True) -> Any:
    """Convert numpy arrays/scalars, tuples and objects with ``to_dict`` to JSON types.

    Parameters
    ----------
    obj : object
    strict : bool
        Replace non-finite floats by ``None`` (strict JSON); ``False`` keeps them, for
        :func:`json.dumps` to write as ``NaN``/``Infinity``.
    """
    if hasattr(obj, "to_dict") and callable(obj.to_dict):
        return to_jsonable(obj.to_dict(), strict)
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v, strict) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v, strict) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist(), strict)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        if strict and (v != v or v in (float("inf"), float("-inf"))):
            return None
        return v
    return obj


def write_json(path: str | Path, obj: Any) -> None:
    """Write ``obj`` as indented, key-sorted JSON (deterministic bytes)."""
    Path(path).write_text(json.dumps(to_jsonable(obj), indent=2, sort_keys=True) + "\n", "utf-8")

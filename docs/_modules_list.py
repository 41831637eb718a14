"""Write the API reference pages (``docs/api/``) from the package tree.

Every public module of :mod:`robustjump` (no path component starting with ``_``; the
command-line layer ``robustjump.cli`` and ``robustjump.commands`` is documented in the user
guide instead) gets one page with ``automodule``; ``api/index.rst`` lists them by
subpackage, and the top-level page maps each name that ``robustjump`` exports to its
defining module.  Run by ``conf.py`` at every build, so a module that is added, renamed or
removed shows up without editing the docs; ``python docs/_modules_list.py`` prints the list.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import sys
from pathlib import Path

PACKAGE = "robustjump"
SKIP = ("robustjump.cli", "robustjump.commands", "robustjump.__main__")
GROUPS = (
    ("robustjump.core", "Core (robot-agnostic)"),
    ("robustjump.climbing", "The climbing robot"),
    ("robustjump.routes", "Routes across a field of pegs"),
    ("robustjump.plots", "Figures"),
    ("", "Pipeline, report, configuration and errors"),
)


def public_modules() -> list[str]:
    """Dotted names of the documented modules, sorted."""
    pkg = importlib.import_module(PACKAGE)
    names = [PACKAGE]
    for info in pkgutil.walk_packages(pkg.__path__, PACKAGE + "."):
        parts = info.name.split(".")
        if any(p.startswith("_") for p in parts):
            continue
        if any(info.name == s or info.name.startswith(s + ".") for s in SKIP):
            continue
        names.append(info.name)
    return sorted(names)


def _group(name: str) -> str:
    for prefix, _title in GROUPS:
        if prefix and (name == prefix or name.startswith(prefix + ".")):
            return prefix
    return ""


def _first_line(obj: object) -> str:
    """The summary line of ``obj``'s docstring, cross-reference roles made literals.

    The summary is shown on the package page, where a role relative to the defining module
    (``:func:`name```) would not resolve.
    """
    doc = inspect.getdoc(obj) or ""
    line = doc.strip().split("\n\n", 1)[0].replace("\n", " ")
    return re.sub(r":(?!math:)(?:py:)?\w+:`~?([^`<]+?)(?: <[^>]+>)?`", r"``\1``", line)


def _title(text: str, char: str = "=") -> str:
    return f"{text}\n{char * len(text)}\n"


def _module_page(name: str) -> str:
    if name == PACKAGE:
        return _package_page()
    is_pkg = hasattr(importlib.import_module(name), "__path__")
    opts = "   :no-members:\n" if is_pkg else ""
    return _title(f"``{name}``") + f"\n.. automodule:: {name}\n{opts}"


def _package_page() -> str:
    pkg = importlib.import_module(PACKAGE)
    rows = []
    for attr in getattr(pkg, "__all__", []):
        obj = getattr(pkg, attr)
        if not (inspect.isclass(obj) or inspect.isfunction(obj)):
            continue
        target = f"{obj.__module__}.{obj.__qualname__}"
        rows.append(f"   * - :py:obj:`{attr} <{target}>`\n     - {_first_line(obj)}\n")
    table = (
        ".. list-table:: Names exported by ``robustjump``\n"
        "   :header-rows: 1\n   :widths: 30 70\n\n"
        "   * - name\n     - what it is\n" + "".join(rows)
    )
    return (
        _title(f"``{PACKAGE}``")
        + f"\n.. automodule:: {PACKAGE}\n   :no-members:\n\n"
        + "``from robustjump import ...`` gives these names; each links to the module "
        "that defines it.\n\n"
        + table
    )


def _index(names: list[str]) -> str:
    out = [
        _title("API reference"),
        "\nOne page per module, generated from the docstrings (numpydoc format). "
        "Dependencies run one way: ``core`` knows nothing of the climbing robot, "
        "``climbing`` implements the maneuver contract of "
        ":mod:`robustjump.core.maneuver`, the pipeline runs the method on a scenario, "
        "and the figures only draw results.\n",
    ]
    for prefix, title in GROUPS:
        members = [n for n in names if _group(n) == prefix]
        if not members:
            continue
        out.append("\n" + _title(title, "-"))
        out.append("\n.. toctree::\n   :maxdepth: 1\n\n")
        out.extend(f"   {n}\n" for n in members)
    return "".join(out)


def _write(path: Path, text: str) -> None:
    if not path.exists() or path.read_text("utf-8") != text:
        path.write_text(text, "utf-8")


def write_api_pages(folder: Path) -> list[str]:
    """Write ``index.rst`` and one page per public module into ``folder``.

    Pages of modules that no longer exist are removed.  Files are only rewritten when
    their text changes, so an incremental build stays incremental.
    """
    folder.mkdir(parents=True, exist_ok=True)
    names = public_modules()
    wanted = {f"{n}.rst" for n in names} | {"index.rst"}
    for old in folder.glob("*.rst"):
        if old.name not in wanted:
            old.unlink()
    for n in names:
        _write(folder / f"{n}.rst", _module_page(n))
    _write(folder / "index.rst", _index(names))
    return names


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    print("\n".join(public_modules()))

"""The documentation stays true: examples run, names exist, links resolve, tables match.

Checks README.md and every Markdown page under docs/ against the code: every Python example
runs, every ``robustjump.<name>`` mentioned resolves to a module or attribute, every relative
link or image points at an existing file, and the tables of the configuration reference
list exactly the keys of each scenario section with their embedded defaults.
"""

import dataclasses
import importlib
import re
import tomllib
from pathlib import Path

import pytest

from robustjump import Scenario
from robustjump.routes.config import FieldParams, GenerateParams, RouteParams

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)
TEXTS = {p: p.read_text("utf-8") for p in [ROOT / "README.md", *PAGES]}


def _blocks(lang, text):
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def _rel(path):
    return str(path.relative_to(ROOT))


def test_the_docs_have_the_promised_pages():
    names = {_rel(p) for p in PAGES}
    for page in ("docs/index.md", "docs/guide.md", "docs/configuration.md",
                 "docs/algorithms/index.md", "docs/development.md"):
        assert page in names, page
    assert (DOCS / "conf.py").is_file()


_README_PYTHON = set(_blocks("python", TEXTS[ROOT / "README.md"]))
_EXAMPLES = [
    pytest.param(code, id=f"{_rel(path)}:{i}")
    for path in PAGES
    for i, code in enumerate(_blocks("python", TEXTS[path]))
    if code not in _README_PYTHON  # the README's examples run in test_readme.py
]


@pytest.mark.parametrize("code", _EXAMPLES)
def test_python_examples_run(code):
    exec(compile(code, "docs example", "exec"), {})


_BUILTIN_CALLS = {"print", "len", "max", "min", "abs", "range", "sqrt", "exp", "log", "cos",
                  "sin", "cosh", "sinh", "expm", "clip", "d", "f", "m", "p", "q", "c", "u",
                  "y", "x", "U", "tanh", "c_y", "margin", "sat"}


def _resolves(dotted):
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return False
        return True
    return False


def test_every_robustjump_name_mentioned_exists():
    missing = set()
    for path, text in TEXTS.items():
        for name in re.findall(r"\brobustjump(?:\.[A-Za-z_]\w*)+", text):
            if not _resolves(name):
                missing.add(f"{_rel(path)}: {name}")
    assert not missing, sorted(missing)


def _public_objects():
    """{name: [objects]} of every public class and function of the documented modules."""
    import inspect
    import pkgutil

    import robustjump

    out = {}
    modules = [robustjump] + [
        importlib.import_module(info.name)
        for info in pkgutil.walk_packages(robustjump.__path__, "robustjump.")
        if not any(part.startswith("_") for part in info.name.split("."))
    ]
    for mod in modules:
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
                continue
            if inspect.isclass(obj) or callable(obj):
                out.setdefault(name, []).append(obj)
                for attr, member in vars(obj).items() if inspect.isclass(obj) else ():
                    if not attr.startswith("_") and callable(getattr(obj, attr, None)):
                        out.setdefault(attr, []).append(member)
    return out


def test_every_class_member_and_call_mentioned_exists():
    """``Class.member`` of a robustjump class, and ``name(`` in code, name real things."""
    objects = _public_objects()
    classes = {n: objs for n, objs in objects.items() if n[:1].isupper()}
    missing = set()
    for path, text in TEXTS.items():
        code = " ".join(re.findall(r"`([^`]+)`", text)) + " ".join(_blocks("python", text))
        for cls, attr in re.findall(r"\b([A-Z]\w*)\.([A-Za-z_]\w*)", code):
            if cls in classes and not any(hasattr(c, attr) for c in classes[cls]):
                missing.add(f"{_rel(path)}: {cls}.{attr}")
        for name in re.findall(r"(?<![.\w])([a-z_]\w*)\(", code):
            if name in _BUILTIN_CALLS or name in objects:
                continue
            missing.add(f"{_rel(path)}: {name}(")
    assert not missing, sorted(missing)


def test_every_relative_link_and_image_exists():
    broken = []
    for path, text in TEXTS.items():
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue
            file = target.split("#", 1)[0]
            if file.startswith("api/") or "/api/" in file:
                continue  # generated at build time by docs/_modules_list.py
            if not (path.parent / file).exists():
                broken.append(f"{_rel(path)}: {target}")
    assert not broken, broken


def _section_tables(text):
    """{section: {key: default cell}} from the ``## `[section]` `` tables."""
    out = {}
    for section, body in re.findall(r"(?m)^## `\[([\w.]+)\]`\n(.*?)(?=^## |\Z)", text, re.S):
        rows = re.findall(r"(?m)^\| `(\w+)` \| `?(.*?)`? \| .* \|$", body)
        out[section] = dict(rows)
    return out


def test_configuration_tables_list_every_key_with_its_default():
    tables = _section_tables(TEXTS[DOCS / "configuration.md"])
    paper = Scenario.paper().to_dict()
    assert set(tables) - set(ROUTE_TABLES) == set(paper)
    for section, values in paper.items():
        assert set(tables[section]) == set(values), section
        for key, cell in tables[section].items():
            if "..." in cell:
                continue  # an abbreviated list; the annotated TOML gives it in full
            value = tomllib.loads(f"v = {cell}")["v"]
            expected = values[key]
            if isinstance(expected, str) or isinstance(value, str):
                assert value == expected, f"{section}.{key}"
            else:
                assert value == pytest.approx(expected), f"{section}.{key}"


#: The tables of a route file, and their sections.
ROUTE_TABLES = {"field": FieldParams, "field.generate": GenerateParams, "route": RouteParams}


def test_route_tables_list_every_key_with_its_default():
    tables = _section_tables(TEXTS[DOCS / "configuration.md"])
    assert set(ROUTE_TABLES) <= set(tables)
    for section, cls in ROUTE_TABLES.items():
        defaults = {f.name: f.default for f in dataclasses.fields(cls) if f.name != "generate"}
        assert set(tables[section]) == set(defaults), section
        for key, cell in tables[section].items():
            value = tomllib.loads(f"v = {cell}")["v"]
            expected = defaults[key]
            if isinstance(expected, tuple):
                assert list(value) == list(expected), f"{section}.{key}"
            else:
                assert value == pytest.approx(expected), f"{section}.{key}"


def test_every_public_function_class_and_method_has_a_docstring():
    """The API reference shows only what has a docstring, so everything public has one.

    Properties and the members of a Protocol are exempt: their class docstring documents
    them (numpydoc ``Attributes``).
    """
    import inspect
    import pkgutil
    from typing import Protocol

    import robustjump

    undocumented = []
    for info in pkgutil.walk_packages(robustjump.__path__, "robustjump."):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        mod = importlib.import_module(info.name)
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
                continue
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            if not inspect.getdoc(obj):
                undocumented.append(f"{mod.__name__}.{name}")
            if not inspect.isclass(obj) or Protocol in obj.__mro__[1:]:
                continue
            for attr, member in vars(obj).items():
                func = member.__func__ if isinstance(member, (classmethod, staticmethod)) \
                    else member
                if attr.startswith("_") or not inspect.isfunction(func):
                    continue
                if not inspect.getdoc(getattr(obj, attr)):  # an override may inherit it
                    undocumented.append(f"{mod.__name__}.{name}.{attr}")
    assert not undocumented, undocumented

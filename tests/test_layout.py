"""The package's layout rules, checked on the source.

* Dependencies run one way: ``core`` <- ``climbing`` <- ``pipeline`` <- ``report``/``plots``
  <- ``cli``/``commands``; the core imports no system, no drawing and no progress bars.
* No import cycle among the package's modules (type-checking-only imports excluded).
* No private name (``_x``) imported from another module.
* Function-level imports only of optional or heavy third-party packages, and in the
  command modules (which import their work on demand so that ``--help`` stays fast).
* No module far over 600 lines.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "robustjump"

#: Layer of each top-level part; a module may import only from its own layer or lower ones.
LAYERS = {
    "errors": 0,
    "core": 1,
    "config": 1,
    "climbing": 2,
    "throwing": 2,
    "measure": 3,
    "views": 3,
    "pipeline": 3,
    "scenarios": 3,
    "stepresults": 3,
    "routes": 3,
    "report": 4,
    "throwreport": 4,
    "plots": 4,
    "cli": 5,
    "commands": 5,
    "__init__": 5,
    "__main__": 5,
}
#: Third-party packages the core must not use.
CORE_FORBIDDEN = {"matplotlib", "tqdm", "ompl", "PIL"}
#: Packages a function may import on first use (optional, or slow to import): python-control
#: and OMPL are optional; numba compiles (or loads from its cache) on first use; highspy's
#: core class is the one that builds a model without printing a banner; scipy.stats and
#: scipy.integrate take most of a second each to import and serve one path each; dask
#: (distributed) takes a second and serves only a route with jumps left to evaluate.
LAZY_OK = {"control", "ompl", "numba", "PIL", "matplotlib", "cvxpy", "highspy", "dask"}
LAZY_SCIPY = {"scipy.stats", "scipy.integrate"}
#: Package modules a function may import on first use, with the reason.
LAZY_MODULES = {
    ("robustjump.climbing.catch", "robustjump.climbing.catch_kernel"): "the numba kernel "
    "is loaded on the first catch-distance call, and the numpy engine serves when numba "
    "cannot be imported",
    ("robustjump.core.sparse", "robustjump.core.sparse_kernel"): "the compiled engine of "
    "the banded interior-point method is loaded on its first solve (numba is slow to "
    "import), and the numpy engine serves when numba cannot be imported",
}
#: Modules allowed above 600 lines, with the reason.
LONG_OK = {
    "core/synthesis.py": "Problems 2-5 share one prediction and workspace; split, they would "
    "cross private state between modules",
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(["robustjump", *parts])] = path
    return out


MODULES = _modules()


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"
    )


def _imports(path: Path) -> list[tuple[str, list[str], bool, bool]]:
    """(module, names, at module level, type-checking only) of every import in a file."""
    tree = ast.parse(path.read_text("utf-8"))
    found: list[tuple[str, list[str], bool, bool]] = []

    def visit(node: ast.AST, top: bool, typing_only: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import):
                for a in child.names:
                    found.append((a.name, [], top, typing_only))
            elif isinstance(child, ast.ImportFrom):
                mod = child.module or ""
                if child.level:
                    base = path.relative_to(SRC).parent.parts
                    base = base[: len(base) - (child.level - 1)]
                    mod = ".".join(["robustjump", *base, *([mod] if mod else [])])
                found.append((mod, [a.name for a in child.names], top, typing_only))
            elif isinstance(child, ast.If) and _is_type_checking(child):
                visit(child, top, True)
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                visit(child, False if not isinstance(child, ast.ClassDef) else top,
                      typing_only)
            else:
                visit(child, top, typing_only)

    visit(tree, True, False)
    return found


def _targets(mod: str, names: list[str]) -> list[str]:
    """Package modules an import statement loads."""
    out = []
    if mod in MODULES:
        out.append(mod)
    for n in names:
        sub = f"{mod}.{n}"
        if sub in MODULES:
            out.append(sub)
    return out


def test_dependencies_run_one_way() -> None:
    bad = []
    for module, path in MODULES.items():
        if module == "robustjump":
            continue
        own = LAYERS[_part(module)]
        for mod, names, _top, _typing in _imports(path):
            for target in _targets(mod, names):
                if target == "robustjump":
                    continue
                if LAYERS[_part(target)] > own:
                    bad.append(f"{module} imports {target}")
    assert not bad, "\n".join(bad)


def test_core_uses_no_system_drawing_or_progress_bar() -> None:
    bad = []
    for module, path in MODULES.items():
        if _part(module) != "core":
            continue
        for mod, _names, _top, _typing in _imports(path):
            if mod.split(".")[0] in CORE_FORBIDDEN:
                bad.append(f"{module} imports {mod}")
    assert not bad, "\n".join(bad)


def test_no_import_cycle() -> None:
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for module, path in MODULES.items():
        for mod, names, top, typing_only in _imports(path):
            if top and not typing_only:
                graph[module].update(t for t in _targets(mod, names) if t != module)
    # the package's __init__ re-exports; a cycle through it is not a cycle of the layout
    for m in graph:
        graph[m].discard("robustjump")
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                return stack[stack.index(t):] + [t]
            if t not in state:
                found = dfs(t)
                if found:
                    return found
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state:
            cycle = dfs(m)
            assert cycle is None, " -> ".join(cycle)


def test_no_private_name_crosses_modules() -> None:
    bad = []
    for module, path in MODULES.items():
        for mod, names, _top, _typing in _imports(path):
            if not mod.startswith("robustjump"):
                continue
            if any(p.startswith("_") and p != "__init__" for p in mod.split(".")[1:]):
                bad.append(f"{module} imports the private module {mod}")
            for n in names:
                if n.startswith("_") and not n.startswith("__"):
                    bad.append(f"{module} imports {mod}.{n}")
    assert not bad, "\n".join(bad)


def test_function_level_imports_are_of_optional_packages_or_commands() -> None:
    bad = []
    for module, path in MODULES.items():
        if _part(module) in ("commands", "cli"):
            continue
        for mod, _names, top, typing_only in _imports(path):
            if top or typing_only:
                continue
            if mod.split(".")[0] in LAZY_OK or mod in LAZY_SCIPY:
                continue
            if any((module, t) in LAZY_MODULES for t in _targets(mod, _names)):
                continue
            bad.append(f"{module}: function-level import of {mod}")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_module_size(module: str) -> None:
    path = MODULES[module]
    rel = path.relative_to(SRC).as_posix()
    lines = len(path.read_text("utf-8").splitlines())
    if rel in LONG_OK:
        return
    assert lines <= 650, f"{rel} has {lines} lines"

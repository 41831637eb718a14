r"""Code generation for the scalar RK4 path of :mod:`robustjump.core.integrate`.

A sampling-based planner propagates one state over one control step hundreds of thousands
of times; in Python the cost is dominated by calls, not by arithmetic.  When a system's
optional ``dynamics_scalar(x, u)`` is a plain method whose body is one ``return`` of a
tuple of expressions, :func:`inlined_rk4_stepper` writes those expressions into the four
RK4 stages of a generated function (no call per stage):

* ``x[i]`` and ``u[j]`` become local variables, ``self.<name>`` the number it holds when
  the stepper is made (systems are frozen), ``module.function`` (e.g. ``math.cos``) the
  function itself;
* arithmetic on inputs, parameters and constants only is computed once per call, before
  the stage loop.

Every operation is the one ``dynamics_scalar`` performs, in the same order, so the result
is bit-for-bit that of RK4 calling ``dynamics_scalar`` once per stage (a test checks it).
Anything else (other statements, other uses of the arguments, attributes that are not
numbers) gives ``None`` and the caller's generic loop.
"""

from __future__ import annotations

import ast
import inspect
import math
import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robustjump.core.maneuver import Maneuver

__all__ = ["ScalarAdvance", "VectorAdvance", "inlined_rk4_stepper", "vectorised_rk4_stepper"]

#: ``advance(x, u, duration, steps) -> x_next`` on tuples of floats.
ScalarAdvance = Callable[[Sequence[float], Sequence[float], float, int], tuple[float, ...]]

#: ``advance(x, u, h, steps) -> x_next`` on arrays ``(..., n)``, ``(..., m)``; ``h`` one step.
VectorAdvance = Callable[[NDArray[np.float64], NDArray[np.float64], float, int],
                         NDArray[np.float64]]


class _Inliner(ast.NodeTransformer):
    """Rewrites ``x[i]``, ``u[j]`` and ``self.name`` of a ``dynamics_scalar`` body."""

    def __init__(self, system: Any, names: tuple[str, str, str], n: int, m: int) -> None:
        self.system = system
        self.me, self.x, self.u = names
        self.n, self.m = n, m
        self.params: dict[str, float] = {}
        self.ok = True

    def visit_Subscript(self, node: ast.Subscript) -> ast.AST:
        if isinstance(node.value, ast.Name) and node.value.id in (self.x, self.u):
            idx = node.slice
            size = self.n if node.value.id == self.x else self.m
            if (
                isinstance(idx, ast.Constant)
                and type(idx.value) is int
                and 0 <= idx.value < size
                and isinstance(node.ctx, ast.Load)
            ):
                prefix = "_x" if node.value.id == self.x else "_u"
                return ast.copy_location(ast.Name(f"{prefix}{idx.value}", ast.Load()), node)
            self.ok = False
            return node
        return self.generic_visit(node)

    def visit_Attribute(self, node: ast.Attribute) -> ast.AST:
        if isinstance(node.value, ast.Name) and node.value.id == self.me:
            value = getattr(self.system, node.attr, None)
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                self.ok = False
                return node
            self.params[node.attr] = float(value)
            return ast.copy_location(ast.Name(f"_p_{node.attr}", ast.Load()), node)
        return self.generic_visit(node)

    def visit_Name(self, node: ast.Name) -> ast.AST:
        if node.id in (self.me, self.x, self.u):  # any other use of the arguments
            self.ok = False
        return node


class _Binder(ast.NodeTransformer):
    """Resolves ``module.function`` (e.g. ``math.cos``) once, to a local of the stepper."""

    def __init__(self, namespace: dict[str, Any]) -> None:
        self.namespace = namespace
        self.bound: dict[str, Any] = {}

    def visit_Attribute(self, node: ast.Attribute) -> ast.AST:
        if isinstance(node.value, ast.Name) and isinstance(node.ctx, ast.Load):
            module = self.namespace.get(node.value.id)
            if inspect.ismodule(module) and callable(getattr(module, node.attr, None)):
                name = f"_g_{node.value.id}_{node.attr}"
                self.bound[name] = getattr(module, node.attr)
                return ast.copy_location(ast.Name(name, ast.Load()), node)
        return self.generic_visit(node)


class _Rename(ast.NodeTransformer):
    """``_x{i}`` -> ``a{i}`` (the first stage reads the state itself)."""

    def visit_Name(self, node: ast.Name) -> ast.AST:
        if node.id.startswith("_x"):
            return ast.copy_location(ast.Name("a" + node.id[2:], node.ctx), node)
        return node


class _Hoister(ast.NodeTransformer):
    """Moves arithmetic on inputs, parameters and constants only out of the stage loop."""

    def __init__(self) -> None:
        self.hoisted: list[str] = []

    @staticmethod
    def _invariant(node: ast.AST) -> bool:
        for sub in ast.walk(node):
            if isinstance(sub, ast.Name):
                if not sub.id.startswith(("_u", "_p_")):
                    return False
            elif not isinstance(sub, (ast.BinOp, ast.UnaryOp, ast.Constant, ast.operator,
                                      ast.unaryop, ast.Load)):
                return False
        return True

    def visit_BinOp(self, node: ast.BinOp) -> ast.AST:
        if self._invariant(node):
            self.hoisted.append(ast.unparse(node))
            return ast.copy_location(ast.Name(f"_c{len(self.hoisted) - 1}", ast.Load()), node)
        return self.generic_visit(node)


@dataclass
class _Parsed:
    """The rewritten return expressions of a ``dynamics_scalar`` and what they read."""

    func: Any
    exprs: list[ast.expr]
    params: dict[str, float]


def _parse(system: Maneuver) -> _Parsed | None:
    """The ``n`` expressions of ``dynamics_scalar`` with ``x[i]``, ``u[j]``, ``self.name``
    rewritten, or ``None`` when that method has another form."""
    func = getattr(type(system), "dynamics_scalar", None)
    if not inspect.isfunction(func) or getattr(system, "dynamics_scalar", None) is None:
        return None
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    except (OSError, TypeError, SyntaxError):
        return None
    fn = tree.body[0] if tree.body else None
    if not isinstance(fn, ast.FunctionDef) or fn.decorator_list:
        return None
    a = fn.args
    if a.posonlyargs or a.vararg or a.kwonlyargs or a.kwarg or len(a.args) != 3:
        return None
    body = [
        st for st in fn.body
        if not (isinstance(st, ast.Expr) and isinstance(st.value, ast.Constant))
    ]
    n, m = system.state_dim, system.input_dim
    if (
        len(body) != 1
        or not isinstance(body[0], ast.Return)
        or not isinstance(body[0].value, ast.Tuple)
        or len(body[0].value.elts) != n
    ):
        return None
    names = (a.args[0].arg, a.args[1].arg, a.args[2].arg)
    inliner = _Inliner(system, names, n, m)
    rewritten = [inliner.visit(e) for e in body[0].value.elts]
    if not inliner.ok:
        return None
    return _Parsed(func, rewritten, inliner.params)


def _build(parsed: _Parsed, bound: dict[str, Any], lines: list[str], label: str) -> Any:
    """Compile ``lines`` (the body of ``advance``) in a closure over ``bound``."""
    source = f"def make({', '.join(bound)}):\n" + "\n".join("    " + line for line in lines)
    source += "\n    return advance\n"
    namespace: dict[str, Any] = {}
    exec(compile(source, f"<{label}>", "exec"), parsed.func.__globals__, namespace)
    return namespace["make"](*bound.values())


def _stages(
    n: int, first: list[str], exprs: list[str], update: str, fresh: frozenset[int] = frozenset(),
    final: bool = False,
) -> list[str]:
    """The lines of one RK4 step (in the stage loop) on the locals ``a0 .. a{n-1}``.

    For the coordinates in ``fresh`` (arrays: derivatives of the shape of the states) the
    sums are accumulated in place in new arrays: the same operations, fewer allocations.
    ``final``: the step's result goes into the columns of the array ``out``.
    """
    rng = range(n)
    lines = [f"        k1_{i} = {first[i]}" for i in rng]
    for k, (coef, prev) in enumerate((("h2", "k1"), ("h2", "k2"), ("h", "k3")), 2):
        for i in rng:
            if i in fresh:  # coef * k + a == a + coef * k, bit for bit
                lines += [f"        _x{i} = {coef} * {prev}_{i}", f"        _x{i} += a{i}"]
            else:
                lines.append(f"        _x{i} = a{i} + {coef} * {prev}_{i}")
        lines += [f"        k{k}_{i} = {exprs[i]}" for i in rng]
    combo = "k1_{i} + 2.0 * k2_{i} + 2.0 * k3_{i} + k4_{i}"
    for i in rng:
        if i in fresh:  # ((k1 + 2 k2) + 2 k3) + k4, times h6, plus a: in that order
            lines += [f"        _s = 2.0 * k2_{i}", f"        _s += k1_{i}",
                      f"        _s += 2.0 * k3_{i}", f"        _s += k4_{i}",
                      "        _s *= h6"]
            lines += ([f"        _np_add(_s, a{i}, out=out[..., {i}])"] if final
                      else [f"        _s += a{i}", f"        a{i} = _s"])
        else:
            lines.append("        " + update.format(i=i, s=combo.format(i=i)))
            if final:
                lines.append(f"        out[..., {i}] = a{i}")
    return lines


def _reads_state(tree: ast.AST) -> bool:
    return any(isinstance(s, ast.Name) and s.id.startswith("_x") for s in ast.walk(tree))


def inlined_rk4_stepper(system: Maneuver) -> ScalarAdvance | None:
    """The RK4 stepper of :func:`robustjump.core.integrate.scalar_stepper`, generated.

    Returns ``advance(x, u, duration, steps) -> x_next`` with the expressions of the
    system's ``dynamics_scalar`` written into the four stages, or ``None`` when that method
    is not one ``return`` of a tuple of ``n`` expressions in ``x[i]``, ``u[j]``, numeric
    attributes of the system and module functions (then the caller calls it per stage).
    """
    parsed = _parse(system)
    if parsed is None:
        return None
    n, m = system.state_dim, system.input_dim
    rewritten = parsed.exprs
    hoister = _Hoister()
    binder = _Binder(parsed.func.__globals__)
    trees = [binder.visit(hoister.visit(e)) for e in rewritten]
    exprs = [ast.unparse(e) for e in trees]
    first = [ast.unparse(_Rename().visit(e)) for e in trees]
    rng = range(n)
    lines = [
        "def advance(x, u, duration, steps):",
        f"    {', '.join(f'a{i}' for i in rng)}, = x",
        *(f"    _u{j} = u[{j}]" for j in range(m)),
        *(f"    _c{i} = {e}" for i, e in enumerate(hoister.hoisted)),
        "    h = duration / steps",
        "    h2, h6 = 0.5 * h, h / 6.0",
        "    for _ in range(steps):",
    ]
    lines += _stages(n, first, exprs, "a{i} += h6 * ({s})")
    lines.append(f"    return ({', '.join(f'a{i}' for i in rng)},)")
    bound = {f"_p_{k}": v for k, v in parsed.params.items()} | binder.bound
    out: ScalarAdvance = _build(parsed, bound, lines, f"rk4 stepper of {type(system).__name__}")
    return out


#: ``math`` functions and the numpy ufuncs the vectorised stepper calls instead.
_NUMPY_OF_MATH = {
    "cos": np.cos, "sin": np.sin, "tan": np.tan, "acos": np.arccos, "asin": np.arcsin,
    "atan": np.arctan, "atan2": np.arctan2, "cosh": np.cosh, "sinh": np.sinh,
    "tanh": np.tanh, "exp": np.exp, "expm1": np.expm1, "log": np.log, "log1p": np.log1p,
    "sqrt": np.sqrt, "hypot": np.hypot, "fabs": np.fabs, "copysign": np.copysign,
}


class _NumpyBinder(_Binder):
    """``math.f`` -> the numpy ufunc ``f`` (a local of the stepper); other modules fail."""

    def __init__(self, namespace: dict[str, Any]) -> None:
        super().__init__(namespace)
        self.ok = True

    def visit_Attribute(self, node: ast.Attribute) -> ast.AST:
        if isinstance(node.value, ast.Name) and isinstance(node.ctx, ast.Load):
            module = self.namespace.get(node.value.id)
            if inspect.ismodule(module):
                ufunc = _NUMPY_OF_MATH.get(node.attr) if module is math else None
                if ufunc is None:
                    self.ok = False
                    return node
                name = f"_g_np_{node.attr}"
                self.bound[name] = ufunc
                return ast.copy_location(ast.Name(name, ast.Load()), node)
        return self.generic_visit(node)


def vectorised_rk4_stepper(system: Maneuver) -> VectorAdvance | None:
    """The batch RK4 map of :func:`robustjump.core.integrate.step`, generated.

    Returns ``advance(x, u, h, steps) -> x_next``: ``steps`` RK4 steps of length ``h`` (a
    float) from the states ``x`` (shape ``(..., n)``) under the held inputs ``u`` (shape
    ``(..., m)``, broadcast against ``x``), as a new ``(..., n)`` array.  The expressions
    of the system's ``dynamics_scalar`` are written into the stages on one contiguous
    array per coordinate, ``math`` functions replaced by the numpy ufuncs of the same name;
    arithmetic on inputs and parameters only is done once, before the stage loop.  Returns
    ``None`` when ``dynamics_scalar`` has another form (as :func:`inlined_rk4_stepper`) or
    calls a function that has no numpy counterpart here.

    Whether the result is bit-for-bit that of RK4 calling the system's vectorised
    ``dynamics`` depends on the two methods doing the same operations in the same order;
    the caller checks it.
    """
    parsed = _parse(system)
    if parsed is None:
        return None
    n, m = system.state_dim, system.input_dim
    hoister = _Hoister()
    binder = _NumpyBinder(parsed.func.__globals__)
    trees = [binder.visit(hoister.visit(e)) for e in parsed.exprs]
    if not binder.ok:
        return None
    fresh = frozenset(i for i, e in enumerate(trees) if _reads_state(e))
    exprs = [ast.unparse(e) for e in trees]
    first = [ast.unparse(_Rename().visit(e)) for e in trees]
    rng = range(n)
    lines = [
        "def advance(x, u, h, steps):",
        *(f"    a{i} = x[..., {i}]" for i in rng),  # views, never written
        *(f"    _u{j} = u[..., {j}]" for j in range(m)),
        *(f"    _c{i} = {e}" for i, e in enumerate(hoister.hoisted)),
        "    h2, h6 = 0.5 * h, h / 6.0",
        "    out = _np_empty(x.shape)",
        "    for _ in range(steps - 1):",
        *_stages(n, first, exprs, "a{i} = a{i} + h6 * ({s})", fresh),
        "    if True:  # the last step writes the columns of out",
        *_stages(n, first, exprs, "a{i} = a{i} + h6 * ({s})", fresh, final=True),
        "    return out",
    ]
    bound = {f"_p_{k}": v for k, v in parsed.params.items()} | binder.bound
    bound["_np_empty"], bound["_np_add"] = np.empty, np.add
    label = f"vectorised rk4 stepper of {type(system).__name__}"
    out: VectorAdvance = _build(parsed, bound, lines, label)
    return out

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
import textwrap
from collections.abc import Callable, Sequence
from typing import Any

from robustjump.core.maneuver import Maneuver

__all__ = ["ScalarAdvance", "inlined_rk4_stepper"]

#: ``advance(x, u, duration, steps) -> x_next`` on tuples of floats.
ScalarAdvance = Callable[[Sequence[float], Sequence[float], float, int], tuple[float, ...]]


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


def inlined_rk4_stepper(system: Maneuver) -> ScalarAdvance | None:
    """The RK4 stepper of :func:`robustjump.core.integrate.scalar_stepper`, generated.

    Returns ``advance(x, u, duration, steps) -> x_next`` with the expressions of the
    system's ``dynamics_scalar`` written into the four stages, or ``None`` when that method
    is not one ``return`` of a tuple of ``n`` expressions in ``x[i]``, ``u[j]``, numeric
    attributes of the system and module functions (then the caller calls it per stage).
    """
    func = getattr(type(system), "dynamics_scalar", None)
    if not inspect.isfunction(func):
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
    hoister = _Hoister()
    binder = _Binder(func.__globals__)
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
    for i in rng:
        lines.append(f"        k1_{i} = {first[i]}")
    for k, (coef, prev) in enumerate((("h2", "k1"), ("h2", "k2"), ("h", "k3")), 2):
        for i in rng:
            lines.append(f"        _x{i} = a{i} + {coef} * {prev}_{i}")
        for i in rng:
            lines.append(f"        k{k}_{i} = {exprs[i]}")
    for i in rng:
        lines.append(f"        a{i} += h6 * (k1_{i} + 2.0 * k2_{i} + 2.0 * k3_{i} + k4_{i})")
    lines.append(f"    return ({', '.join(f'a{i}' for i in rng)},)")
    bound = {f"_p_{k}": v for k, v in inliner.params.items()} | binder.bound
    params = ", ".join(bound)
    source = f"def make({params}):\n" + "\n".join("    " + line for line in lines)
    source += "\n    return advance\n"
    namespace: dict[str, Any] = {}
    exec(compile(source, f"<rk4 stepper of {type(system).__name__}>", "exec"),
         func.__globals__, namespace)
    out: ScalarAdvance = namespace["make"](*bound.values())
    return out

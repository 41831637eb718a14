r"""Exact backward recursion of robust entry sets for planar affine systems.

For a two-state system :math:`x^+ = A x + B u + c` with :math:`u` in the box
:math:`U = [u_{min}, u_{max}]` and a bounded polygon :math:`P`, let

.. math::

   K_0 = P, \qquad K_{k+1} = P \cap \mathrm{Pre}(K_k), \qquad
   \mathrm{Pre}(K) = \{x : \exists u \in U,\ A x + B u + c \in K\}.

:math:`K_k` is the set of states from which some admissible input sequence keeps the
state in :math:`P` for :math:`k` steps (states :math:`x(0..k)`), so the most-robust length
of Problem 4 is the largest :math:`k` with :math:`K_k \neq \emptyset` -- obtained here
without any LP, which makes this module an independent oracle for
:func:`robustjump.core.synthesis.most_robust`.

Every operation is a polygon operation: :math:`\mathrm{Pre}(K) = \{x : A x \in K \oplus
(-BU) - c\}`, where the Minkowski sum is the convex hull of the pairwise sums of the
vertices of :math:`K` and of the zonotope :math:`-BU`; its edges, pulled back through
:math:`A` (no inverse needed, so singular :math:`A` is fine), are half-planes that clip
the vertex list of :math:`P` (Sutherland-Hodgman).  Sets may degenerate to segments or
points; they are kept as such.  Once :math:`K_{k+1} = K_k` the sequence is constant.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core.polytope import Polytope, clip_polygon, convex_hull_2d, hrep_from_hull
from robustjump.core.record import Record
from robustjump.core.synthesis import problem, step_count
from robustjump.errors import ConfigError, DimensionError

__all__ = ["RobustEntrySets", "robust_entry_sets"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class RobustEntrySets(Record):
    """The sets :math:`K_0, \\dots, K_n` of :func:`robust_entry_sets`.

    Attributes
    ----------
    sets : tuple of Polytope
        ``sets[k]`` is :math:`K_k`, the states from which a window of ``k`` steps exists;
        ``sets[-1]`` is the robust entry set of the most-robust length.
    vertices : tuple of ndarray
        Counter-clockwise vertices of each set, shape (v_k, 2) (2 for a segment, 1 for a
        point).
    most_robust_steps : int
        Largest ``k <= max_steps`` with a non-empty :math:`K_k` (``len(sets) - 1``).
    reached_max_steps : bool
        Whether :math:`K_{max\\_steps}` is non-empty (longer windows may exist).
    max_steps : int
        Longest length searched.
    converged_at : int or None
        First ``k`` with :math:`K_{k+1} = K_k` (the sequence is constant from there), if
        seen within ``max_steps``.
    """

    sets: tuple[Polytope, ...]
    vertices: tuple[FloatArray, ...]
    most_robust_steps: int
    reached_max_steps: bool
    max_steps: int
    converged_at: int | None = None

    @property
    def entry_set(self) -> Polytope:
        """:math:`K_n` for the most-robust length n."""
        return self.sets[-1]

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable dict."""
        return {
            "sets": [p.to_dict() for p in self.sets],
            "vertices": [v.tolist() for v in self.vertices],
            "most_robust_steps": self.most_robust_steps,
            "reached_max_steps": self.reached_max_steps,
            "max_steps": self.max_steps,
            "converged_at": self.converged_at,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobustEntrySets:
        """Inverse of :meth:`to_dict`."""
        return cls(
            sets=tuple(Polytope.from_dict(p) for p in data["sets"]),
            vertices=tuple(np.asarray(v, float).reshape(-1, 2) for v in data["vertices"]),
            most_robust_steps=int(data["most_robust_steps"]),
            reached_max_steps=bool(data["reached_max_steps"]),
            max_steps=int(data["max_steps"]),
            converged_at=data.get("converged_at"),
        )


def _frozen(a: np.ndarray) -> FloatArray:
    out = np.array(a, dtype=float, copy=True)
    out.flags.writeable = False
    return out


def robust_entry_sets(
    system: Any,
    region: Polytope,
    u_min: ArrayLike,
    u_max: ArrayLike,
    max_steps: int,
    tol: float = 1e-9,
) -> RobustEntrySets:
    """Exact sets of robust entry states of a planar affine system.

    Parameters
    ----------
    system : AffineSystem or object with ``.A``, ``.B`` (and optionally ``.c``)
        Two-state discrete-time dynamics.
    region : Polytope
        Bounded, non-empty 2-D region P.
    u_min, u_max : float or array_like, shape (nu,)
        Finite input bounds.
    max_steps : int
        Longest length computed.
    tol : float
        Distance (relative to the region's size) within which a point counts as being on
        a half-plane's boundary.

    Returns
    -------
    RobustEntrySets

    Raises
    ------
    DimensionError
        If the system does not have exactly two states.
    ConfigError
        If an input bound is infinite or ``max_steps`` is invalid.
    """
    prob = problem(system, region, u_min, u_max)
    sys_ = prob.system
    if sys_.nx != 2:
        raise DimensionError(
            f"robust_entry_sets works for two-state systems only, got nx = {sys_.nx}"
        )
    if not (np.all(np.isfinite(prob.u_lo)) and np.all(np.isfinite(prob.u_hi))):
        raise ConfigError("u_min and u_max must be finite for the planar recursion")
    max_steps = step_count(max_steps, "max_steps")
    A, B, c = sys_.A, sys_.B, sys_.c
    assert c is not None  # AffineSystem always sets c
    Vp = np.asarray(prob.region.vertices(), float)
    scale = max(1.0, float(np.max(np.abs(Vp))))
    tol_len = float(tol) * scale
    corners = np.array(list(itertools.product(*zip(prob.u_lo, prob.u_hi, strict=True))))
    Z = convex_hull_2d(corners @ B.T, tol_len)  # vertices of the zonotope B U
    shift = -Z - c  # K + shift = K (+) (-B U) - c

    vertices: list[FloatArray] = [Vp]
    converged_at: int | None = None
    K = Vp
    for k in range(1, max_steps + 1):
        pts = (K[:, None, :] + shift[None, :, :]).reshape(-1, 2)
        Fk, gk = hrep_from_hull(convex_hull_2d(pts, tol_len))
        Fpre = Fk @ A  # Pre(K) = {x : Fk (A x) <= gk}
        norms = np.linalg.norm(Fpre, axis=1)
        Knew = Vp
        for a, b, nrm in zip(Fpre, gk, norms, strict=True):
            if nrm <= 1e-14:
                if b < -tol_len:
                    Knew = np.zeros((0, 2))
                    break
                continue
            Knew = clip_polygon(Knew, a / nrm, b / nrm, tol_len)
            if Knew.shape[0] == 0:
                break
        if Knew.shape[0] == 0:
            break
        Knew = convex_hull_2d(Knew, tol_len)
        if Knew.shape == K.shape and np.max(np.abs(Knew - K)) <= tol_len:
            converged_at = k - 1
            vertices.extend([K] * (max_steps - k + 1))
            break
        vertices.append(Knew)
        K = Knew
    sets = (prob.region,) + tuple(Polytope(*hrep_from_hull(V)) for V in vertices[1:])
    n = len(vertices) - 1
    return RobustEntrySets(
        sets=sets,
        vertices=tuple(_frozen(V) for V in vertices),
        most_robust_steps=n,
        reached_max_steps=n == max_steps,
        max_steps=max_steps,
        converged_at=converged_at,
    )

r"""Certified convex subset of a goal preimage around a nominal state, chosen for robustness.

Section 4 of the paper synthesises inside a convex subset :math:`F x \le g` of the goal
preimage but does not say how to build it.  :func:`convex_subset` builds it for any
:class:`~robustjump.core.maneuver.Maneuver` in three stages.

1. **Neighbourhood.**  A box of half-widths about the nominal state is the domain; the
   complement of the preimage inside it is sampled on a grid (every grid state whose
   catch margin :math:`-m` is below ``obstacle_margin``) and refined onto the level set
   (:func:`robustjump.core.iris.sample_obstacles`).
2. **IRIS** (:func:`robustjump.core.iris.iris`) from seed ellipsoids that differ in their
   long axis (the preimage's principal axis, or the vector field :math:`f(x, u)` at the
   nominal state with the input at its lower bound, its midpoint and its upper bound:
   ``"flow-"``, ``"flow0"``, ``"flow+"``), their stretch, the seed point and the
   iteration cap.
3. **Certification** (:func:`robustjump.core.certify.certify_polytope`) and **selection
   for robustness**.  Each candidate's ``most_robust`` window on the model linearised at
   the nominal state (through the system's Jacobians, input at the midpoint of its
   bounds, zero-order hold) is computed; candidates are certified -- shrunk about the
   nominal state until they pass -- in decreasing order of (window, size), and the longest
   certified window is kept (ties: the larger size).  A candidate whose uncertified window
   and size cannot beat the best certified one is not certified ("dominated"): shrinking
   never lengthens a window, so the choice is the one certifying every candidate would
   make.  The size is the area in two dimensions and the volume in more.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage
from scipy.spatial import ConvexHull

from robustjump.core import checks
from robustjump.core.certify import Certificate, bounding_box, certify_polytope, polytope_vertices
from robustjump.core.io import to_jsonable
from robustjump.core.iris import ObstacleSample, iris, sample_obstacles
from robustjump.core.maneuver import Maneuver, input_bounds
from robustjump.core.polytope import Polytope
from robustjump.core.record import Record
from robustjump.core.synthesis import SynthesisResult, most_robust
from robustjump.core.systems import AffineSystem, linearize
from robustjump.errors import CertificationError, DimensionError, InfeasibleError, RegionError

__all__ = [
    "SubsetSettings",
    "ConvexSubsetResult",
    "linearized_model",
    "robust_window",
    "convex_subset",
    "user_subset",
]

FloatArray = NDArray[np.float64]
Progress = Callable[..., None]


class SubsetSettings(Protocol):
    """The settings of :func:`convex_subset` (e.g. the scenario's ``[region]`` section).

    They are taken as validated; see :class:`robustjump.climbing.scenario.RegionParams`
    for their meaning.
    """

    @property
    def F(self) -> Sequence[Sequence[float]]: ...

    @property
    def g(self) -> Sequence[float]: ...

    @property
    def grid(self) -> Sequence[int]: ...

    @property
    def obstacle_margin(self) -> float: ...

    @property
    def metric_axes(self) -> Sequence[str]: ...

    @property
    def stretches(self) -> Sequence[float]: ...

    @property
    def seed_shifts(self) -> Sequence[float]: ...

    @property
    def max_iterations(self) -> Sequence[int]: ...

    @property
    def shrink(self) -> float: ...

    @property
    def max_shrinks(self) -> int: ...


@dataclass(frozen=True)
class ConvexSubsetResult(Record):
    """A certified convex subset of the goal preimage and how it was chosen.

    Attributes
    ----------
    polytope : Polytope
        The chosen subset ``F x <= g``, absolute coordinates.
    certificate : Certificate
        Its certification against the system's goal margin.
    candidates : tuple of dict
        Every candidate tried: ``name``, ``status`` (``"ok"`` or why it was dropped),
        ``area``, ``window_steps``, ``window_s``, ``certified_margin``,
        ``min_sampled_margin``, ``scale`` (shrink factor about the nominal state that made
        it pass), ``facets``, the IRIS settings and outcome, and its ``F``, ``g``.
    chosen : int
        Index of the chosen candidate.
    nominal : tuple of float
        The nominal transition state.
    box : tuple of tuple of float
        The neighbourhood box ``(lo, hi)``.
    window_steps : int
        The chosen subset's most-robust window on the linearised model, steps.
    window_s : float
        The same in seconds.
    dt : float
        Step of the window, s.
    source : str
        ``"iris"`` (automatic) or ``"user"`` (F and g given).
    timings : dict
        Wall time of each stage, s (not part of :meth:`to_dict`, which is deterministic).
    """

    polytope: Polytope
    certificate: Certificate
    candidates: tuple[dict[str, Any], ...]
    chosen: int
    nominal: tuple[float, ...]
    box: tuple[tuple[float, ...], tuple[float, ...]]
    window_steps: int
    window_s: float
    dt: float
    source: str
    timings: dict[str, float] = field(default_factory=dict, compare=False)

    @property
    def F(self) -> FloatArray:
        """Rows of the chosen subset ``F x <= g``."""
        return np.asarray(self.polytope.F, float)

    @property
    def g(self) -> FloatArray:
        """Right-hand side of the chosen subset."""
        return np.asarray(self.polytope.g, float)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (``F`` and ``g`` of every candidate included)."""
        return to_jsonable(
            {
                "F": self.F,
                "g": self.g,
                "certificate": self.certificate.to_dict(),
                "candidates": list(self.candidates),
                "chosen": self.chosen,
                "nominal": list(self.nominal),
                "box": [list(self.box[0]), list(self.box[1])],
                "window_steps": self.window_steps,
                "window_s": self.window_s,
                "dt": self.dt,
                "source": self.source,
            }
        )

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ConvexSubsetResult:
        """Inverse of :meth:`to_dict`."""
        return cls(
            polytope=Polytope(np.asarray(data["F"], float), np.asarray(data["g"], float)),
            certificate=Certificate.from_dict(data["certificate"]),
            candidates=tuple(dict(c) for c in data["candidates"]),
            chosen=int(data["chosen"]),
            nominal=tuple(float(v) for v in data["nominal"]),
            box=(tuple(data["box"][0]), tuple(data["box"][1])),
            window_steps=int(data["window_steps"]),
            window_s=float(data["window_s"]),
            dt=float(data["dt"]),
            source=str(data["source"]),
        )


def _size(poly: Polytope) -> float:
    """Area (two dimensions) or volume of a bounded polytope."""
    if poly.dim == 2:
        return float(poly.area())
    centre, radius = poly.chebyshev_center()
    if radius <= 0.0:
        return 0.0
    return float(ConvexHull(polytope_vertices(poly, centre)).volume)


def linearized_model(system: Maneuver, nominal: ArrayLike, dt: float) -> AffineSystem:
    """The system linearised at ``nominal`` (input at the midpoint of its bounds), ZOH ``dt``."""
    checks.maneuver(system)
    lo, hi = input_bounds(system)
    x = checks.state(nominal, system.state_dim, "nominal")
    return linearize(system.dynamics, x, 0.5 * (lo + hi), jac=system.jacobians).discretize(dt)


def _window(model: AffineSystem, system: Maneuver, polytope: Polytope,
            max_steps: int) -> tuple[int, SynthesisResult | None]:
    lo, hi = input_bounds(system)
    u_lo = float(lo[0]) if lo.size == 1 else lo
    u_hi = float(hi[0]) if hi.size == 1 else hi
    try:
        res = most_robust(model, polytope, u_lo, u_hi, max_steps)
    except InfeasibleError:
        return 0, None
    return int(res.steps), res


def robust_window(
    system: Maneuver, polytope: Polytope, nominal: ArrayLike, dt: float, max_steps: int
) -> tuple[int, SynthesisResult | None]:
    """Longest most-robust window in ``polytope`` on the model linearised at ``nominal``.

    Parameters
    ----------
    system : Maneuver
    polytope : Polytope
    nominal : array_like, shape (n,)
        Operating state of the linearisation.
    dt : float
        Control step, s.
    max_steps : int
        Longest window searched.

    Returns
    -------
    steps : int
        Window length in steps (0 when no state of the polytope survives one step).
    result : SynthesisResult or None
        The most-robust solution (``None`` when ``steps`` is 0).
    """
    return _window(linearized_model(system, nominal, dt), system, polytope, max_steps)


def _principal_axis(sample: ObstacleSample, nominal: FloatArray, half: FloatArray) -> FloatArray:
    """Unit principal axis, in box-normalised coordinates, of the free component at nominal."""
    shape = sample.shape
    n = len(shape)
    axes = [np.linspace(sample.lo[k], sample.hi[k], shape[k]) for k in range(n)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, n)
    free_mask = sample.free_mask.reshape(-1)
    labels, _ = ndimage.label(sample.free_mask)
    labels = labels.reshape(-1)
    pts = grid[free_mask]
    lab = labels[free_mask]
    if pts.shape[0] < n + 1:
        raise RegionError("too few preimage samples in the box to orient the seed ellipsoids; "
                          "refine region.grid or enlarge region.half_widths")
    nearest = int(np.argmin(np.linalg.norm((pts - nominal) / half, axis=1)))
    comp = (pts[lab == lab[nearest]] - nominal) / half
    if comp.shape[0] < n + 1:
        comp = (pts - nominal) / half
    w, V = np.linalg.eigh(np.cov(comp.T))
    v = V[:, -1]
    return v / np.linalg.norm(v)


def _seed_metric(axis_z: FloatArray, stretch: float, half: FloatArray) -> FloatArray:
    """Symmetric square root of D S^2 D with S = stretch v v^T + (I - v v^T), D = diag(half)."""
    n = axis_z.size
    vv = np.outer(axis_z, axis_z)
    S = stretch * vv + (np.eye(n) - vv)
    D = np.diag(half)
    Q = D @ S @ S @ D
    w, V = np.linalg.eigh(0.5 * (Q + Q.T))
    return (V * np.sqrt(np.maximum(w, 0.0))) @ V.T  # rounding may leave -0 eigenvalues


def _choose(candidates: list[dict[str, Any]]) -> int:
    ok = [i for i, c in enumerate(candidates)
          if c["status"] == "ok" and c.get("same_as") is None]
    if not ok:
        counts: dict[str, int] = {}
        for c in candidates:
            counts[c["status"]] = counts.get(c["status"], 0) + 1
        raise CertificationError(
            f"no convex-subset candidate passed certification ({len(candidates)} tried: "
            + ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
            + "); try a smaller region.obstacle_margin, more region.max_shrinks or other "
            "seed settings"
        )
    return max(ok, key=lambda i: (candidates[i]["window_steps"], candidates[i]["area"], -i))


def _metric_axis(name: str, system: Maneuver, nominal: FloatArray, half: FloatArray,
                 preimage_axis: FloatArray) -> FloatArray:
    """Unit seed-ellipsoid axis, box-normalised: the preimage's or the flow's."""
    if name == "preimage":
        return preimage_axis
    lo, hi = input_bounds(system)
    u = {"flow-": lo, "flow0": 0.5 * (lo + hi), "flow+": hi}[name]
    v = np.asarray(system.dynamics(nominal, u), dtype=float) / half
    norm = float(np.linalg.norm(v))
    return preimage_axis if norm == 0.0 else v / norm


def _certify_shrinking(
    system: Maneuver, poly: Polytope, nominal: FloatArray, *, shrink: float, max_shrinks: int,
    cert_kw: dict[str, Any]
) -> tuple[Polytope, Certificate, float]:
    """Certify, scaling about the nominal state by ``shrink`` after every failure."""
    scale = 1.0
    cert = certify_polytope(system, poly, **cert_kw)
    current = poly
    for _ in range(max_shrinks):
        if cert.certified:
            break
        scale *= shrink
        current = poly.scale(scale, nominal)
        cert = certify_polytope(system, current, **cert_kw)
    return current, cert, scale


def convex_subset(
    system: Maneuver,
    nominal: ArrayLike,
    half_widths: ArrayLike,
    settings: SubsetSettings,
    dt: float,
    max_steps: int,
    progress: Progress | None = None,
    *,
    certify_all: bool = False,
    certify_options: dict[str, Any] | None = None,
) -> ConvexSubsetResult:
    """Certified convex subset of the goal preimage around ``nominal``, chosen for robustness.

    With ``settings.F`` and ``settings.g`` set this is :func:`user_subset` of them.
    Otherwise: sample the preimage's complement in the neighbourhood box, run IRIS for
    every combination of seed-ellipsoid axis, stretch, seed shift and iteration cap,
    certify each result (shrinking it about the nominal state until it passes), compute
    its most-robust window on the linearised model, and keep the longest window (ties: the
    larger size).  See the module notes.

    Parameters
    ----------
    system : Maneuver
    nominal : array_like, shape (n,)
        The nominal transition state; it must clear ``settings.obstacle_margin``.
    half_widths : array_like, shape (n,)
        The neighbourhood box is ``nominal +- half_widths``.
    settings : SubsetSettings
        Grid, obstacle margin, seed axes, stretches, seed shifts, iteration caps, shrink
        factor and count (already validated; e.g. the scenario's ``[region]``).
    dt : float
        Control step of the windows, s.
    max_steps : int
        Longest window searched.
    progress : callable, optional
        Called as ``progress(stage, done, total)`` with ``stage`` ``"iris"`` or
        ``"certify"`` after each candidate.
    certify_all : bool
        Certify every candidate.  By default candidates are certified in decreasing order
        of their uncertified (window, size), and one that cannot beat the best certified
        candidate so far is listed as ``"dominated"`` without being certified.
    certify_options : dict, optional
        Extra keyword arguments of :func:`robustjump.core.certify.certify_polytope`.

    Returns
    -------
    ConvexSubsetResult

    Raises
    ------
    CertificationError
        If no candidate can be certified, or the nominal state does not clear the
        obstacle margin.
    """
    checks.maneuver(system)
    if len(settings.F):
        return user_subset(system, settings.F, settings.g, nominal, dt, max_steps,
                           certify_options=certify_options)
    n = int(system.state_dim)
    half = np.asarray(half_widths, float)
    grid = tuple(settings.grid)
    level = float(settings.obstacle_margin)
    axes = tuple(settings.metric_axes)
    specs = [
        (a, s, f, k) for a in axes for s in settings.stretches for f in settings.seed_shifts
        for k in settings.max_iterations
    ]
    shrink = float(settings.shrink)
    max_shrinks = int(settings.max_shrinks)
    cert_kw = dict(certify_options or {})

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    nominal = np.asarray(nominal, float)
    if nominal.shape != (n,) or half.shape != (n,):
        raise DimensionError(f"nominal and half_widths must have shape ({n},), got "
                             f"{nominal.shape} and {half.shape}")
    lo, hi = nominal - half, nominal + half
    box = Polytope.from_box(lo, hi)

    def margin(X: FloatArray) -> FloatArray:
        return -np.asarray(system.goal_margin(X), float)

    m0 = float(margin(nominal[None, :])[0])
    if m0 <= level:
        pt = ", ".join(f"{v:.6g}" for v in nominal)
        raise CertificationError(
            f"the nominal state ({pt}) has catch margin {m0:.3e}, not above "
            f"region.obstacle_margin = {level}; it must lie well inside the goal preimage"
        )
    sample = sample_obstacles(margin, lo, hi, grid, level=level)
    axis_z = _principal_axis(sample, nominal, half)
    timings["sample"] = time.perf_counter() - t0

    directions = {a: _metric_axis(a, system, nominal, half, axis_z) for a in axes}
    model = linearized_model(system, nominal, dt)
    dt = float(dt)

    def window(poly: Polytope) -> int:
        return _window(model, system, poly, max_steps)[0]

    # ---- stage 1: every IRIS candidate and its (uncertified) window, an upper bound
    candidates: list[dict[str, Any]] = []
    raw: dict[int, Polytope] = {}
    seen: dict[bytes, int] = {}
    t_iris = t_cert = t_win = 0.0
    for done, (axis, stretch, shift, cap) in enumerate(specs, start=1):
        entry: dict[str, Any] = {
            "name": f"{axis} x{stretch:g} shift {shift:+g} iterations<={cap}",
            "axis": axis, "stretch": float(stretch), "seed_shift": float(shift),
            "max_iterations": int(cap), "status": "ok", "certified": False,
            "iterations": 0, "termination": None, "raw_area": 0.0, "raw_window_steps": 0,
            "area": 0.0, "window_steps": 0, "window_s": 0.0, "certified_margin": None,
            "min_sampled_margin": None, "scale": None, "facets": 0, "F": None, "g": None,
        }
        candidates.append(entry)
        seed = nominal + shift * axis_z * half
        if shift != 0.0 and not margin(seed[None, :])[0] > level:
            entry["status"] = "seed_outside_preimage"
        else:
            ta = time.perf_counter()
            try:
                res = iris(sample.obstacles, box, seed,
                           metric=_seed_metric(directions[axis], stretch, half),
                           contain=nominal, max_iterations=int(cap))
            except RegionError as err:
                entry["status"] = "iris_failed"
                entry["error"] = str(err)
                res = None
            t_iris += time.perf_counter() - ta
            if res is not None:
                entry["iterations"] = res.iterations
                entry["termination"] = res.termination
                key = np.round(np.concatenate([res.polytope.F.ravel(), res.polytope.g]),
                               9).tobytes()
                if key in seen:
                    entry["same_as"] = seen[key]
                else:
                    seen[key] = len(candidates) - 1
                    raw[len(candidates) - 1] = res.polytope
                    tc = time.perf_counter()
                    entry["raw_window_steps"] = window(res.polytope)
                    t_win += time.perf_counter() - tc
                    entry["raw_area"] = _size(res.polytope)
        if progress is not None:
            progress("iris", done, len(specs))

    # ---- stage 2: certify (shrinking on failure) in order of the upper bound; a
    # candidate whose uncertified (window, size) cannot beat the best certified one so far
    # is "dominated" and skipped (shrinking never lengthens the window or grows the size)
    order = sorted(raw, key=lambda i: (candidates[i]["raw_window_steps"],
                                       candidates[i]["raw_area"]), reverse=True)
    best: tuple[int, float] | None = None
    polys: dict[int, Polytope] = {}
    certs: dict[int, Certificate] = {}
    for done, i in enumerate(order, start=1):
        entry = candidates[i]
        bound = (entry["raw_window_steps"], entry["raw_area"])
        if not certify_all and best is not None and bound <= best:
            entry.update(status="dominated", area=entry["raw_area"],
                         window_steps=entry["raw_window_steps"],
                         window_s=entry["raw_window_steps"] * dt,
                         facets=int(len(raw[i].g)),
                         F=np.asarray(raw[i].F).tolist(), g=np.asarray(raw[i].g).tolist())
        else:
            tb = time.perf_counter()
            poly, cert, scale = _certify_shrinking(
                system, raw[i], nominal, shrink=shrink, max_shrinks=max_shrinks,
                cert_kw=cert_kw,
            )
            t_cert += time.perf_counter() - tb
            entry.update(
                scale=scale, facets=int(len(poly.g)), area=_size(poly),
                min_sampled_margin=cert.min_sampled_margin,
                F=np.asarray(poly.F).tolist(), g=np.asarray(poly.g).tolist(),
            )
            if not cert.certified:
                entry["status"] = "not_certified"
            else:
                tc = time.perf_counter()
                steps = entry["raw_window_steps"] if scale == 1.0 else window(poly)
                t_win += time.perf_counter() - tc
                entry.update(certified=True, certified_margin=cert.margin_lower_bound,
                             window_steps=steps, window_s=steps * dt)
                polys[i], certs[i] = poly, cert
                if best is None or (steps, entry["area"]) > best:
                    best = (steps, entry["area"])
        if progress is not None:
            progress("certify", done, len(order))
    for entry in candidates:
        j = entry.get("same_as")
        if j is not None:
            for k in ("status", "certified", "raw_area", "raw_window_steps", "area",
                      "window_steps", "window_s", "certified_margin", "min_sampled_margin",
                      "scale", "facets", "F", "g"):
                entry[k] = candidates[j][k]
    timings.update(iris=t_iris, certify=t_cert, window=t_win)
    chosen = _choose(candidates)
    poly, cert = polys[chosen], certs[chosen]
    timings["total"] = time.perf_counter() - t0
    return ConvexSubsetResult(
        polytope=poly,
        certificate=cert,
        candidates=tuple(candidates),
        chosen=chosen,
        nominal=tuple(float(v) for v in nominal),
        box=(tuple(float(v) for v in lo), tuple(float(v) for v in hi)),
        window_steps=int(candidates[chosen]["window_steps"]),
        window_s=float(candidates[chosen]["window_s"]),
        dt=dt,
        source="iris",
        timings=timings,
    )


def user_subset(
    system: Maneuver,
    F: ArrayLike,
    g: ArrayLike,
    nominal: ArrayLike,
    dt: float,
    max_steps: int,
    *,
    certify_options: dict[str, Any] | None = None,
) -> ConvexSubsetResult:
    """Certify a user's convex subset ``F x <= g`` (absolute coordinates) of the preimage.

    Parameters
    ----------
    system : Maneuver
    F : array_like, shape (m, n)
    g : array_like, shape (m,)
    nominal : array_like, shape (n,)
        The nominal transition state; the subset must contain it strictly.
    dt : float
        Control step of the window, s.
    max_steps : int
        Longest window searched.
    certify_options : dict, optional
        Extra keyword arguments of :func:`robustjump.core.certify.certify_polytope`.

    Returns
    -------
    ConvexSubsetResult
        With a single candidate, ``"user"``.

    Raises
    ------
    DimensionError
        If ``F`` is not (m, n) or ``g`` does not have m entries.
    CertificationError
        If the polytope does not contain the nominal state strictly, is empty or
        unbounded, or leaves the goal preimage (the message gives the worst point found
        and its catch margin).
    """
    checks.maneuver(system)
    n = int(system.state_dim)
    F = np.atleast_2d(np.asarray(F, dtype=float))
    g = np.asarray(g, dtype=float).reshape(-1)
    if F.ndim != 2 or F.shape[1] != n:
        raise DimensionError(f"F must have shape (m, {n}), got {F.shape}")
    if g.size != F.shape[0]:
        raise DimensionError(f"g must have {F.shape[0]} entries (rows of F), got {g.size}")
    nominal = np.asarray(nominal, float)
    if nominal.shape != (n,):
        raise DimensionError(f"nominal must have shape ({n},), got {nominal.shape}")
    poly = Polytope(F, g)
    slack = g - F @ nominal
    pt = ", ".join(f"{v:.6g}" for v in nominal)
    if np.any(slack <= 0.0):
        i = int(np.argmin(slack))
        raise CertificationError(
            f"the region F x <= g does not contain the nominal state ({pt}) in its "
            f"interior: row {i} gives F x - g = {-slack[i]:.3e} >= 0"
        )
    try:
        empty, bounded = poly.is_empty(), poly.is_bounded()
    except RegionError as err:
        raise CertificationError(f"the region F x <= g is unusable: {err}") from err
    if empty or not bounded:
        raise CertificationError("the region F x <= g must be bounded and non-empty")
    cert = certify_polytope(system, poly, **dict(certify_options or {}))
    if not cert.certified:
        where = "(" + ", ".join(f"{v:.6g}" for v in cert.worst_point) + ")"
        if cert.reason == "counterexample":
            msg = (f"the region F x <= g leaves the goal preimage: at {where} the catch "
                   f"margin is {cert.min_sampled_margin:.3e} (< 0)")
        else:
            msg = (f"the region F x <= g could not be certified inside the goal preimage "
                   f"({cert.reason}): smallest catch margin found {cert.min_sampled_margin:.3e}"
                   f" at {where}")
        raise CertificationError(msg)
    steps, _ = robust_window(system, poly, nominal, dt, max_steps)
    lo, hi = bounding_box(poly)
    entry = {
        "name": "user", "status": "ok", "area": _size(poly), "window_steps": steps,
        "window_s": steps * dt,
        "certified_margin": cert.margin_lower_bound,
        "min_sampled_margin": cert.min_sampled_margin, "scale": 1.0,
        "facets": int(len(g)), "F": F.tolist(), "g": g.tolist(),
    }
    return ConvexSubsetResult(
        polytope=poly,
        certificate=cert,
        candidates=(entry,),
        chosen=0,
        nominal=tuple(float(v) for v in nominal),
        box=(tuple(float(v) for v in lo), tuple(float(v) for v in hi)),
        window_steps=steps,
        window_s=steps * dt,
        dt=float(dt),
        source="user",
    )

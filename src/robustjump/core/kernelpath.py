r"""A trajectory read off a grid viability kernel, verified on the nonlinear model.

The grid kernel of :mod:`robustjump.core.viability` says, for every cell, how many more
steps *some* input sequence might keep a state of the cell in the target set (its
``depth``); it is an upper bound and holds no controller.  :func:`kernel_path` turns it
into one by a beam search on the true nonlinear system.  From the centres of the deepest
cells it simulates the state (:func:`robustjump.core.integrate.step`, the RK4 step map)
under candidate inputs spread over the bounds (:func:`candidate_inputs`); a landing state
is kept when

1. its exact goal margin is ``<= -tol``
   (:meth:`~robustjump.core.maneuver.Maneuver.goal_margin`), and so is that of ``samples``
   states inside the interval (the continuous state may leave the set between two control
   instants, e.g. across a cut narrower than one step),
2. its cell belongs to ``V_0``.

Of the kept landings, the best per grid cell survives, ranked by the kernel depth
interpolated between cell centres (:func:`smooth_depth`: deeper, and away from the set's
edge), and of those the ``beam`` best go on to the next step.  The search ends when no
landing is kept; each of the longest paths found is checked with
:func:`robustjump.core.windowcheck.check_window` (the continuous state sampled every
``check_resolution`` seconds must stay in the set and the box) and the one with the longest
verified prefix is returned, cut to that prefix.  Its length is a lower bound on the longest
window (a real input sequence achieves it), the kernel's ``bound_steps`` an upper bound.

Along a periodic coordinate of the grid the path is continuous (unwrapped): its states may
leave the grid box through one face, their cells are found modulo the period.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks, integrate
from robustjump.core.io import to_jsonable
from robustjump.core.maneuver import Maneuver, input_bounds
from robustjump.core.record import Record
from robustjump.core.viability import ViabilityResult
from robustjump.core.windowcheck import check_window
from robustjump.errors import ConfigError, DimensionError, InfeasibleError

__all__ = ["KernelPath", "candidate_inputs", "kernel_path", "shooting_path", "cell_depth",
           "smooth_depth", "path_box"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class KernelPath(Record):
    """A window read off a grid viability kernel and verified on the nonlinear model.

    Attributes
    ----------
    x0 : ndarray, shape (n,)
        First state (the centre of the start cell).
    u : ndarray, shape (N, m)
        Inputs, each held for ``dt``; ``N = verified_steps``.
    states : ndarray, shape (N + 1, n)
        RK4 states at the control instants (continuous along periodic coordinates).
    dt : float
        Control step, s.
    verified_steps : int
        Every sampled continuous state of ``[0, N dt]`` is in the goal preimage and the box
        (:func:`~robustjump.core.windowcheck.check_window`).
    search_steps : int
        Length of the searched path before the continuous check cut it.
    depths : tuple of int
        Kernel depth of the cell of every state of the window.
    start_depth : int
        Depth of the start cell.
    bound_steps : int
        The kernel's upper bound.
    starts_tried : int
        Start cells simulated.
    box : ndarray, shape (2, n)
        The box the continuous check used (:func:`path_box` of the searched path).
    timing : dict
        Seconds: ``search``, ``check``, ``total``.
    """

    x0: FloatArray
    u: FloatArray
    states: FloatArray
    dt: float
    verified_steps: int
    search_steps: int
    depths: tuple[int, ...]
    start_depth: int
    bound_steps: int
    starts_tried: int
    box: FloatArray
    timing: dict[str, float] = field(default_factory=dict)

    @property
    def ratio_to_bound(self) -> float:
        """``verified_steps / bound_steps`` (1 when the bound is 0)."""
        return 1.0 if self.bound_steps <= 0 else self.verified_steps / self.bound_steps

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field."""
        return to_jsonable({
            "x0": self.x0,
            "u": self.u,
            "states": self.states,
            "dt": self.dt,
            "verified_steps": self.verified_steps,
            "search_steps": self.search_steps,
            "depths": list(self.depths),
            "start_depth": self.start_depth,
            "bound_steps": self.bound_steps,
            "starts_tried": self.starts_tried,
            "box": self.box,
            "timing": self.timing,
        })

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> KernelPath:
        """Inverse of :meth:`to_dict`."""
        x0 = np.asarray(data["x0"], float)
        u = np.asarray(data["u"], float)
        return cls(
            x0=x0,
            u=u.reshape(u.shape[0], -1) if u.size else u.reshape(0, 1),
            states=np.asarray(data["states"], float).reshape(-1, x0.size),
            dt=float(data["dt"]),
            verified_steps=int(data["verified_steps"]),
            search_steps=int(data["search_steps"]),
            depths=tuple(int(v) for v in data["depths"]),
            start_depth=int(data["start_depth"]),
            bound_steps=int(data["bound_steps"]),
            starts_tried=int(data["starts_tried"]),
            box=np.asarray(data["box"], float),
            timing={str(k): float(v) for k, v in data.get("timing", {}).items()},
        )


def candidate_inputs(system: Maneuver, levels: int) -> FloatArray:
    """``levels`` evenly spaced values per input over its bounds, every combination.

    Returns
    -------
    ndarray, shape (levels ** m, m)
        The bounds themselves are included.
    """
    checks.maneuver(system, "system")
    lo, hi = input_bounds(system)
    levels = checks.integer(levels, "levels", minimum=2,
                            maximum=max(2, int(1e7 ** (1.0 / max(lo.size, 1)))))
    axes = [np.linspace(lo[i], hi[i], levels) for i in range(lo.size)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, lo.size)


def cell_depth(kernel: ViabilityResult, depth_grid: NDArray[np.int64], x: FloatArray
               ) -> NDArray[np.int64]:
    """Kernel depth of the cells holding the states ``x`` (shape (..., 2)).

    ``-1`` outside ``V_0`` and outside the box along a non-periodic coordinate; along a
    periodic one the cell is found modulo the period.
    """
    checks.instance(kernel, "kernel", ViabilityResult)
    out = np.full(x.shape[:-1], -1, dtype=np.int64)
    idx = []
    inside = np.ones(x.shape[:-1], dtype=bool)
    for a in range(2):
        lo = kernel.box[0, a]
        n = kernel.resolution[a]
        i = np.floor((x[..., a] - lo) / kernel.cell_size[a]).astype(np.int64)
        if kernel.periodic[a] is not None:
            i = np.mod(i, n)
        else:
            inside &= (i >= 0) & (i < n)
            i = np.clip(i, 0, n - 1)
        idx.append(i)
    out[inside] = depth_grid[idx[0][inside], idx[1][inside]]
    return out


def smooth_depth(kernel: ViabilityResult, depth_grid: NDArray[np.int64], x: FloatArray
                 ) -> FloatArray:
    """Kernel depth interpolated bilinearly between cell centres at the states ``x``.

    Cells outside ``V_0`` (and outside a non-periodic box) count as depth ``-1``; along a
    periodic coordinate the neighbours wrap.  Used to rank states of the same cell depth:
    nearer deeper cells, farther from the set's edge.
    """
    checks.instance(kernel, "kernel", ViabilityResult)
    frac = []
    lo_idx = []
    for a in range(2):
        f = (x[..., a] - kernel.box[0, a]) / kernel.cell_size[a] - 0.5
        i = np.floor(f).astype(np.int64)
        frac.append(f - i)
        lo_idx.append(i)
    out = np.zeros(x.shape[:-1])
    for da in (0, 1):
        for db in (0, 1):
            w = (frac[0] if da else 1.0 - frac[0]) * (frac[1] if db else 1.0 - frac[1])
            ij = []
            inside = np.ones(x.shape[:-1], dtype=bool)
            for a, d in ((0, da), (1, db)):
                n = kernel.resolution[a]
                i = lo_idx[a] + d
                if kernel.periodic[a] is not None:
                    i = np.mod(i, n)
                else:
                    inside &= (i >= 0) & (i < n)
                    i = np.clip(i, 0, n - 1)
                ij.append(i)
            val = np.where(inside, depth_grid[ij[0], ij[1]], -1)
            out += w * val
    return out


def path_box(kernel: ViabilityResult, states: ArrayLike) -> FloatArray:
    """The box of a path through ``states`` (shape (k, 2)): the kernel's box, along a
    periodic coordinate the states' range widened by one period on either side."""
    checks.instance(kernel, "kernel", ViabilityResult)
    x = np.asarray(states, dtype=float).reshape(-1, 2)
    box = np.array(kernel.box, dtype=float, copy=True)
    for a, p in enumerate(kernel.periodic):
        if p is not None:
            box[:, a] = [x[:, a].min() - p, x[:, a].max() + p]
    return box


def _beam(
    system: Maneuver, kernel: ViabilityResult, grid: NDArray[np.int64], starts: FloatArray,
    inputs: FloatArray, width: int, substeps: int, tol: float, max_steps: int,
    between: FloatArray,
) -> list[tuple[int, FloatArray, FloatArray]]:
    """Beam search from the starts; the longest paths as (start index, inputs, states).

    Every level expands each kept state by every candidate input, drops the landings outside
    the goal preimage (exact margin) or outside ``V_0``, keeps the best landing per grid cell
    (by :func:`smooth_depth`) and of those the ``width`` best.  Paths of the last
    non-empty level are returned, best first.
    """
    n = starts.shape[1]
    K = inputs.shape[0]
    dt = kernel.dt
    x = starts.copy()
    g = np.asarray(system.goal_margin(x), dtype=float)
    key = smooth_depth(kernel, grid, x)
    root = np.arange(x.shape[0])
    parents: list[NDArray[np.int64]] = []
    chosen: list[NDArray[np.int64]] = []
    levels: list[FloatArray] = [x]
    for _ in range(max_steps):
        nxt = np.asarray(integrate.step(
            system, np.repeat(x, K, axis=0), np.tile(inputs, (x.shape[0], 1)), dt, substeps
        ))
        g = np.asarray(system.goal_margin(nxt), dtype=float)
        depth = cell_depth(kernel, grid, nxt)
        ok = (g <= -tol) & (depth >= 0)
        for frac in between:
            # the continuous state inside the interval must stay in the preimage too
            mid = np.asarray(integrate.step(
                system, np.repeat(x, K, axis=0), np.tile(inputs, (x.shape[0], 1)),
                frac * dt, substeps,
            ))
            ok &= np.asarray(system.goal_margin(mid), dtype=float) <= -tol
        if not ok.any():
            break
        cand = np.nonzero(ok)[0]
        k_c = smooth_depth(kernel, grid, nxt[cand])
        # one landing per grid cell (the best), then the best `width` cells
        cells = np.floor((nxt[cand] - kernel.box[0]) / np.asarray(kernel.cell_size))
        order = np.argsort(-k_c, kind="stable")
        _, first = np.unique(cells[order], axis=0, return_index=True)
        keep = order[np.sort(first)]
        keep = keep[np.argsort(-k_c[keep], kind="stable")][:width]
        sel = cand[keep]
        parents.append(sel // K)
        chosen.append(sel % K)
        x = nxt[sel]
        key = k_c[keep]
        levels.append(x)
    out = []
    for j in np.argsort(-key, kind="stable"):
        idx = int(j)
        u_rows: list[int] = []
        states = [levels[-1][idx]]
        for lev in range(len(parents) - 1, -1, -1):
            u_rows.append(int(chosen[lev][idx]))
            idx = int(parents[lev][idx])
            states.append(levels[lev][idx])
        u = inputs[u_rows[::-1]] if u_rows else np.zeros((0, inputs.shape[1]))
        out.append((int(root[idx]), u, np.array(states[::-1]).reshape(-1, n)))
    return out


def kernel_path(
    system: Maneuver,
    kernel: ViabilityResult,
    *,
    starts: int = 16,
    levels: int = 11,
    beam: int = 64,
    candidates: int = 8,
    samples: int = 7,
    substeps: int = 4,
    check_resolution: float = 1e-4,
    tol: float = 1e-9,
    start_states: ArrayLike | None = None,
) -> KernelPath:
    """A window of the nonlinear system read off a grid kernel (module notes).

    Parameters
    ----------
    system : Maneuver
        The two-state system of the kernel.
    kernel : ViabilityResult
        A grid kernel with its per-cell ``depth`` (as
        :func:`~robustjump.core.viability.viability_kernel` returns it; not one read back
        by ``from_dict``).
    starts : int
        Start cells tried: the deepest ones (deepest first, then the largest goal-margin
        headroom at the centre).
    levels : int
        Candidate input values per input coordinate (:func:`candidate_inputs`).
    beam : int
        Landing states kept per step (1: the greedy path of each start).
    candidates : int
        Longest paths checked on the continuous model (the best verified one is kept).
    samples : int
        States inside each control interval (evenly spaced) whose exact goal margin the
        search checks beside the landing state.
    substeps : int
        RK4 steps per control step.
    check_resolution : float
        Sampling step of the continuous check, s.
    tol : float
        Required goal margin (``goal_margin <= -tol``) at every checked state.
    start_states : array_like, shape (k, 2), optional
        Further start states to try beside the deepest cells.

    Returns
    -------
    KernelPath
        The path with the longest verified prefix (ties: the deeper start).

    Raises
    ------
    DimensionError
        If the system does not have two states.
    InfeasibleError
        If the kernel is empty or no start state is verified inside the preimage.
    """
    checks.maneuver(system, "system")
    checks.instance(kernel, "kernel", ViabilityResult)
    t0 = time.perf_counter()
    if int(system.state_dim) != 2:
        raise DimensionError(f"kernel_path needs a system with 2 states, got {system.state_dim}")
    if kernel.cell_index is None or kernel.depth is None:
        raise ConfigError("kernel_path needs the kernel's per-cell depth (not kept by from_dict)")
    starts = checks.integer(starts, "starts", minimum=1)
    beam = checks.integer(beam, "beam", minimum=1)
    candidates = checks.integer(candidates, "candidates", minimum=1)
    samples = checks.integer(samples, "samples", minimum=0)
    substeps = checks.integer(substeps, "substeps", minimum=1)
    check_resolution = checks.positive(check_resolution, "check_resolution")
    tol = checks.non_negative(tol, "tol")
    inputs = candidate_inputs(system, levels)
    if kernel.depth.size == 0:
        raise InfeasibleError("the viability kernel is empty: no state can be held in the set",
                              reason="empty_kernel", longest_feasible=None)
    grid = kernel.depth_grid()
    centres = np.stack([
        kernel.box[0, a] + (kernel.cell_index[:, a] + 0.5) * kernel.cell_size[a]
        for a in range(2)
    ], axis=1)
    # deepest cells first; among equally deep, the largest headroom at the centre
    g0 = np.asarray(system.goal_margin(centres), dtype=float)
    order = np.lexsort((g0, -kernel.depth))
    chosen = [i for i in order if g0[i] <= -tol][:starts]
    pts = centres[chosen]
    if start_states is not None:
        extra = np.asarray(start_states, dtype=float).reshape(-1, 2)
        pts = np.concatenate([pts, extra])
    if pts.shape[0] == 0:
        raise InfeasibleError("no kernel cell centre lies in the goal preimage",
                              reason="init_outside", longest_feasible=None)
    horizon = max(1, kernel.bound_steps + 2)
    between = np.arange(1, samples + 1) / (samples + 1)
    paths = _beam(system, kernel, grid, pts, inputs, beam, substeps, tol, horizon, between)
    t1 = time.perf_counter()
    best: tuple[int, int, FloatArray, FloatArray] | None = None
    for root, u, X in paths[:candidates]:
        chk = check_window(system, pts[root], u, kernel.dt, path_box(kernel, X),
                           resolution=check_resolution, tol=tol, substeps=substeps)
        if best is None or chk.verified_steps > best[0]:
            best = (chk.verified_steps, root, u, X)
        if chk.ok:
            break
    t2 = time.perf_counter()
    assert best is not None
    v, s, u, X = best
    if v < 0:
        raise InfeasibleError("no start state of the kernel passed the continuous check",
                              reason="verification", longest_feasible=None)
    return _verified_path(kernel, grid, pts[s], u, X, v, int(u.shape[0]), int(pts.shape[0]),
                          {"search": t1 - t0, "check": t2 - t1, "total": t2 - t0})


def _verified_path(
    kernel: ViabilityResult, grid: NDArray[np.int64], x0: FloatArray, u: FloatArray,
    X: FloatArray, verified: int, search_steps: int, starts_tried: int,
    timing: dict[str, float],
) -> KernelPath:
    """The :class:`KernelPath` of a searched path ``(x0, u, X)`` cut to its verified prefix."""
    states = X[: verified + 1].copy()
    return KernelPath(
        x0=np.array(x0, dtype=float),
        u=u[:verified].copy(),
        states=states,
        dt=kernel.dt,
        verified_steps=verified,
        search_steps=search_steps,
        depths=tuple(int(d) for d in cell_depth(kernel, grid, states)),
        start_depth=int(cell_depth(kernel, grid, np.asarray(x0, dtype=float)[None, :])[0]),
        bound_steps=kernel.bound_steps,
        starts_tried=starts_tried,
        box=path_box(kernel, X),
        timing=timing,
    )


def shooting_path(
    system: Maneuver,
    kernel: ViabilityResult,
    *,
    count: int = 2000,
    levels: int = 9,
    shallower: int = 3,
    samples: int = 4,
    substeps: int = 4,
    check_resolution: float = 1e-4,
    tol: float = 1e-9,
    seed: int = 0,
) -> KernelPath:
    """A window found by shooting held inputs from many states of the deep kernel cells.

    A second read-off beside :func:`kernel_path`, which follows the kernel's depth from
    cell centres: the grid over-approximates, so the best start is not always at the
    centre of a deepest cell.  Here ``count`` start states are drawn (seeded, uniformly
    within their cells) from the cells of depth at least ``bound_steps - shallower``, every
    one is simulated under each of ``levels`` constant inputs across the bounds (the
    vertices of the input box and points between), and its continuous stay in the goal
    preimage is counted in whole steps (exact goal margin at ``samples`` instants inside
    every step).  The longest is checked with
    :func:`~robustjump.core.windowcheck.check_window` and cut to its verified prefix.

    Parameters
    ----------
    system : Maneuver
        The two-state system of the kernel.
    kernel : ViabilityResult
        A grid kernel with its per-cell ``depth``.
    count : int
        Start states drawn.
    levels : int
        Constant inputs tried per start (:func:`candidate_inputs`).
    shallower : int
        Cells down to this many steps below the deepest supply start states.
    samples : int
        Instants inside each step at which the goal margin is checked.
    substeps : int
        RK4 steps per control step (and per sample).
    check_resolution, tol : float
        Settings of the final continuous check.
    seed : int
        Seed of the start states.

    Returns
    -------
    KernelPath
        ``starts_tried`` is ``count``; ``search_steps`` the longest stay the shooting
        counted.
    """
    checks.maneuver(system, "system")
    checks.instance(kernel, "kernel", ViabilityResult)
    t0 = time.perf_counter()
    count = checks.integer(count, "count", minimum=1)
    shallower = checks.integer(shallower, "shallower", minimum=0)
    samples = checks.integer(samples, "samples", minimum=0)
    depth = np.asarray(kernel.depth)
    if kernel.bound_steps < 1 or depth.size == 0:
        raise InfeasibleError("the kernel holds no window to shoot for", reason="empty_kernel",
                              longest_feasible=None)
    cells = np.asarray(kernel.cell_index)
    pick = np.nonzero(depth >= max(1, kernel.bound_steps - shallower))[0]
    rng = np.random.default_rng(seed)
    chosen = rng.choice(pick, size=count, replace=pick.size < count)
    lo = np.asarray(kernel.box, dtype=float)[0]
    size = np.asarray(kernel.cell_size, dtype=float)
    starts = lo + (cells[chosen] + rng.random((count, 2))) * size
    inputs = candidate_inputs(system, levels)
    horizon = kernel.bound_steps + 2
    h = kernel.dt / (samples + 1)
    best = (-1, 0, inputs[0])
    for u in inputs:
        x = starts.copy()
        alive = np.asarray(system.goal_margin(x), dtype=float) < -tol
        steps = np.zeros(count, dtype=np.int64)
        held = np.broadcast_to(u, (count, u.size))
        for _ in range(horizon):
            for _ in range(samples + 1):
                x = np.asarray(integrate.step(system, x, held, h, substeps))
                alive &= np.asarray(system.goal_margin(x), dtype=float) < -tol
            if not alive.any():
                break
            steps += alive
        i = int(np.argmax(steps))
        if steps[i] > best[0]:
            best = (int(steps[i]), i, u)
    n, i, u = best
    x0 = starts[i].copy()
    uu = np.repeat(u[None, :], max(n, 1), axis=0)
    X = np.asarray(integrate.rollout(system, x0, uu, kernel.dt, substeps))
    t1 = time.perf_counter()
    chk = check_window(system, x0, uu, kernel.dt, path_box(kernel, X),
                       resolution=check_resolution, tol=tol, substeps=substeps)
    v = chk.verified_steps
    if v < 0:
        raise InfeasibleError("no shot start state passed the continuous check",
                              reason="verification", longest_feasible=None)
    t2 = time.perf_counter()
    return _verified_path(kernel, kernel.depth_grid(), x0, uu, X, v, n, count,
                          {"search": t1 - t0, "check": t2 - t1, "total": t2 - t0})


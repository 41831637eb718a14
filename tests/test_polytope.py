"""Polytope value type: closed forms first, scipy's Qhull as the oracle for vertices."""

import json

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from robustjump import DimensionError, Polytope, RegionError
from robustjump.core.polytope import clip_polygon, convex_hull_2d


def signed_area(V):
    x, y = V[:, 0], V[:, 1]
    return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)


# --------------------------------------------------------------------------- validation
def test_validation_names_the_array():
    with pytest.raises(DimensionError, match="F must be a 2-D array"):
        Polytope(np.ones(3), np.ones(3))
    with pytest.raises(DimensionError, match=r"g must have shape \(2,\)"):
        Polytope(np.ones((2, 2)), np.ones(3))
    with pytest.raises(DimensionError, match="g must contain only finite"):
        Polytope(np.ones((2, 2)), [1.0, np.inf])
    P = Polytope.from_box([0, 0], [1, 1])
    assert P.dim == 2 and P.n_constraints == 4
    assert not P.F.flags.writeable
    with pytest.raises(DimensionError, match="x must have last dimension 2"):
        P.contains(np.zeros(3))


def test_contains_broadcasts():
    P = Polytope.from_box([0, 0], [2, 1])
    pts = np.array([[[0.5, 0.5], [3.0, 0.0]], [[2.0, 1.0], [2.0, 1.0 + 1e-6]]])
    np.testing.assert_array_equal(P.contains(pts), [[True, False], [True, False]])
    assert P.contains([1.0, 1.0 + 1e-10])
    assert not P.contains([1.0, 1.0 + 1e-10], tol=0.0)
    assert P.residual([1.0, 0.5]) == pytest.approx(-0.5)


# --------------------------------------------------------------------------- closed forms
def test_box_and_triangle_closed_forms():
    P = Polytope.from_box([0, 0], [2, 1])
    V = P.vertices()
    assert V.shape == (4, 2) and signed_area(V) > 0
    assert {tuple(v) for v in np.round(V, 12) + 0.0} == {(0, 0), (2, 0), (2, 1), (0, 1)}
    assert P.area() == pytest.approx(2.0)
    center, radius = P.chebyshev_center()
    assert radius == pytest.approx(0.5)
    assert 0.5 - 1e-9 <= center[0] <= 1.5 + 1e-9 and center[1] == pytest.approx(0.5)
    # right triangle with legs 3, 4: inradius (3 + 4 - 5) / 2 = 1, centre (1, 1)
    T = Polytope.from_vertices([[0, 0], [3, 0], [0, 4]])
    c, r = T.chebyshev_center()
    assert r == pytest.approx(1.0) and np.allclose(c, [1.0, 1.0])
    assert T.area() == pytest.approx(6.0)


def test_emptiness_and_boundedness():
    assert Polytope.from_box([0, 0, 0], [1, 1, 1]).is_bounded()
    half = Polytope([[1.0, 0.0]], [1.0])
    slab = Polytope([[1.0, 0.0], [-1.0, 0.0]], [1.0, 1.0])
    empty = Polytope([[1.0, 0.0], [-1.0, 0.0]], [0.0, -1.0])
    open_cube = Polytope(np.vstack([np.eye(3), -np.eye(3)])[:-1], np.ones(5))
    assert not half.is_empty() and not half.is_bounded()
    assert not slab.is_bounded()
    assert slab.chebyshev_center()[1] == pytest.approx(1.0)
    assert not open_cube.is_bounded()
    assert empty.is_empty() and empty.is_bounded()
    with pytest.raises(RegionError, match="empty"):
        empty.chebyshev_center()
    with pytest.raises(RegionError, match="unbounded"):
        half.chebyshev_center()
    with pytest.raises(RegionError, match="unbounded"):
        half.vertices()
    assert empty.vertices().shape == (0, 2)
    # a zero row with negative right-hand side empties the set
    assert Polytope([[0.0, 0.0], [1.0, 0.0]], [-1.0, 1.0]).is_empty()


def test_flat_polytopes():
    seg = Polytope.from_vertices([[0, 0], [1, 1], [2, 2]])
    assert seg.vertices().shape == (2, 2)
    assert not seg.is_empty() and seg.area() == 0.0
    assert seg.chebyshev_center()[1] == 0.0
    assert seg.contains([1.5, 1.5]) and not seg.contains([1.5, 1.6])
    pt = Polytope.from_vertices([[1.0, 2.0]] * 3)
    np.testing.assert_allclose(pt.vertices(), [[1.0, 2.0]])


@pytest.mark.parametrize("seed", range(5))
def test_vertices_match_qhull(seed):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(30, 2)) * rng.uniform(0.1, 10)
    P = Polytope.from_vertices(pts)
    hull = ConvexHull(pts)
    ref = pts[hull.vertices]  # counter-clockwise in 2-D
    V = P.vertices()
    assert V.shape == ref.shape
    start = int(np.argmin(np.linalg.norm(ref - V[0], axis=1)))
    np.testing.assert_allclose(np.roll(ref, -start, axis=0), V, atol=1e-9)
    assert P.area() == pytest.approx(hull.volume, rel=1e-12)
    assert np.all(P.contains(pts, tol=1e-9))


def test_vertices_only_in_2d():
    with pytest.raises(DimensionError, match="2-D polytopes only"):
        Polytope.from_box([0, 0, 0], [1, 1, 1]).vertices()
    with pytest.raises(DimensionError, match=r"V must have shape \(k, 2\)"):
        Polytope.from_vertices(np.zeros((4, 3)))


# --------------------------------------------------------------------------- transformations
def test_translate_and_scale():
    P = Polytope.from_vertices([[0, 0], [3, 0], [0, 4]])
    np.testing.assert_allclose(
        np.sort(P.translate([1, -1]).vertices(), axis=0),
        np.sort(P.vertices() + [1, -1], axis=0), atol=1e-12,
    )
    a = np.array([1.0, 1.0])
    S = P.scale(0.5, a)
    np.testing.assert_allclose(
        np.sort(S.vertices(), axis=0), np.sort(a + 0.5 * (P.vertices() - a), axis=0),
        atol=1e-12,
    )
    assert S.area() == pytest.approx(P.area() / 4)
    np.testing.assert_allclose(P.scale(0.0, a).vertices(), [a], atol=1e-9)
    with pytest.raises(RegionError, match="gamma must be"):
        P.scale(-1.0, a)
    both = P.intersect(Polytope.from_box([0, 0], [1, 1]))
    assert both.area() == pytest.approx(1.0)


def test_remove_redundant_keeps_the_set():
    P = Polytope.from_box([0, 0], [1, 1])
    F = np.vstack([P.F, [[1.0, 1.0]], 3.0 * P.F[:1], [[1.0, 0.0]]])
    g = np.concatenate([P.g, [5.0], 3.0 * P.g[:1], [2.0]])
    Q = Polytope(F, g).remove_redundant()
    assert Q.n_constraints == 4
    np.testing.assert_allclose(np.sort(Q.vertices(), axis=0), np.sort(P.vertices(), axis=0))
    cube = Polytope(np.vstack([np.eye(3), -np.eye(3), [[1, 1, 1]]]), np.r_[np.ones(6), 10.0])
    assert cube.remove_redundant().n_constraints == 6


def test_from_box_errors_and_round_trip():
    with pytest.raises(RegionError, match=r"lo\[1\] = 2.0 exceeds hi\[1\] = 1.0"):
        Polytope.from_box([0, 2], [1, 1])
    P = Polytope.from_vertices([[0, 0], [3, 0], [0, 4]])
    back = Polytope.from_dict(json.loads(json.dumps(P.to_dict())))
    assert back == P


# --------------------------------------------------------------------------- polygon helpers
def test_clip_polygon_handles_degenerate_cases():
    square = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    out = clip_polygon(square, np.array([1.0, 1.0]) / np.sqrt(2), 1 / np.sqrt(2), 1e-12)
    np.testing.assert_allclose(out, [[0, 0], [1, 0], [0, 1]], atol=1e-12)
    seg = np.array([[0.0, 0.0], [2.0, 0.0]])
    np.testing.assert_allclose(clip_polygon(seg, np.array([1.0, 0.0]), 1.0, 1e-12),
                               [[0, 0], [1, 0]])
    assert clip_polygon(seg, np.array([1.0, 0.0]), -1.0, 1e-12).shape == (0, 2)
    point = np.array([[0.5, 0.5]])
    assert clip_polygon(point, np.array([1.0, 0.0]), 0.5, 1e-12).shape == (1, 2)
    hull = convex_hull_2d(np.array([[0, 0], [1, 0], [2, 0], [1, 1e-15]]), 1e-12)
    np.testing.assert_allclose(hull, [[0, 0], [2, 0]])

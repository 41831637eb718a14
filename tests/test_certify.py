"""Certification of polytopes in any state dimension, on a 4-state system."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robustjump.core.certify import Certificate, boundary_samples, bounding_box, certify_polytope
from robustjump.core.maneuver import check_maneuver
from robustjump.core.polytope import Polytope


class PlanarThrow:
    """A point mass in the plane, pushed by a bounded force, released at a commanded instant.

    State ``(px, py, vx, vy)``, input the force per unit mass.  After release it coasts for
    ``T`` seconds (no gravity); it succeeds when it lands within ``radius`` of ``target``:
    ``m(x) = |p + T v - target| - radius``.  ``m`` is 1-Lipschitz in ``p + T v``, so over a
    box the half-widths add at most ``h_p + T h_v`` per axis (the weights).
    """

    state_dim = 4
    input_dim = 2
    angle_coordinates: tuple[int, ...] = ()
    state_names = ("px", "py", "vx", "vy")
    state_units = ("m", "m", "m/s", "m/s")
    input_names = ("ax", "ay")
    input_units = ("m/s^2", "m/s^2")
    input_lower = np.array([-1.0, -1.0])
    input_upper = np.array([1.0, 1.0])

    def __init__(self, T=1.0, target=(1.0, 0.5), radius=0.2):
        self.T, self.target, self.radius = T, np.asarray(target, float), radius

    def dynamics(self, x, u):
        x, u = np.asarray(x, float), np.asarray(u, float)
        return np.concatenate(np.broadcast_arrays(x[..., 2:], u), axis=-1)

    def jacobians(self, x, u):
        A = np.zeros((4, 4))
        A[0, 2] = A[1, 3] = 1.0
        B = np.zeros((4, 2))
        B[2, 0] = B[3, 1] = 1.0
        return A, B

    def goal_margin(self, x):
        x = np.asarray(x, float)
        land = x[..., :2] + self.T * x[..., 2:]
        return np.linalg.norm(land - self.target, axis=-1) - self.radius

    def margin_upper_bound(self, centres, half_widths):
        h = np.asarray(half_widths, float)
        weights = np.concatenate([h[:, :2], self.T * h[:, 2:]], axis=1)
        return self.goal_margin(centres) + weights.sum(axis=1), weights

    def margin_lower_bound(self, centres, half_widths):
        upper, weights = self.margin_upper_bound(centres, half_widths)
        return upper - 2.0 * weights.sum(axis=1)

    def after_transition(self, x, t):
        x, t = np.asarray(x, float), np.asarray(t, float)
        return (x[:2] + t[:, None] * x[2:])[:, None, :]


SYSTEM = PlanarThrow()
# a state that lands on the target: p + T v = target
CENTRE = np.array([0.4, 0.1, 0.6, 0.4])


def _random_polytope(rng, centre, size, facets=12):
    """A random bounded polytope around ``centre``: tangent planes of a sphere of ``size``."""
    d = rng.normal(size=(facets, 4))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    F = np.vstack([d, np.eye(4), -np.eye(4)])
    g = np.concatenate([size * rng.uniform(0.5, 1.0, facets), np.full(8, size)]) + F @ centre
    return Polytope(F, g)


def _points_in(poly, rng, k):
    lo, hi = bounding_box(poly)
    pts = rng.uniform(lo, hi, size=(40 * k, 4))
    return pts[poly.contains(pts, tol=0.0)][:k]


def test_the_four_state_system_is_a_maneuver():
    check_maneuver(SYSTEM, CENTRE)
    assert SYSTEM.goal_margin(CENTRE) == pytest.approx(-SYSTEM.radius)


def test_bounding_box_and_boundary_samples_in_four_dimensions():
    rng = np.random.default_rng(3)
    poly = _random_polytope(rng, CENTRE, 0.05)
    lo, hi = bounding_box(poly)
    pts = _points_in(poly, rng, 2000)
    assert np.all(pts >= lo - 1e-12) and np.all(pts <= hi + 1e-12)
    b = boundary_samples(poly, count=300)
    assert b.shape[0] >= 300 and b.shape[1] == 4
    res = poly.residual(b)
    assert np.all(np.abs(res) < 1e-9)  # on the boundary: one facet tight, none violated
    # the vertices are among the samples, and the box is tight around them
    np.testing.assert_allclose(b.min(axis=0), lo, atol=1e-9)
    np.testing.assert_allclose(b.max(axis=0), hi, atol=1e-9)


def test_small_polytope_inside_the_goal_is_certified():
    rng = np.random.default_rng(0)
    # the landing point moves by at most |dp| + T |dv| <= 4 * 0.02 * sqrt(2) < 0.2
    poly = _random_polytope(rng, CENTRE, 0.02)
    cert = certify_polytope(SYSTEM, poly, initial_cells=4)
    assert cert.certified, cert.describe()
    assert 0.0 < cert.margin_lower_bound <= cert.min_sampled_margin
    pts = _points_in(poly, rng, 3000)
    true = -SYSTEM.goal_margin(pts)
    assert true.min() >= cert.margin_lower_bound - 1e-12
    assert len(cert.lipschitz) == 4 and len(cert.finest_spacing) == 4
    back = Certificate.from_dict(json.loads(json.dumps(cert.to_dict())))
    assert back == cert


def test_polytope_leaving_the_goal_is_rejected_with_a_counterexample():
    rng = np.random.default_rng(1)
    poly = _random_polytope(rng, CENTRE, 0.3)
    cert = certify_polytope(SYSTEM, poly, initial_cells=4)
    assert not cert.certified and cert.reason == "counterexample"
    worst = np.asarray(cert.worst_point)
    assert worst.shape == (4,)
    assert poly.contains(worst, tol=1e-9)
    assert SYSTEM.goal_margin(worst) > 0.0  # a real point of the polytope that misses
    assert -SYSTEM.goal_margin(worst) == pytest.approx(cert.min_sampled_margin, abs=1e-12)


def test_polytope_over_a_hole_of_the_goal_is_rejected():
    # the goal is an annulus of landing points (0.05 to 0.15 from the target); the box's
    # landing points reach into the hole around the target
    class Ring(PlanarThrow):
        def goal_margin(self, x):
            r = -super().goal_margin(x) - self.radius  # -(distance to target)
            return np.abs(-r - 0.1) - 0.05

        def margin_upper_bound(self, centres, half_widths):
            h = np.asarray(half_widths, float)
            weights = np.concatenate([h[:, :2], self.T * h[:, 2:]], axis=1)
            return self.goal_margin(centres) + weights.sum(axis=1), weights

    ring = Ring()
    box = Polytope.from_box(CENTRE - [0.03, 0.03, 0.0, 0.0], CENTRE + [0.03, 0.03, 0.0, 0.0]
                            + [0.0, 0.0, 0.1, 0.1])
    cert = certify_polytope(ring, box, initial_cells=4)
    assert not cert.certified
    assert ring.goal_margin(np.asarray(cert.worst_point)) > 0.0


def test_dimension_of_the_polytope_must_match_the_system():
    from robustjump.errors import DimensionError

    with pytest.raises(DimensionError, match="4-D"):
        certify_polytope(SYSTEM, Polytope.from_box(np.zeros(2), np.ones(2)))

"""Certification of polytopes in any state dimension, on a 4-state system."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest
from fourstate import PointMassTarget

from robustjump.core.certify import (
    Certificate,
    boundary_samples,
    bounding_box,
    certify_polytope,
    polytope_vertices,
)
from robustjump.core.maneuver import check_maneuver
from robustjump.core.polytope import Polytope
from robustjump.core.subset import ConvexSubsetResult, convex_subset, robust_window
from robustjump.errors import DimensionError, RegionError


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

    def goal_constraints(self, x):
        # one smooth constraint, the margin itself, linearised at x
        x = np.asarray(x, float)
        off = x[..., :2] + self.T * x[..., 2:] - self.target
        e = off / np.maximum(np.linalg.norm(off, axis=-1, keepdims=True), 1e-300)
        grad = np.concatenate([e, self.T * e], axis=-1)
        return self.goal_margin(x)[..., None], grad[..., None, :]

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


@pytest.mark.parametrize("n", [3, 4, 5])
def test_vertices_of_boxes_and_a_box_too_elongated_for_qhull(n):
    box = Polytope(np.vstack([np.eye(n), -np.eye(n)]), np.ones(2 * n))
    V = polytope_vertices(box, np.zeros(n))
    assert V.shape == (2**n, n)
    np.testing.assert_allclose(np.sort(np.abs(V).ravel()), 1.0, atol=1e-12)
    long = Polytope(box.F, np.r_[1e300, np.ones(n - 1), 1e300, np.ones(n - 1)])
    with pytest.raises(RegionError, match="too thin or too elongated"):
        polytope_vertices(long, np.zeros(n))
    with pytest.raises(DimensionError):
        polytope_vertices(box, np.zeros(n + 1))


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


# ----------------------------------------------------------------- the shared 4-state system
@dataclass(frozen=True)
class _Settings:
    """``[region]``-like settings for a four-state box."""

    F: tuple = ()
    g: tuple = ()
    grid: tuple = (5, 5, 5, 5)
    obstacle_margin: float = 0.05
    metric_axes: tuple = ("preimage", "flow0")
    stretches: tuple = (3.0,)
    seed_shifts: tuple = (0.0,)
    max_iterations: tuple = (3,)
    shrink: float = 0.9
    max_shrinks: int = 20


def _on_target(system: PointMassTarget) -> np.ndarray:
    """A state whose ball lands on the target."""
    T, g = system.flight_time, system.gravity
    p = np.array([0.5, 0.2])
    v = (np.asarray(system.target) - p + [0.0, 0.5 * g * T * T]) / T
    return np.concatenate([p, v])


def test_certification_of_the_point_mass_maneuver():
    system = PointMassTarget()
    x0 = _on_target(system)
    assert system.goal_margin(x0) == pytest.approx(-system.radius)
    rng = np.random.default_rng(5)
    good = _random_polytope(rng, x0, 0.03)
    cert = certify_polytope(system, good, initial_cells=4)
    assert cert.certified, cert.describe()
    pts = _points_in(good, rng, 2000)
    assert (-system.goal_margin(pts)).min() >= cert.margin_lower_bound
    bad = _random_polytope(rng, x0, 0.4)
    cert = certify_polytope(system, bad, initial_cells=4)
    assert not cert.certified and cert.reason == "counterexample"
    assert system.goal_margin(np.asarray(cert.worst_point)) > 0.0


def test_convex_subset_of_a_four_state_maneuver():
    system = PointMassTarget()
    x0 = _on_target(system)
    half = np.array([0.2, 0.2, 0.4, 0.4])
    res = convex_subset(system, x0, half, _Settings(), 0.02, 60,
                        certify_options={"initial_cells": 4})
    P = res.polytope
    assert P.dim == 4 and P.contains(x0, tol=0.0)
    assert res.certificate.certified and res.certificate.margin_lower_bound > 0.0
    lo, hi = bounding_box(P)
    assert np.all(lo >= x0 - half - 1e-9) and np.all(hi <= x0 + half + 1e-9)
    pts = _points_in(P, np.random.default_rng(6), 2000)
    assert pts.shape[0] > 200
    assert np.all(system.goal_margin(pts) < 0.0)  # an independent check of the certificate
    steps, sol = robust_window(system, P, x0, 0.02, 60)
    assert steps == res.window_steps > 0
    assert np.all(P.F @ sol.states.T <= P.g[:, None] + 1e-9)
    assert res.candidates[res.chosen]["area"] > 0.0  # the 4-D volume
    back = ConvexSubsetResult.from_dict(json.loads(json.dumps(res.to_dict())))
    np.testing.assert_array_equal(back.F, res.F)
    assert back.nominal == res.nominal and len(back.nominal) == 4

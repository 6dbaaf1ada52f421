"""The gait's polynomial fit: continuous least squares is a property of the trajectory, not of its grid."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import chebyshev as cheb

from kneewalker.planning import optimize_gait
from kneewalker.planning.gait import (
    POLY_ORDER,
    collocation_quadrature,
    fit_coefficients,
    hermite_interpolate,
)
from kneewalker.planning.optimize import gait_distance

STEP = 0.88


def _spline(rng: np.random.Generator, knots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A random C1 cubic Hermite trajectory: q and v (4 joints) at ``knots``."""
    return rng.normal(size=(len(knots), 4)), rng.normal(size=(len(knots), 4))


def _hermite_simpson_grid(knots: np.ndarray, q: np.ndarray, v: np.ndarray, fine_knots: np.ndarray):
    """The same trajectory on the grid of another mesh: knots ``fine_knots`` and their midpoints, sampled from
    the spline through ``knots`` (so every node lies on the same function)."""
    t = np.sort(np.concatenate([fine_knots, 0.5 * (fine_knots[1:] + fine_knots[:-1])]))
    qs, vs, _ = hermite_interpolate(knots, q, v, t)
    return t, qs, vs


def test_quadrature_is_exact_for_degree_21_on_an_uneven_mesh(rng):
    knots = np.sort(np.concatenate([[0.0, STEP], rng.uniform(0, STEP, 9)]))
    x, w = collocation_quadrature(knots)
    p = rng.normal(size=22)
    exact = np.polynomial.polynomial.polyval(STEP, np.polynomial.polynomial.polyint(p))
    assert abs(np.sum(w * np.polynomial.polynomial.polyval(x, p)) - exact) < 1e-11 * max(1.0, abs(exact))


def test_one_trajectory_on_two_meshes_fits_the_same_coefficients(rng):
    """Refinement that only moves and adds nodes on the same trajectory leaves the continuous fits unchanged;
    the fit at the nodes moves with where they are."""
    knots = np.linspace(0.0, STEP, 9)
    q, v = _spline(rng, knots)
    coarse = _hermite_simpson_grid(knots, q, v, knots)
    # A refined mesh packed at both ends, as refinement does, keeping the old knots among the new ones.
    extra = np.concatenate([np.linspace(0, 0.05, 6)[1:], STEP - np.linspace(0, 0.05, 6)[1:], [0.31, 0.57]])
    fine = _hermite_simpson_grid(knots, q, v, np.unique(np.concatenate([knots, extra])))
    for fit in ("least-squares", "endpoints"):
        a, b = (fit_coefficients(fit, *grid, STEP) for grid in (coarse, fine))
        assert np.abs(a - b).max() < 1e-10, fit
    a, b = (fit_coefficients("nodes", *grid, STEP) for grid in (coarse, fine))
    assert np.abs(a - b).max() > 1e-3


def test_least_squares_is_the_l2_projection_and_endpoints_hold_the_ends(rng):
    knots = np.sort(np.concatenate([[0.0, STEP], rng.uniform(0, STEP, 12)]))
    q, v = _spline(rng, knots)
    grid = _hermite_simpson_grid(knots, q, v, knots)
    x, w = collocation_quadrature(knots)
    target, _, _ = hermite_interpolate(knots, q, v, x)
    basis = cheb.chebvander(2 * x / STEP - 1, POLY_ORDER)
    c = fit_coefficients("least-squares", *grid, STEP)
    residual = target - basis @ c.T
    # Orthogonality of the residual to every basis polynomial: the normal equations of the continuous fit.
    assert np.abs(basis.T @ (w[:, None] * residual)).max() < 1e-10
    e = fit_coefficients("endpoints", *grid, STEP)
    ends = cheb.chebvander(np.array([-1.0, 1.0]), POLY_ORDER) @ e.T
    slopes = np.array([cheb.chebval(s, cheb.chebder(e[j])) for s in (-1.0, 1.0) for j in range(4)]).reshape(2, 4)
    assert np.abs(ends - q[[0, -1]]).max() < 1e-10
    assert np.abs(slopes * 2 / STEP - v[[0, -1]]).max() < 1e-9
    # Holding the ends costs residual: the free fit's integral of the squared error is the smaller one.
    held = target - basis @ e.T
    assert np.all(np.sum(w[:, None] * residual**2, axis=0) <= np.sum(w[:, None] * held**2, axis=0) + 1e-15)


@pytest.mark.slow
def test_two_planned_meshes_fit_as_closely_as_their_gaits_agree(biped, planner, default_gait):
    """A gait refined from a first mesh of 16 segments without the canonical mesh meets the replay tolerance but is
    not the default trajectory. The continuous fit is an orthogonal projection, so their polynomials differ, in L2
    over the step, by no more than their interpolants do, joint by joint."""
    other = optimize_gait(biped, segments=16, planner=planner, canonical=False)
    assert other.checks.replay_error <= 1e-5 and gait_distance(other, default_gait) > 1e-4
    knots = np.union1d(default_gait.grid_t[::2], other.grid_t[::2])
    x, w = collocation_quadrature(knots)
    s = 2 * x / STEP - 1
    gap_fit, gap_gait = [], []
    for fit_of, gait in ((default_gait.coefficients, default_gait), (other.coefficients, other)):
        gap_fit.append(cheb.chebvander(s, POLY_ORDER) @ fit_of.T)
        gap_gait.append(hermite_interpolate(gait.grid_t[::2], gait.grid_q[::2], gait.grid_v[::2], x)[0])
    l2 = [np.sqrt(np.sum(w[:, None] * (a - b) ** 2, axis=0)) for a, b in (gap_fit, gap_gait)]
    assert np.all(l2[0] <= l2[1] * (1 + 1e-9) + 1e-12)
    assert default_gait.fit == other.fit == "least-squares"


@pytest.mark.slow
def test_refit_changes_the_polynomials_and_their_checks_only(biped, default_gait):
    endpoints = default_gait.refit("endpoints", biped)
    assert endpoints.fit == "endpoints" and default_gait.fit == "least-squares"
    assert np.array_equal(endpoints.grid_q, default_gait.grid_q)
    assert endpoints.checks.fit_impact_mismatch < 1e-9 < default_gait.checks.fit_impact_mismatch
    assert endpoints.checks.replay_error == default_gait.checks.replay_error

"""The stage-assembled NLP: its exact derivatives against CasADi's own differentiation and finite differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from kneewalker.planning import GaitOptions
from kneewalker.planning.optimize import SAFETY, bisected, refined_mesh
from kneewalker.planning.separable import Stage, StageFunctions, assemble
from kneewalker.walker import InvalidArgumentError


def _reference(problem: dict) -> ca.Function:
    """f, grad f, g, jac g and the upper Hessian of the Lagrangian by CasADi's AD of the whole graph."""
    x, p, f, g = problem["x"], problem["p"], problem["f"], problem["g"]
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.shape[0])
    hessian = ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0])
    return ca.Function("reference", [x, p, lam_f, lam_g], [f, ca.gradient(f, x), g, ca.jacobian(g, x), hessian])


def _compare(nlp, x, p, lam_f, lam_g) -> list[float]:
    """Largest differences (f, grad, g, jac, hess) between the assembled derivatives and the reference."""
    d = nlp.derivatives
    f, grad = d["grad_f"](x, p)
    g, jac = d["jac_g"](x, p)
    hess = d["hess_lag"](x, p, lam_f, lam_g)
    ref = _reference(nlp.problem)(x, p, lam_f, lam_g)
    ours = (f, grad, g, jac, hess)
    return [float(np.abs(np.array(ca.densify(a)) - np.array(ca.densify(b))).max())
            for a, b in zip(ours, ref, strict=True)]


@pytest.mark.parametrize("options", [
    GaitOptions(segments=5),
    GaitOptions(segments=4, method="trapezoid", cost="lagrangian", friction=0.8),
    GaitOptions(segments=5, passive_ankle=True, virtual_constraint_degree=4, max_zero_dynamics_multiplier=0.9),
], ids=["hermite-simpson", "trapezoid-lagrangian-friction", "virtual-constraints"])
def test_gait_nlp_derivatives_equal_casadi_automatic_differentiation(planner, options):
    nlp = planner.build(options)
    rng = np.random.default_rng(3)
    x = nlp.x0 + 0.02 * rng.standard_normal(nlp.x0.size)
    p = np.concatenate(([options.step_time], options.mesh_fractions()))
    lam_g = rng.standard_normal(nlp.n_constraints)
    differences = _compare(nlp, x, p, 0.7, lam_g)
    scale = float(np.abs(np.array(ca.densify(nlp.derivatives["hess_lag"](x, p, 0.7, lam_g)))).max())
    assert scale > 1.0  # a Hessian that is not trivially zero
    assert max(differences[:4]) < 1e-9 and differences[4] < 1e-9 * scale


def test_shared_and_repeated_variables_add_up_against_finite_differences():
    """Two instances share x[1]; one instance reads x[2] twice: every derivative adds, as the chain rule says."""
    w, p = ca.SX.sym("w", 2), ca.SX.sym("p", 1)
    piece = StageFunctions.of("piece", w, p, p[0] * w[0] ** 2 * ca.sin(w[1]),
                              [("product", w[0] * w[1] ** 3), ("sum", ca.exp(w[0]) + w[1])])
    x = ca.MX.sym("x", 3)
    P = ca.MX.sym("P", 2)
    nlp = assemble(x, P, [Stage(piece, np.array([[0, 1], [1, 2]]).T, P.T),  # (x0, x1) and (x1, x2)
                          Stage(piece, np.array([[2], [2]]), ca.DM([[0.5]]))])  # (x2, x2)
    assert nlp.blocks == {"product": [0, 2, 4], "sum": [1, 3, 5]}
    f_g = ca.Function("fg", [x, P], [nlp.problem["f"], nlp.problem["g"]])
    x0, p0 = np.array([0.3, -0.7, 1.1]), np.array([1.5, -2.0])
    lam = np.array([0.4, -1.2, 0.9, 0.3, -0.6, 1.7])
    f0, grad = (np.array(v).ravel() for v in nlp.derivatives["grad_f"](x0, p0))
    jac = np.array(ca.densify(nlp.derivatives["jac_g"](x0, p0)[1]))
    upper = np.array(ca.densify(nlp.derivatives["hess_lag"](x0, p0, 1.0, lam)))
    hess = upper + upper.T - np.diag(np.diag(upper))
    eps = 1e-6

    def lagrangian_gradient(xv):
        xs = ca.MX.sym("xs", 3)
        f, g = f_g(xs, p0)
        return np.array(ca.Function("dl", [xs], [ca.gradient(f + ca.dot(ca.DM(lam), g), xs)])(xv)).ravel()

    for i in range(3):
        step = np.zeros(3)
        step[i] = eps
        f_plus, g_plus = (np.array(v).ravel() for v in f_g(x0 + step, p0))
        f_minus, g_minus = (np.array(v).ravel() for v in f_g(x0 - step, p0))
        assert (f_plus - f_minus)[0] / (2 * eps) == pytest.approx(grad[i], rel=1e-6, abs=1e-8)
        assert np.allclose((g_plus - g_minus) / (2 * eps), jac[:, i], rtol=1e-6, atol=1e-8)
        column = (lagrangian_gradient(x0 + step) - lagrangian_gradient(x0 - step)) / (2 * eps)
        assert np.allclose(column, hess[:, i], rtol=1e-6, atol=1e-7)


def test_a_stage_reading_outside_x_is_refused():
    w, p = ca.SX.sym("w", 2), ca.SX.sym("p", 0)
    piece = StageFunctions.of("piece", w, p, 0, [("row", w[0] - w[1])])
    with pytest.raises(InvalidArgumentError, match="stage piece"):
        assemble(ca.MX.sym("x", 2), ca.MX.sym("p", 0), [Stage(piece, np.array([[0], [2]]))])


def test_bisection_halves_exactly_the_marked_segments():
    mesh = np.array([0.2, 0.3, 0.5])
    out = bisected(mesh, np.array([False, True, False]))
    assert np.allclose(out, [0.2, 0.15, 0.15, 0.5]) and out.sum() == pytest.approx(1.0)


def test_the_refined_mesh_equidistributes_the_modelled_error():
    """Under the model C h^5, a region with 32x the error constant gets segments half as wide, and every
    new segment errs by at most SAFETY x tolerance (by about that much: none finer than needed)."""
    mesh = np.full(20, 0.05)
    constant = np.where(np.arange(20) < 10, 1.0, 32.0)
    tolerance = 1e-4 * 0.05**5
    out = refined_mesh(mesh, constant * mesh**5, tolerance)
    assert out.sum() == pytest.approx(1.0)
    centres = np.cumsum(out) - out / 2
    left, right = out[centres < 0.45], out[centres > 0.6]  # away from the jump (smoothed over a neighbour)
    assert np.allclose(left, left[0]) and np.allclose(right, right[0])
    assert right[0] / left[0] == pytest.approx(0.5, rel=0.05)
    for width, c in ((left[0], 1.0), (right[0], 32.0)):
        assert 0.6 * SAFETY * tolerance < c * width**5 <= SAFETY * tolerance


def test_an_error_small_by_chance_does_not_widen_its_segment():
    """A segment whose landing error nearly cancelled (1e-9 among 1e-6) keeps its neighbours' density."""
    mesh = np.full(10, 0.1)
    errors = np.full(10, 1e-6)
    errors[5] = 1e-9
    out = refined_mesh(mesh, errors, 1e-6)
    assert np.allclose(out, out[0])  # uniform, as if segment 5 erred like the others


def test_planners_of_one_body_share_its_pieces_and_the_cache_is_bounded(biped, tmp_path, monkeypatch):
    """A second planner of the same body (another object) derives nothing; sweeps over bodies do not grow
    the cache past MAX_BODIES."""
    from kneewalker.planning import GaitPlanner, gait_nlp
    from kneewalker.walker import Biped, urdf_variant

    options = GaitOptions(segments=4)
    first = GaitPlanner(biped).build(options)
    again = GaitPlanner(Biped.from_urdf(biped.urdf_path)).build(options)
    assert again.problem is first.problem and again.derivatives is first.derivatives
    monkeypatch.setattr(gait_nlp._ASSEMBLIES, "maxsize", 2)
    bodies = [Biped.from_urdf(urdf_variant(biped.urdf_path, mass_scale=s, output=tmp_path / f"m{s}.urdf"))
              for s in (1.1, 1.2)]
    for body in bodies:
        GaitPlanner(body).build(options)
    fingerprints = list(gait_nlp._ASSEMBLIES)
    assert len(fingerprints) == 2 and gait_nlp.body_fingerprint(biped) not in fingerprints

"""Partially separable NLPs: stages of one small SX function each, mapped over their instances.

A collocation NLP is a chain of identical pieces (one segment's defects, one node's dynamics)
that share only their end knots. Written once as an SX function of its own few variables, a
piece is differentiated once, symbolically and exactly: its gradient, constraint Jacobian and
Lagrangian Hessian. The NLP's derivatives are then those functions mapped over the instances
and scattered into place by constant 0/1 matrices (sums where instances share a variable).

This replaces automatic differentiation of the whole expression graph: IPOPT gets the same
exact derivatives, but building them takes milliseconds instead of a large share of a solve, and
each evaluation runs a few mapped SX functions instead of an MX graph per node.

Usage: describe each piece as a :class:`StageFunctions` (its ``value(w, p) -> (cost, g)``), place
its instances with a :class:`Stage` (which entries of ``x`` each instance reads, its parameters),
and :func:`assemble` gives the NLP dict and the derivative functions for ``casadi.nlpsol``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from kneewalker.walker.errors import InvalidArgumentError


@dataclass(frozen=True)
class StageFunctions:
    """One piece of an NLP and its exact derivatives (all SX functions of the piece's variables).

    Attributes:
        value: ``(w, p) -> (cost, g)``: the piece's scalar cost and its constraint rows.
        gradient: ``(w, p) -> d cost / d w`` (dense).
        jacobian: ``(w, p) -> nonzeros of d g / d w`` (at ``jacobian_rows``, ``jacobian_cols``).
        hessian: ``(w, p, sigma, lam) -> nonzeros of the Hessian of sigma cost + lam . g`` (full
            symmetric pattern, at ``hessian_rows``, ``hessian_cols``).
        rows: names of the constraint rows, one per row of g (for reports).
        evaluate: evaluates ``value`` where it need not be differentiated (in the derivative functions);
            a compiled twin sets it (:mod:`kneewalker.planning.native_stages`), None means ``value``.
        recipe: what the piece is built from, hashed (names its compiled twin); "" for none.
    """

    value: ca.Function
    gradient: ca.Function
    jacobian: ca.Function
    hessian: ca.Function
    jacobian_rows: np.ndarray
    jacobian_cols: np.ndarray
    hessian_rows: np.ndarray
    hessian_cols: np.ndarray
    rows: tuple[str, ...]
    evaluate: ca.Function | None = None
    recipe: str = ""

    @property
    def n_variables(self) -> int:
        """Variables of one stage instance."""
        return int(self.value.size1_in(0))

    @property
    def n_parameters(self) -> int:
        """Parameters of one stage instance."""
        return int(self.value.size1_in(1))

    @property
    def n_rows(self) -> int:
        """Constraint rows of one stage instance."""
        return int(self.value.size1_out(1))

    @classmethod
    def of(cls, name: str, w: ca.SX, p: ca.SX, cost, rows: list[tuple[str, ca.SX]]) -> StageFunctions:
        """Differentiate a piece given by expressions of its variables ``w`` and parameters ``p``.

        Args:
            name: the piece's name (CasADi function names derive from it).
            w, p: SX column symbols of the variables and the parameters.
            cost: SX scalar (or 0).
            rows: the constraint rows as (block name, SX column) pairs, in order.
        """
        g = ca.vertcat(*[ca.vec(ca.SX(expr)) for _, expr in rows]) if rows else ca.SX(0, 1)
        names = tuple(block for block, expr in rows for _ in range(ca.SX(expr).numel()))
        cost = ca.SX(cost)
        lam = ca.SX.sym("lam", g.shape[0])
        sigma = ca.SX.sym("sigma")
        jac = ca.jacobian(g, w)
        hess = ca.hessian(sigma * cost + ca.dot(lam, g), w)[0]
        j_rows, j_cols = (np.asarray(i, dtype=np.int64) for i in jac.sparsity().get_triplet())
        h_rows, h_cols = (np.asarray(i, dtype=np.int64) for i in hess.sparsity().get_triplet())
        return cls(ca.Function(name, [w, p], [cost, g]),
                   ca.Function(f"{name}_gradient", [w, p], [ca.densify(ca.gradient(cost, w))]),
                   ca.Function(f"{name}_jacobian", [w, p], [_nonzeros(jac)]),
                   ca.Function(f"{name}_hessian", [w, p, sigma, lam], [_nonzeros(hess)]),
                   j_rows, j_cols, h_rows, h_cols, names)


@dataclass(frozen=True)
class Stage:
    """The instances of one piece in an NLP.

    Attributes:
        functions: the piece.
        variables: (n_w, count) indices into ``x``: column k holds instance k's variables (an index
            may repeat within a column: its derivatives then add up).
        parameters: (n_p, count) MX or DM: instance k's parameters (None when the piece has none).
    """

    functions: StageFunctions
    variables: np.ndarray
    parameters: object = None

    @property
    def count(self) -> int:
        """Instances of the stage in the NLP (columns of ``variables``)."""
        return int(self.variables.shape[1])


@dataclass
class SeparableNLP:
    """An assembled NLP: ``problem`` for ``casadi.nlpsol`` and ``derivatives`` for its options.

    Attributes:
        problem: {"x", "p", "f", "g"} (MX).
        derivatives: {"grad_f", "jac_g", "hess_lag"}: nlpsol's options for the exact derivatives.
        blocks: constraint rows by block name (indices into g).
    """

    problem: dict
    derivatives: dict
    blocks: dict[str, list[int]]


def assemble(x: ca.MX, p: ca.MX, stages: list[Stage]) -> SeparableNLP:
    """The NLP ``min sum of the stages' costs  s.t. the stages' rows`` and its exact derivatives.

    Rows of g come stage by stage, instance by instance (each instance's rows together).
    """
    nx = int(x.shape[0])
    lam_f = ca.MX.sym("lam_f")
    costs, rows, multipliers = [], [], []
    evaluated_costs, evaluated_rows = [], []  # the same, by the pieces' ``evaluate`` (for the derivatives)
    gradients, jacobians, hessians = [], [], []
    grad_at, jac_r, jac_c, hess_r, hess_c = [], [], [], [], []
    blocks: dict[str, list[int]] = {}
    offset = 0
    for stage in stages:
        fns, n_g, count = stage.functions, stage.functions.n_rows, stage.count
        if stage.variables.shape[0] != fns.n_variables or stage.variables.min() < 0 or stage.variables.max() >= nx:
            raise InvalidArgumentError(f"stage {fns.value.name()}: variables must be ({fns.n_variables}, count) "
                                       f"indices into x (size {nx}), got shape {stage.variables.shape}")
        W = ca.reshape(x[stage.variables.ravel(order="F").tolist()], fns.n_variables, count)
        P = ca.MX(fns.n_parameters, count) if stage.parameters is None else stage.parameters
        cost, g = fns.value.map(count)(W, P)
        costs.append(ca.sum2(cost))
        rows.append(ca.vec(g))
        if fns.evaluate is not None:
            cost, g = fns.evaluate.map(count)(W, P)
        evaluated_costs.append(ca.sum2(cost))
        evaluated_rows.append(ca.vec(g))
        lam = ca.MX.sym(f"lam_{fns.value.name()}", n_g * count)
        multipliers.append(lam)
        gradients.append(ca.vec(fns.gradient.map(count)(W, P)))
        jacobians.append(ca.vec(fns.jacobian.map(count)(W, P)))
        hessians.append(ca.vec(fns.hessian.map(count)(W, P, lam_f, ca.reshape(lam, n_g, count))))
        columns = stage.variables.T  # (count, n_w): instance-major, as the mapped outputs' columns
        starts = offset + n_g * np.arange(count)
        grad_at.append(columns.ravel())
        jac_r.append(np.add.outer(starts, fns.jacobian_rows).ravel())
        jac_c.append(columns[:, fns.jacobian_cols].ravel())
        hess_r.append(columns[:, fns.hessian_rows].ravel())
        hess_c.append(columns[:, fns.hessian_cols].ravel())
        for local, name in enumerate(fns.rows):
            blocks.setdefault(name, []).extend((starts + local).tolist())
        offset += n_g * count
    f, f_evaluated = _sum(costs), _sum(evaluated_costs)
    g, g_evaluated = ca.vertcat(*rows), ca.vertcat(*evaluated_rows)
    lam_g = ca.vertcat(*multipliers)

    at = np.concatenate(grad_at)
    gradient = _scatter(at, np.zeros_like(at), (nx, 1), ca.vertcat(*gradients))
    jacobian = _scatter(np.concatenate(jac_r), np.concatenate(jac_c), (offset, nx), ca.vertcat(*jacobians))
    r, c = np.concatenate(hess_r), np.concatenate(hess_c)
    upper = r <= c  # IPOPT takes the upper triangle; each global pair once (both local orders land here)
    hessian = _scatter(r, c, (nx, nx), ca.vertcat(*hessians), keep=upper)
    derivatives = {
        "grad_f": ca.Function("nlp_grad_f", [x, p], [f_evaluated, ca.densify(gradient)], ["x", "p"],
                              ["f", "grad_f_x"]),
        "jac_g": ca.Function("nlp_jac_g", [x, p], [g_evaluated, jacobian], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [hessian],
                                ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"]),
    }
    return SeparableNLP({"x": x, "p": p, "f": f, "g": g}, derivatives, blocks)


def _sum(terms: list[ca.MX]) -> ca.MX:
    total = terms[0]
    for term in terms[1:]:
        total = total + term
    return total


def _nonzeros(expr: ca.SX) -> ca.SX:
    return ca.vertcat(*expr.nonzeros()) if expr.nnz() else ca.SX(0, 1)


def _scatter(rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int], values: ca.MX,
             keep: np.ndarray | None = None) -> ca.MX:
    """The sparse matrix with ``values[i]`` added at ``(rows[i], cols[i])`` (only where ``keep``)."""
    source = np.arange(len(rows)) if keep is None else np.flatnonzero(keep)
    r, c = rows[source], cols[source]
    pattern = ca.Sparsity.triplet(shape[0], shape[1], r.tolist(), c.tolist())
    pattern_rows, pattern_cols = (np.asarray(i, dtype=np.int64) for i in pattern.get_triplet())
    # Compressed-column order: the nonzeros sort by (column, row).
    position = np.searchsorted(pattern_cols * shape[0] + pattern_rows, c * shape[0] + r)
    selector = ca.DM(ca.Sparsity.triplet(pattern.nnz(), len(rows), position.tolist(), source.tolist()), 1.0)
    return ca.MX(pattern, ca.mtimes(selector, values))

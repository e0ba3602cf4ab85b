"""NLPs whose nonlinear rows each depend on the few coordinates of one site, with derivatives assembled.

Every row of a site is a small symbolic (SX) function of the site's
coordinates and the data looked up there; the sites' coordinates are linear
in the variables, ``z_k = M(p) x``. The NLP's Jacobian is then
``blockdiag(J_k) M`` and its Lagrangian Hessian ``M^T blockdiag(H_k) M``,
both assembled from the sites' small derivatives and handed to IPOPT.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ....chart.types import FloatArray, IntArray


@dataclass(frozen=True)
class Site:
    """The nonlinear rows of one site of a :class:`SiteRows` NLP.

    Parameters
    ----------
    rows : casadi.Function
        ``(z, z_ref, data) -> rows (R,)``, SX, of the site's coordinates ``z``
        and the data looked up at ``z_ref``; the lookups enter as their local
        models about ``z_ref``, so at ``z = z_ref`` value, gradient and Hessian
        are exact.
    lower, upper : ndarray, shape (R,)
        The rows' bounds (a clearance row's lower bound is the offset, set per solve).
    clearance : tuple of int
        The clearance rows.
    """

    rows: ca.Function
    lower: FloatArray
    upper: FloatArray
    clearance: tuple[int, ...]


class SiteRows:
    """An NLP whose nonlinear rows each depend on the few coordinates of one site, with its derivatives assembled.

    The coordinates of all ``K`` sites are linear in the variables, ``vec(Z)
    = M(p) x``. The site function gives a site's rows from its coordinates
    and the data looked up there; its Jacobian ``J_k`` and the Hessian ``H_k``
    of its rows weighted by their multipliers are small symbolic (SX)
    functions mapped over the sites, so the NLP's Jacobian is
    ``blockdiag(J_k) M`` and its Lagrangian Hessian ``M^T blockdiag(H_k) M``
    plus the objective's: cheaper to build and to evaluate than CasADi's AD
    through the table lookups, which sees the whole expression graph at once.

    Parameters
    ----------
    site : Site
    lookups : tuple of casadi.Function
        ``Z -> data`` at every site to order 0, 1 and 2, for the rows, their Jacobian and the Hessian
        (as :func:`_time_domain_lookups` builds them from :func:`_lookup_orders`).
    """

    def __init__(self, site: Site, lookups: tuple[ca.Function, ...]):
        self._site, self._lookups = site, lookups
        function = site.rows
        z, reference, data = (ca.SX.sym(function.name_in(k), function.sparsity_in(k)) for k in range(3))
        rows = function(z, reference, data)
        weights = ca.SX.sym("lam", rows.shape[0])
        self._jacobian = ca.Function("site_jacobian", [z, reference, data], [rows, ca.jacobian(rows, z)])
        weighted = ca.hessian(ca.dot(weights, rows), z)[0]
        self._hessian = ca.Function("site_hessian", [z, reference, data, weights], [weighted])

    def problem(self, x, p, objective, linear, sites, keep: np.ndarray) -> tuple[dict, dict]:
        """The ``nlpsol`` problem and its ``jac_g`` and ``hess_lag`` options.

        Parameters
        ----------
        x, p : casadi.SX
            Variables and parameters (columns).
        objective : casadi.SX
            Of ``x`` and ``p``; its Hessian is taken symbolically.
        linear : casadi.SX
            Rows linear in ``x`` (kept at 0), imposed first.
        sites : casadi.SX, shape (nz, K)
            Each site's coordinates, linear in ``x``.
        keep : ndarray of bool, shape (R, K)
            The site rows imposed (in ``g`` site by site, after ``linear``).
        """
        count, n_linear, width = sites.shape[1], linear.shape[0], self._site.lower.size
        chosen = np.flatnonzero(keep.T)
        lift, slopes = ca.jacobian(ca.vec(sites), x), ca.jacobian(linear, x)
        assert not ca.depends_on(lift, x) and not ca.depends_on(slopes, x), "site coordinates and rows must be linear"
        coordinates = ca.Function("coordinates", [x, p], [sites, lift])
        linear_rows = ca.Function("linear_rows", [x, p], [linear, slopes])
        goal = ca.Function("objective", [x, p], [objective, ca.hessian(objective, x)[0]])
        X, P = ca.MX.sym("x", x.shape[0]), ca.MX.sym("p", p.shape[0])
        Z, M = coordinates(X, P)
        values, first, second = (lookup(Z) for lookup in self._lookups)
        g_linear, J_linear = linear_rows(X, P)
        g = ca.vertcat(g_linear, ca.vec(self._site.rows.map(count)(Z, Z, values))[chosen])
        rows, jacobians = self._jacobian.map(count)(Z, Z, first)
        D = ca.sparsity_cast(jacobians, _repeated(self._jacobian.sparsity_out(1), count))
        jacobian = ca.vertcat(J_linear, ca.mtimes(D, M)[chosen.tolist(), :])
        jac_g = ca.Function(
            "nlp_jac_g", [X, P], [ca.vertcat(g_linear, ca.vec(rows)[chosen]), jacobian], ["x", "p"], ["g", "jac_g_x"]
        )
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.shape[0])
        scatter = np.full(width * count, len(chosen))  # rows not imposed weigh 0 (the appended entry)
        scatter[chosen] = np.arange(len(chosen))
        weights = ca.reshape(ca.vertcat(lam_g[n_linear:], 0.0)[scatter.tolist()], width, count)
        hessians = self._hessian.map(count)(Z, Z, second, weights)
        B = ca.sparsity_cast(hessians, _repeated(self._hessian.sparsity_out(0), count))
        f, objective_hessian = goal(X, P)
        lagrangian = ca.triu(ca.mtimes(M.T, ca.mtimes(B, M)) + lam_f * objective_hessian)
        names = ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]
        hess_lag = ca.Function("nlp_hess_l", [X, P, lam_f, lam_g], [lagrangian], *names)
        return {"x": X, "p": P, "f": f, "g": g}, {"jac_g": jac_g, "hess_lag": hess_lag}

    def bounds(self, n_linear: int, keep: np.ndarray) -> tuple[FloatArray, FloatArray, IntArray]:
        """Lower and upper bounds of :meth:`problem`'s ``g``, and its clearance rows (indices into ``g``).

        ``n_linear`` and ``keep`` are :meth:`problem`'s: the number of linear rows, and the site rows imposed.
        """
        chosen, zeros = np.flatnonzero(keep.T), np.zeros(n_linear)
        count = keep.shape[1]
        is_clearance = np.zeros((count, self._site.lower.size), dtype=bool)
        is_clearance[:, list(self._site.clearance)] = True
        return (
            np.concatenate([zeros, np.tile(self._site.lower, count)[chosen]]),
            np.concatenate([zeros, np.tile(self._site.upper, count)[chosen]]),
            n_linear + np.flatnonzero(is_clearance.ravel()[chosen]),
        )

    def values(self, x, p, core, sites) -> ca.Function:
        """``(core, p) -> site rows (R, K)`` with every variable of ``x`` after ``core`` (the slacks) at 0."""
        slacks = x[core.shape[0] :]
        at_zero = ca.substitute(sites, slacks, ca.DM.zeros(slacks.shape))
        C, P = ca.MX.sym("core", core.shape[0]), ca.MX.sym("p", p.shape[0])
        Z = ca.Function("coordinates", [core, p], [at_zero])(C, P)
        return ca.Function("site_values", [C, P], [self._site.rows.map(sites.shape[1])(Z, Z, self._lookups[0](Z))])


def _repeated(block: ca.Sparsity, count: int) -> ca.Sparsity:
    """The block-diagonal sparsity of ``count`` copies of ``block``."""
    return ca.diagcat(*[ca.DM(block, 1.0)] * count).sparsity()

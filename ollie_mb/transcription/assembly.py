"""The NLP and IPOPT's derivative functions assembled from its pieces: SX rows and mapped knot blocks.

A transcription with mapped blocks (:mod:`.mapping`) is an MX graph: one SX function for
the rows built one by one (the phases' first and last knots, the impacts, the knot and
design constraints) and the objective, and one map call per block of knots of one kind.
CasADi's own derivatives of such a graph are made by colouring the whole NLP and
sweeping the map once per colour, which costs several times the flat SX graph's
evaluation per IPOPT iteration.  Here every piece is differentiated on its own (SX,
exact), and the pieces' nonzeros are placed into the NLP's sparsity patterns:

- the Jacobian of the rows: each row belongs to one piece, so its nonzeros are a
  permutation of the pieces' (knot ``j`` of a block: row ``r0 + j r + a``, column
  ``idx[b, j]`` for the per-knot Jacobian's nonzero ``(a, b)``);
- the Hessian of the Lagrangian ``sigma f + lambda^T g`` (upper triangle): the sum of the
  pieces' Hessians, each weighted by its own rows' multipliers; neighbouring knots share
  variables, so the nonzeros are added by one constant sparse matrix.

The functions have the signatures CasADi's IPOPT interface takes in place of its own
(``grad_f``, ``jac_g``, ``hess_lag``: ``(x, p, ...)``); their values are the flat graph's
(tests/test_mapped.py compares them at random points).
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def _nonzeros(m: ca.SX) -> ca.SX:
    """The nonzeros of ``m`` in column-major order, as a column."""
    return ca.vertcat(*m.nonzeros()) if m.nnz() else ca.SX(0, 1)


def _triplets(m: ca.SX) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of each nonzero of ``m`` (column-major order)."""
    r, c = m.sparsity().get_triplet()
    return np.asarray(r, int), np.asarray(c, int)


class Assembly:
    """``x, f, g`` (MX) of an NLP whose rows are ``items`` (SX columns and mapped blocks, in the rows' order),
    with :meth:`ipopt_functions`.  ``x`` is the SX column of the variables, ``f`` the objective (SX)."""

    def __init__(self, x: ca.SX, f: ca.SX, items: list):
        self.nx = x.shape[0]
        self._x, self._f = x, f
        flat, flat_rows, self.blocks, row = [], [], [], 0
        for item in items:
            if isinstance(item, ca.SX):
                flat.append(item)
                flat_rows.append(np.arange(row, row + item.shape[0]))
                row += item.shape[0]
            else:
                self.blocks.append((item, row))
                row += item.labels.__len__()
        self.ng = row
        self._g_flat = ca.vertcat(*flat) if flat else ca.SX(0, 1)
        self._flat_rows = np.concatenate(flat_rows) if flat_rows else np.zeros(0, int)
        self.x = ca.MX.sym("x", self.nx)
        f_m, g_flat_m = ca.Function("rows", [x], [f, self._g_flat])(self.x)
        self.f = f_m
        pieces = ca.vertsplit(g_flat_m, np.cumsum([0] + [e.shape[0] for e in flat]).tolist()) if flat else []
        flat_iter = iter(pieces)
        self.g = ca.vertcat(*[next(flat_iter) if isinstance(item, ca.SX) else item.rows(self.x) for item in items]) \
            if items else ca.MX(0, 1)

    # -- the pieces' own derivatives, mapped where the piece is ------------------------------------------------
    def _knot_inputs(self, block, v: ca.MX, width: int, start: int = 0) -> ca.MX:
        """Columns of ``v`` per knot of ``block``: its variables (``v`` = x) or its rows' multipliers."""
        if width == 0:
            return ca.MX(0, block.n)
        if v is self.x:
            return ca.reshape(v[block.idx.ravel(order="F").tolist()], width, block.n)
        return ca.reshape(v[start:start + width * block.n], width, block.n)

    def ipopt_functions(self) -> dict:
        """``grad_f``, ``jac_g`` and ``hess_lag`` for ``casadi.nlpsol(..., "ipopt", ...)``'s options."""
        x, p = self.x, ca.MX.sym("p", 0, 1)
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.ng)
        xs = self._x

        grad = ca.Function("grad_f_rows", [xs], [self._f, ca.gradient(self._f, xs)])
        f_m, grad_m = grad(x)

        # Jacobian: the flat rows', then each block's (nonzeros knot by knot)
        Jf = ca.jacobian(self._g_flat, xs)
        r, c = _triplets(Jf)
        rows, cols = [self._flat_rows[r]], [c]
        nz = [ca.Function("jac_rows", [xs], [_nonzeros(Jf)])(x)]
        # Hessian of the Lagrangian: the flat rows' and the objective's, then each block's
        sig, lam_flat = ca.SX.sym("sigma"), ca.SX.sym("lambda", self._g_flat.shape[0])
        Hf = ca.triu(ca.hessian(sig * self._f + ca.dot(lam_flat, self._g_flat), xs)[0])
        hr, hc = _triplets(Hf)
        hrows, hcols = [hr], [hc]
        lam_flat_m = lam_g[self._flat_rows.tolist()] if len(self._flat_rows) else ca.MX(0, 1)
        hnz = [ca.Function("hess_rows", [xs, sig, lam_flat], [_nonzeros(Hf)])(x, lam_f, lam_flat_m)]
        for block, row0 in self.blocks:
            n_in, r_k = block.idx.shape[0], len(block.labels) // block.n
            xk = ca.SX.sym("xk", n_in)
            ek = block.fn(xk)
            Jk = ca.jacobian(ek, xk)
            a, b = _triplets(Jk)
            j = np.arange(block.n)
            rows.append((row0 + j[:, None] * r_k + a[None, :]).ravel())
            cols.append(block.idx[b][:, j].T.ravel())
            X = self._knot_inputs(block, x, n_in)
            nz.append(ca.vec(ca.Function("jac_knot", [xk], [_nonzeros(Jk)]).map(block.n)(X)))
            lk = ca.SX.sym("lk", r_k)
            Hk = ca.triu(ca.hessian(ca.dot(lk, ek), xk)[0])
            a, b = _triplets(Hk)
            gi, gj = block.idx[a][:, j].T.ravel(), block.idx[b][:, j].T.ravel()
            hrows.append(np.minimum(gi, gj))
            hcols.append(np.maximum(gi, gj))
            Lk = self._knot_inputs(block, lam_g, r_k, row0)
            hnz.append(ca.vec(ca.Function("hess_knot", [xk, lk], [_nonzeros(Hk)]).map(block.n)(X, Lk)))

        rows, cols = np.concatenate(rows), np.concatenate(cols)
        order = np.lexsort((rows, cols))  # column-major: CasADi's order of nonzeros
        J_sp = ca.Sparsity.triplet(self.ng, self.nx, rows[order].tolist(), cols[order].tolist())
        if J_sp.nnz() != len(rows):
            raise AssertionError("two pieces of the NLP claim one Jacobian entry")
        J = ca.MX(J_sp, ca.vertcat(*nz)[order.tolist()])

        hrows, hcols = np.concatenate(hrows), np.concatenate(hcols)
        key = hcols.astype(np.int64) * self.nx + hrows
        uniq, where = np.unique(key, return_inverse=True)  # sorted keys: column-major
        # the sum of the pieces' nonzeros that fall on one entry: one 1 per column, in the row of the entry
        S_dm = ca.DM(ca.Sparsity.triplet(len(uniq), len(key), where.tolist(), list(range(len(key)))), 1.0)
        H_sp = ca.Sparsity.triplet(self.nx, self.nx, (uniq % self.nx).tolist(), (uniq // self.nx).tolist())
        H = ca.MX(H_sp, ca.mtimes(S_dm, ca.vertcat(*hnz)))
        g = self.g
        return {
            "grad_f": ca.Function("nlp_grad_f", [x, p], [f_m, grad_m], ["x", "p"], ["f", "grad_f_x"]),
            "jac_g": ca.Function("nlp_jac_g", [x, p], [g, J], ["x", "p"], ["g", "jac_g_x"]),
            "hess_lag": ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [H],
                                    ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
        }

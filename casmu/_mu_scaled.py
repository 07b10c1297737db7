"""The scaled mixed-mu matrix and the smoothed objective's derivatives (internal).

Part of the upper-bound solver (:mod:`casmu._mu_upper`, which describes the
method): for log-scalings ``x = log d`` and real ``g`` the Hermitian matrix

    H = A^H A + j (G~ A - A^H G~^T),  A = Dc^(1/2) M Dr^(-1/2),  g~_i = g_i / d_i,

whose largest eigenvalue bounds ``mu(M)^2``, and, in :class:`_Problem`, the
value, gradient and Hessian of its log-sum-exp smoothing over a batch of
frequencies.
"""

import numpy as np

from . import _mu_linalg as _la

__all__ = ["scaled_matrix", "gmat", "hmat"]


def _as_index(ix):
    """A slice for a contiguous index range (basic indexing gives views), else ``ix``."""
    ix = np.asarray(ix, int)
    if ix.size and np.array_equal(ix, np.arange(ix[0], ix[0] + ix.size)):
        return slice(int(ix[0]), int(ix[0]) + ix.size)
    return ix


def scaled_matrix(M, x, st):
    """``A = Dc^(1/2) M Dr^(-1/2)`` for log-scalings ``x`` of shape (k, nb)."""
    h = np.exp(0.5 * x)
    return M * (h[:, st.rowblk][:, :, None] / h[:, st.colblk][:, None, :])


def gmat(gs, st):
    """``G~^T`` as a (k, nc, nr) real array from g~ of shape (k, n_real)."""
    Gt = np.zeros((gs.shape[0], st.nc, st.nr))
    Gt[:, st.rrows, st.rcols] = gs[:, st.rch]
    return Gt


def hmat(A, gs, st):
    """Hermitian ``A^H A + j (G~ A - A^H G~^T)``."""
    AH = np.conj(np.swapaxes(A, -1, -2))
    H = AH @ A
    if st.nreal:
        K = AH @ (1j * gmat(gs, st))              # j A^H G~^T
        H = H - K - np.conj(np.swapaxes(K, -1, -2))
    return H


class _Problem:
    """Fixed data of one batched solve and the smoothed objective's derivatives.

    ``H`` is assembled from precomputed pieces: with ``P = M^H Dc M + j (G M -
    M^H G^T) = sum_i d_i Q_i + sum_r g_r S_r`` (``Q_i = M^H E_i M``, ``S_r =
    j (E_r M - M^H E_r^T)``, all fixed) and ``s = Dr^(-1/2)`` (a vector),
    ``H = diag(s) P diag(s)``, one small matrix product per evaluation.
    """

    def __init__(self, M, st):
        self.M, self.st = M, st
        nb, nx, ng = st.nblocks, st.nblocks - 1, st.nreal
        self.nx, self.ng, self.np = nx, ng, nx + ng
        k, nc, nr = M.shape
        er = (st.rowblk[:, None] == np.arange(nb)).astype(float)
        ec = (st.colblk[:, None] == np.arange(nb)).astype(float)
        self.Erow, self.Ecol = er, ec
        self.ErowT, self.EcolT = er.T.copy(), ec.T.copy()
        self.Ech = (st.rch[:, None] == np.arange(ng)).astype(float)   # (nch, ng)
        self.EchT = self.Ech.T.copy()
        # linear pieces of P: (k, nb + ng, nr * nr)
        Q = (er.T @ (np.conj(M)[:, :, :, None] * M[:, :, None, :]).reshape(k, nc, nr * nr)
             ).reshape(k, nb, nr, nr)
        S = np.zeros((k, ng, nr, nr), complex)
        for ch in range(st.rcols.size):
            c, rho, r = st.rcols[ch], st.rrows[ch], st.rch[ch]
            S[:, r, c, :] += 1j * M[:, rho, :]
            S[:, r, :, c] -= 1j * np.conj(M[:, rho, :])
        self.lin = np.concatenate([Q, S], axis=1).reshape(k, nb + ng, nr * nr)
        nch = st.rcols.size
        # coefficients of E = Cx O over the rows of L = [B_x, V_x, V_R, B_R j/d] and
        # R = [B_x, V_x, B_R j/d, V_R] (see ``derivs``)
        rx = np.flatnonzero(st.rowblk < nx)
        cx = np.flatnonzero(st.colblk < nx)
        self.rx, self.cx = _as_index(rx), _as_index(cx)
        self.rrows, self.rcols = _as_index(st.rrows), _as_index(st.rcols)
        nrx, ncx = rx.size, cx.size
        Cx = np.zeros((self.np, nrx + ncx + 2 * nch))
        Cx[st.rowblk[rx], np.arange(nrx)] = 1.0
        Cx[st.colblk[cx], nrx + np.arange(ncx)] = 1.0
        Cx[nx + st.rch, nrx + ncx + np.arange(nch)] = 1.0       # the j is in B_R j/d
        Cx[nx + st.rch, nrx + ncx + nch + np.arange(nch)] = 1.0
        self.ov = slice(nrx, nrx + ncx)                           # the V_x products
        # theta @ Pxr = log d of the real blocks (0 for the last block)
        self.Pxr = np.zeros((self.np, ng))
        fr = np.flatnonzero(st.real < nx)
        self.Pxr[st.real[fr], fr] = 1.0
        self.Cx = Cx
        # simple structures (one row and column per free block, one channel per real block)
        # need no matrix product: E_x = O[B_x] + O[V_x], E_g = O[V_R] + O[B_R j/d]
        self.pairs = bool(nrx == nx and ncx == nx and nch == ng
                          and np.array_equal(st.rowblk[rx], np.arange(nx))
                          and np.array_equal(st.colblk[cx], np.arange(nx))
                          and np.array_equal(st.rch, np.arange(ng)))
        self.hrow = st.rowblk[:, None] + np.zeros((1, nr), int)
        self.hcol = np.zeros((nc, 1), int) + st.colblk[None, :]
        self.n = nr
        self._ws = {}
        self.real_ch = st.real[st.rch]               # block of each real channel
        self.dg = np.arange(nr) * (nr + 1)          # flat diagonal positions
        self.bdg = np.arange(nb)
        self.ecol_id = bool(np.array_equal(st.colblk, np.arange(nb)))   # one column per block
        self.ch_id = bool(np.array_equal(st.rch, np.arange(ng)))         # one channel per block
        # flat positions of (channel, its column block) in X and of (rho, c) in A P
        self.xflat = np.arange(nch) * (nr if self.ecol_id else nb) + (
            st.rcols if self.ecol_id else st.colblk[st.rcols])
        self.apflat = st.rrows * nr + st.rcols

    @staticmethod
    def _whole(idx, K):
        """Whether the index array ``idx`` is ``arange(K)``."""
        return idx.size == K and (K < 2 or bool(np.all(idx[1:] > idx[:-1])))

    def _rows(self, a, idx):
        """``a[idx]``, without a copy when ``idx`` is the whole batch."""
        return a if self._whole(idx, a.shape[0]) else a[idx]

    def _buf(self, name, k):
        """View of the first ``k`` members of a preallocated work array."""
        b = self._ws.get(name)
        if b is None or b.shape[0] < k:
            m, nn = self.Cx.shape[1], self.n * self.n
            shape, dt = {"L": ((m, self.n), complex), "R": ((m, self.n), complex),
                         "O": ((m * nn,), complex), "E": ((self.np, nn), complex),
                         "EG": ((self.np, nn), complex), "lin": (self.lin.shape[1:], complex),
                         "h": ((self.st.nblocks,), float), "rhs": ((self.np, 2), float)}[name]
            b = self._ws[name] = np.empty((max(k, self.M.shape[0]),) + shape, dt)
            if name == "h":
                b[:, -1] = 1.0                           # the last block's d is 1
        return b[:k]

    def subset(self, which):
        """The same problem restricted to the members ``which`` (no recomputation)."""
        sub = object.__new__(_Problem)
        sub.__dict__.update(self.__dict__)
        sub.M, sub.lin = self.M[which], self.lin[which]
        sub._ws = {}
        return sub

    def coefs(self, theta):
        """(d and g of all blocks, log d of all blocks) from the variables."""
        k = theta.shape[0]
        x = np.concatenate([theta[:, :self.nx], np.zeros((k, 1))], axis=1)
        return np.concatenate([np.exp(x), theta[:, self.nx:]], axis=1), x

    def split(self, theta):
        """Optimisation variables ``(x_1..x_{nb-1}, g)`` -> (log d, scaled g~)."""
        k = theta.shape[0]
        x = np.concatenate([theta[:, :self.nx], np.zeros((k, 1))], axis=1)
        return x, theta[:, self.nx:self.np] * np.exp(-x[:, self.st.real])

    def H(self, idx, theta):
        cf, x = self.coefs(theta)
        k, n = theta.shape[0], self.st.nr
        lin = self.lin if self._whole(idx, self.lin.shape[0]) else np.take(
            self.lin, idx, axis=0, out=self._buf("lin", k))
        P = (cf[:, None, :] @ lin)[:, 0].reshape(k, n, n)
        s = np.exp(-0.5 * x)[:, self.st.colblk]
        return P * (s[:, :, None] * s[:, None, :])

    def eig(self, idx, theta):
        """Eigen-decomposition of H at ``theta`` (members ``idx`` of the batch)."""
        return _la.eigh(self.H(idx, theta))

    def values(self, idx, theta):
        return _la.eigvalsh(self.H(idx, theta))

    def derivs(self, idx, theta, lam, V, t):
        """Smoothed value ``F_t``, the Newton right-hand sides and the Hessian.

        Returns ``F`` (k,), ``rhs`` (k, np, 2) = ``-[gradient, d(gradient)/dt]``
        and the Hessian (k, np, np).

        With ``x = log d`` and ``H = diag(s) P diag(s)``:
        ``dH/dx_i = A^H E_i A - (C_i H + H C_i) / 2`` (``C_i`` the columns of
        block ``i``) and ``dH/dg_r = (j/d_r) (e_c A_rho - A_rho^H e_c^T)``, so
        ``E_a = V^H (dH/dtheta_a) V`` is a fixed combination of outer products
        of rows of ``B = A V`` and ``V`` (the ``V`` products weighted by
        ``-(lam_j + lam_l) / 2``).  The Hessian is the Daleckii-Krein term (the
        ``j = l`` part as a covariance of the eigenvalue gradients, free of
        cancellation) plus the second derivatives of ``H`` contracted with
        ``Pi = V diag(p) V^H``.  Large arrays live in preallocated buffers
        (fresh ones of this size cost page faults).
        """
        st, nx, ng, n = self.st, self.nx, self.ng, self.n
        nn = n * n
        k = V.shape[0]
        h = self._buf("h", k)
        np.exp(0.5 * theta[:, :nx], out=h[:, :nx])
        A = self._rows(self.M, idx) * (h[:, self.hrow] / h[:, self.hcol])
        B = A @ V
        # softmax weights
        lmax = lam[:, -1]
        ti = 1.0 / t
        e = np.exp((lam - lmax[:, None]) * ti[:, None])
        Z = e.sum(1)
        p = e / Z[:, None]
        F = lmax + t * np.log(Z)
        # E_a from outer products conj(L_m)^T R_m of the rows of L = [B_x, V_x, V_R,
        # B_R j/d], R = [B_x, V_x, B_R j/d, V_R]
        L, R = self._buf("L", k), self._buf("R", k)
        Bx, Vx = B[:, self.rx], V[:, self.cx]
        if ng:
            dinv = 1.0 / h[:, self.real_ch] ** 2                     # 1 / d of the channels
            bc = B[:, self.rrows] * (1j * dinv)[:, :, None]
            Vr = V[:, self.rcols]
            np.concatenate([Bx, Vx, Vr, bc], axis=1, out=L)
            np.concatenate([Bx, Vx, bc, Vr], axis=1, out=R)
        else:
            np.concatenate([Bx, Vx], axis=1, out=L)
            np.concatenate([Bx, Vx], axis=1, out=R)
        O = self._buf("O", k).reshape(k, -1, n, n)
        np.matmul(np.conj(L)[:, :, :, None], R[:, :, None, :], out=O)    # outer products
        O[:, self.ov] *= (-0.5 * (lam[:, :, None] + lam[:, None, :]))[:, None]   # V_x rows
        E = self._buf("E", k)
        if self.pairs:       # every parameter sums exactly two consecutive row blocks of O
            O = O.reshape(k, -1, nn)
            np.add(O[:, :nx], O[:, nx:2 * nx], out=E[:, :nx])
            if ng:
                np.add(O[:, 2 * nx:2 * nx + ng], O[:, 2 * nx + ng:], out=E[:, nx:])
        else:
            np.matmul(self.Cx, O.view(float).reshape(k, -1, 2 * nn), out=E.view(float))
        dE = E[:, :, ::n + 1].real                                # eigenvalue gradients
        rhs = self._buf("rhs", k)
        grad = np.matmul(dE, p[:, :, None], out=rhs[:, :, :1])[:, :, 0]
        dEc = dE - grad[:, :, None]
        np.matmul(dEc, (p * lam)[:, :, None], out=rhs[:, :, 1:])
        rhs[:, :, 1] *= (ti * ti)[:, None]
        rhs[:, :, 0] *= -1.0
        hess = (dEc * (p * ti[:, None])[:, None, :]) @ np.swapaxes(dEc, 1, 2)
        # off-diagonal Daleckii-Krein weights (divided differences of p)
        dl = lam[:, :, None] - lam[:, None, :]
        pj = p[:, :, None] * np.ones(n)
        gam = np.where(np.abs(dl) > 1e-8 * t[:, None, None], (pj - p[:, None, :]) / dl,
                       pj * ti[:, None, None])
        gam.reshape(k, nn)[:, ::n + 1] = 0.0
        # Re(sum_jl gam_jl E_a[jl] conj(E_b[jl])) as a real product of (re, im) pairs
        EG = np.multiply(E, gam.reshape(k, 1, nn), out=self._buf("EG", k))
        hess += EG.view(float) @ np.swapaxes(E.view(float), 1, 2)
        # second derivatives of H contracted with Pi = V diag(p) V^H
        VH = np.conj(np.swapaxes(V, 1, 2))
        W = (np.concatenate([V, B], axis=1) * p[:, None, :]) @ VH
        Pi, AP = W[:, :n], W[:, n:]
        CA = (np.conj(A) * AP).real
        T3 = (np.conj(Pi) * ((V * lam[:, None, :]) @ VH)).real
        T2 = self.ErowT @ CA
        if not self.ecol_id:
            T2 = T2 @ self.Ecol
            T3 = self.EcolT @ T3 @ self.Ecol
        T = 0.5 * T3 - T2 - np.swapaxes(T2, 1, 2)
        nb = st.nblocks
        T.reshape(k, nb * nb)[:, ::nb + 1] += T2.sum(2) + 0.5 * T3.sum(2)
        hess[:, :nx, :nx] += T[:, :nx, :nx]
        if ng:
            X = np.conj(A[:, self.rrows]) * Pi[:, self.rcols]               # (k, nch, nr)
            if not self.ecol_id:
                X = X @ self.Ecol                                        # (k, nch, nb)
            Xf = X.reshape(k, -1)
            Xf[:, self.xflat] -= AP.reshape(k, -1)[:, self.apflat]
            T4 = X.imag * dinv[:, :, None]
            if not self.ch_id:
                T4 = self.EchT @ T4                                      # (k, ng, nb)
            T4 = T4[:, :, :nx]
            hess[:, nx:, :nx] -= T4
            hess[:, :nx, nx:] -= np.swapaxes(T4, 1, 2)
        return F, rhs, hess

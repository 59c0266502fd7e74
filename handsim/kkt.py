"""Active-set Newton on the Karush-Kuhn-Tucker conditions of a bound- and
equality-constrained problem with a diagonal quadratic objective:

    minimise  g(z) = 1/2 z' diag(D) z + d' z   subject to  c(z) = 0,  lo <= z <= hi.

Why it exists: a general optimiser (SLSQP, trust-region least squares) stops where its
own tolerances say, and where that is depends on the rounding of every BLAS call on its
way there, so the same problem solved on two processors ends at two points. The KKT
conditions of a strict local minimum define one point, whatever the path: with the set
of bounds that hold (the active set) fixed, Newton converges on

    grad g + J' lam - mu = 0,   c = 0,   z_A at their bounds,

to round-off, and the answer is unique when the KKT matrix [H J_F'; J_F 0] is
nonsingular (J_F of full row rank, the reduced Hessian Z' H Z nonsingular), strictly
so (a strict local minimum) when Z' H Z is positive definite. The solver reports both,
with the active set and the final residual, so a caller can say why its answer is
unique. H's constraint part (sum lam_i d2c_i) comes from differences of the exact
Jacobians; only the Newton matrix uses it, never the residual, so its error slows the
convergence slightly and does not move the converged point.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

HESSIAN_STEP = 1e-7       # forward-difference step of the exact Jacobians (rad or excitation)


@dataclass
class KKTResult:
    z: np.ndarray
    lam: np.ndarray
    converged: bool
    residual: float                 # max |KKT residual| over the free rows and the constraints
    at_lower: list = field(default_factory=list)     # indices held at their lower bound
    at_upper: list = field(default_factory=list)
    reduced_hessian_min_eig: float = float("nan")    # > 0: a strict local minimum
    kkt_matrix_cond: float = float("nan")
    iterations: int = 0
    message: str = ""


def _lam_estimate(grad_f, JF):
    """Multipliers that best cancel the free gradient: min |grad_F + J_F' lam|."""
    return np.linalg.lstsq(JF.T, -grad_f, rcond=None)[0]


def _constraint_hessian(jac, z, lam, free, lo, hi):
    """sum_i lam_i d2c_i/dz2 on the free block, by forward differences of J' lam (away
    from the nearer bound, so a point never leaves the box)."""
    base = jac(z).T @ lam
    nf = len(free)
    H = np.empty((nf, nf))
    for k, j in enumerate(free):
        h = HESSIAN_STEP
        if z[j] + h > hi[j]:
            h = -h
        zp = z.copy()
        zp[j] += h
        H[:, k] = ((jac(zp).T @ lam) - base)[free] / h
    return 0.5 * (H + H.T)


def solve_kkt(con, jac, D, d, z0, lo, hi, active_tol=1e-7, tol=1e-11, max_iter=200,
              bounded=None) -> KKTResult:
    """Refine z0 to a KKT point of min 1/2 z'Dz + d'z s.t. con(z) = 0, lo <= z <= hi.

    con(z) -> (m,), jac(z) -> (m, n). Variables within active_tol of a bound start held
    there (only those flagged in `bounded`, default all). Primal active set: a Newton
    step that would leave the box stops at the first bound it meets and holds that
    variable; at convergence a held variable whose bound multiplier has the wrong sign is
    released. Returns the point, its multipliers, the active set and the diagnostics."""
    z = np.clip(np.asarray(z0, float).copy(), lo, hi)
    n = z.size
    D, d = np.asarray(D, float), np.asarray(d, float)
    bounded = np.ones(n, bool) if bounded is None else np.asarray(bounded, bool)
    span = hi - lo
    held_lo = bounded & (z - lo <= active_tol * span)
    held_hi = bounded & (hi - z <= active_tol * span) & ~held_lo
    z[held_lo], z[held_hi] = lo[held_lo], hi[held_hi]
    lam = None
    res = np.inf
    msg = "iteration limit"
    released: set = set()
    it = 0
    for it in range(1, max_iter + 1):
        free = np.flatnonzero(~(held_lo | held_hi))
        c, J = con(z), jac(z)
        grad = D * z + d
        if lam is None:
            lam = _lam_estimate(grad[free], J[:, free])
        r1 = grad[free] + J[:, free].T @ lam
        res = max(float(np.abs(r1).max(initial=0.0)), float(np.abs(c).max()))
        if res <= tol:
            mu = grad + J.T @ lam           # bound multipliers: >= 0 at a lower, <= 0 at an upper bound
            wrong = np.where(held_lo, -mu, 0.0) + np.where(held_hi, mu, 0.0)
            j = int(np.argmax(wrong))
            if wrong[j] > 1e3 * tol and j not in released:
                released.add(j)              # release the worst one, once: no cycling
                held_lo[j] = held_hi[j] = False
                continue
            msg = "converged"
            break
        nf, m = len(free), c.size
        H = np.diag(D[free]) + _constraint_hessian(jac, z, lam, free, lo, hi)
        K = np.zeros((nf + m, nf + m))
        K[:nf, :nf] = H
        K[:nf, nf:] = J[:, free].T
        K[nf:, :nf] = J[:, free]
        try:
            step = np.linalg.solve(K, -np.concatenate([r1, c]))
        except np.linalg.LinAlgError:
            msg = "singular KKT matrix"
            break
        dz, dlam = step[:nf], step[nf:]
        if not np.all(np.isfinite(step)):
            msg = "non-finite Newton step"
            break
        # the longest step inside the box; the variable that stops it is held at its bound
        alpha, block, block_hi = 1.0, -1, False
        for k, j in enumerate(free):
            if not bounded[j] or dz[k] == 0.0:
                continue
            lim = (hi[j] - z[j]) / dz[k] if dz[k] > 0 else (lo[j] - z[j]) / dz[k]
            if lim < alpha:
                alpha, block, block_hi = max(lim, 0.0), j, dz[k] > 0
        z[free] += alpha * dz
        lam = lam + alpha * dlam
        if block >= 0:
            if block_hi:
                held_hi[block], z[block] = True, hi[block]
            else:
                held_lo[block], z[block] = True, lo[block]
    free = np.flatnonzero(~(held_lo | held_hi))
    out = KKTResult(z=z, lam=np.zeros(0) if lam is None else lam, converged=msg == "converged",
                    residual=float(res), at_lower=[int(i) for i in np.flatnonzero(held_lo)],
                    at_upper=[int(i) for i in np.flatnonzero(held_hi)], iterations=it, message=msg)
    if out.converged:
        J = jac(z)[:, free]
        H = np.diag(D[free]) + _constraint_hessian(jac, z, out.lam, free, lo, hi)
        # null-space basis of J_F from its SVD; the reduced Hessian on it
        _, sv, vt = np.linalg.svd(J)
        rank = int(np.sum(sv > sv[0] * 1e-12)) if sv.size else 0
        Z = vt[rank:].T
        out.reduced_hessian_min_eig = float(np.linalg.eigvalsh(Z.T @ H @ Z).min()) if Z.shape[1] else float("inf")
        K = np.block([[H, J.T], [J, np.zeros((J.shape[0], J.shape[0]))]])
        out.kkt_matrix_cond = float(np.linalg.cond(K))
    return out


__all__ = ["KKTResult", "solve_kkt"]

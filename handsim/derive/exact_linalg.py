"""Dense linear algebra whose every rounding is fixed by this file: the same bits on any
machine, BLAS kernel and thread count.

numpy's `@`, `np.dot`, `np.inner`, `np.linalg.*`, `np.tensordot` and `np.einsum(optimize=True)`
hand the arithmetic to BLAS/LAPACK, whose kernels (chosen at run time from the CPU, or by
OPENBLAS_CORETYPE) and thread splits sum in different orders: the derived model file then
depends on the machine in its last written digits.  Rounding the output to fewer digits does
not cure that (a value near a rounding boundary still flips).  Here every product is an
elementwise numpy multiply (one IEEE rounding per element, never fused with the add) and
every sum a sequence of elementwise adds in an order fixed by the number of terms alone
(`_sum0`: chunks of _ROWS terms, each summed pairwise, then the chunk sums pairwise).
Elementwise ufuncs give the same bits for any memory layout and SIMD width, so the results
do not depend on C/F order, on how a product is split into blocks, on what else is in the
same product, or on numpy's own reduction strategy.

Built on that: `lstsq` (Householder QR), `lu_solve` (partial pivoting) and
`least_squares_box` (a bounded Levenberg-Marquardt with a fixed iteration rule).  They are
written for the derivation's sizes (tens of thousands of rows, hundreds of columns at most),
not for speed in general.
"""

from __future__ import annotations

import math

import numpy as np

# A sum over k terms adds them in chunks of _ROWS consecutive terms, each chunk pairwise
# (tree order), then the chunk sums pairwise: the order depends on k alone.  The chunks keep
# the temporaries in cache; _BLOCK (elements) bounds a temporary by splitting the
# dimensions that are not summed, which does not change any sum.
_ROWS = 256
_BLOCK = 1 << 17


def _tree(buf: np.ndarray) -> None:
    """Pairwise sum over axis 0, in place, into buf[0]: element i is added to element i + h,
    h = ceil(n / 2), then the first h are summed the same way.  Error O(log n) eps."""
    n = buf.shape[0]
    while n > 1:
        h = (n + 1) // 2
        buf[:n - h] += buf[h:n]         # disjoint halves: an elementwise add
        n = h


def _part(x: np.ndarray, rows: slice, cols: slice) -> np.ndarray:
    """x[rows, cols], leaving a broadcast (length-1) axis whole."""
    return x[rows if x.shape[0] != 1 else slice(None), cols if x.shape[1] != 1 else slice(None)]


def _sum0(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """sum over axis 0 of a * b (broadcast against each other, at least 2-D) in the fixed
    order above: each product rounded once (an elementwise multiply, never fused), each
    sum an elementwise add, so the bits do not depend on memory layout or SIMD width."""
    shape = np.broadcast_shapes(a.shape, b.shape)
    k, free = shape[0], shape[1:]
    out = np.zeros(free)
    if k == 0 or out.size == 0:
        return out
    rows = min(k, _ROWS)
    width = max(1, _BLOCK // (rows * math.prod(free[1:])))
    width = min(width, free[0])
    nchunk = -(-k // _ROWS)
    buf = np.empty((rows, width) + free[1:])
    part = np.empty((nchunk, width) + free[1:])
    for c0 in range(0, free[0], width):
        cs = slice(c0, min(c0 + width, free[0]))
        w = cs.stop - cs.start
        for i in range(nchunk):
            rs = slice(i * _ROWS, min(k, (i + 1) * _ROWS))
            kk = rs.stop - rs.start
            np.multiply(_part(a, rs, cs), _part(b, rs, cs), out=buf[:kk, :w])
            _tree(buf[:kk, :w])
            part[i, :w] = buf[0, :w]
        _tree(part[:, :w])
        out[cs] = part[0, :w]
    return out


def _float(x) -> np.ndarray:
    return np.asarray(x, dtype=float)


def tree_sum(x, axis: int = 0) -> np.ndarray:
    """Sum along `axis` in this module's fixed order."""
    x = np.moveaxis(_float(x), axis, 0)
    if x.ndim == 1:
        return np.float64(_sum0(x[:, None], np.ones((1, 1)))[0])
    return _sum0(x, np.ones((1,) * x.ndim))


def dot(a, b) -> float:
    """a . b of two vectors."""
    a, b = _float(a), _float(b)
    if a.ndim != 1 or a.shape != b.shape:
        raise ValueError(f"dot: shapes {a.shape} and {b.shape}")
    return float(_sum0(a[:, None], b[:, None])[0])


def norm(x) -> float:
    """Euclidean norm of a vector."""
    return math.sqrt(dot(x, x))


def matvec(A, x) -> np.ndarray:
    """A @ x: A (m, n), x (n,) -> (m,)."""
    A, x = _float(A), _float(x)
    if A.ndim != 2 or x.shape != A.shape[1:]:
        raise ValueError(f"matvec: shapes {A.shape} and {x.shape}")
    return _sum0(A.T, x[:, None])


def vecmat(x, A) -> np.ndarray:
    """x @ A (= A.T @ x): x (m,), A (m, n) -> (n,)."""
    A, x = _float(A), _float(x)
    if A.ndim != 2 or x.shape != A.shape[:1]:
        raise ValueError(f"vecmat: shapes {x.shape} and {A.shape}")
    return _sum0(A, x[:, None])


def matmul(A, B) -> np.ndarray:
    """A @ B for 2-D A (m, k) and B (k, n); a 1-D operand is a vector (matvec/vecmat/dot)."""
    A, B = _float(A), _float(B)
    if A.ndim == 1 and B.ndim == 1:
        return np.float64(dot(A, B))
    if B.ndim == 1:
        return matvec(A, B)
    if A.ndim == 1:
        return vecmat(A, B)
    if A.ndim != 2 or B.ndim != 2 or A.shape[1] != B.shape[0]:
        raise ValueError(f"matmul: shapes {A.shape} and {B.shape}")
    return _sum0(A.T[:, :, None], B[:, None, :])


def contract(T, c, axis: int) -> np.ndarray:
    """sum_k T[..., k, ...] c[k] over `axis` of T (e.g. a basis (n, K, M) with coefficients
    (K,) -> (n, M))."""
    T, c = _float(T), _float(c)
    Tk = np.moveaxis(T, axis, 0)
    if c.shape != Tk.shape[:1]:
        raise ValueError(f"contract: axis {axis} of {T.shape} against {c.shape}")
    if Tk.ndim == 1:
        return np.float64(dot(Tk, c))
    return _sum0(Tk, c.reshape((-1,) + (1,) * (Tk.ndim - 1)))


def column_norms(A) -> np.ndarray:
    """Euclidean norm of each column of A (m, n)."""
    A = _float(A)
    return np.sqrt(_sum0(A, A))


# --- solvers -------------------------------------------------------------------------------
def lstsq(A, b) -> np.ndarray:
    """x minimising |A x - b| for A (m, n) of full column rank, m >= n: Householder QR in
    column order (no pivoting), then back substitution.  Backward stable, so the error is
    the problem's conditioning times eps, as with LAPACK's least-squares drivers (which
    choose their own blocking and kernels, and so their own bits).  Raises on a column that
    is (numerically) a combination of the ones before it."""
    R = np.array(A, dtype=float, order="C")         # overwritten by R (upper triangle)
    y = np.array(b, dtype=float)
    m, n = R.shape
    if y.shape != (m,) or m < n:
        raise ValueError(f"lstsq: shapes {R.shape} and {y.shape} (need m >= n)")
    floor = m * np.finfo(float).eps * column_norms(R)
    diag = np.empty(n)
    for j in range(n):
        v = R[j:, j].copy()
        alpha = norm(v)
        if not alpha > floor[j]:
            raise np.linalg.LinAlgError(f"lstsq: column {j} is (numerically) dependent on the earlier ones")
        # reflect the column onto s e1 with s = -sign(x0) |x|: v = x - s e1 has no cancellation
        s = -alpha if v[0] >= 0 else alpha
        v[0] -= s
        tau = 2.0 / dot(v, v)                       # H = I - tau v v^T
        if j + 1 < n:
            w = vecmat(v, R[j:, j + 1:]) * tau
            R[j:, j + 1:] -= np.multiply(v[:, None], w[None, :])
        y[j:] -= v * (dot(v, y[j:]) * tau)
        diag[j] = s
    return _back_substitute(R, diag, y[:n])


def _back_substitute(U, diag, y) -> np.ndarray:
    """Solve the upper triangle of U (its diagonal given separately) against y (n,) or (n, k)."""
    n = len(diag)
    x = np.empty(y.shape)
    for i in range(n - 1, -1, -1):
        if y.ndim == 1:
            t = y[i] - dot(U[i, i + 1:n], x[i + 1:]) if i + 1 < n else y[i]
        else:
            t = y[i] - vecmat(U[i, i + 1:n], x[i + 1:]) if i + 1 < n else y[i]
        x[i] = t / diag[i]
    return x


def lu_solve(A, b) -> np.ndarray:
    """x with A x = b for a square A (n, n), b (n,) or (n, k): Gaussian elimination with
    partial pivoting (the first largest |pivot| wins a tie), then back substitution.
    Raises on an exactly singular pivot column."""
    LU = np.array(A, dtype=float, order="C")
    x = np.array(b, dtype=float)
    n = LU.shape[0]
    if LU.shape != (n, n) or x.shape[:1] != (n,) or x.ndim > 2:
        raise ValueError(f"lu_solve: shapes {LU.shape} and {x.shape}")
    for j in range(n):
        p = j + int(np.argmax(np.abs(LU[j:, j])))
        if LU[p, j] == 0.0:
            raise np.linalg.LinAlgError(f"lu_solve: singular matrix (column {j})")
        if p != j:
            LU[[j, p]] = LU[[p, j]]
            x[[j, p]] = x[[p, j]]
        if j + 1 < n:
            l = LU[j + 1:, j] / LU[j, j]
            LU[j + 1:, j + 1:] -= np.multiply(l[:, None], LU[j, None, j + 1:])
            x[j + 1:] -= np.multiply(l.reshape((-1,) + (1,) * (x.ndim - 1)), x[j, None])
    return _back_substitute(LU, np.diag(LU).copy(), x)


def jacobian(fun, x, step: float) -> np.ndarray:
    """d fun / d x (m, n) by central differences of width 2 step (the difference of the
    arguments as actually rounded is the divisor)."""
    x = np.asarray(x, dtype=float)
    cols = []
    for j in range(len(x)):
        xp, xm = x.copy(), x.copy()
        xp[j] += step
        xm[j] -= step
        cols.append((np.asarray(fun(xp), dtype=float) - np.asarray(fun(xm), dtype=float)) / (xp[j] - xm[j]))
    return np.column_stack(cols)


def least_squares_box(fun, x0, lo, hi, *, jac=None, step: float = 2.0 ** -17, max_iter: int = 200):
    """x minimising |fun(x)|^2 over the box lo <= x <= hi, for small problems.

    A fixed iteration rule, so that where it stops depends on the problem alone (all its
    arithmetic is this module's).  At each iterate: J = jac(x) (or central differences of
    width 2 step); a variable on a bound whose gradient J^T r points out of the box is held
    there; the step solves (J^T J + lam diag(J^T J)) d = -J^T r over the others (lu_solve)
    and is clipped onto the box.  First Levenberg-Marquardt: a step is taken only if it
    lowers |r|^2 (then lam / 10, else lam x 10), until a step taken moves no variable by
    more than _NEAR relative.  From there |r|^2 stops deciding (a step of 1e-9 changes it in
    its last bits), so Gauss-Newton (lam = 0) steps are taken unconditionally until one is
    below _TOL relative, or for _POLISH steps after the first below _FLOOR (the round-off
    floor of the gradient; iterates then hop between neighbouring floats).  Returns
    (x, iterations)."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    x = np.clip(np.asarray(x0, dtype=float), lo, hi)
    r = np.asarray(fun(x), dtype=float)
    cost = dot(r, r)
    lam = 1e-3
    newton, polish = False, 0
    for it in range(1, max_iter + 1):
        J = np.asarray(jac(x), dtype=float) if jac is not None else jacobian(fun, x, step)
        g = vecmat(r, J)
        H = matmul(J.T, J)
        held = ((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0))
        free = np.flatnonzero(~held)
        if free.size == 0:
            return x, it
        HF = H[np.ix_(free, free)]
        damp = np.diag(lam * np.maximum(np.diag(HF), np.finfo(float).tiny))
        while True:
            d = np.zeros_like(x)
            d[free] = lu_solve(HF if newton else HF + damp, -g[free])
            xn = np.clip(x + d, lo, hi)
            size = float(np.max(np.abs(xn - x) / np.maximum(np.abs(x), 1.0)))
            rn = np.asarray(fun(xn), dtype=float)
            cn = dot(rn, rn)
            if newton or cn < cost:
                break
            lam *= 10.0
            if lam > 1e20:              # no step lowers |r|^2: at a minimum to round-off
                return x, it
            damp *= 10.0
        x, r, cost = xn, rn, cn
        lam = max(lam / 10.0, 1e-15)
        newton = newton or size <= _NEAR
        if size <= _TOL:
            return x, it
        if size <= _FLOOR:
            polish += 1
            if polish == _POLISH:
                return x, it
    raise RuntimeError(f"least_squares_box: no convergence in {max_iter} iterations")


_NEAR = 1e-6        # relative step from which least_squares_box takes Gauss-Newton steps
_TOL = 1e-15        # relative step at which it has converged
_FLOOR = 1e-13      # relative step at the round-off floor of the gradient ...
_POLISH = 5         # ... after which it stops this many steps later

"""handsim.derive.exact_linalg: BLAS-free products and solvers whose bits are fixed.

The products are checked against numpy (accuracy) and against a plain-Python statement of
the documented summation order (bits); the bits must not depend on memory layout, views or
on how much else is in the same product.  lstsq and lu_solve are checked against LAPACK to
the problem's conditioning, least_squares_box on problems with a known minimum."""
from __future__ import annotations

import math

import numpy as np
import pytest

from handsim.derive import exact_linalg as xl

EPS = np.finfo(float).eps


def _reference_sum(terms: list[float]) -> float:
    """The documented order, in Python floats: chunks of _ROWS consecutive terms, each
    summed pairwise (element i + element i + ceil(n/2), repeated), then the chunk sums
    pairwise."""
    def tree(v):
        v = list(v)
        n = len(v)
        while n > 1:
            h = (n + 1) // 2
            for i in range(n - h):
                v[i] = v[i] + v[i + h]
            n = h
        return v[0] if v else 0.0
    R = xl._ROWS
    return tree([tree(terms[i:i + R]) for i in range(0, len(terms), R)])


@pytest.mark.parametrize("n", [1, 2, 3, 7, 255, 256, 257, 600, 1000])
def test_dot_follows_the_documented_order_bit_for_bit(n):
    rng = np.random.default_rng(n)
    a, b = rng.standard_normal(n), rng.standard_normal(n) * 10.0 ** rng.integers(-8, 8, n)
    want = _reference_sum([float(x) * float(y) for x, y in zip(a, b)])
    assert xl.dot(a, b) == want
    assert xl.tree_sum(a * b) == want


def test_order_is_pairwise_not_sequential():
    # sequentially (1e16 + 1) - 1e16 + 1 = 1 (1 is lost against 1e16); pairwise (1e16 - 1e16) + (1 + 1)
    assert xl.dot([1e16, 1.0, -1e16, 1.0], [1.0, 1.0, 1.0, 1.0]) == 2.0


def _rel(got, want, scale):
    return float(np.max(np.abs(got - want) / scale))


def test_products_agree_with_numpy():
    rng = np.random.default_rng(1)
    A = rng.standard_normal((700, 300))
    B = rng.standard_normal((300, 40))
    x, y = rng.standard_normal(300), rng.standard_normal(700)
    # error relative to the sum of |terms| (what any summation order is accurate to)
    assert _rel(xl.matvec(A, x), A @ x, np.abs(A) @ np.abs(x)) < 1e-14
    assert _rel(xl.vecmat(y, A), y @ A, np.abs(y) @ np.abs(A)) < 1e-14
    assert _rel(xl.matmul(A, B), A @ B, np.abs(A) @ np.abs(B)) < 1e-14
    assert abs(xl.dot(x, x) - x @ x) < 1e-14 * (x @ x)
    assert abs(xl.norm(x) - np.linalg.norm(x)) < 1e-14 * np.linalg.norm(x)
    assert np.max(np.abs(xl.column_norms(A) - np.linalg.norm(A, axis=0))) < 1e-14 * np.max(np.linalg.norm(A, axis=0))
    T, c = rng.standard_normal((50, 30, 4)), rng.standard_normal(30)
    assert _rel(xl.contract(T, c, axis=1), np.einsum("nkj,k->nj", T, c),
                np.einsum("nkj,k->nj", np.abs(T), np.abs(c))) < 1e-14
    assert _rel(xl.tree_sum(A, axis=1), A.sum(axis=1), np.abs(A).sum(axis=1)) < 1e-14
    # 1-D operands of matmul, and empty sums
    assert xl.matmul(A, x).shape == (700,) and xl.matmul(y, A).shape == (300,)
    assert xl.matmul(x, x) == xl.dot(x, x)
    assert np.array_equal(xl.matvec(np.zeros((3, 0)), np.zeros(0)), np.zeros(3))


def test_products_are_bit_identical_for_any_layout_and_block():
    rng = np.random.default_rng(2)
    A = rng.standard_normal((600, 90))
    B = rng.standard_normal((90, 7))
    x, y = rng.standard_normal(90), rng.standard_normal(600)
    big = np.zeros((1200, 200))
    big[::2, 5:95] = A                                  # A as a strided view of a bigger array
    layouts = [A, np.asfortranarray(A), big[::2, 5:95], np.ascontiguousarray(A.T).T]
    ref_mv, ref_vm, ref_mm = xl.matvec(A, x), xl.vecmat(y, A), xl.matmul(A, B)
    for L in layouts:
        assert np.array_equal(xl.matvec(L, x), ref_mv)
        assert np.array_equal(xl.vecmat(y, L), ref_vm)
        assert np.array_equal(xl.matmul(L, np.asfortranarray(B)), ref_mm)
        assert np.array_equal(xl.column_norms(L), xl.column_norms(A))
    # each output is its own sum: the same bits alone or among others, transposed or not
    assert np.array_equal(ref_vm, xl.matvec(np.asfortranarray(A.T), y))
    assert all(ref_mv[i] == xl.dot(A[i], x) for i in range(0, 600, 37))
    assert all(ref_vm[j] == xl.vecmat(y, A[:, j:j + 1])[0] for j in range(90))
    assert all(ref_mm[i, j] == xl.dot(A[i], B[:, j]) for i in range(0, 600, 53) for j in range(7))
    T = rng.standard_normal((20, 30, 3))
    assert np.array_equal(xl.contract(T, x[:30], 1), xl.contract(np.asfortranarray(T), x[:30], 1))
    assert np.array_equal(xl.contract(T, x[:30], 1)[4], xl.matvec(T[4].T, x[:30]))


def test_a_temporary_block_does_not_change_the_bits(monkeypatch):
    rng = np.random.default_rng(3)
    A, x = rng.standard_normal((1000, 60)), rng.standard_normal(1000)
    ref = xl.vecmat(x, A)
    monkeypatch.setattr(xl, "_BLOCK", 1000)            # split into many column blocks
    assert np.array_equal(xl.vecmat(x, A), ref)


def _conditioned(rng, m, n, cond):
    U, _ = np.linalg.qr(rng.standard_normal((m, n)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return (U * np.geomspace(1.0, 1.0 / cond, n)) @ V.T


@pytest.mark.parametrize("cond", [1e1, 1e5, 1e9])
def test_lstsq_agrees_with_lapack_to_the_conditioning(cond):
    rng = np.random.default_rng(int(np.log10(cond)))
    m, n = 400, 12
    A = _conditioned(rng, m, n, cond) * np.geomspace(1.0, 1e3, n)    # unequal column scales
    x_true = rng.standard_normal(n)
    b = A @ x_true + 1e-3 * np.linalg.norm(A @ x_true) / np.sqrt(m) * rng.standard_normal(m)
    x = xl.lstsq(A, b)
    x_np = np.linalg.lstsq(A, b, rcond=None)[0]
    c = np.linalg.cond(A)
    r = np.linalg.norm(b - A @ x_np)
    # perturbation bound of least squares: eps (cond + cond^2 |r| / (|A| |x|)), with room
    bound = 100 * EPS * (c + c ** 2 * r / (np.linalg.norm(A, 2) * np.linalg.norm(x_np)))
    assert np.linalg.norm(x - x_np) / np.linalg.norm(x_np) < bound
    # both minimise the residual equally well
    assert abs(np.linalg.norm(b - A @ x) - r) <= 1e-12 * np.linalg.norm(b)
    # and layout does not matter
    assert np.array_equal(xl.lstsq(np.asfortranarray(A), b), x)


def test_lstsq_square_and_exact():
    A = np.array([[2.0, 1.0], [1.0, 3.0]])
    assert np.allclose(xl.lstsq(A, A @ np.array([1.0, -2.0])), [1.0, -2.0], rtol=0, atol=1e-15)


def test_lstsq_refuses_dependent_columns():
    rng = np.random.default_rng(5)
    A = rng.standard_normal((50, 3))
    A = np.column_stack([A, A[:, 0] - 2 * A[:, 2]])
    with pytest.raises(np.linalg.LinAlgError):
        xl.lstsq(A, rng.standard_normal(50))
    with pytest.raises(ValueError):
        xl.lstsq(A.T, rng.standard_normal(4))                    # fewer rows than columns


def test_lu_solve_agrees_with_lapack():
    rng = np.random.default_rng(6)
    for n in (1, 2, 5, 30):
        M = rng.standard_normal((n, n)) + n * np.eye(n)
        b = rng.standard_normal(n)
        x = xl.lu_solve(M, b)
        assert np.linalg.norm(x - np.linalg.solve(M, b)) <= 1e-13 * np.linalg.norm(x)
        assert np.array_equal(xl.lu_solve(np.asfortranarray(M), b), x)
        Bm = rng.standard_normal((n, 3))
        X = xl.lu_solve(M, Bm)
        assert np.max(np.abs(X - np.linalg.solve(M, Bm))) <= 1e-13 * np.max(np.abs(X))
        assert all(np.array_equal(X[:, k], xl.lu_solve(M, Bm[:, k])) for k in range(3))


def test_lu_solve_pivots_and_reaches_the_conditioning():
    # a zero leading entry needs the row exchange; a permutation is solved exactly
    P = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    assert np.array_equal(xl.lu_solve(P, [1.0, 2.0, 3.0]), [3.0, 1.0, 2.0])
    # without pivoting, the tiny pivot 1e-20 would wipe out the answer
    assert np.allclose(xl.lu_solve([[1e-20, 1.0], [1.0, 1.0]], [1.0, 2.0]), [1.0, 1.0], rtol=1e-15)
    n = 8
    H = 1.0 / (np.arange(n)[:, None] + np.arange(n)[None, :] + 1.0)   # Hilbert, cond 1.5e10
    x_true = np.ones(n)
    x = xl.lu_solve(H, H @ x_true)
    assert np.linalg.norm(x - x_true) / np.sqrt(n) < 100 * EPS * np.linalg.cond(H)
    with pytest.raises(np.linalg.LinAlgError):
        xl.lu_solve([[1.0, 2.0], [2.0, 4.0]], [1.0, 1.0])


def test_least_squares_box_finds_known_minima():
    # Rosenbrock as least squares, minimum (1, 1): converged to round-off
    f = lambda z: np.array([1.0 - z[0], 10.0 * (z[1] - z[0] ** 2)])
    jac = lambda z: np.array([[-1.0, 0.0], [-20.0 * z[0], 10.0]])
    for jac_ in (jac, None):
        z, _ = xl.least_squares_box(f, [-1.2, 1.0], [-5.0, -5.0], [5.0, 5.0], jac=jac_)
        assert np.max(np.abs(z - 1.0)) < (1e-15 if jac_ else 1e-9)
    # the same with the minimum cut off by a bound: x0 = 0.5 exactly, x1 the minimiser given x0
    z, _ = xl.least_squares_box(f, [-1.2, 1.0], [-5.0, -5.0], [0.5, 5.0], jac=jac)
    assert z[0] == 0.5 and abs(z[1] - 0.25) < 1e-15
    # a variable held at a bound whose gradient points out of the box, the other free
    g = lambda z: np.array([z[0] + 2.0, z[1] - 0.3, 0.1 * z[0] * z[1]])
    z, _ = xl.least_squares_box(g, [0.5, 0.5], [0.0, -1.0], [1.0, 1.0])
    assert z[0] == 0.0 and abs(z[1] - 0.3) < 1e-12


def test_least_squares_box_agrees_with_scipy_and_ends_on_the_same_bits():
    from scipy.optimize import least_squares
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 3.0, 25)
    data = 2.0 * np.exp(-1.3 * t) + 0.5 * np.sin(2.0 * t) + 0.01 * rng.standard_normal(t.size)
    f = lambda p: p[0] * np.exp(-p[1] * t) + p[2] * np.sin(2.0 * t) - data
    jac = lambda p: np.column_stack([np.exp(-p[1] * t), -p[0] * t * np.exp(-p[1] * t), np.sin(2.0 * t)])
    lo, hi = np.array([0.0, 0.0, -1.0]), np.array([5.0, 5.0, 1.0])
    z, _ = xl.least_squares_box(f, [1.0, 1.0, 0.0], lo, hi, jac=jac)
    ref = least_squares(f, [1.0, 1.0, 0.0], jac=jac, bounds=(lo, hi), xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    assert np.max(np.abs(z - ref)) < 1e-9
    # a minimum reached from elsewhere is the same to a few ulp: converged, not stopped early
    z2, _ = xl.least_squares_box(f, [3.0, 0.5, 0.7], lo, hi, jac=jac)
    assert np.max(np.abs(z2 - z) / np.abs(z)) < 8 * EPS


def test_jacobian_by_central_differences():
    f = lambda z: np.array([math.sin(z[0]) * z[1], z[1] ** 3])
    J = xl.jacobian(f, np.array([0.4, 1.5]), 2.0 ** -17)
    assert np.allclose(J, [[math.cos(0.4) * 1.5, math.sin(0.4)], [0.0, 3 * 1.5 ** 2]], rtol=1e-9, atol=1e-12)


def test_lstsq_column_already_along_the_first_axis():
    # x0 = |x| to within 1e-18: the reflection must go to -sign(x0)|x| e1, or v cancels to 0
    A = np.array([[1.0, 0.0], [1e-9, 1.0], [0.0, 1.0], [0.0, 2.0]])
    x_true = np.array([3.0, -1.0])
    assert np.max(np.abs(xl.lstsq(A, A @ x_true) - x_true)) < 1e-14

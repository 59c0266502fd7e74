"""handsim.kkt.solve_kkt on problems whose KKT points are known in closed form."""
from __future__ import annotations

import numpy as np
import pytest

from handsim.kkt import solve_kkt

INF = np.full(2, 1e9)


def _linear(a, b):
    """The constraint a . z = b and its Jacobian."""
    a = np.asarray(a, float)
    return (lambda z: np.array([a @ z - b])), (lambda z: a[None, :].copy())


def test_equality_only_reaches_the_projection_to_round_off():
    # min 1/2 |z|^2 s.t. z0 + z1 = 1: z = (0.5, 0.5), lambda = -0.5
    con, jac = _linear([1.0, 1.0], 1.0)
    r = solve_kkt(con, jac, np.ones(2), np.zeros(2), np.array([3.0, -2.0]), -INF, INF)
    assert r.converged and r.residual <= 1e-11
    np.testing.assert_allclose(r.z, [0.5, 0.5], atol=1e-14)
    np.testing.assert_allclose(r.lam, [-0.5], atol=1e-14)
    assert r.at_lower == [] and r.at_upper == []
    assert r.reduced_hessian_min_eig == pytest.approx(1.0)


def test_a_bound_that_blocks_is_held_and_one_that_does_not_is_released():
    con, jac = _linear([1.0, 1.0], 1.0)
    # z1 >= 0.7 binds: z = (0.3, 0.7)
    lo = np.array([-1e9, 0.7])
    r = solve_kkt(con, jac, np.ones(2), np.zeros(2), np.array([0.0, 1.0]), lo, INF)
    assert r.converged
    np.testing.assert_allclose(r.z, [0.3, 0.7], atol=1e-14)
    assert r.at_lower == [1]
    # started on a bound that does not bind (z1 >= 0.2, starting at 0.2): released
    lo = np.array([-1e9, 0.2])
    r = solve_kkt(con, jac, np.ones(2), np.zeros(2), np.array([0.8, 0.2]), lo, INF)
    assert r.converged
    np.testing.assert_allclose(r.z, [0.5, 0.5], atol=1e-14)
    assert r.at_lower == []


def test_nonlinear_constraint_and_the_reduced_hessian_sign():
    # min (z0 - 2)^2 + z1^2 on the unit circle: (1, 0) is the minimum, (-1, 0) the maximum
    def con(z):
        return np.array([z @ z - 1.0])

    def jac(z):
        return 2.0 * z[None, :]

    D, d = np.full(2, 2.0), np.array([-4.0, 0.0])
    r = solve_kkt(con, jac, D, d, np.array([0.8, 0.5]), -INF, INF)
    assert r.converged
    np.testing.assert_allclose(r.z, [1.0, 0.0], atol=1e-12)
    assert r.reduced_hessian_min_eig > 0            # a strict local minimum
    r = solve_kkt(con, jac, D, d, np.array([-0.8, 0.3]), -INF, INF)
    assert r.converged
    np.testing.assert_allclose(r.z, [-1.0, 0.0], atol=1e-12)
    assert r.reduced_hessian_min_eig < 0            # a KKT point that is a maximum: reported as such


def test_the_answer_does_not_depend_on_the_start():
    def con(z):
        return np.array([z @ z - 1.0])

    def jac(z):
        return 2.0 * z[None, :]

    D, d = np.full(2, 2.0), np.array([-4.0, 0.0])
    ends = [solve_kkt(con, jac, D, d, np.array(z0), -INF, INF).z for z0 in ([0.8, 0.5], [0.9, -0.4], [1.2, 1e-6])]
    for z in ends[1:]:
        assert np.abs(z - ends[0]).max() <= 1e-14

"""The most-effort search's release probes (handsim/equilibrium.py, RELEASE_PROBES): a
near-tie of two neighbouring strict maxima, one holding a muscle at its bound and one
just off it, is settled the same way from every start: the better one."""
from __future__ import annotations

import sys

import numpy as np
import pytest

import handsim.equilibrium  # noqa: F401  (the module, not the function handsim exports)
from handsim.kkt import solve_kkt

eqm = sys.modules["handsim.equilibrium"]


def _two_maxima():
    """max y^2 on y = h(x), 0 <= x <= 1: h falls from x = 0, has a minimum at S and a
    maximum at A = 6 S, where h(A) - h(0) = K A^2 (A - 3 S) / 6 = 1.8e-7. x = 0 (held at
    its bound, the multiplier of the right sign) and x = A are both strict local maxima,
    x = S a saddle between them."""
    K, S, A = 1e4, 1e-4, 6e-4

    def h(x):
        return 1.0 - K * (x ** 3 / 3 - (S + A) * x ** 2 / 2 + S * A * x)

    def con(z):
        return np.array([z[1] - h(z[0])])

    def jac(z):
        return np.array([[K * (z[0] - S) * (z[0] - A), 1.0]])

    D, d = np.array([0.0, -2.0]), np.zeros(2)
    lo, hi = np.array([0.0, -10.0]), np.array([1.0, 10.0])

    def refine(z0):
        return solve_kkt(con, jac, D, d, np.asarray(z0, float), lo, hi)

    def obj(z):
        return float(0.5 * D @ (z * z) + d @ z)

    return refine, obj, h, A


def test_release_probes_move_a_held_optimum_to_the_better_neighbour():
    refine, obj, h, A = _two_maxima()
    held = refine([0.0, 1.0])
    assert held.converged and held.at_lower == [0] and held.reduced_hessian_min_eig > 0
    best, improved = eqm._release_probes(refine, obj, held, {0})
    assert improved == 1 and best.converged and best.reduced_hessian_min_eig > 0 and best.at_lower == []
    np.testing.assert_allclose(best.z, [A, h(A)], atol=1e-12)
    assert obj(held.z) - obj(best.z) == pytest.approx(2 * 1.8e-7, rel=1e-3)
    # from the better optimum nothing improves: both starts end at the same point
    again, improved = eqm._release_probes(refine, obj, best, {0})
    assert improved == 0 and np.array_equal(again.z, best.z)


def test_release_probes_keep_a_point_when_the_gain_is_below_the_margin():
    refine, obj, _, _ = _two_maxima()
    held = refine([0.0, 1.0])
    kept, improved = eqm._release_probes(refine, obj, held, {0}, margin=1e-6)
    assert improved == 0 and np.array_equal(kept.z, held.z)
    kept, improved = eqm._release_probes(refine, obj, held, set())      # x not among the variables
    assert improved == 0 and np.array_equal(kept.z, held.z)


@pytest.fixture(scope="module")
def taut_flexors():
    """hand24 as it was before its strength was calibrated (the source F_max) with every
    calibrated tendon taut at 1.96 N (not 0.98 N): its posture B's most-effort equilibrium has a
    rival that holds PL at 0, lower by 2.7e-7 in sum u^2, which the fixed starts found or
    missed by the start. (The calibrated hand has no such near-tie there; this one is kept
    because it is a documented case of the rule.)"""
    from handsim.derive import tendon_slack
    from handsim.model import Model
    from handsim.model.file import read_model_file, uncalibrated
    from handsim.studies.tendon_slack import calibrated_model_spec
    spec, _ = read_model_file("hand24")
    taut = 0.2 * 9.80665
    saved = tendon_slack.targets
    try:        # the rule of that time: one tension for the flexors, extensors and wrist muscles
        tendon_slack.targets = lambda flexor_target=None: {g: (taut, "a study value") for g in
                                                           ("flexor", "extensor", "wrist")}
        return Model(calibrated_model_spec(uncalibrated(spec, ("f_max",)), taut))
    finally:
        tendon_slack.targets = saved


@pytest.mark.slow
def test_a_near_tie_of_most_effort_maxima_is_settled_the_same_from_every_start(taut_flexors, monkeypatch):
    monkeypatch.setattr(eqm, "RELEASE_PROBES", True)     # off by default (see the module)
    m = taut_flexors
    pl = list(m.muscle_names).index("PL")
    base = eqm.equilibrium(m, "B", "max", threads=1)
    moved = eqm.equilibrium(m, "B", "max", start_shift=1e-6 * np.cos(1.7 * np.arange(m.nq)))
    assert base.success and moved.success
    for e in (base, moved):
        assert "PL" not in e.kkt["at_lower"] and e.u[pl] == pytest.approx(6.297e-4, abs=1e-6)
    assert np.abs(np.degrees(base.q - moved.q)).max() <= 1e-6
    assert np.abs(base.u - moved.u).max() <= 1e-6
    # the rival itself, reached by the KKT solve with PL put at its bound: a strict optimum
    # the probes leave for the better one
    p = eqm._Problem(m, eqm.posture_target(m, "B"), None)
    z1, _ = eqm._phase1(p, 500)                   # the phase-1 point of `base`, cached
    weight, wtarget = eqm._effort_weights(p, z1, "max")

    def obj(z):
        return float(np.sum(weight * z * z - 2.0 * wtarget * z))

    z0 = np.concatenate([base.q, base.u])
    z0[m.nq + pl] = 0.0
    rival = p.refine(z0, weight, wtarget)
    assert rival.converged and rival.reduced_hessian_min_eig > 0 and m.nq + pl in rival.at_lower
    assert np.sum(rival.z[m.nq:] ** 2) == pytest.approx(base.effort_value - 2.7e-7, abs=2e-8)

    def refine(v):
        return p.refine(v, weight, wtarget)

    best, improved = eqm._release_probes(refine, obj, rival, set(range(m.nq, m.nq + m.nmus)))
    assert improved >= 1
    assert np.abs(np.degrees(best.z[: m.nq] - base.q)).max() <= 1e-6
    assert np.abs(best.z[m.nq:] - base.u).max() <= 1e-6

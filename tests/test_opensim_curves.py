"""Millard's curves as OpenSim builds them from the export's fits, against Chadwick's laws
(DESIGN eq 4) on grids denser than the fits', with the bounds the export states."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

pytest.importorskip("opensim")
import opensim as osim

from handsim.opensim import curves

W, K_REL, U_MAX, A, G_MAX = 0.56, 1.0, 0.04, 0.25, 1.5


def _values(curve, xs):
    return np.array([curve.calcValue(float(x)) for x in xs])


def test_active_force_length_within_0_04():
    c = osim.ActiveForceLengthCurve(*curves.active_force_length(W).params)
    l = np.linspace(0.5, 1.5, 401)
    err = np.abs(_values(c, l) - np.exp(-((l - 1) / W) ** 2))
    assert err.max() < 0.04
    assert c.calcValue(1.0) == pytest.approx(1.0, abs=1e-9)      # the optimum is the optimum


def test_force_velocity_within_0_03_with_exact_slopes():
    c = osim.ForceVelocityCurve(*curves.force_velocity(A, G_MAX).params)
    v = np.linspace(-1.0, 1.0, 401)
    assert np.abs(_values(c, v) - curves.chadwick_velocity(v, A, G_MAX)).max() < 0.03
    c3 = A * (G_MAX - 1) / (A + 1)
    assert c.calcValue(0.0) == pytest.approx(1.0, abs=1e-12)
    assert c.calcDerivative(0.0, 1) == pytest.approx(1 + 1 / A, rel=1e-9)          # both branches' slope at 0
    assert c.calcValue(-1.0) == pytest.approx(0.0, abs=1e-12)
    assert c.calcDerivative(-1.0, 1) == pytest.approx(1 / (1 + 1 / A), rel=1e-9)
    assert c.calcValue(1.0) == pytest.approx((G_MAX + c3) / (1 + c3), rel=1e-12)
    assert c.calcDerivative(1.0, 1) == pytest.approx((G_MAX - 1) * c3 / (1 + c3) ** 2, rel=1e-9)


def test_tendon_strain_within_0_05_u_max_at_every_force():
    """Inverted exactly (not the fit's first-order residual): the strain at which OpenSim's
    tendon carries each force, against Chadwick's u_max sqrt(F); slack below 0."""
    c = osim.TendonForceLengthCurve(*curves.tendon(U_MAX).params)
    forces = np.geomspace(0.002, 1.0, 97)
    strain = np.array([brentq(lambda e: c.calcValue(1 + e) - f, 0.0, 0.2, xtol=1e-15) for f in forces])
    assert np.abs(strain - U_MAX * np.sqrt(forces)).max() / U_MAX < 0.05
    assert c.calcValue(1.0) == 0.0 and c.calcValue(0.98) == 0.0


@pytest.mark.parametrize("pee_slack", [1.0, 1.15, 1.4])
def test_passive_fibre_within_10_percent_and_slack_below_pee_slack(pee_slack):
    c = osim.FiberForceLengthCurve(*curves.passive_fibre(W, K_REL, pee_slack))
    x = np.linspace(0.0, math.sqrt(curves.FIBRE_FIT_TOP) * W / math.sqrt(K_REL), 301)
    target = K_REL / W ** 2 * x ** 2
    got = _values(c, pee_slack + x)
    assert (np.abs(got - target) / (target + curves.FIBRE_FLOOR)).max() < 0.10
    assert np.all(_values(c, np.linspace(0.5, pee_slack - 1e-9, 21)) == 0.0)
    assert c.calcValue(pee_slack) < 1e-30


def test_the_fits_report_their_residuals_and_repeat_exactly():
    """Fit.residual is the worst residual on the fit's own grid (below the bounds above);
    fitted again from scratch, every parameter is the same to the last bit."""
    fits = {"active": (curves.active_force_length, (W,), 0.04), "velocity": (curves.force_velocity, (A, G_MAX), 0.03),
            "tendon": (curves.tendon, (U_MAX,), 0.05), "fibre": (curves.passive_fibre_shape, (W, K_REL), 0.10)}
    for name, (fn, args, bound) in fits.items():
        first = fn(*args)
        assert 0 < first.residual < bound, name
        fn.cache_clear()
        assert fn(*args) == first, name

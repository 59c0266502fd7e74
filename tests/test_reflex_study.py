"""The linear stretch-reflex study (handsim.paper.reflex): the closed loop's system matrix
is wired as its law says (no gain: the plant and the lag poles; a vanishing delay: direct
feedback; a very slow reference filter: the fixed equilibrium reference)."""
from __future__ import annotations

import numpy as np
import pytest

from handsim.paper import reflex
from handsim.model import load_model


@pytest.fixture(scope="module")
def plant():
    model = load_model("hand24")
    x = model.passive_start()             # the passive equilibrium (unstable, as the paper's)
    u = np.zeros(model.nmus)
    A, B = reflex.system(model, x, u)
    return model, A, B


def test_without_gain_the_loop_adds_only_the_lag_poles(plant):
    model, A, B = plant
    M = reflex.augmented(model, A, B, 0.0, 0.0, 0.025)
    w = np.sort_complex(np.linalg.eigvals(M))
    lag = np.full(reflex.N_LAGS * model.nmus, -reflex.N_LAGS / 0.025)
    want = np.sort_complex(np.concatenate([np.linalg.eigvals(A), lag]))
    np.testing.assert_allclose(w.real.max(), want.real.max(), rtol=1e-9)
    assert reflex.mre(M) == pytest.approx(reflex.mre(A), rel=1e-9)


def test_a_vanishing_delay_is_direct_feedback(plant):
    model, A, B = plant
    direct = reflex.mre(reflex.augmented(model, A, B, 0.5, 0.05, 0.0))
    lagged = reflex.mre(reflex.augmented(model, A, B, 0.5, 0.05, 1e-7))
    assert direct != pytest.approx(reflex.mre(A), rel=1e-3)      # the feedback does something
    assert lagged == pytest.approx(direct, rel=1e-4, abs=1e-6)


def test_a_very_slow_filter_is_the_equilibrium_reference(plant):
    model, A, B = plant
    fixed = reflex.mre(reflex.augmented(model, A, B, 0.5, 0.0, 0.025))
    slow = reflex.mre(reflex.augmented(model, A, B, 0.5, 0.0, 0.025, "filter", t_ref=1e7))
    fast = reflex.mre(reflex.augmented(model, A, B, 0.5, 0.0, 0.025, "filter", t_ref=1e-3))
    assert slow == pytest.approx(fixed, rel=1e-5, abs=1e-6)
    assert fast != pytest.approx(fixed, rel=1e-3)

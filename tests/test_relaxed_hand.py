"""The relaxed hand's tendons, as issue 24 asks of the calibrated model: every muscle can carry
passive force somewhere in its joints' range, and the finger extensors are taut in a fist with
the wrist flexed (activations 0, gravity off: the tendon forces of the passive elements alone)."""
from __future__ import annotations

import numpy as np
import pytest

import handsim

EXTENSORS = ("EDCL", "EDCR", "EDCM", "EDCI", "EDM", "EIP")


@pytest.fixture(scope="module")
def relaxed():
    m = handsim.load_model("hand24")
    m.set_gravity(False)
    return m


def _forces(m, q):
    return m.muscle_forces(m.rest_state(np.asarray(q, dtype=float)))


def test_every_muscle_carries_passive_force_somewhere(relaxed):
    """Over 1000 random postures inside the joint ranges and the two all-limit corners, each
    muscle's largest passive tension exceeds 0.5 N (the source slack lengths left 10 muscles
    slack everywhere; the calibration makes each taut at 0.98 N or more at a stated posture)."""
    m = relaxed
    lo, hi = m.q_range.T
    rng = np.random.default_rng(24)
    postures = np.vstack([lo + (hi - lo) * rng.random((1000, m.nq)), lo, hi])
    most = np.max([_forces(m, q) for q in postures], axis=0)
    slack = {n: round(float(f), 3) for n, f in zip(m.muscle_names, most) if not f > 0.5}
    assert not slack, f"muscles that never carry 0.5 N of passive force: {slack}"


def test_the_extensors_are_taut_in_a_fist_with_the_wrist_flexed(relaxed):
    """Wrist at its flexion limit, every finger joint at its flexion limit, the thumb at q_pep:
    each finger extensor carries more than Schuind et al.'s 0.98 N resting tension, and more
    than with the wrist and fingers straight (the textbook's 'the extensor tendons are
    passively tightened')."""
    m = relaxed
    names = m.dof_names
    lo, hi = m.q_range.T
    straight = np.array([float(d["q_pep"]) for d in m.spec["dofs"]])
    for j, n in enumerate(names):
        if n == "flexion" or (n.endswith("_flexion") and n.startswith(("mcp", "pm", "md"))):
            straight[j] = 0.0
    fist = straight.copy()
    for j, n in enumerate(names):
        if n == "flexion" or (n.endswith("_flexion") and n.startswith(("mcp", "pm", "md"))):
            fist[j] = hi[j]
    f_fist, f_straight = _forces(m, fist), _forces(m, straight)
    for mu in EXTENSORS:
        i = m.muscle_names.index(mu)
        assert f_fist[i] > 0.98 and f_fist[i] > f_straight[i], (mu, f_fist[i], f_straight[i])

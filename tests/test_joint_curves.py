"""The joints' measured elastic curves (handsim.derive.joint_curves, hs_muscle.c joint_curve):
the core computes the fitted form with an exact derivative, the model's total passive moment
lies in each source's corridor, the paper's variant is the paper's eq 2, and bad data stop
the derivation with their name."""
from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from handsim.core.codegen import CURVE_KEYS
from handsim.derive import joint_curves as jc
from handsim.model import Model, ModelFileError, load_model, read_model_file

CURVE = {"curve_lo_moment": 0.05, "curve_lo_rate": 6.0, "curve_lo_angle": -0.2,
         "curve_hi_moment": 0.08, "curve_hi_rate": 4.0, "curve_hi_angle": 1.2}


@pytest.fixture(scope="module")
def hand():
    return load_model("hand24")


@pytest.fixture(scope="module")
def paper():
    return load_model("hand24-paper")


def _passive_moment(model, dof, angles, others=None):
    """The model's total passive moment about `dof` (N m): activations 0, muscles balanced,
    gravity off, the other joints at `others` (default q_pep)."""
    model.set_gravity(False)
    j = model.dof_names.index(dof)
    out = []
    for a in angles:
        q = (model.q_pep if others is None else others).copy()
        q[j] = a
        x = model.rest_state(q, np.zeros(model.nmus))
        out.append(-model.residual(x, np.zeros(model.nx), np.zeros(model.nmus))[model.nq + j])
    model.set_gravity(True)
    return np.array(out)


def test_the_core_computes_the_curve_and_its_exact_slope(paper):
    """A curve put on one DoF of the paper's model (no curve there) adds exactly the form's
    moment to the residual, and the Jacobian's entry matches a central difference."""
    dof = "pm3_flexion"
    m = paper.with_parameters(**{k: {dof: v} for k, v in CURVE.items()})
    j = m.dof_names.index(dof)
    xd, u = np.zeros(m.nx), np.zeros(m.nmus)
    for a in (-0.3, 0.0, 0.5, 1.3, 1.8):
        x = m.rest_state(np.where(np.arange(m.nq) == j, a, m.q_pep), u)
        added = paper.residual(x, xd, u)[m.nq + j] - m.residual(x, xd, u)[m.nq + j]
        assert added == pytest.approx(jc.evaluate(CURVE, a), rel=1e-12, abs=1e-15)
        # the curve's own slope: the Jacobians' difference against a central difference of it
        slope = m.jacobians(x, xd, u)[0][m.nq + j, j] - paper.jacobians(x, xd, u)[0][m.nq + j, j]
        eps = 1e-6
        xp, xm = x.copy(), x.copy()
        xp[j] += eps
        xm[j] -= eps
        fd = -(jc.evaluate(CURVE, a + eps) - jc.evaluate(CURVE, a - eps)) / (2 * eps)
        assert slope == pytest.approx(fd, rel=1e-7, abs=1e-10)
        diff = lambda y: m.residual(y, xd, u)[m.nq + j] - paper.residual(y, xd, u)[m.nq + j]
        assert slope == pytest.approx((diff(xp) - diff(xm)) / (2 * eps), rel=1e-6, abs=1e-9)


def test_a_curve_compiled_from_the_spec_equals_the_run_time_edit(paper):
    dof = "md2_flexion"
    edited = paper.with_parameters(**{k: {dof: v} for k, v in CURVE.items()})
    compiled = Model(edited.spec)
    x = paper.passive_start()
    xd, u = np.zeros(paper.nx), np.zeros(paper.nmus)
    np.testing.assert_array_equal(edited.residual(x, xd, u), compiled.residual(x, xd, u))


def test_a_diverging_state_gets_a_finite_moment(hand):
    x = hand.passive_start().copy()
    x[hand.dof_names.index("cmc_flexion")] = 40.0          # rad: far beyond any range
    f = hand.residual(x, np.zeros(hand.nx), np.zeros(hand.nmus))
    assert np.all(np.isfinite(f))


def test_the_thumb_follows_the_authors_tables(hand):
    """The thumb's joint element is the authors' table (their muscles add to it in their
    model as ours do here): the fitted curve within 5 % of the table's largest moment at
    every table point inside our range."""
    points = jc.thumb_points()
    for dof, p in points.items():
        d = next(d for d in hand.spec["dofs"] if d["name"] == dof)
        lo, hi = d["range"]
        q = np.array(p["q"])
        keep = (q >= lo - 1e-9) & (q <= hi + 1e-9)
        fitted = np.array([jc.evaluate(d, a) for a in q[keep]])
        table = np.array(p["tau"])[keep]
        assert np.abs(fitted - table).max() <= 0.05 * np.abs(table).max(), dof


FINGER_CORRIDOR_NM = 0.02     # N m: about a third of Kamper's largest moment over 0-60 deg (0.055); the
                              # PIP cubic turns back above 45 deg, which no restoring curve follows


@pytest.mark.parametrize("dof", [f"{j}{f}_flexion" for f in "2345" for j in ("mcp", "pm", "md")])
def test_the_fingers_total_passive_moment_follows_kamper(hand, dof):
    """Joint curve + relaxed muscles = the measured whole-joint moment (Kamper et al. 2002,
    the index's curve for every finger) within the corridor, at every sampled angle."""
    prefix = next(p for p in ("mcp", "pm", "md") if dof.startswith(p))
    p = jc.kamper_points()[prefix]
    total = _passive_moment(hand, dof, p["q"])
    assert np.abs(total - np.array(p["tau"])).max() <= FINGER_CORRIDOR_NM, dof


def test_every_finger_flexion_has_its_measured_curve(hand):
    """With the calibrated tendons (taut with the fingers straight, handsim.derive.tendon_slack)
    no finger's relaxed muscles exceed Kamper's moment, so every finger flexion DoF gets a
    curve and no eq-2 spring (with the source slack lengths the middle MCP's did, and kept the
    paper's spring)."""
    for d in hand.spec["dofs"]:
        if d["name"].endswith("_flexion") and d["name"].startswith(("mcp", "pm", "md")):
            assert d["joint_curve_source"].startswith("Kamper") and d["stiffness"] == 0.0, d["name"]
            assert d.get("curve_lo_moment") or d.get("curve_hi_moment"), d["name"]


def test_the_wrist_passive_moment_is_near_zero_over_its_range(hand):
    """Delp et al. 1996: passive flexion-extension moments near zero over the central
    150 deg; the model's +-45 deg lies inside. The wrist is held at each angle by a stiff
    spring while the relaxed fingers settle (free, as a relaxed subject's are), gravity off;
    the spring's reaction is the passive moment. 'Near zero' read as under 0.2 N m (a sixth
    of the 1.2 N m they give at 90 deg extension): an interpretation, the abstract gives none."""
    k = 1e3
    for deg in np.linspace(-44, 44, 9):
        a = float(np.radians(deg))
        held = hand.with_parameters(stiffness={"flexion": k, "deviation": k}, q_pep={"flexion": a, "deviation": 0.0})
        held.set_gravity(False)
        q = held.q_pep.copy()
        e = held.static_equilibrium(q)
        moment = k * (e.q[held.dof_names.index("flexion")] - a)
        assert abs(moment) < 0.2, (deg, moment)


def test_the_paper_variant_is_eq_2(hand, paper):
    """hand24-paper: the paper's springs and damping, no curve, the tendons' source slack
    lengths and the muscles' source F_max; otherwise the same model."""
    for a, b in zip(hand.spec["dofs"], paper.spec["dofs"]):
        assert b["stiffness"] == a["paper"]["stiffness"] and b["damping"] == a["paper"]["damping"]
        assert not any(b.get(k) for k in CURVE_KEYS)
    assert paper.name == "hand24-paper" and paper.guid != hand.guid
    for a, b in zip(hand.spec["muscles"], paper.spec["muscles"]):
        assert "calibrated" not in b
        for key in ("l_slack", "f_max"):            # the source values: the paper's tendons and strength
            cal = a.get("calibrated", {}).get(key)
            assert b[key] == (cal["source_value"] if cal else a[key]), (a["name"], key)
        assert {k: v for k, v in a.items() if k not in ("l_slack", "f_max", "calibrated", "provenance")} == \
               {k: v for k, v in b.items() if k not in ("l_slack", "f_max", "calibrated", "provenance")}
    assert "calibration" in hand.spec and "calibration" not in paper.spec


def test_every_curve_records_its_source_and_fit(hand):
    for d in hand.spec["dofs"]:
        assert d["joint_curve_source"]
        if d.get("curve_lo_moment") or d.get("curve_hi_moment"):
            fit = d["joint_curve_fit"]
            assert len(fit["angles_rad"]) == len(fit["measured_Nm"]) == len(fit["relaxed_muscles_Nm"]) >= 4
            assert fit["rms_residual_Nm"] >= 0 and d["stiffness"] == 0.0


def test_bad_published_values_stop_the_derivation_with_their_name(tmp_path, monkeypatch):
    data = json.load(open(jc.PUBLISHED))
    s = next(s for s in data["datasets"] if s["id"] == jc.KAMPER_ID)
    s["fitted_curve"]["coefficients"]["PIP"]["c0"] = 50.0        # a 50 N m finger: no human has it
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    monkeypatch.setattr(jc, "PUBLISHED", str(bad))
    with pytest.raises(jc.JointDataError, match="PIP"):
        jc.kamper_points()
    tables = json.load(open(jc.THUMB_TABLES))
    tables["dofs"][2]["torque_Nm"][3] = math.nan
    bad2 = tmp_path / "bad_thumb.json"
    bad2.write_text(json.dumps(tables))
    monkeypatch.setattr(jc, "THUMB_TABLES", str(bad2))
    with pytest.raises(jc.JointDataError, match="mpflxn"):
        jc.thumb_points()


def test_a_corrupt_curve_in_a_model_file_is_refused_by_name(tmp_path):
    spec, _ = read_model_file("hand24")
    spec = copy.deepcopy(spec)
    spec["dofs"][4]["curve_hi_rate"] = -3.0
    path = tmp_path / "m.json"
    path.write_text(json.dumps(spec))
    with pytest.raises((ModelFileError, ValueError), match="mp_flexion.*curve_hi_rate"):
        read_model_file(str(path))

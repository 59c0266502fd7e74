"""Physiological data: every sourced value equals its source (after the coordinate map), the
coordinate map agrees with our moment-arm signs, and the data checks refuse corrupted input."""

import copy
import json
import os

import numpy as np
import pytest

from handsim.derive import das_map, data_checks, inertia, muscle_sources, myosim, segment_sources
from handsim.derive.inertia import tensor33

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS = ("hand24", "hand37")


def load(name):
    with open(os.path.join(REPO, "handsim", "data", f"{name}.json")) as f:
        return json.load(f)


@pytest.fixture(scope="module", params=MODELS)
def mj(request):
    return load(request.param)


@pytest.fixture(scope="module")
def h24():
    return load("hand24")


def _ctx(mj):
    names = [d["name"] for d in mj["dofs"]]
    ranges = {d["name"]: tuple(d["range"]) for d in mj["dofs"]}
    return names, ranges, {m["name"]: m for m in mj["muscles"]}


# ---------------------------------------------------------------- the source file

def test_source_file_carries_source_licence_and_citation():
    src = das_map.source()["source"]
    assert src["repository"] == "github.com/dasproject/das-hand" and src["commit"]
    assert "Apache" in src["licence"] and "10.1109/TNSRE.2020.2967901" in src["citation"]
    lic = os.path.join(REPO, "handsim", "data", "sources", "das_hand.LICENSE")
    with open(lic) as f:
        assert "Apache License" in f.read()
    assert len(das_map.source()["muscles"]) == 18 and len(das_map.source()["dofs"]) == 16


# ---------------------------------------------------------------- equality to the source

def _source(m, key):
    """A muscle's value before the derivation's calibrations (specific_tension, tendon_slack)."""
    cal = m.get("calibrated", {}).get(key)
    return (cal["source_value"], cal["source_provenance"]) if cal else (m[key], m["provenance"][key])


def _source_slack(m):
    return _source(m, "l_slack")


def test_das_muscles_equal_source_after_map(mj):
    names, ranges, mus = _ctx(mj)
    src = das_map.source_muscles()
    for name, s in src.items():
        m = mus[name]
        for ours, theirs in (("f_max", "fmax"), ("l_ceopt", "lceopt"), ("pennation_opt", "pennopt"),
                             ("pee_slack", "PEEslack"), ("v_max", "vmax"), ("t_act", "tact"),
                             ("t_deact", "tdeact")):
            value, prov = _source(m, ours)
            assert value == s[theirs], (name, ours)
            assert prov.startswith("das-hand"), (name, ours)
        # tendon slack: theirs plus the mean offset of our path over theirs, recomputed here
        # from the committed polynomial on a fresh sample of the shared joint space
        box = das_map.shared_box(s, ranges)
        Q = das_map.sample_box(box, 4000, 7)
        off = np.mean(das_map.our_length(m, names, Q) - das_map.their_length(s, Q))
        slack, prov = _source_slack(m)
        assert slack == pytest.approx(s["lslack"] + off, abs=0.3e-3), name
        assert prov.startswith("rebased")
        assert m["rebase"]["offset_mm"] == pytest.approx((slack - s["lslack"]) * 1e3, abs=1e-6)


def test_wrist_muscles_equal_mobl_table(mj):
    _, _, mus = _ctx(mj)
    assert set(muscle_sources.MOBL_WRIST) == {"ECRL", "ECRB", "ECU", "FCR", "FCU", "PL"}
    for name, (lce, ls, pen) in muscle_sources.MOBL_WRIST.items():
        m = mus[name]
        slack, prov = _source_slack(m)
        assert (m["l_ceopt"], slack) == (lce, ls)
        assert m["pennation_opt"] == pytest.approx(np.radians(pen), abs=1e-12)
        assert "Holzbaur" in m["provenance"]["l_ceopt"] and "Holzbaur" in prov
        assert _source(m, "f_max")[0] == m["myosim_parameters"]["f_max"]


def test_every_value_has_a_provenance_and_none_is_calibrated_silently(mj):
    for m in mj["muscles"]:
        prov = m["provenance"]
        assert set(prov) == {"f_max", "l_ceopt", "l_slack", "pennation_opt", "pee_slack", "v_max",
                             "t_act", "t_deact"}, m["name"]
        for key, text in prov.items():
            assert text.strip(), (m["name"], key)
            if "calibrated" in text:
                assert "target" in text, (m["name"], key)
                cal = m["calibrated"][key]          # its target, bound and residual beside it
                assert cal["target"] and cal["bound"] and cal["value"] == m[key], (m["name"], key)
                if key == "l_slack":
                    assert abs(cal["residual_N"]) < 1e-6, m["name"]
                else:                               # F_max: its whole-hand residual, in the model's record
                    assert cal["residual"].startswith("the model's 'calibration' block"), m["name"]
                    assert cal["value"] == pytest.approx(cal["pcsa_cm2"] * cal["specific_tension_N_per_cm2"],
                                                         rel=1e-9), m["name"]
        assert 1.1 <= m["pee_slack"] <= 1.4 and m["v_max"] > 0 and 0 < m["t_act"] < m["t_deact"]


def test_edcl_source_is_39_4_newton(mj):
    """The authors' EDCL (39.4 N, not myo-sim's 139.4 N) is the source value the specific
    tension's calibration replaces."""
    m = next(m for m in mj["muscles"] if m["name"] == "EDCL")
    assert _source(m, "f_max")[0] == 39.4 and m["myosim_parameters"]["f_max"] == pytest.approx(139.4)


def test_every_tendon_slack_positive_and_fibres_physiological(mj):
    for m in mj["muscles"]:
        assert m["l_slack"] > 0, m["name"]
        assert 0.01 <= m["l_ceopt"] <= 0.1, m["name"]
        r = m["operating_range"]
        assert 0.5 <= r["at_q_pep"] <= 1.6, (m["name"], r["at_q_pep"])
        assert r["slack_fraction"] == 0.0, m["name"]
        assert r["outside_fraction"] < 0.25, m["name"]


def test_segments_equal_source_after_map(mj):
    seg = {s["name"]: s for s in das_map.source()["segments"]}
    bodies = {b["name"]: b for b in mj["bodies"]}
    carpus = sum(bodies[b]["mass"] for b in segment_sources.CARPALS)
    assert carpus == pytest.approx(seg[segment_sources.CARPUS]["mass"], rel=1e-10)
    for ours, theirs in segment_sources.SEGMENT_MAP.items():
        b, s = bodies[ours], seg[theirs]
        assert b["mass"] == s["mass"], ours
        if "same frame" in b["inertia_source"]:
            assert np.allclose(b["com"], s["mass_center"], rtol=0, atol=1e-15), ours
            assert np.allclose(tensor33(b["inertia"]), s["inertia"], rtol=1e-11, atol=0), ours
    hand = [b for b in mj["bodies"] if b["link"] >= 0]
    assert all(b["inertia_source"].startswith("das-hand") for b in hand)
    # the moving hand weighs what the authors' hand does (their segments, placeholders aside)
    total = sum(b["mass"] for b in hand)
    assert 0.36 <= total <= 0.38


def test_no_mass_from_wrapping_geoms(mj):
    bodies = {b["name"]: b for b in mj["bodies"]}
    for b in mj["bodies"]:
        assert "wrap" not in b["inertia_source"], b["name"]
    lunate = bodies["lunate_r"]
    assert lunate["myosim_mass"] > 0.16           # myo-sim's, 162.6 g of wrapping geoms
    assert lunate["mass"] < 0.02
    for b in segment_sources.CARPALS:             # one density over the carpal bones
        assert bodies[b]["inertia_source"].split("(")[1] == bodies["lunate_r"]["inertia_source"].split("(")[1]


# ---------------------------------------------------------------- the coordinate map

def _agreement(m_src, m_ours, names, ranges, sign_flip=None, n=2000):
    box = das_map.shared_box(m_src, ranges)
    Q = das_map.sample_box(box, n, 5)
    keys = list(box)
    mo = das_map.moment_arms(lambda q: das_map.our_length(m_ours, names, q), Q, keys)
    if sign_flip:
        def theirs(q):
            q = dict(q)
            q[sign_flip] = -q[sign_flip]
            return das_map.their_length(m_src, q)
    else:
        theirs = lambda q: das_map.their_length(m_src, q)
    mt = das_map.moment_arms(theirs, Q, keys)
    return {k: float(np.mean(np.sign(mo[:, j]) == np.sign(mt[:, j]))) for j, k in enumerate(keys)}


def test_map_finger_muscle_moment_arm_signs(h24):
    names, ranges, mus = _ctx(h24)
    src = das_map.source_muscles()
    for name in ("FDPI", "EDCM", "FDSL"):
        agree = _agreement(src[name], mus[name], names, ranges)
        assert min(agree.values()) == 1.0, (name, agree)


def test_map_thumb_muscle_moment_arm_signs(h24):
    names, ranges, mus = _ctx(h24)
    src = das_map.source_muscles()
    # IP and (EPL, EPB) MP agree in sign with the flip of the mirrored joints, and disagree
    # without it: the test can fail.  FPL's MP moment arm changes sign inside the range in one
    # of the two models (54 % either way), so it does not decide the MP sign.
    for name, joints in (("EPL", ("mp_flexion", "ip_flexion")), ("FPL", ("ip_flexion",)),
                         ("EPB", ("mp_flexion",))):
        agree = _agreement(src[name], mus[name], names, ranges)
        for j in joints:
            assert agree[j] > 0.95, (name, j, agree)
            wrong = _agreement(src[name], mus[name], names, ranges, sign_flip=j)
            assert wrong[j] < 0.25, (name, j, wrong)
    assert _agreement(src["FPL"], mus["FPL"], names, ranges)["cmc_abduction"] == 1.0


def test_thumb_extra_columns_come_last_and_are_held():
    """The order itself is proved in tests/test_das_thumb.py (the authors' equilibrium)."""
    src = das_map.source_muscles()
    for name, ncol in (("EPL", 6), ("FPL", 6), ("EPB", 5), ("APL", 4)):
        cols = das_map.muscle_columns(src[name])
        n = len(src[name]["dof_names"])
        assert len(cols) == ncol and ncol - n == 2
        assert [c.dof for c in cols[:n]] == [das_map.DOF_MAP[d][0] for d in src[name]["dof_names"]]
        assert [c.value for c in cols[n:]] == list(das_map.HELD_COLUMNS)
        assert all(c.dof is None for c in cols[n:])
    # the held columns enter no term with a named DoF: they shift the length, not the moment arms
    for name in ("EPL", "FPL", "EPB"):
        E = np.asarray(src[name]["lparams"])
        n = len(src[name]["dof_names"])
        assert not np.any((E[:, n:].sum(1) > 0) & (E[:, :n].sum(1) > 0)), name
    # our wrist does not enter their lengths
    names, ranges, _ = _ctx(load("hand24"))
    Q = das_map.sample_box(das_map.shared_box(src["FPL"], ranges), 50, 3)
    L0 = das_map.their_length(src["FPL"], Q)
    Q["flexion"] = np.full(50, 0.5)
    assert np.array_equal(das_map.their_length(src["FPL"], Q), L0)


def test_map_refuses_zero_based_indices():
    m = copy.deepcopy(das_map.source_muscles()["FDSL"])
    m["dof_indeces"] = [i - 1 for i in m["dof_indeces"]]
    with pytest.raises(ValueError, match="FDSL.*1-based"):
        das_map.muscle_columns(m)
    m = copy.deepcopy(das_map.source_muscles()["EPB"])
    m["lparams"] = [row + [0] for row in m["lparams"]]
    with pytest.raises(ValueError, match="EPB: 6 exponent columns for 3 DoFs"):
        das_map.muscle_columns(m)


def test_thumb_mp_ip_ranges_are_mirrored():
    theirs = {d["name"]: d["range"] for d in das_map.source_dofs()}
    ours = {d["name"]: d["range"] for d in load("hand24")["dofs"]}
    for t in ("mpflxn", "pflxon"):
        o, sign = das_map.DOF_MAP[t]
        assert sign == -1.0
        assert sorted(-np.array(theirs[t])) == pytest.approx(ours[o], abs=0.02)


# ---------------------------------------------------------------- corrupted inputs refused

@pytest.fixture(scope="module")
def fdpi_lengths(h24):
    names, ranges, mus = _ctx(h24)
    rng = np.random.default_rng(0)
    Q = {k: rng.uniform(lo, hi, 500) for k, (lo, hi) in ranges.items()}
    return mus["FDPI"], das_map.our_length(mus["FDPI"], names, Q)


def test_check_passes_the_real_muscle(fdpi_lengths):
    m, L = fdpi_lengths
    data_checks.check_muscle("FDPI", m["l_ceopt"], m["l_slack"], m["pennation_opt"], L)


def test_check_refuses_nonpositive_tendon_slack(fdpi_lengths):
    m, L = fdpi_lengths
    with pytest.raises(data_checks.DataCheckError, match="FDPI: tendon slack length -19.7 mm <= 0"):
        data_checks.check_muscle("FDPI", m["l_ceopt"], -0.0197, m["pennation_opt"], L)


def test_check_refuses_muscle_slack_over_its_whole_range(fdpi_lengths):
    m, L = fdpi_lengths
    with pytest.raises(data_checks.DataCheckError, match="FDPI: slack over its whole sampled range"):
        data_checks.check_muscle("FDPI", m["l_ceopt"], float(L.max()) + 0.001, m["pennation_opt"], L)


def test_check_refuses_fibre_outside_band_everywhere(fdpi_lengths):
    m, L = fdpi_lengths
    # FDSR's old case: tendon far too long for the path, the fibre always short
    with pytest.raises(data_checks.DataCheckError, match="FDPI: fibre 0.0.-0.4. L_CEopt .*never inside 0.5-1.6"):
        data_checks.check_muscle("FDPI", m["l_ceopt"], float(L.max()) - 0.45 * m["l_ceopt"], 0.05, L)
    # MuJoCo's normalisation with a short tendon: the fibre always too long
    with pytest.raises(data_checks.DataCheckError, match="never inside"):
        data_checks.check_muscle("FDPI", 0.02, float(L.min()) - 0.04, 0.0, L)


@pytest.fixture(scope="module")
def arm():
    spec = myosim.arm_spec()
    return spec, myosim.compile_spec(spec)


def test_check_refuses_mass_from_wrapping_geoms(arm):
    spec, model = arm
    lunate = myosim.body_id(model, "lunate_r")
    with pytest.raises(data_checks.DataCheckError, match="lunate_r: 162.6 g of its 163.8 g come from non-bone geoms"):
        inertia.body_inertial(model, spec, lunate)
    # a body made of its bone passes
    capitate = myosim.body_id(model, "capitate_r")
    assert inertia.body_inertial(model, spec, capitate)["mass"] == pytest.approx(0.00184, abs=1e-4)


def test_check_refuses_impossible_segment_density(arm):
    spec, model = arm
    meshes = {b: inertia.bone_meshes(spec, b)
              for b in segment_sources.CARPALS + tuple(segment_sources.SEGMENT_MAP)}
    assert segment_sources.segment_inertials(meshes)["pisiform_r"]["density"] < 20000
    segs = copy.deepcopy(das_map.source()["segments"])
    for s in segs:
        if s["name"] == "dstph2":
            s["mass"] = 0.02        # myo-sim-like round number: 20 g on a 0.2 cm^3 bone
    with pytest.raises(data_checks.DataCheckError, match=r"distph2_r: 20.0 g over a bone of 0.20 cm\^3"):
        segment_sources.segment_inertials(meshes, segs)
    with pytest.raises(data_checks.DataCheckError, match="pisiform_r: 20.0 g .* 40"):
        data_checks.check_density("pisiform_r", 0.020, 0.020 / 40440)


# ---------------------------------------------------------------- at the passive start

@pytest.mark.parametrize("name", MODELS)
def test_every_fibre_in_range_at_the_passive_start(name):
    import handsim
    m = handsim.load_model(name)
    spec = load(name)
    x = m.passive_start()
    q, qd, s, a = m.split(x)
    pen = np.array([mu["pennation_opt"] for mu in spec["muscles"]])
    fibre = np.sqrt(s ** 2 + np.sin(pen) ** 2)          # s = L_CE cos(phi) in L_CEopt
    bad = [(mu["name"], round(float(f), 3)) for mu, f in zip(spec["muscles"], fibre) if not 0.5 <= f <= 1.6]
    assert not bad, bad

"""The OpenSim export: the .osim read back by OpenSim must be handsim's hand.

Mass matrix, inverse dynamics (gravity and Coriolis separately), fingertip stations,
muscle-tendon lengths and moment arms at random postures and velocities, the passive
moments of eq 2, masses, ranges and muscle parameters; the polynomial coefficient order
against OpenSim's own monomials; motion files read back with OpenSim's adapters; the
peer benchmark's quick mode."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import opensim as osim
import pytest

import handsim
from handsim.bench import opensim as bench_opensim
from handsim.opensim import export as opensim_export
from handsim.opensim import motion as opensim_motion
from handsim.opensim.export import ExportError, export, opensim_exponents, polynomial_coefficients
from handsim.opensim.support import OpenSimMissing, require_opensim

from synthetic import random_model

osim.Logger.setLevelString("error")
N_POSTURES = 12


class Loaded:
    """An exported .osim loaded by OpenSim, with handsim's DoF order mapped onto its U."""

    def __init__(self, osim_path: Path, spec: dict):
        self.model = osim.Model(str(osim_path))
        self.state = self.model.initSystem()
        self.spec = spec
        cs = self.model.getCoordinateSet()
        self.coords = [cs.get(d["name"]) for d in spec["dofs"]]
        nu = self.state.getNU()
        self.nu = nu
        self.u_index = []
        for c in self.coords:      # where each coordinate's speed sits in OpenSim's U
            self.state.setU(osim.Vector(nu, 0.0))
            c.setSpeedValue(self.state, 1.0)
            u = np.array([self.state.getU().get(i) for i in range(nu)])
            assert np.count_nonzero(u) == 1
            self.u_index.append(int(np.argmax(u)))

    def set(self, q, qd):
        for c, v, w in zip(self.coords, q, qd):
            c.setValue(self.state, float(v), False)
            c.setSpeedValue(self.state, float(w))
        self.model.realizeVelocity(self.state)

    def mass_matrix(self):
        M = osim.Matrix()
        self.model.getMatterSubsystem().calcM(self.state, M)
        full = np.array([[M.get(i, j) for j in range(self.nu)] for i in range(self.nu)])
        return full[np.ix_(self.u_index, self.u_index)]

    def forces_on(self, which):
        """Let only the named forces apply (None: none; gravity always acts)."""
        fs = self.model.getForceSet()
        for k in range(fs.getSize()):
            f = fs.get(k)
            f.setAppliesForce(self.state, which is not None and f.getName() in which)

    def inverse_dynamics(self):
        """Generalised forces for zero accelerations with the forces currently on."""
        self.model.realizeVelocity(self.state)
        tau = osim.InverseDynamicsSolver(self.model).solve(self.state, osim.Vector(self.nu, 0.0))
        return np.array([tau.get(i) for i in range(self.nu)])[self.u_index]


@pytest.fixture(scope="module")
def exported(hand_spec, tmp_path_factory):
    spec, path = hand_spec
    out = tmp_path_factory.mktemp("osim") / "hand"
    osim_path = export(path, out)
    return out, osim_path


@pytest.fixture(scope="module")
def loaded(exported, hand_spec):
    return Loaded(exported[1], hand_spec[0])


def _postures(model, seed, n=N_POSTURES):
    """Random postures over each range and 0.2 rad beyond it, random velocities."""
    rng = np.random.default_rng(seed)
    lo, hi = model.q_range[:, 0] - 0.2, model.q_range[:, 1] + 0.2
    return [(rng.uniform(lo, hi), rng.normal(0.0, 3.0, model.nq)) for _ in range(n)]


def test_coefficient_order_is_opensims(tmp_path):
    """opensim_exponents lists monomials in MultivariatePolynomialFunction's order:
    with prime arguments every monomial value factorises uniquely."""
    primes = [2.0, 3.0, 5.0, 7.0, 11.0, 13.0]
    for dim in range(1, 7):
        for order in range(0, 6):
            ex = opensim_exponents(dim, order)
            assert len(ex) == math.comb(dim + order, order)
            f = osim.MultivariatePolynomialFunction(osim.Vector(len(ex), 1.0), dim, order)
            tv = f.getTermValues(osim.Vector(primes[:dim]))
            got = [tv.get(i) for i in range(tv.size())]
            want = [float(np.prod([p ** e for p, e in zip(primes, row)])) for row in ex]
            assert got == want, (dim, order)


def test_polynomial_value_and_derivative(hand_spec):
    """Our coefficients placed in OpenSim's order give our polynomial and its derivative."""
    spec, _ = hand_spec
    rng = np.random.default_rng(5)
    for mu in spec["muscles"][:6]:
        dim = len(mu["dofs"])
        order, c = polynomial_coefficients(mu["exponents"], mu["coefficients"], dim)
        f = osim.MultivariatePolynomialFunction(osim.Vector(c), dim, order)
        x = rng.uniform(-1, 1, dim)
        ours = sum(k * np.prod(x ** np.asarray(e)) for e, k in zip(mu["exponents"], mu["coefficients"]))
        assert f.calcValue(osim.Vector(list(x))) == pytest.approx(ours, rel=1e-13, abs=1e-15)


def test_mass_matrix_and_inverse_dynamics(hand_model, loaded):
    """M(q) and ID(q, qd, 0) (gravity + Coriolis) to 1e-9 relative; the Coriolis part
    (ID(q, qd) - ID(q, 0)) separately, since gravity dominates the bias."""
    loaded.forces_on(None)
    worst = {"M": 0.0, "bias": 0.0, "coriolis": 0.0}
    for q, qd in _postures(hand_model, 1):
        M, b = hand_model.multibody_terms(q, qd)
        _, b0 = hand_model.multibody_terms(q, np.zeros_like(qd))
        loaded.set(q, qd)
        Mo, bo = loaded.mass_matrix(), loaded.inverse_dynamics()
        loaded.set(q, np.zeros_like(qd))
        bo0 = loaded.inverse_dynamics()
        worst["M"] = max(worst["M"], np.max(np.abs(Mo - M)) / np.max(np.abs(M)))
        worst["bias"] = max(worst["bias"], np.max(np.abs(bo - b)) / np.max(np.abs(b)))
        c, co = b - b0, bo - bo0
        assert np.max(np.abs(c)) > 1e-6           # the velocities do produce Coriolis terms
        worst["coriolis"] = max(worst["coriolis"], np.max(np.abs(co - c)) / np.max(np.abs(c)))
    assert max(worst.values()) < 1e-9, worst


def test_fingertip_markers(hand_model, hand_spec, loaded):
    spec, _ = hand_spec
    assert spec["fingertips"]
    for q, qd in _postures(hand_model, 2):
        pos, rot = hand_model.link_poses(q)
        loaded.set(q, qd)
        for digit, tip in spec["fingertips"].items():
            want = pos[tip["dof"]] + rot[tip["dof"]] @ np.asarray(tip["pos"])
            v = loaded.model.getMarkerSet().get(f"tip_{digit}").getLocationInGround(loaded.state)
            got = np.array([v.get(i) for i in range(3)])
            assert np.max(np.abs(got - want)) < 1e-9, digit


def test_bone_meshes_sit_on_the_bones(hand_model, hand_spec, exported, loaded):
    """Every bone mesh is in Geometry/ and its frame is where handsim poses the bone."""
    spec, _ = hand_spec
    out, _ = exported
    files = opensim_export.mesh_files(spec)
    assert files and all((out / "Geometry" / f).is_file() for f in files)
    q, qd = _postures(hand_model, 3, 1)[0]
    loaded.set(q, qd)
    poses = hand_model.body_poses(q)
    n = 0
    for b in spec["bodies"]:
        p, R = poses[b["name"]]
        for k, mesh in enumerate(b["meshes"]):
            frame = loaded.model.getComponent(
                f"/{'ground' if b['link'] < 0 else 'bodyset/' + loaded_body(loaded, spec, b['link'])}/{b['name']}_mesh{k}")
            T = osim.PhysicalFrame.safeDownCast(frame).getTransformInGround(loaded.state)
            got_p = np.array([T.p().get(i) for i in range(3)])
            got_R = np.array([[T.R().get(i, j) for j in range(3)] for i in range(3)])
            want_p = p + R @ np.asarray(mesh["pos"])
            want_R = R @ np.asarray(mesh["rot"]).reshape(3, 3)
            assert np.max(np.abs(got_p - want_p)) < 1e-9 and np.max(np.abs(got_R - want_R)) < 1e-9, b["name"]
            n += 1
    assert n == sum(len(b["meshes"]) for b in spec["bodies"])


def loaded_body(loaded, spec, link):
    """The OpenSim body carrying handsim link `link` (the child of its coordinate's joint)."""
    joint = loaded.coords[link].getJoint()
    return joint.getChildFrame().findBaseFrame().getName()


def test_muscle_lengths_and_moment_arms(hand_model, loaded):
    muscles = loaded.model.getMuscles()
    for q, qd in _postures(hand_model, 4):
        L, R = hand_model.muscle_lengths(q), hand_model.moment_arms(q)
        loaded.set(q, qd)
        for i, name in enumerate(hand_model.muscle_names):
            path = muscles.get(name).getPath()
            assert abs(path.getLength(loaded.state) - L[i]) < 1e-9, name
            arms = np.array([path.computeMomentArm(loaded.state, c) for c in loaded.coords])
            assert np.max(np.abs(arms - R[i])) < 1e-9, name
            # lengthening speed follows from the moment arms: -R qd
            assert abs(path.getLengtheningSpeed(loaded.state) + R[i] @ qd) < 1e-9, name


def test_passive_moments_of_eq2(hand_model, hand_spec, loaded):
    """OpenSim's ExpressionBasedCoordinateForces against handsim's residual, inside and
    outside the joint ranges (where the quadratic limit springs act)."""
    spec, _ = hand_spec
    passive = {f"passive_{d['name']}" for d in spec["dofs"]}
    outside = 0
    for q, qd in _postures(hand_model, 6):
        x = hand_model.passive_start(q, equilibrium=False)   # zero activations, balanced contraction states
        x[hand_model.nq:2 * hand_model.nq] = qd
        # residual's multibody rows: ID - tau_passive - tau_muscle at zero acceleration
        f = hand_model.residual(x, np.zeros(hand_model.nx), np.zeros(hand_model.nmus))[hand_model.nq:2 * hand_model.nq]
        _, F, R = hand_model.muscle_outputs(x)
        _, b = hand_model.multibody_terms(q, qd)
        tau_pas = b - R.T @ F - f
        loaded.set(q, qd)
        loaded.forces_on(None)
        id_none = loaded.inverse_dynamics()
        loaded.forces_on(passive)
        id_pas = loaded.inverse_dynamics()
        assert np.max(np.abs((id_none - id_pas) - tau_pas)) < 1e-9 * max(1.0, np.max(np.abs(tau_pas)))
        outside += int(np.sum((q < hand_model.q_range[:, 0]) | (q > hand_model.q_range[:, 1])))
    assert outside > 0
    loaded.forces_on(None)


def test_masses_ranges_and_names(hand_spec, loaded):
    spec, _ = hand_spec
    m = loaded.model
    total = sum(d["mass"] for d in spec["dofs"])
    bodies = m.getBodySet()
    assert sum(bodies.get(i).getMass() for i in range(bodies.getSize())) == pytest.approx(total, rel=1e-14)
    for i, d in enumerate(spec["dofs"]):
        c = loaded.coords[i]
        assert (c.getRangeMin(), c.getRangeMax()) == (d["range"][0], d["range"][1])
        assert c.getDefaultValue() == d["q_pep"] and not c.getDefaultClamped()
        if d["mass"] > 0:
            body = bodies.get(loaded_body(loaded, spec, i))
            assert body.getMass() == d["mass"]
            assert [body.getMassCenter().get(k) for k in range(3)] == d["com"]
    assert bodies.getSize() == sum(1 for d in spec["dofs"] if d["mass"] > 0)
    g = m.getGravity()
    assert [g.get(k) for k in range(3)] == spec["gravity"]
    assert m.getCoordinateSet().getSize() == len(spec["dofs"])


@pytest.mark.parametrize("muscle_model", opensim_export.MUSCLE_MODELS)
def test_muscle_parameters_follow_the_model_file(hand_spec, tmp_path, muscle_model):
    """Per-muscle fields (v_max, t_act, t_deact, pee_slack) win over muscle_constants; each
    muscle model gets its own curves (Millard's fitted ones, DGF's parameters)."""
    from handsim.opensim import curves

    spec, _ = hand_spec
    spec = json.loads(json.dumps(spec))
    mc = spec["muscle_constants"]
    mu0 = spec["muscles"][0]
    mu0.update({"v_max": 7.5, "t_act": 0.02, "t_deact": 0.07, "pee_slack": 1.1})
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(spec))
    m = osim.Model(str(export(path, tmp_path / "out", with_geometry=False, muscle_model=muscle_model)))
    cls = getattr(osim, opensim_export.OPENSIM_MUSCLE_CLASS[muscle_model])
    for mu in spec["muscles"][:3]:
        d = cls.safeDownCast(m.getMuscles().get(mu["name"]))
        assert d is not None, f"{mu['name']} is not a {cls.__name__}"
        v_max = mu.get("v_max", mc["v_max"])
        pee = mu.get("pee_slack", mc["PEE_slack"])
        assert d.get_max_isometric_force() == mu["f_max"]
        assert d.get_optimal_fiber_length() == mu["l_ceopt"]
        assert d.get_tendon_slack_length() == mu["l_slack"]
        assert d.get_pennation_angle_at_optimal() == mu.get("pennation_opt", 0.0)
        assert d.get_max_contraction_velocity() == v_max
        assert d.get_activation_time_constant() == mu.get("t_act", mc["T_act"])
        assert d.get_deactivation_time_constant() == mu.get("t_deact", mc["T_deact"])
        assert d.get_fiber_damping() == pytest.approx(mc["damping"] * v_max, rel=1e-15)
        assert d.get_default_activation() == opensim_export.DEFAULT_ACTIVATION[muscle_model]
        assert not d.get_ignore_tendon_compliance()
        if muscle_model == "degroote":
            assert d.get_tendon_strain_at_one_norm_force() == mc["u_max"]
            assert d.get_passive_fiber_strain_at_one_norm_force() == pytest.approx(
                pee - 1 + mc["W"] / math.sqrt(mc["k_rel"]), rel=1e-15)
            continue
        fibre = d.get_FiberForceLengthCurve()
        assert fibre.get_strain_at_zero_force() == pytest.approx(pee - 1.0, abs=1e-15)
        assert fibre.get_strain_at_one_norm_force() == pytest.approx(curves.passive_fibre(mc["W"], mc["k_rel"], pee)[1],
                                                                     abs=1e-15)
        t = d.get_TendonForceLengthCurve()
        want = curves.tendon(mc["u_max"]).params
        assert [t.get_strain_at_one_norm_force(), t.get_stiffness_at_one_norm_force()] == pytest.approx(list(want[:2]), rel=1e-12)
        fv = d.get_ForceVelocityCurve()
        assert fv.get_isometric_slope() == pytest.approx(1 + 1 / mc["A"], rel=1e-15)
        assert d.get_minimum_activation() == 0.0


def test_unknown_muscle_model_is_refused(hand_spec, tmp_path):
    with pytest.raises(ExportError, match="muscle model 'hill' is not one of millard, degroote"):
        export(hand_spec[1], tmp_path / "out", with_geometry=False, muscle_model="hill")
    assert not (tmp_path / "out").exists()


def _relaxed_forces(loaded, model, q, activation: float) -> tuple[np.ndarray, np.ndarray]:
    """Tendon forces (N) at posture q, at rest with every activation `activation` (OpenSim)
    or 0 (handsim), fibres balanced: (OpenSim, handsim)."""
    loaded.forces_on(set(model.muscle_names))
    st = loaded.state
    for c, v in zip(loaded.coords, q):
        c.setValue(st, float(v), False)
        c.setSpeedValue(st, 0.0)
    muscles = [loaded.model.getMuscles().get(n) for n in model.muscle_names]
    for m in muscles:
        m.setActivation(st, activation)
    loaded.model.equilibrateMuscles(st)
    loaded.model.realizeDynamics(st)
    return (np.array([m.getTendonForce(st) for m in muscles]),
            model.muscle_outputs(model.rest_state(q))[1])


RELAXED_REL, RELAXED_ABS_N = 0.2, 0.03       # the export's relaxed-force tolerance


def _relaxed_postures(model, n=10, seed=24):
    rng = np.random.default_rng(seed)
    lo, hi = model.q_range[:, 0], model.q_range[:, 1]
    return [model.passive_start()[: model.nq], model.q_pep] + [rng.uniform(lo, hi) for _ in range(n)]


def test_relaxed_muscle_forces_match_handsims(hand_model, loaded):
    """Relaxed (a = 0, at rest, fibres balanced), every muscle's force in the exported model
    (Millard, fitted curves) is handsim's within 20 % + 0.03 N: at the passive start, at
    q_pep and at random postures across the joints' ranges (forces up to 0.45 F_max there);
    slack in OpenSim where slack in handsim."""
    _check_relaxed(hand_model, loaded)


@pytest.mark.slow
def test_relaxed_forces_of_hand37_match(tmp_path):
    """The same for hand37, whose 13 intrinsic muscles have their own pennation, PEE_slack
    and tendon-to-fibre ratios."""
    from handsim.model import read_model_file

    spec, path = read_model_file("hand37")
    _check_relaxed(handsim.Model(spec, path), Loaded(export(path, tmp_path / "h37", with_geometry=False), spec))


def _check_relaxed(hand_model, loaded):
    rel = []
    for q in _relaxed_postures(hand_model):
        f_os, f_hs = _relaxed_forces(loaded, hand_model, q, 0.0)
        excess = np.abs(f_os - f_hs) - (RELAXED_REL * f_hs + RELAXED_ABS_N)
        assert excess.max() <= 0.0, (f"{hand_model.muscle_names[int(np.argmax(excess))]}: OpenSim "
                                     f"{f_os[np.argmax(excess)]:.4g} N, handsim {f_hs[np.argmax(excess)]:.4g} N")
        taut = f_hs > 0.1
        rel.extend(((f_os - f_hs)[taut] / f_hs[taut]).tolist())
    assert len(rel) > 100                        # the postures stretch many muscles
    assert abs(float(np.median(rel))) < 0.05     # no bias beyond the curves' fits


@pytest.mark.slow
def test_degroote_relaxed_forces_do_not_match(hand_model, hand_spec, tmp_path):
    """The same check fails for DeGrooteFregly2016Muscle, whose passive fibre pulls below
    PEE_slack: why Millard's muscle is the default."""
    lo = Loaded(export(hand_spec[1], tmp_path / "dgf", with_geometry=False, muscle_model="degroote"), hand_spec[0])
    q = hand_model.passive_start()[: hand_model.nq]
    f_os, f_hs = _relaxed_forces(lo, hand_model, q, opensim_export.DEFAULT_ACTIVATION["degroote"])
    assert (np.abs(f_os - f_hs) - (RELAXED_REL * f_hs + RELAXED_ABS_N)).max() > 0.5


def test_isometric_forces_match_handsims(hand_model, loaded):
    """At full activation at the passive start, every muscle's isometric force is handsim's
    within 5 % (the active force-length and tendon fits)."""
    q = hand_model.passive_start()[: hand_model.nq]
    f_os, _ = _relaxed_forces(loaded, hand_model, q, 1.0)
    s = hand_model.balance_muscles(q, np.ones(hand_model.nmus))
    x = np.concatenate([q, np.zeros(hand_model.nq), s, np.ones(hand_model.nmus)])
    f_hs = hand_model.muscle_outputs(x)[1]
    assert np.abs(f_os / f_hs - 1).max() < 0.05


def test_synthetic_trees(tmp_path):
    """Random trees nobody tuned the export for (random joint frames, a two-hinge root):
    mass matrix, bias and muscle lengths as for the hand."""
    for seed in (11, 12):
        spec = random_model(seed, nq=7, nmus=4)
        path = tmp_path / f"synthetic{seed}.json"
        path.write_text(json.dumps(spec))
        hm = handsim.load_model(path)
        lo = Loaded(export(path, tmp_path / f"out{seed}", with_geometry=False), spec)
        lo.forces_on(None)
        for q, qd in _postures(hm, seed, 5):
            M, b = hm.multibody_terms(q, qd)
            lo.set(q, qd)
            assert np.max(np.abs(lo.mass_matrix() - M)) < 1e-9 * np.max(np.abs(M))
            assert np.max(np.abs(lo.inverse_dynamics() - b)) < 1e-9 * np.max(np.abs(b))
            L = hm.muscle_lengths(q)
            got = [lo.model.getMuscles().get(n).getPath().getLength(lo.state) for n in hm.muscle_names]
            assert np.max(np.abs(np.array(got) - L)) < 1e-9


def test_command_line_and_atomic_output(tmp_path, capsys):
    out = tmp_path / "hand"
    assert opensim_export.main(["--out", str(out), "--no-geometry"]) == 0
    assert f"wrote {out / 'hand24.osim'}" in capsys.readouterr().out
    before = (out / "hand24.osim").read_bytes()
    # a model that cannot be exported leaves the previous output untouched, nothing half-written
    assert opensim_export.main(["--model", "no_such_model", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no_such_model" in err and "does not exist" in err
    assert (out / "hand24.osim").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hand"]
    bad = tmp_path / "bad.json"
    spec = random_model(3, nq=4, nmus=2)
    spec["muscles"][0]["exponents"][1] = spec["muscles"][0]["exponents"][1] + [1]   # one entry too many
    bad.write_text(json.dumps(spec))
    assert opensim_export.main(["--model", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "muscle m0" in err and "exponent rows" in err
    assert (out / "hand24.osim").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json", "hand"]


def test_bench_refuses_unknown_settings(capsys):
    with pytest.raises(SystemExit):
        bench_opensim.main(["--quick", "--settings", "CPodes,nonsense"])
    assert "unknown nonsense" in capsys.readouterr().err


def test_missing_opensim_is_a_clear_message(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "opensim", None)       # import opensim now fails
    with pytest.raises(OpenSimMissing, match="pip install"):
        require_opensim()
    assert opensim_export.main(["--out", str(tmp_path / "x")]) == 2
    assert "pip install 'handsim[opensim]'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
    assert bench_opensim.main(["--quick", "--quiet", "--out", str(tmp_path / "b")]) == 2
    assert "OpenSim Python bindings are not available" in capsys.readouterr().err


def test_mot_reads_back_and_plays_in_the_model(hand_model, exported, loaded, tmp_path, capsys):
    """handsim's paper-test angles as .mot: OpenSim's STOFileAdapter reads the same
    numbers under the coordinate names, and posing the model from the file puts the
    fingertips where handsim has them."""
    mot = tmp_path / "paper.mot"
    assert opensim_motion.main(["--out", str(mot), "--duration", "0.3"]) == 0
    assert "101 rows" in capsys.readouterr().out
    t, q = opensim_motion.paper_test_angles(hand_model, 0.3)
    assert np.ptp(q, axis=0).max() > 0.3                  # it moves
    table = osim.TimeSeriesTable(str(mot))   # read by OpenSim's STOFileAdapter
    assert list(table.getColumnLabels()) == list(hand_model.dof_names)
    assert table.getTableMetaDataAsString("inDegrees") == "yes"
    times = np.array(list(table.getIndependentColumn()))
    values = np.array([[table.getRowAtIndex(i).getElt(0, j) for j in range(table.getNumColumns())]
                       for i in range(table.getNumRows())])
    assert np.array_equal(times, t)
    assert np.max(np.abs(np.radians(values) - q)) < 1e-12
    # OpenSim's own reading of a motion: Storage, degrees converted by the model
    sto = osim.Storage(str(mot))
    loaded.model.getSimbodyEngine().convertDegreesToRadians(sto)
    spec = loaded.spec
    cols = {}
    for name in hand_model.dof_names:
        col = osim.ArrayDouble()
        sto.getDataColumn(name, col)
        cols[name] = np.array([col.get(i) for i in range(col.getSize())])
        assert cols[name].shape == t.shape, name
    assert max(np.max(np.abs(cols[n] - q[:, j])) for j, n in enumerate(hand_model.dof_names)) < 1e-12
    for row in (0, 50, 100):
        loaded.set([cols[n][row] for n in hand_model.dof_names], np.zeros(hand_model.nq))
        pos, rot = hand_model.link_poses(q[row])
        for digit, tip in spec["fingertips"].items():
            v = loaded.model.getMarkerSet().get(f"tip_{digit}").getLocationInGround(loaded.state)
            want = pos[tip["dof"]] + rot[tip["dof"]] @ np.asarray(tip["pos"])
            assert np.max(np.abs(np.array([v.get(i) for i in range(3)]) - want)) < 1e-9


@pytest.mark.slow
def test_peer_benchmark_quick(tmp_path, capsys):
    """The quick mode prints the figures and writes them: OpenSim's default, CPodes and a
    rigid tendon, with a cap generous enough for a loaded machine. Whether a setting gets
    through the quick test depends on the model data; the implicit integrator must."""
    chosen = ["default", "CPodes", "CPodes rigid tendon"]
    assert bench_opensim.main(["--quick", "--quiet", "--settings", ",".join(chosen), "--cap", "300",
                               "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "handsim h=2.5 ms" in text and "RT factor" in text
    r = json.loads((tmp_path / "bench_opensim.json").read_text())
    assert r["quick"] and r["duration_s"] == bench_opensim.QUICK_DURATION
    assert r["handsim"]["completed"] and r["handsim"]["real_time_factor"] > 1
    runs = r["opensim"]
    assert list(runs) == chosen
    for o in runs.values():
        # each run either completed the quick test or says where and why it stopped
        assert o["completed"] == (o["stopped_by"] is None)
        assert o["completed"] == (o["reached_s"] == pytest.approx(r["duration_s"]))
        assert 0 <= o["reached_s"] <= r["duration_s"] + 1e-12
        assert math.isfinite(o["rms_vs_handsim_deg"])
    done = [k for k, o in runs.items() if o["completed"]]
    assert "CPodes" in done
    assert r["most_favourable"] == min(done, key=lambda k: runs[k]["cpu_s"])
    assert runs["CPodes rigid tendon"]["rigid_tendon"] and not runs["CPodes"]["rigid_tendon"]
    # the two tendon models are different models: no integrator spread between them
    assert not any("rigid" in k and "CPodes vs" in k for k in r["integrator_spread"])
    best = runs[r["most_favourable"]]
    assert best["completed"] and best["rms_vs_handsim_deg"] > 0
    iso = r["isometric_full_activation"]["force_ratio_opensim_over_handsim"]
    assert 0.9 < iso["min"] <= iso["median"] <= iso["max"] < 1.1
    rest = r["rest_forces_N"]
    assert rest["opensim"]["min"] <= rest["opensim"]["max"] and rest["handsim"]["min"] <= rest["handsim"]["max"]
    assert rest["opensim"]["activation"] == 0.0 and rest["max_abs_difference"] < 0.1
    rx = r["relaxed_forces"]
    assert rx["taut"]["count"] > 50 and abs(rx["taut"]["relative_difference"]["median"]) < 0.05
    assert "relaxed muscle forces over" in text
    # the paper report's section 7 (python -m handsim.paper --opensim) from the same figures
    from handsim.paper import report
    section = report.opensim_section({"opensim_peer": r})
    assert section.startswith("## 7. The same test in OpenSim")
    assert all(f"OpenSim {k} |" in section for k in chosen) and f"runs at" in section
    assert report.opensim_section({}) == ""
    assert "muscle forces at rest" in text
    assert bench_opensim.mot_name("CPodes u>=0.01") == "CPodes_u_0.01.mot"
    for f in ["handsim.mot", "bench_opensim.png", *[bench_opensim.mot_name(k) for k in runs]]:
        assert (tmp_path / f).is_file(), f
    table = osim.TimeSeriesTable(str(tmp_path / "handsim.mot"))   # read by OpenSim's STOFileAdapter
    assert table.getNumRows() == round(r["duration_s"] / r["grid_s"]) + 1


def test_a_mesh_opensim_cannot_find_is_refused(exported, tmp_path):
    """The load-back check that guards the export sees a missing bone mesh."""
    import shutil

    out, osim_path = exported
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    opensim_export.check_loads(osim, copy / osim_path.name)     # all there: accepted
    (copy / "Geometry" / "2mc.stl").unlink()
    with pytest.raises(ExportError, match="2mc.stl"):
        opensim_export.check_loads(osim, copy / osim_path.name)


def test_active_force_length_is_fitted_to_chadwicks():
    """The width scale brings DGF's active force-length curve within 0.08 F_max of
    exp(-((L-1)/W)^2) over 0.5..1.5 L_opt (OpenSim's default scale is 0.4 away)."""
    W = 0.56
    probe = osim.DeGrooteFregly2016Muscle()
    lengths = np.linspace(0.5, 1.5, 41)
    target = np.exp(-((lengths - 1) / W) ** 2)

    def worst(scale):
        probe.set_active_force_width_scale(scale)
        return max(abs(probe.calcActiveForceLengthMultiplier(float(l)) - t) for l, t in zip(lengths, target))

    scale = opensim_export.active_width_scale(W)
    assert worst(scale) < 0.08 < 0.3 < worst(1.0)

"""The hand as an OpenSim 4.x model (.osim), generated from the model file.

``python -m handsim.opensim.export --model hand24 --out DIR`` writes DIR/<model>.osim and
DIR/Geometry/ (myo-sim's bone meshes), so that OpenSim's GUI opens the hand with its bones.
What maps to what:

- ground = our base frame (the forearm frame; the radius and ulna are welded to it, drawn
  only), gravity = the model's ``gravity``.
- one OpenSim body per link that carries mass (our link frame = the body frame, so ``com``
  and ``inertia`` carry over unchanged); a massless first hinge of a two-hinge body
  (deviation, cmc_flexion, mcpN_flexion: massless, one child at its own origin) is merged
  with its child into one CustomJoint with two rotations, the first about its axis in the
  joint frame and the second about the child's axis in the rotated (intermediate) frame,
  exactly our two links. Coordinates are named as our DoFs, with our ranges (not clamped:
  the limits act through the eq-2 springs, as in handsim).
- eq 2 (damping, linear spring toward q_pep, quadratic spring k2 outside the range) and the
  joint's measured elastic curve (two exponentials) as one
  ExpressionBasedCoordinateForce per DoF.
- each muscle on a FunctionBasedPath whose length function is our eq-5 polynomial as a
  MultivariatePolynomialFunction over the muscle's crossed coordinates, and whose moment-arm
  functions are the polynomials' exact derivatives; the muscle itself is one of MUSCLE_MODELS:
  Millard2012EquilibriumMuscle (the default: its curves are fitted to Chadwick's laws in
  handsim.opensim.curves; slack below PEE_slack and tendon slack like Chadwick's, and its
  damped fibre allows handsim's zero activation) or DeGrooteFregly2016Muscle (the muscle of
  OpenSim Moco; its fixed passive curves pull at rest). What neither can reproduce is in
  MUSCLE_MODEL_DIFFERENCES.
- fingertips as markers ``tip_<digit>`` on their distal bodies.
"""
from __future__ import annotations

import argparse
import math
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from handsim.core.codegen import CURVE_KEYS
from handsim.model import ModelFileError, read_model_file
from handsim.opensim.support import OpenSimMissing, require_opensim

GEOMETRY_DIR = "Geometry"
MUSCLE_MODELS = ("millard", "degroote")
DEFAULT_MUSCLE_MODEL = "millard"
OPENSIM_MUSCLE_CLASS = {"millard": "Millard2012EquilibriumMuscle", "degroote": "DeGrooteFregly2016Muscle"}
# DeGrooteFregly2016Muscle refuses a default activation of 0 (handsim's rest state); Millard's
# damped fibre (fiber_damping > 0) takes 0
DEFAULT_ACTIVATION = {"millard": 0.0, "degroote": 1e-3}
# DGF's activation law blends its activation and deactivation rates by
# 0.5 + 0.5 tanh(b (e - a)); OpenSim's default b = 0.1 is almost a 50/50 blend. On the paper's
# test b = 10 brings the activation closest to eq 3 (RMS difference 0.026 against 0.049 at
# b = 0.1; time to a = 0.5: 0.119 s, ours 0.123 s), computed by integrating both laws.
ACTIVATION_SMOOTHING = 10.0

# What each OpenSim muscle cannot reproduce of the Chadwick et al. (2014) muscle that handsim
# uses (DESIGN, eq 4); the export sets every parameter that has a counterpart.
_DAMPING = ("fiber_damping = ce damping * v_max (OpenSim normalises fibre velocity by v_max L_opt, "
            "Chadwick's 0.001 multiplies ds/dt in L_opt/s).")
MUSCLE_MODEL_DIFFERENCES = {
    "millard": {
        "curves": "each of the four curves is quintic Bezier segments from a few shape parameters (Millard et al. "
                  "2013), fitted to Chadwick's law in handsim.opensim.curves (each fit's worst residual is in its "
                  "Fit.residual): active force-length within 0.04 F_max over 0.5..1.5 L_opt, force-velocity within "
                  "0.03 F_max (its slopes at 0 and +-v_max and its eccentric force at v_max exact), tendon strain "
                  "within 0.05 u_max at every force from 0.002 to 1 F_max, the parallel element within 10 % "
                  "(+ 0.001 F_max) up to 0.2 F_max.",
        "relaxed_forces": "both elements are slack below their slack lengths, as Chadwick's; a relaxed muscle's force "
                          "(fibre and tendon in series) differs from handsim's by the two fits' errors, amplified by "
                          "L_slack/L_opt at small forces: tests/test_opensim.py measures it at rest and at random "
                          "postures.",
        "activation": "Millard's first-order law with time constants T_act (0.5 + 1.5 a) rising and "
                      "T_deact / (0.5 + 1.5 a) falling; Chadwick (eq 3): (u/T_act + (1-u)/T_deact)(u - a). Both "
                      "time constants carry over.",
        "pennation": "both keep the fibre's thickness constant; Millard limits pennation to acos(0.1) (84 deg).",
        "floors": "handsim's tendon has a one-sided softplus floor (k_lin = 10 N/m, 7 mN at slack) and its fibre a "
                  "linear term (k_lin times the fibre's stretch beyond PEE_slack, in metres), both small against the "
                  "quadratic elements, that Millard's curves do not have (the relaxed-force comparison includes "
                  "them on handsim's side).",
        "damping": _DAMPING,
    },
    "degroote": {
        "force_length": "DGF: a sum of three Gaussian-like curves (De Groote et al. 2016), width scaled by "
                        "active_force_width_scale (>= 1 in OpenSim); Chadwick: exp(-((L_CE-1)/W)^2), W = 0.56. "
                        "The export chooses the scale by least squares over L_CE 0.5..1.5 (ACTIVE_FL_FIT): 1.308 for "
                        "W = 0.56, worst difference 0.077 F_max there (0.41 at OpenSim's default scale 1).",
        "force_velocity": "DGF: an asinh curve with about 1.8 F_max eccentric plateau; Chadwick: Hill's hyperbola "
                          "(A = 0.25) concentric and g_max = 1.5 eccentric. Only v_max carries over. DGF's concentric "
                          "force is higher: 0.745 against 0.643 at -0.1 v_max, 0.545 against 0.444 at -0.2 v_max.",
        "passive_fibre": "DGF: exponential, 0 only at 0.2 L_opt (0.0043 F_max at 0.8, 0.018 F_max at L_opt), strain "
                         "at F_max set to PEE_slack - 1 + W/sqrt(k_rel); Chadwick: k_PEE (L_CE - PEE_slack)^2 beyond "
                         "PEE_slack and nothing below. So DGF's muscles pull at rest where Chadwick's are slack.",
        "tendon": "DGF: exponential, strain at F_max = u_max (0.04 here, DGF default 0.049); below slack the curve "
                  "turns negative (-0.12 F_max at 2 % below slack), so the fibre equilibrium keeps the tendon taut; "
                  "Chadwick: quadratic k_SEE e^2 with k_SEE = 1/(u_max L_slack)^2 plus a k_lin floor.",
        "activation": "DGF: tanh-smoothed switch between T_act (0.5 + 1.5 a) and T_deact / (0.5 + 1.5 a) "
                      "(smoothing ACTIVATION_SMOOTHING); Chadwick (eq 3): (u/T_act + (1-u)/T_deact)(u - a). Both time "
                      "constants carry over; on the paper's test the activations differ by 0.026 RMS.",
        "minimum_activation": "DGF refuses a = 0: the export starts it at DEFAULT_ACTIVATION['degroote'].",
        "damping": _DAMPING,
    },
}
# least-squares fit of DGF's active force-length width scale to Chadwick's curve
ACTIVE_FL_FIT = np.linspace(0.5, 1.5, 201)


class ExportError(ValueError):
    """The model cannot be expressed as an OpenSim model the way this exporter maps it."""


# --- eq-5 polynomials in OpenSim's convention ------------------------------------------------
def opensim_exponents(dim: int, order: int) -> list[tuple[int, ...]]:
    """Exponent tuples of MultivariatePolynomialFunction's coefficients, in its order: every
    monomial of total degree <= order, nested loops with the first variable outermost, each
    exponent ascending ((0,0), (0,1), (0,2), (1,0), (1,1), (2,0) for dim 2, order 2).
    tests/test_opensim.py proves the order against OpenSim's own getTermValues."""
    if dim == 1:
        return [(e,) for e in range(order + 1)]
    return [(e,) + rest for e in range(order + 1) for rest in opensim_exponents(dim - 1, order - e)]


def polynomial_coefficients(exponents, coefficients, dim: int) -> tuple[int, list[float]]:
    """(order, coefficients in OpenSim's order) of sum_k c_k prod_j q_j^e_kj; zeros for the
    terms we do not use. Repeated exponent rows add up."""
    rows = [tuple(int(e) for e in row) for row in exponents]
    if any(len(r) != dim or min(r, default=0) < 0 for r in rows):
        raise ExportError(f"exponent rows must have {dim} non-negative entries")
    order = max((sum(r) for r in rows), default=0)
    index = {e: i for i, e in enumerate(opensim_exponents(dim, order))}
    c = [0.0] * len(index)
    for r, v in zip(rows, coefficients):
        c[index[r]] += float(v)
    return order, c


def derivative_polynomial(exponents, coefficients, j: int):
    """Exponents and coefficients of d/dq_j of the polynomial (terms without q_j drop out)."""
    ex, co = [], []
    for row, v in zip(exponents, coefficients):
        if row[j] > 0:
            r = list(row)
            r[j] -= 1
            ex.append(r)
            co.append(float(v) * row[j])
    return ex, co


# --- geometry helpers -----------------------------------------------------------------------
def _rot(v) -> np.ndarray:
    return np.asarray(v, dtype=float).reshape(3, 3)


def body_fixed_xyz(R: np.ndarray) -> tuple[float, float, float]:
    """Euler angles (a, b, c) with R = Rx(a) Ry(b) Rz(c): OpenSim's frame orientation."""
    b = math.asin(max(-1.0, min(1.0, R[0, 2])))
    if abs(R[0, 2]) < 1.0 - 1e-12:
        a = math.atan2(-R[1, 2], R[2, 2])
        c = math.atan2(-R[0, 1], R[0, 0])
    else:                     # gimbal lock: put the whole turn about x
        a, c = math.atan2(R[2, 1], R[1, 1]), 0.0
    return a, b, c


def _complement(axes: list[np.ndarray]) -> list[np.ndarray]:
    """Unit axes that make `axes` a set of three independent rotation axes."""
    out = [a / np.linalg.norm(a) for a in axes]
    while len(out) < 3:
        if len(out) == 2:
            n = np.cross(out[0], out[1])
        else:
            e = np.eye(3)[int(np.argmin(np.abs(out[0])))]
            n = np.cross(out[0], e)
        out.append(n / np.linalg.norm(n))
    return out


def _merge_plan(spec: dict) -> tuple[dict[int, list[int]], dict[int, int]]:
    """OpenSim bodies: {carrying link: [its DoFs, first to last]} and {DoF: carrying link}.
    A massless link with exactly one child that sits at its origin with no turn is merged
    into that child; every other link is a body of its own."""
    dofs = spec["dofs"]
    children: dict[int, list[int]] = {}
    for i, d in enumerate(dofs):
        children.setdefault(int(d["parent"]), []).append(i)
    owner = {}
    for i, d in enumerate(dofs):
        kids = children.get(i, [])
        if (d["mass"] == 0.0 and not d.get("bodies") and len(kids) == 1
                and np.allclose(dofs[kids[0]]["pos"], 0.0, atol=0) and np.allclose(_rot(dofs[kids[0]]["rot"]), np.eye(3), atol=0)):
            owner[i] = kids[0]
    links: dict[int, list[int]] = {}
    carrier = {}
    for i in range(len(dofs)):
        k = i
        chain = [i]
        while k in owner:
            k = owner[k]
            chain.append(k)
        carrier[i] = k
    for i in range(len(dofs)):
        links.setdefault(carrier[i], [])
        links[carrier[i]].append(i)
    for k, chain in links.items():
        if len(chain) > 3:
            raise ExportError(f"link {dofs[k]['name']} would carry {len(chain)} hinges; a CustomJoint has 3 rotations")
    return links, carrier


def _muscle_param(mu: dict, mc: dict, key: str, fallback: str):
    """A per-muscle parameter, else the model's global muscle constant."""
    v = mu.get(key, mc.get(fallback))
    if v is None:
        raise ExportError(f"muscle {mu['name']}: no {key} and no muscle_constants.{fallback}")
    return float(v)


def _mesh_dir() -> Path:
    import myo_sim
    return Path(myo_sim.__file__).resolve().parent / "models" / "meshes"


# --- the model ------------------------------------------------------------------------------
def build_model(spec: dict, with_geometry: bool = True, muscle_model: str = DEFAULT_MUSCLE_MODEL):
    """The OpenSim Model of a model file's content (not yet finalised to a system), its
    muscles one of MUSCLE_MODELS."""
    if muscle_model not in MUSCLE_MODELS:
        raise ExportError(f"muscle model {muscle_model!r} is not one of {', '.join(MUSCLE_MODELS)}")
    osim = require_opensim()
    dofs = spec["dofs"]
    links, carrier = _merge_plan(spec)
    model = osim.Model()
    model.setName(spec["name"])
    g = [float(v) for v in spec["gravity"]]
    model.setGravity(osim.Vec3(*g))
    ground = model.getGround()
    names = [d["name"] for d in dofs]
    if len(set(names)) != len(names):
        raise ExportError("DoF names must be unique (they become coordinate names)")

    # bones of a link: the link's own bones name its body
    bones_of: dict[int, list[dict]] = {}
    for b in spec.get("bodies", []):
        bones_of.setdefault(int(b["link"]), []).append(b)
    body_names, bodies, joint_of = {}, {}, {}
    for k in sorted(links):
        d = dofs[k]
        own = [b["name"] for b in bones_of.get(k, [])]
        body_names[k] = own[0] if own else d["name"]
    if len(set(body_names.values())) != len(body_names):
        raise ExportError("two links would get the same body name")

    for k in sorted(links):              # parents come before children in the DoF list
        chain = links[k]
        d = dofs[k]
        first = dofs[chain[0]]
        body = osim.Body(body_names[k], float(d["mass"]), osim.Vec3(*map(float, d["com"])),
                         osim.Inertia(*map(float, d["inertia"])))
        parent_link = int(first["parent"])
        parent = ground if parent_link < 0 else bodies[carrier[parent_link]]
        if parent_link >= 0 and carrier[parent_link] != parent_link:
            raise ExportError(f"DoF {first['name']}: its parent {dofs[parent_link]['name']} was merged away")
        st = osim.SpatialTransform()
        axes = [np.asarray(dofs[i]["axis"], float) for i in chain]
        for r, axis in enumerate(_complement(axes)):
            ta = st.updTransformAxis(r)
            ta.setAxis(osim.Vec3(*map(float, axis)))
            if r < len(chain):
                cn = osim.ArrayStr()
                cn.append(names[chain[r]])
                ta.setCoordinateNames(cn)
                ta.set_function(osim.LinearFunction(1.0, 0.0))
            else:
                ta.set_function(osim.Constant(0.0))
        for r in range(3):
            ta = st.updTransformAxis(3 + r)
            ta.setAxis(osim.Vec3(*np.eye(3)[r]))
            ta.set_function(osim.Constant(0.0))
        joint = osim.CustomJoint(f"{body_names[k]}_joint", parent,
                                 osim.Vec3(*map(float, first["pos"])), osim.Vec3(*body_fixed_xyz(_rot(first["rot"]))),
                                 body, osim.Vec3(0, 0, 0), osim.Vec3(0, 0, 0), st)
        model.addBody(body)
        model.addJoint(joint)
        bodies[k] = body
        joint_of.update({i: joint for i in chain})
    model.finalizeFromProperties()       # the CustomJoints create their coordinates here
    for i, d in enumerate(dofs):
        c = model.updCoordinateSet().get(names[i])
        lo, hi = (float(v) for v in d["range"])
        c.setRangeMin(lo)
        c.setRangeMax(hi)
        c.setDefaultValue(float(d["q_pep"]))
        c.setDefaultClamped(False)

    # eq 2 as one expression per coordinate; q, qdot are OpenSim's names for the coordinate
    for i, d in enumerate(dofs):
        lo, hi = (repr(float(v)) for v in d["range"])
        k2 = repr(float(d["limit_stiffness"]))
        expr = (f"-{float(d['damping'])!r}*qdot - {float(d['stiffness'])!r}*(q - {float(d['q_pep'])!r})"
                f" + {k2}*min(q - {lo}, 0)^2 - {k2}*max(q - {hi}, 0)^2")
        # the joint's measured elastic curve (hs_muscle.c joint_curve; within its exponent bound)
        c = [float(d.get(k, 0.0)) for k in CURVE_KEYS]
        if c[0]:
            expr += f" + {c[0]!r}*(exp(-{c[1]!r}*(q - ({c[2]!r}))) - 1)"
        if c[3]:
            expr += f" - {c[3]!r}*(exp({c[4]!r}*(q - ({c[5]!r}))) - 1)"
        f = osim.ExpressionBasedCoordinateForce(names[i], expr)
        f.setName(f"passive_{names[i]}")
        model.addForce(f)

    make = _millard if muscle_model == "millard" else _degroote
    for mu in spec["muscles"]:
        m = make(osim, spec, mu)
        m.set_path(_path(osim, spec, mu, joint_of))
        model.addForce(m)

    for digit, tip in spec.get("fingertips", {}).items():
        k = int(tip["dof"])
        if k not in bodies:
            raise ExportError(f"fingertip {digit} is on {dofs[k]['name']}, which is merged into another body")
        model.addMarker(osim.Marker(f"tip_{digit}", bodies[k], osim.Vec3(*map(float, tip["pos"]))))

    if with_geometry:
        _attach_meshes(osim, spec, model, model.updGround(), bodies)
    return model


def active_width_scale(W: float) -> float:
    """DGF's active_force_width_scale (>= 1) closest in least squares to exp(-((l-1)/W)^2)
    over ACTIVE_FL_FIT."""
    osim = require_opensim()
    from scipy.optimize import minimize_scalar

    probe = osim.DeGrooteFregly2016Muscle()
    target = np.exp(-((ACTIVE_FL_FIT - 1.0) / W) ** 2)

    def cost(scale):
        probe.set_active_force_width_scale(float(scale))
        return float(sum((probe.calcActiveForceLengthMultiplier(float(l)) - t) ** 2 for l, t in zip(ACTIVE_FL_FIT, target)))

    res = minimize_scalar(cost, bounds=(1.0, 3.0), method="bounded", options={"xatol": 1e-6})
    return float(res.x)


def _path(osim, spec: dict, mu: dict, joint_of: dict):
    """The muscle's eq-5 path as a FunctionBasedPath (length and exact moment arms)."""
    dofs = spec["dofs"]
    name = mu["name"]
    cross = [int(j) for j in mu["dofs"]]
    if not cross:
        raise ExportError(f"muscle {name} crosses no DoF")
    dim = len(cross)
    path = osim.FunctionBasedPath()
    path.setName("path")
    for j in cross:
        path.appendCoordinatePath(f"/jointset/{joint_of[j].getName()}/{dofs[j]['name']}")
    if len(mu["exponents"]) != len(mu["coefficients"]):
        raise ExportError(f"muscle {name}: {len(mu['exponents'])} exponent rows but {len(mu['coefficients'])} coefficients")
    try:
        order, coefs = polynomial_coefficients(mu["exponents"], mu["coefficients"], dim)
    except ExportError as exc:
        raise ExportError(f"muscle {name}: {exc}") from None
    path.setLengthFunction(osim.MultivariatePolynomialFunction(osim.Vector(coefs), dim, order))
    for j in range(dim):
        ex, co = derivative_polynomial(mu["exponents"], mu["coefficients"], j)
        if not ex:              # a crossed DoF absent from every term: moment arm 0
            ex, co = [[0] * dim], [0.0]
        o, c = polynomial_coefficients(ex, [-v for v in co], dim)   # moment arm = -dL/dq
        path.appendMomentArmFunction(osim.MultivariatePolynomialFunction(osim.Vector(c), dim, o))
    return path


def _common(m, mu: dict, mc: dict, kind: str) -> float:
    """The parameters both muscle models share; returns v_max."""
    m.setName(mu["name"])
    m.set_max_isometric_force(float(mu["f_max"]))
    m.set_optimal_fiber_length(float(mu["l_ceopt"]))
    m.set_tendon_slack_length(float(mu["l_slack"]))
    m.set_pennation_angle_at_optimal(float(mu.get("pennation_opt", 0.0)))
    v_max = _muscle_param(mu, mc, "v_max", "v_max")
    m.set_max_contraction_velocity(v_max)
    m.set_activation_time_constant(_muscle_param(mu, mc, "t_act", "T_act"))
    m.set_deactivation_time_constant(_muscle_param(mu, mc, "t_deact", "T_deact"))
    m.set_fiber_damping(float(mc.get("damping", 0.0)) * v_max)
    m.set_ignore_tendon_compliance(False)
    m.set_default_activation(DEFAULT_ACTIVATION[kind])
    return v_max


def _degroote(osim, spec: dict, mu: dict):
    mc = spec["muscle_constants"]
    m = osim.DeGrooteFregly2016Muscle()
    _common(m, mu, mc, "degroote")
    m.set_tendon_strain_at_one_norm_force(_muscle_param(mu, mc, "u_max", "u_max"))
    W, k_rel = _muscle_param(mu, mc, "W", "W"), _muscle_param(mu, mc, "k_rel", "k_rel")
    pee = _muscle_param(mu, mc, "pee_slack", "PEE_slack")
    m.set_passive_fiber_strain_at_one_norm_force(pee - 1.0 + W / math.sqrt(k_rel))
    m.set_active_force_width_scale(active_width_scale(W))
    m.set_tendon_compliance_dynamics_mode("explicit")
    m.set_activation_dynamics_smoothing(ACTIVATION_SMOOTHING)
    return m


def _millard(osim, spec: dict, mu: dict):
    from handsim.opensim import curves

    mc = spec["muscle_constants"]
    m = osim.Millard2012EquilibriumMuscle()
    _common(m, mu, mc, "millard")
    W, k_rel = _muscle_param(mu, mc, "W", "W"), _muscle_param(mu, mc, "k_rel", "k_rel")
    pee = _muscle_param(mu, mc, "pee_slack", "PEE_slack")
    A, g_max = _muscle_param(mu, mc, "A", "A"), _muscle_param(mu, mc, "g_max", "g_max")
    if not m.get_fiber_damping() > 0.0:
        raise ExportError(f"muscle {mu['name']}: Millard's muscle at zero activation needs fibre damping > 0 "
                          f"(muscle_constants.damping is {mc.get('damping', 0.0)})")
    m.set_ActiveForceLengthCurve(osim.ActiveForceLengthCurve(*curves.active_force_length(W).params))
    m.set_ForceVelocityCurve(osim.ForceVelocityCurve(*curves.force_velocity(A, g_max).params))
    m.set_FiberForceLengthCurve(osim.FiberForceLengthCurve(*curves.passive_fibre(W, k_rel, pee)))
    m.set_TendonForceLengthCurve(osim.TendonForceLengthCurve(*curves.tendon(_muscle_param(mu, mc, "u_max", "u_max")).params))
    m.set_minimum_activation(0.0)
    return m


def _attach_meshes(osim, spec: dict, model, ground, bodies: dict) -> None:
    """Each bone mesh on an offset frame at its pose in its link (or the base)."""
    for b in spec.get("bodies", []):
        k = int(b["link"])
        frame_parent = ground if k < 0 else bodies.get(k)
        if frame_parent is None:
            raise ExportError(f"bone {b['name']} is on a link merged into another body")
        bp, bR = np.asarray(b["pos"], float), _rot(b["rot"])
        for n, mesh in enumerate(b.get("meshes", [])):
            p = bp + bR @ np.asarray(mesh["pos"], float)
            R = bR @ _rot(mesh["rot"])
            frame = osim.PhysicalOffsetFrame(f"{b['name']}_mesh{n}", frame_parent,
                                             osim.Transform(osim.Rotation(osim.Mat33(*R.ravel())), osim.Vec3(*p)))
            geom = osim.Mesh(mesh["file"])
            geom.set_scale_factors(osim.Vec3(*map(float, mesh.get("scale", [1, 1, 1]))))
            frame.attachGeometry(geom)
            frame_parent.addComponent(frame)


def mesh_files(spec: dict) -> list[str]:
    return sorted({m["file"] for b in spec.get("bodies", []) for m in b.get("meshes", [])})


def check_loads(osim, osim_path: Path) -> None:
    """Load the written model, and refuse it if a mesh it names is not beside it (in the
    model's directory or its Geometry/, where OpenSim's GUI looks first). The file check is
    ours because OpenSim's own search path also holds directories of models loaded earlier
    in the process, so its load alone can miss a mesh that is absent."""
    import xml.etree.ElementTree as ET

    osim.Model(str(osim_path)).initSystem()
    names = sorted({e.text.strip() for e in ET.parse(osim_path).iter("mesh_file") if e.text and e.text.strip()})
    base = osim_path.parent
    lost = [m for m in names if not ((base / GEOMETRY_DIR / m).is_file() or (base / m).is_file())]
    if lost:
        raise ExportError(f"meshes named in {osim_path.name} are not in {GEOMETRY_DIR}/: {', '.join(lost)}")


def export(model_name: str | Path, out_dir: str | Path, with_geometry: bool = True,
           muscle_model: str = DEFAULT_MUSCLE_MODEL) -> Path:
    """Write out_dir/<name>.osim (and out_dir/Geometry/ with the bone meshes) atomically:
    everything goes to a temporary directory beside out_dir, which replaces out_dir only
    when complete. Returns the .osim path."""
    spec, _ = read_model_file(model_name)
    osim = require_opensim()
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ExportError(f"{out_dir} exists and is not a directory")
    src = _mesh_dir()
    files = mesh_files(spec) if with_geometry else []
    missing = [f for f in files if not (src / f).is_file()]
    if missing:
        raise ExportError(f"bone meshes not found in {src}: {', '.join(missing)}")
    # an in-memory model has no directory to find its meshes in: OpenSim's complaints about
    # them while it is built are noise (the load-back below checks the written model)
    level = osim.Logger.getLevelString()
    osim.Logger.setLevelString("off")
    try:
        model = build_model(spec, with_geometry, muscle_model)
        model.finalizeConnections()
    finally:
        osim.Logger.setLevelString(level)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}-", dir=out_dir.parent))
    try:
        osim_path = tmp / f"{spec['name']}.osim"
        if not model.printToXML(str(osim_path)):
            raise ExportError(f"OpenSim could not write {osim_path.name}")
        if files:
            (tmp / GEOMETRY_DIR).mkdir()
            for f in files:
                shutil.copyfile(src / f, tmp / GEOMETRY_DIR / f)
        check_loads(osim, osim_path)   # it must load back before it replaces anything
        old = None
        if out_dir.exists():
            old = out_dir.with_name(f".{out_dir.name}-old-{tmp.name}")
            out_dir.rename(old)
        tmp.rename(out_dir)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out_dir / f"{spec['name']}.osim"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m handsim.opensim.export",
                                description="Write the hand as an OpenSim 4.x model (.osim) with its bone meshes.")
    p.add_argument("--model", default="hand24", help="model name or JSON path (default hand24)")
    p.add_argument("--out", type=Path, required=True, help="output directory (replaced as a whole)")
    p.add_argument("--no-geometry", action="store_true", help="leave out the bone meshes")
    p.add_argument("--muscle", choices=MUSCLE_MODELS, default=DEFAULT_MUSCLE_MODEL,
                   help="OpenSim muscle: Millard2012EquilibriumMuscle with curves fitted to handsim's (default) "
                        "or DeGrooteFregly2016Muscle (OpenSim Moco's)")
    args = p.parse_args(argv)
    try:
        require_opensim().Logger.setLevelString("warn")
        path = export(args.model, args.out, with_geometry=not args.no_geometry, muscle_model=args.muscle)
    except (OpenSimMissing, ModelFileError, ExportError) as exc:
        print(f"opensim_export: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

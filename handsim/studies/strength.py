"""Maximum isometric strength of a model against published adult data.

``python -m handsim.studies.strength --model hand24 [--out DIR]`` prints the table and writes
``strength.json``, ``strength.md`` and ``strength.png``; :func:`strength_report` is what the
paper and derivation reports call, :func:`markdown_table` formats it.

How every figure is computed (isometric: q fixed, qd = 0, every contraction state balanced
at sdot = 0 by the core, so a muscle's force at activation a is its static force there):

- Wrist moments at neutral (wrist 0/0, digits at q_pep): the muscles whose moment arm at the
  wrist DoF points the tested way are fully active (a = 1), all others passive (a = 0); the
  moment is the sum over all muscles of moment arm x force, as a dynamometer about that axis
  reads it, the other joints held by the fixture. Once with the six wrist muscles only, once
  with every muscle (the extrinsic finger and thumb muscles cross the wrist too).
- Fingertip forces (tip pinch, key pinch, grip) in standard postures (:data:`POSTURES`):
  the largest normal contact force f for which some activations 0 <= a <= 1 hold the pressing
  digits in static equilibrium, f(x, 0, u = a) = 0 on every joint of those digits, with the
  contact's reaction at the fingertip (the core's fingertip force, J^T F): the pad presses
  along its normal n (the way the tip moves when the distal joint flexes) and friction may add
  a tangential force up to FRICTION x f. Every muscle may take part. A muscle's static force
  grows monotonically with a, so this is a linear programme in the muscle forces
  F_i in [F_i(a=0), F_i(a=1)] (exact, no linearisation; scipy linprog); each a_i is recovered
  from F_i afterwards and the balance re-checked in the core (``balance_residual``). Held by
  the fixture: the wrist (forearm and hand rest on the table) and the digits not pressing
  (for the key pinch the index, on which the gauge rests). Tip pinch: index and thumb press
  the gauge's two jaws (PINCH_GAP apart) with equal and opposite forces; grip: each finger
  presses the bar with its pad and the dynamometer reads the component toward the palm.
  "0" means that no such equilibrium exists: the model's muscles cannot hold those digits
  against a pad-normal reaction in that posture.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares, linprog

from handsim.model import Model, load_model
from handsim.atomic_file import save_figure, write_text

LBF = 4.4482216152605       # N per pound-force
WRIST_MUSCLES = ("ECRL", "ECRB", "ECU", "FCR", "FCU", "PL")
DIGIT_DOFS = {                 # every joint of a digit: all are balanced when it presses
    "thumb": ("cmc_flexion", "cmc_abduction", "mp_flexion", "ip_flexion"),
    **{t: (f"mcp{k}_flexion", f"mcp{k}_abduction", f"pm{k}_flexion", f"md{k}_flexion")
       for k, t in ((2, "index"), (3, "middle"), (4, "ring"), (5, "little"))},
}
# Friction at the contacts: the tangential force may reach FRICTION times the normal force.
# 0.5 is a conservative value for a finger pad on a metal or plastic gauge (measured
# fingerpad coefficients lie around 0.4-1.0 and rise with moisture); the frictionless
# figure (FRICTION = 0) is reported beside it.
FRICTION = 0.5
THUMB_DOFS = ("cmc_flexion", "cmc_abduction", "mp_flexion", "ip_flexion")
PINCH_GAP = 0.015           # m: thickness of a pinch gauge's jaws (B&L type), tip to tip

# Standard test postures (deg), wrist neutral throughout as the norms' protocols ask for
# (seated, shoulder adducted, elbow 90 deg, forearm neutral, wrist 0-30 deg extension:
# Mathiowetz et al. 1985); joints not listed stay at q_pep. The thumb of the pinches is placed
# by inverse kinematics (:func:`place_thumb`).
POSTURES = {
    "tip_pinch": {"mcp2_flexion": 45.0, "pm2_flexion": 45.0, "md2_flexion": 30.0,
                  "mcp3_flexion": 70.0, "pm3_flexion": 80.0, "md3_flexion": 40.0,
                  "mcp4_flexion": 70.0, "pm4_flexion": 80.0, "md4_flexion": 40.0,
                  "mcp5_flexion": 70.0, "pm5_flexion": 80.0, "md5_flexion": 40.0},
    "key_pinch": {"mcp2_flexion": 60.0, "pm2_flexion": 70.0, "md2_flexion": 30.0,
                  "mcp3_flexion": 70.0, "pm3_flexion": 80.0, "md3_flexion": 40.0,
                  "mcp4_flexion": 70.0, "pm4_flexion": 80.0, "md4_flexion": 40.0,
                  "mcp5_flexion": 70.0, "pm5_flexion": 80.0, "md5_flexion": 40.0},
    # Jamar handle position 2 (about 5 cm between the bars): fingers wrapped round the bar
    "grip": {f"{j}{k}_flexion": v for k in (2, 3, 4, 5) for j, v in (("mcp", 45.0), ("pm", 60.0), ("md", 30.0))},
}

# Published adult values. Each: mean and SD (None where the source gives none) per sex, the
# unit, the posture and population, the source.
PUBLISHED = {
    "wrist_flexion": {
        "unit": "N m", "male": (12.2, 3.7), "female": None, "range": (5.2, 18.7),
        "population": "10 healthy adult men; peak over the flexion range (at 40 deg flexion); "
                      "shoulder abducted 90 deg, elbow flexed 90 deg",
        "source": "Delp, Grierson & Buchanan 1996, J Biomech 29(10):1371-1375"},
    "wrist_extension": {
        "unit": "N m", "male": (7.1, 2.1), "female": None, "range": (3.4, 9.4),
        "population": "10 healthy adult men; peak (about constant from 30 deg flexion to 70 deg extension)",
        "source": "Delp, Grierson & Buchanan 1996, J Biomech 29(10):1371-1375"},
    "radial_deviation": {
        "unit": "N m", "male": (11.0, 2.0), "female": None, "range": (7.9, 15.3),
        "population": "10 healthy adult men; peak over the deviation range",
        "source": "Delp, Grierson & Buchanan 1996, J Biomech 29(10):1371-1375"},
    "ulnar_deviation": {
        "unit": "N m", "male": (9.5, 2.2), "female": None, "range": (5.9, 11.9),
        "population": "10 healthy adult men; peak over the deviation range",
        "source": "Delp, Grierson & Buchanan 1996, J Biomech 29(10):1371-1375"},
    "tip_pinch": {
        "unit": "N", "male": (18.0 * LBF, 3.0 * LBF), "female": (11.1 * LBF, 2.1 * LBF), "range": None,
        "population": "age 20-24, dominant hand, B&L pinch gauge, thumb tip to index tip; seated, "
                      "elbow 90 deg, forearm neutral",
        "source": "Mathiowetz et al. 1985, Arch Phys Med Rehabil 66(2):69-74 (18.0 +- 3.0 lb men, "
                  "11.1 +- 2.1 lb women)"},
    "key_pinch": {
        "unit": "N", "male": (23.16 * LBF, None), "female": (16.03 * LBF, None), "range": None,
        "population": "135 healthy adults aged 20-88, right hand, forearm neutral, B&L pinch gauge, "
                      "thumb pad to the lateral side of the index middle phalanx",
        "source": "Stegink Jansen et al. 2003, J Hand Ther 16:326-336 (23.16 lb men, 16.03 lb women)"},
    "grip": {
        "unit": "N", "male": (121.0 * LBF, 20.6 * LBF), "female": (70.4 * LBF, 14.5 * LBF), "range": None,
        "population": "age 20-24, right hand, Jamar dynamometer at handle position 2; seated, elbow 90 deg, "
                      "forearm neutral",
        "source": "Mathiowetz et al. 1985, Arch Phys Med Rehabil 66(2):69-74 (121.0 +- 20.6 lb men, "
                  "70.4 +- 14.5 lb women)"},
}


class StrengthError(ValueError):
    """A strength test cannot be set up on this model (a missing DoF, muscle or fingertip)."""


@dataclass
class Test:
    """One strength figure of the model."""

    name: str
    label: str
    value: float                        # N m or N (in the tested direction, >= 0)
    unit: str
    published: str                      # key of PUBLISHED
    posture_deg: dict                   # the posture, every DoF
    active: list                        # muscles at (or recruited above) their passive force
    how: str
    details: dict = field(default_factory=dict)

    def published_range(self) -> tuple[float, float]:
        """The adult range the value is judged against: the source's observed range, or
        women's mean - 2 SD to men's mean + 2 SD (mean +- 20 % where no SD is given)."""
        p = PUBLISHED[self.published]
        if p["range"]:
            return p["range"]
        lo_src, hi_src = p["female"] or p["male"], p["male"]
        lo = lo_src[0] - 2 * lo_src[1] if lo_src[1] else 0.8 * lo_src[0]
        hi = hi_src[0] + 2 * hi_src[1] if hi_src[1] else 1.2 * hi_src[0]
        return lo, hi

    def within(self) -> bool:
        lo, hi = self.published_range()
        return lo <= self.value <= hi


# --- the model at a posture ---------------------------------------------------------------

def _index(names, name, kind):
    try:
        return names.index(name)
    except ValueError:
        raise StrengthError(f"the model has no {kind} {name!r}") from None


def posture(model: Model, overrides_deg: dict | None = None) -> np.ndarray:
    """q_pep with the wrist neutral and the given joints (deg) set."""
    q = model.q_pep.copy()
    q[_index(model.dof_names, "deviation", "DoF")] = 0.0
    q[_index(model.dof_names, "flexion", "DoF")] = 0.0
    for name, deg in (overrides_deg or {}).items():
        j = _index(model.dof_names, name, "DoF")
        q[j] = np.clip(np.radians(deg), *model.q_range[j])
    return q


def force_bounds(model: Model, q) -> tuple[np.ndarray, np.ndarray]:
    """Each muscle's static force (N) at posture q, passive (a = 0) and fully active (a = 1)."""
    f0 = model.muscle_forces(model.rest_state(q, np.zeros(model.nmus)))
    f1 = model.muscle_forces(model.rest_state(q, np.ones(model.nmus)))
    return f0, f1


def activations_for_forces(model: Model, q, forces, tol: float = 1e-12) -> np.ndarray:
    """The activations at which each muscle's static force at q equals `forces` (bisection:
    the force grows with a; the muscles are independent, so all are bisected at once)."""
    lo, hi = np.zeros(model.nmus), np.ones(model.nmus)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        f = model.muscle_forces(model.rest_state(q, mid))
        below = f < forces
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        if np.max(hi - lo) < tol:
            break
    return 0.5 * (lo + hi)


def tip_positions(model: Model, q) -> dict:
    pos, rot = model.link_poses(q)
    return {t: pos[v["dof"]] + rot[v["dof"]] @ np.asarray(v["pos"]) for t, v in model.spec["fingertips"].items()}


def place_thumb(model: Model, q, target, facing=None, q_ref_deg=None) -> np.ndarray:
    """q with the thumb's DoFs moved (within their ranges) so that its tip reaches `target`
    (base frame, m) with its pad facing `facing` (a unit vector, if given; weighted as 1 cm
    of tip position per unit of misalignment), staying close to its start posture."""
    idx = [_index(model.dof_names, d, "DoF") for d in THUMB_DOFS]
    ref = np.array(q, float)[idx] if q_ref_deg is None else np.radians(q_ref_deg)
    lo, hi = model.q_range[idx, 0], model.q_range[idx, 1]

    def resid(v):
        qq = np.array(q, float)
        qq[idx] = v
        parts = [tip_positions(model, qq)["thumb"] - target, 0.01 * (v - ref)]
        if facing is not None:
            parts.append(0.01 * (pad_normal(model, qq, "thumb") - facing))
        return np.concatenate(parts)

    sol = least_squares(resid, np.clip(ref, lo, hi), bounds=(lo, hi), xtol=1e-12, ftol=1e-12)
    out = np.array(q, float)
    out[idx] = _polish_on_box(resid, sol.x, lo, hi)
    return out


def _polish_on_box(resid, x, lo, hi, iterations: int = 50, step: float = 1e-7) -> np.ndarray:
    """Projected Gauss-Newton from a least-squares solution to its stationary point on the
    box: a variable at a bound whose gradient points out of the box is held there, the
    others take Gauss-Newton steps until one moves nothing by more than 1e-13 rad.
    scipy's trust region stops near bounds where its tolerances say (0.09 mm apart in a
    thumb placement under two OpenBLAS kernels); the stationary point is one point."""
    x = np.clip(np.asarray(x, float), lo, hi)
    for _ in range(iterations):
        r = resid(x)
        J = np.empty((r.size, x.size))
        for j in range(x.size):           # central differences, kept inside the box
            h = step
            xp, xm = x.copy(), x.copy()
            xp[j] = min(x[j] + h, hi[j])
            xm[j] = max(x[j] - h, lo[j])
            J[:, j] = (resid(xp) - resid(xm)) / (xp[j] - xm[j])
        g = J.T @ r
        held = ((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0))
        free = np.flatnonzero(~held)
        if free.size == 0:
            break
        d = np.linalg.solve(J[:, free].T @ J[:, free], -g[free])
        x_new = x.copy()
        x_new[free] = np.clip(x[free] + d, lo[free], hi[free])
        moved = float(np.abs(x_new - x).max())
        x = x_new
        if moved <= 1e-13:
            break
    return x


# --- the tests ----------------------------------------------------------------------------

def wrist_moment(model: Model, dof: str, sign: int, muscles=None, q=None) -> tuple[float, list]:
    """Net muscle moment (N m) about `dof` in direction `sign` (+1: increasing q) with the
    muscles of `muscles` (default: all) whose moment arm points that way fully active."""
    q = posture(model) if q is None else q
    j = _index(model.dof_names, dof, "DoF")
    f0, f1 = force_bounds(model, q)
    arm = model.moment_arms(q)[:, j]
    pool = model.muscle_names if muscles is None else [m for m in muscles if m in model.muscle_names]
    active = [m for m in pool if sign * arm[model.muscle_names.index(m)] > 0]
    F = f0.copy()
    for m in active:
        i = model.muscle_names.index(m)
        F[i] = f1[i]
    # an exactly rounded sum, not BLAS's dot: the model file records this moment (its
    # 'calibration' block), and a dot's last bits follow the machine's OpenBLAS kernel
    return float(sign * math.fsum(arm * F)), active


def _tangents(n):
    """Two unit vectors orthogonal to n and to each other."""
    a = np.eye(3)[int(np.argmin(np.abs(n)))]
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def max_pinch(model: Model, q, contacts: list, balanced_dofs, mu: float = FRICTION) -> dict:
    """The largest total normal force (N) the contacts can exert with the joints in
    `balanced_dofs` in static equilibrium (see the module docstring).

    contacts: a list of (n, {tip: sign}): n the unit direction (base frame) in which the
    contact presses, and the tips that carry it: a tip with sign +1 presses the object with
    the contact force F = f n + c1 t1 + c2 t2, one with -1 with -F (the two jaws of a
    pinch gauge, which then stays in equilibrium). Tangential (friction) components
    |c_k| <= mu f (a friction pyramid). Maximises the sum of the contacts' f."""
    nq, nm = model.nq, model.nmus
    rows = [_index(model.dof_names, d, "DoF") for d in balanced_dofs]
    x0 = model.rest_state(q)
    zero_xd, zero_u = np.zeros(model.nx), np.zeros(model.nmus)
    r0 = model.residual(x0, zero_xd, zero_u)[nq:2 * nq]
    # the residual is linear in each tip's force: its columns per base axis
    tips = sorted({t for _, group in contacts for t in group})
    C = {}
    for tip in tips:
        cols = []
        for axis in np.eye(3):
            model.set_tip_force(tip, axis)
            try:
                cols.append(model.residual(x0, zero_xd, zero_u)[nq:2 * nq] - r0)
            finally:
                model.set_tip_force(tip, [0.0, 0.0, 0.0])
        C[tip] = np.array(cols).T                       # (nq, 3)
    f0, f1 = force_bounds(model, q)
    arm = model.moment_arms(q)                           # (nmus, nq)
    ng = len(contacts)
    nv = nm + 3 * ng                                     # muscle forces, then (f, c1, c2) per contact
    A = np.zeros((len(rows), nv))
    A[:, :nm] = -arm[:, rows].T
    bases = []
    for g, (n, group) in enumerate(contacts):
        n = _unit(n)
        basis = np.array([n, *_tangents(n)]).T           # columns n, t1, t2
        bases.append(basis)
        for tip, sign in group.items():
            # the tip's reaction is -sign F; its residual contribution C_tip (-sign F)
            A[:, nm + 3 * g: nm + 3 * g + 3] += -sign * (C[tip] @ basis)[rows]
    b = -r0[rows] - arm[:, rows].T @ f0
    A_ub = np.zeros((4 * ng, nv))
    for g in range(ng):
        for k, (ck, sk) in enumerate(((1, 1), (1, -1), (2, 1), (2, -1))):
            A_ub[4 * g + k, nm + 3 * g + ck] = sk
            A_ub[4 * g + k, nm + 3 * g] = -mu
    c = np.zeros(nv)
    c[nm::3] = -1.0
    bounds = [(f0[i], f1[i]) for i in range(nm)] + [(0.0, None), (None, None), (None, None)] * ng
    lp = linprog(c, A_ub=A_ub, b_ub=np.zeros(4 * ng), A_eq=A, b_eq=b, bounds=bounds, method="highs")
    if lp.status != 0:
        # can the muscles hold these digits in this posture at all (no contact force)?
        unloaded = bounds[:nm] + [(0.0, 0.0)] * (3 * ng)
        hold = linprog(np.zeros(nv), A_eq=A, b_eq=b, bounds=unloaded, method="highs")
        return {"force_N": 0.0, "per_contact_N": [0.0] * ng, "status": lp.message, "active": [],
                "activations": {}, "balance_residual": float("nan"), "friction": mu,
                "holds_posture_unloaded": bool(hold.status == 0)}
    F = lp.x[:nm]
    fc = [lp.x[nm + 3 * g: nm + 3 * g + 3] for g in range(ng)]
    a = activations_for_forces(model, q, F)
    # the check in the core: activations a, the reactions at the tips, the balanced rows
    x = model.rest_state(q, a)
    reaction = {t: np.zeros(3) for t in tips}
    for g, (_, group) in enumerate(contacts):
        for tip, sign in group.items():
            reaction[tip] += -sign * (bases[g] @ fc[g])
    try:
        for tip in tips:
            model.set_tip_force(tip, reaction[tip])
        res = model.residual(x, zero_xd, a)[nq:2 * nq][rows]
    finally:
        for tip in tips:
            model.set_tip_force(tip, [0.0, 0.0, 0.0])
    return {"force_N": float(sum(v[0] for v in fc)), "per_contact_N": [float(v[0]) for v in fc],
            "tangential_over_normal": [float(np.hypot(v[1], v[2]) / v[0]) if v[0] > 0 else 0.0 for v in fc],
            "status": "optimal", "friction": mu, "holds_posture_unloaded": True,
            "active": [model.muscle_names[i] for i in range(nm) if a[i] > 1e-6],
            "activations": {model.muscle_names[i]: float(a[i]) for i in range(nm) if a[i] > 1e-6},
            "balance_residual": float(np.abs(res).max())}


def _deg(model, q):
    return {d: round(float(np.degrees(v)), 2) for d, v in zip(model.dof_names, q)}


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def pad_normal(model: Model, q, tip: str) -> np.ndarray:
    """Unit direction in which the tip's pad faces: the way the tip moves when the digit's
    distal joint flexes (the flexors' side of the distal phalanx)."""
    dof = DIGIT_DOFS[tip][-1]
    j = _index(model.dof_names, dof, "DoF")
    # the sense of flexion: the distal joint's long flexor (FDP / FPL) pulls that way
    flexor = {"thumb": "FPL", "index": "FDPI", "middle": "FDPM", "ring": "FDPR", "little": "FDPL"}[tip]
    sign = np.sign(model.moment_arms(q)[_index(model.muscle_names, flexor, "muscle"), j]) or 1.0
    eps = 1e-6
    qp, qm = np.array(q, float), np.array(q, float)
    qp[j] += eps
    qm[j] -= eps
    return _unit(sign * (tip_positions(model, qp)[tip] - tip_positions(model, qm)[tip]))


def _pinch(model, q, contacts, dofs):
    res = max_pinch(model, q, contacts, dofs)
    res["frictionless_N"] = max_pinch(model, q, contacts, dofs, mu=0.0)["force_N"]
    return res


def pinch_tests(model: Model) -> list[Test]:
    for tip in ("thumb", "index", "middle", "ring", "little"):
        if tip not in model.spec.get("fingertips", {}):
            raise StrengthError(f"the model has no {tip} fingertip")
    out = []
    # tip pinch: the thumb tip placed PINCH_GAP in front of the index pad; the index presses
    # along its pad normal, the thumb back (the gauge between them in equilibrium)
    q = posture(model, POSTURES["tip_pinch"])
    n = pad_normal(model, q, "index")
    q = place_thumb(model, q, tip_positions(model, q)["index"] + PINCH_GAP * n, facing=-n)
    tips = tip_positions(model, q)
    res = _pinch(model, q, [(n, {"index": +1, "thumb": -1})], DIGIT_DOFS["index"] + DIGIT_DOFS["thumb"])
    res["thumb_pad_alignment"] = float(-pad_normal(model, q, "thumb") @ n)
    out.append(Test("tip_pinch", "Tip pinch (index)", res["force_N"], "N", "tip_pinch", _deg(model, q), res["active"],
                    f"every index and thumb joint balanced; the tips {1e3 * np.linalg.norm(tips['thumb'] - tips['index']):.1f} "
                    f"mm apart, the index pressing along its pad normal, friction <= {FRICTION} x normal; wrist "
                    "and other digits held", res))
    # key pinch: the thumb pad presses on the radial side of the index middle phalanx
    q = posture(model, POSTURES["key_pinch"])
    pos, _ = model.link_poses(q)
    pm = _index(model.dof_names, "pm2_flexion", "DoF")
    md = _index(model.dof_names, "md2_flexion", "DoF")
    middle_phalanx = 0.5 * (pos[pm] + pos[md])
    radial = _unit(np.cross(pos[md] - pos[pm], model.spec["source"]["palm_normal_base"]))
    if radial @ (tip_positions(model, model.q_pep)["thumb"] - middle_phalanx) < 0:
        radial = -radial                                    # the side the thumb is on
    target = middle_phalanx + PINCH_GAP * radial
    q = place_thumb(model, q, target, facing=-radial)
    n = pad_normal(model, q, "thumb")
    res = _pinch(model, q, [(n, {"thumb": +1})], DIGIT_DOFS["thumb"])
    res["pad_toward_index"] = float(n @ _unit(middle_phalanx - tip_positions(model, q)["thumb"]))
    out.append(Test("key_pinch", "Lateral (key) pinch", res["force_N"], "N", "key_pinch", _deg(model, q), res["active"],
                    "every thumb joint balanced, its pad on the gauge at the radial side of the index middle "
                    f"phalanx ({1e3 * np.linalg.norm(target - tip_positions(model, q)['thumb']):.1f} mm from the "
                    f"gauge point), pressing along its pad normal, friction <= {FRICTION} x normal; the index "
                    "(resting on the gauge) and wrist held", res))
    # grip: fingers 2-5 press the bar with their pads; the dynamometer reads the component
    # along its axis (toward the palm)
    q = posture(model, POSTURES["grip"])
    axis = -_unit(model.spec["source"]["palm_normal_base"])
    per = {}
    for t in ("index", "middle", "ring", "little"):
        n = pad_normal(model, q, t)
        r = _pinch(model, q, [(n, {t: +1})], DIGIT_DOFS[t])
        r["reading_N"] = r["force_N"] * max(float(n @ axis), 0.0)
        r["pad_along_axis"] = float(n @ axis)
        per[t] = r
    res = {"force_N": float(sum(r["reading_N"] for r in per.values())), "friction": FRICTION,
           "per_finger": {t: {k: r[k] for k in ("force_N", "reading_N", "pad_along_axis", "frictionless_N",
                                                "status", "balance_residual", "holds_posture_unloaded")}
                          for t, r in per.items()},
           "active": sorted({m for r in per.values() for m in r["active"]}),
           "activations": {k: v for r in per.values() for k, v in r["activations"].items()},
           "balance_residual": float(np.nanmax([r["balance_residual"] for r in per.values()] + [0.0]))}
    out.append(Test("grip", "Grip (fingertips 2-5)", res["force_N"], "N", "grip", _deg(model, q), res["active"],
                    "fingers 2-5 each balanced at every joint, each fingertip pad pressing the bar along its "
                    f"normal (friction <= {FRICTION} x normal), the reading its component toward the palm; "
                    "thumb and wrist held; contact at the fingertips only (a real grip also loads the proximal "
                    "and middle phalanges)", res))
    return out


def wrist_tests(model: Model) -> list[Test]:
    q = posture(model)
    out = []
    for name, label, dof, sign in (("wrist_flexion", "Wrist flexion", "flexion", +1),
                                   ("wrist_extension", "Wrist extension", "flexion", -1),
                                   ("radial_deviation", "Radial deviation", "deviation", +1),
                                   ("ulnar_deviation", "Ulnar deviation", "deviation", -1)):
        for group, muscles in (("wrist muscles", WRIST_MUSCLES), ("all muscles", None)):
            value, active = wrist_moment(model, dof, sign, muscles, q)
            out.append(Test(f"{name}_{'wrist' if muscles else 'all'}", f"{label} ({group})", value, "N m", name,
                            _deg(model, q), active,
                            f"wrist neutral, digits at q_pep; {group} with a moment arm that way at a = 1, the "
                            "rest passive; sum of muscle moments", {"group": group}))
    return out


def strength_report(model: Model | str = "hand24") -> dict:
    """Every strength figure of the model with the published values it is compared with."""
    if isinstance(model, str):
        model = load_model(model)
    tests = wrist_tests(model) + pinch_tests(model)
    rows = []
    for t in tests:
        p = PUBLISHED[t.published]
        lo, hi = t.published_range()
        rows.append({"test": t.name, "label": t.label, "value": t.value, "unit": t.unit,
                     "male": p["male"], "female": p["female"], "range": [lo, hi], "within": t.within(),
                     "population": p["population"], "source": p["source"], "how": t.how,
                     "active_muscles": t.active, "posture_deg": t.posture_deg,
                     **{k: v for k, v in t.details.items() if k not in ("active",)}})
    return {"model": model.name, "deviation_sign": "positive deviation = radial (ECRL, APL have positive "
            "moment arms)", "rows": rows}


def _fmt_sex(v, unit):
    if not v:
        return "-"
    return f"{v[0]:.1f}" + (f" +- {v[1]:.1f}" if v[1] else "") + f" {unit}"


def markdown_table(report: dict) -> str:
    lines = [f"Maximum isometric strength of {report['model']} against published adult values "
             "(men / women: mean +- SD; range: the source's observed range, or women's mean - 2 SD to men's "
             "mean + 2 SD)", "",
             "| test | model | men | women | adult range | within | source |", "|---|---|---|---|---|---|---|"]
    for r in report["rows"]:
        lines.append(f"| {r['label']} | {r['value']:.2f} {r['unit']} | {_fmt_sex(r['male'], r['unit'])} | "
                     f"{_fmt_sex(r['female'], r['unit'])} | {r['range'][0]:.1f}-{r['range'][1]:.1f} | "
                     f"{'yes' if r['within'] else 'no'} | {r['source']} |")
    lines += ["", "- Wrist moments: wrist neutral, digits at q_pep; the muscles (of the six wrist muscles, or of "
              "all) with a moment arm the tested way at a = 1, the rest passive; sum of all muscle moments"]
    for r in report["rows"]:
        if r["test"] not in ("tip_pinch", "key_pinch", "grip"):
            continue
        note = f"- {r['label']}: {r['how']}"
        if r["test"] in ("tip_pinch", "key_pinch") and r["value"] == 0.0:
            held = r.get("holds_posture_unloaded")
            note += (". No static equilibrium for any pinch force: " + (
                "the muscles cannot hold these digits in this posture even unloaded" if held is False else
                "the muscles hold the posture unloaded but not against a pad-normal reaction"))
        if r["test"] == "grip":
            per = r.get("per_finger", {})
            note += ". Per finger (N, reading): " + ", ".join(
                f"{t} {v['reading_N']:.1f}" + ("" if v.get("holds_posture_unloaded", True) else " (cannot hold the posture)")
                for t, v in per.items())
        lines.append(note)
    return "\n".join(lines)


def plot(report: dict, path: Path) -> Path:
    """Bars: the model's value over the published adult range (grey) and the men's and
    women's means (markers), one panel for moments and one for forces."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = report["rows"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [8, 3]})
    for ax, unit in zip(axes, ("N m", "N")):
        sel = [r for r in rows if r["unit"] == unit]
        x = np.arange(len(sel))
        for k, r in enumerate(sel):
            lo, hi = r["range"]
            ax.add_patch(matplotlib.patches.Rectangle((k - 0.4, lo), 0.8, hi - lo, color="0.85", zorder=0))
            if r["male"]:
                ax.plot(k, r["male"][0], "s", color="tab:blue", ms=7, zorder=3, label="men (mean)" if k == 0 else None)
            if r["female"]:
                ax.plot(k, r["female"][0], "o", color="tab:red", ms=7, zorder=3, label="women (mean)" if k == 0 else None)
        ax.bar(x, [r["value"] for r in sel], width=0.45, color=["tab:green" if r["within"] else "tab:orange"
                                                                   for r in sel], zorder=2, label="model")
        ax.set_xticks(x, [r["label"].replace(" (", "\n(") for r in sel], rotation=0, fontsize=7)
        ax.set_ylabel(unit)
        ax.legend(fontsize=7)
    axes[0].set_title(f"{report['model']}: wrist moments at neutral (grey: adult range)")
    axes[1].set_title("fingertip forces")
    fig.tight_layout()
    return save_figure(fig, path)


def main(argv=None) -> int:
    from handsim.studies import specific_tension     # it imports this module
    ap = argparse.ArgumentParser(prog="python -m handsim.studies.strength", description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", default="hand24", help="model name in handsim/data or a JSON path")
    ap.add_argument("--out", help="output directory (default: build/strength/<model>)")
    ap.add_argument("--no-specific-tension", action="store_true",
                    help="leave out F_max against PCSA x specific tension (handsim.studies.specific_tension)")
    args = ap.parse_args(argv)
    try:
        model = load_model(args.model)
        report = strength_report(model)
        tension = None
        if not args.no_specific_tension and all(m in specific_tension.load_pcsa()["pcsa_cm2"]
                                                for m in model.muscle_names):
            tension = specific_tension.study(model)
    except (ValueError, OSError) as exc:
        print(f"python -m handsim.studies.strength: {exc}", file=sys.stderr)
        return 2
    from handsim.paths import BUILD_DIR
    out = Path(args.out) if args.out else BUILD_DIR / "strength" / model.name
    text = markdown_table(report)
    print(text)
    write_text(out / "strength.json", json.dumps(report, indent=1, default=float) + "\n")
    write_text(out / "strength.md", text + "\n")
    plot(report, out / "strength.png")
    written = "strength.md, strength.png"
    if tension is not None:
        text = specific_tension.markdown(tension)
        print("\n" + text)
        write_text(out / "specific_tension.json", json.dumps(tension, indent=1, default=float) + "\n")
        write_text(out / "specific_tension.md", text + "\n")
        written += ", specific_tension.json, specific_tension.md"
    elif not args.no_specific_tension:
        print(f"\n(no F_max against PCSA x specific tension: {model.name} has muscles without a PCSA in "
              "handsim/data/sources/muscle_pcsa.json)")
    print(f"\nwrote {out / 'strength.json'}, {written}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The joints' own elastic moments (capsule and ligaments) from published data, fitted per DoF.

Each curve is the core's two-exponential element (hs_muscle.c joint_curve, the DoF fields
handsim.core.codegen.CURVE_KEYS):

    tau(q) = A_lo (e^{-k_lo (q - q_lo)} - 1) - A_hi (e^{k_hi (q - q_hi)} - 1),

fitted to the data by least squares over the amplitudes (>= 0) and offset for each pair of
rates on a fixed grid, the slack angles q_lo, q_hi following from them (BLAS-free: sums by
math.fsum, so every machine derives the same file).

What each DoF's curve rests on (handsim/data/sources/passive_joint_data.json holds every data
set with its quote, address and how far it was checked):

- Thumb CMC flexion, CMC abduction, MP, IP: the authors' own joint torque tables (das-hand,
  model_SmartHand: handsim/data/sources/das_hand_thumb_torques.json), which are their model's
  joint element (their muscles add to them), so they are our joint element as they are, after
  the coordinate map of handsim.derive.das_map (angle and moment change sign where the
  coordinate does). Their origin (measured or constructed) is not stated by the authors.
- Finger MCP, PIP, DIP flexion: Kamper, Hornby, Rymer 2002 (J Biomech 35:1581-1589), the
  index finger's static passive torque in vivo, relaxed, wrist neutral: a whole-joint moment,
  so the joint element is that minus the model's own relaxed-muscle moment at each angle
  (the other joints at q_pep, gravity off). The cubic's coefficients are myo_sim's
  transcription of the paper's Table 2 (secondary: the table itself was not retrieved).
  Digits 3-5 take the index's curves (no measurement exists; McFarland et al. 2023 did the
  same).
- Wrist flexion and deviation: Delp, Grierson, Buchanan 1996 measured passive wrist moments
  "near zero in the central 150 deg of motion" (0.5 N m at 90 deg flexion, 1.2 N m at 90 deg
  extension): the model's +-45 deg flexion range lies inside that central span, so the wrist
  gets no curve and keeps the weak eq-2 spring (its total passive moment is checked against
  that corridor in the tests). Deviation has no usable static data: Delp et al.'s moment is
  near zero from radial deviation to neutral and reaches 0.9 N m "in full ulnar deviation",
  an angle they do not give; the model's range (myo-sim's deviation_r: 10 deg ulnar to 25 deg
  radial, positive radial) stops well short of full ulnar deviation (about 30-40 deg of active
  range in the textbook of the passive-joint collection), and how the moment rises between
  neutral and there is not given, so no curve can be fitted. MCP abduction has none at all
  (Becker & Mote 1990 give no numbers): the paper's 0.1 N m/rad spring stays, stated as
  assumed.
- Damping is the paper's everywhere: the published values found are secondary (index MCP,
  PIP, DIP 0.0142, 0.0105, 0.0081 N m s/rad, Kamper 2002 via myo_sim, against 0.01 here;
  wrist 0.028 against 0.1 here) and enter the sensitivity study's ranges instead.

A DoF with a curve has no eq-2 spring (the curve is the whole joint element); the paper's
springs are kept in each DoF's ``paper`` block for the paper's model (the ``hand24-paper``
variant, handsim.model.file).
"""
from __future__ import annotations

import copy
import json
import math
import os

from handsim.derive import das_map

SOURCES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "sources")
THUMB_TABLES = os.path.join(SOURCES, "das_hand_thumb_torques.json")
PUBLISHED = os.path.join(SOURCES, "passive_joint_data.json")
KAMPER_ID = "kamper2002_index_static_torque"
KAMPER_JOINTS = {"MCP": "mcp", "PIP": "pm", "DIP": "md"}
KAMPER_STEP_DEG = 5.0            # the cubic sampled every 5 deg over the span it holds for
# fit grid of the two rates (1/rad): 0.5 .. 30 in steps of 0.5
RATE_GRID = tuple(0.5 * i for i in range(1, 61))
SIGNIFICANT = 4                  # fitted amplitudes kept to 4 significant digits


SUMMARY = ("per DoF (joint_curve_source, joint_curve_fit): thumb CMC, MP, IP from the authors' das-hand joint "
           "torque tables; finger MCP, PIP, DIP flexion from Kamper et al. 2002's index static passive torque "
           "minus this model's relaxed-muscle moment (digits 3-5 take the index's; coefficients secondary, via "
           "myo_sim); the wrist keeps the eq-2 spring (Delp et al. 1996: near zero over its whole range here); MCP "
           "abduction and wrist deviation keep the paper's springs (no usable data). The paper's eq-2 values are "
           "in each DoF's 'paper' block (model hand24-paper)")


class JointDataError(ValueError):
    """A published data set is missing, malformed or outside what a human joint has."""


def _load(path: str) -> dict:
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, json.JSONDecodeError) as exc:
        raise JointDataError(f"joint data file {path}: {exc}") from None


def _round_sig(x: float, digits: int = SIGNIFICANT) -> float:
    if x == 0.0:
        return 0.0
    return float(f"{x:.{digits - 1}e}")


def _check_points(name: str, q: list[float], tau: list[float]) -> None:
    """Refuse data no human joint has: non-finite values, moments beyond 20 N m (far above any
    passive finger or wrist moment), angles beyond +-180 deg, fewer than 4 points."""
    if len(q) != len(tau) or len(q) < 4:
        raise JointDataError(f"{name}: needs at least 4 (angle, moment) pairs, got {len(q)} and {len(tau)}")
    for a, t in zip(q, tau):
        if not (math.isfinite(a) and math.isfinite(t)):
            raise JointDataError(f"{name}: a non-finite value ({a!r} rad, {t!r} N m)")
        if abs(a) > math.pi:
            raise JointDataError(f"{name}: angle {a!r} rad is beyond +-180 deg")
        if abs(t) > 20.0:
            raise JointDataError(f"{name}: moment {t!r} N m is beyond any passive joint moment of a hand")
    if any(b <= a for a, b in zip(q, q[1:])):
        raise JointDataError(f"{name}: angles are not strictly increasing")


def thumb_points() -> dict[str, dict]:
    """{our DoF: {q, tau, source}} from the authors' tables, mapped into our coordinates."""
    data = _load(THUMB_TABLES)
    out = {}
    for dof in data.get("dofs", []):
        name = dof.get("name")
        if name not in das_map.DOF_MAP:
            raise JointDataError(f"{THUMB_TABLES}: unknown DoF {name!r}")
        ours, sign = das_map.DOF_MAP[name]
        q = [sign * float(a) for a in dof["angle_rad"]]
        tau = [sign * float(t) for t in dof["torque_Nm"]]
        pairs = sorted(zip(q, tau))
        q, tau = [p[0] for p in pairs], [p[1] for p in pairs]
        _check_points(f"{THUMB_TABLES} {name}", q, tau)
        out[ours] = {"q": q, "tau": tau, "whole_joint": False,
                     "source": f"das-hand joint torque table {name} ({len(q)} points; {data['source']})"}
    return out


def kamper_points() -> dict[str, dict]:
    """{'mcp'|'pm'|'md': {q, tau, source}}: Kamper 2002's cubic static torque, sampled."""
    sets = {s["id"]: s for s in _load(PUBLISHED).get("datasets", [])}
    if KAMPER_ID not in sets:
        raise JointDataError(f"{PUBLISHED}: no data set {KAMPER_ID}")
    s = sets[KAMPER_ID]
    fit = s["fitted_curve"]
    lo_deg, hi_deg = (float(v) for v in fit["valid_range_deg"])
    out = {}
    for joint, prefix in KAMPER_JOINTS.items():
        c = fit["coefficients"][joint]
        c3, c2, c1, c0 = (float(c[k]) for k in ("c3", "c2", "c1", "c0"))
        # our finger ranges start at 0 (full extension): sample the part of the span inside them
        n = int(round((hi_deg - max(lo_deg, 0.0)) / KAMPER_STEP_DEG))
        q = [math.radians(max(lo_deg, 0.0) + KAMPER_STEP_DEG * i) for i in range(n + 1)]
        tau = [((c3 * a + c2) * a + c1) * a + c0 for a in q]
        _check_points(f"{KAMPER_ID} {joint}", q, tau)
        out[prefix] = {"q": q, "tau": tau, "whole_joint": True,
                       "source": (f"Kamper, Hornby, Rymer 2002, J Biomech 35(12):1581-1589, index {joint} static "
                                  f"passive torque tau_s = c3 q^3 + c2 q^2 + c1 q + c0 (c = {c3}, {c2}, {c1}, {c0} "
                                  f"N m, q rad), sampled every {KAMPER_STEP_DEG:g} deg over "
                                  f"{max(lo_deg, 0.0):g}..{hi_deg:g} deg; coefficients as transcribed by myo_sim "
                                  "(secondary: the paper's Table 2 was not retrieved)")}
    return out


def _dot(u, v) -> float:
    return math.fsum(a * b for a, b in zip(u, v))


def _solve(cols, y):
    """Least squares coefficients for y ~ sum_i c_i cols[i] (normal equations, Cramer's rule,
    exact sums); None if singular."""
    n = len(cols)
    G = [[_dot(cols[i], cols[j]) for j in range(n)] for i in range(n)]
    r = [_dot(c, y) for c in cols]

    def det(M):
        if len(M) == 1:
            return M[0][0]
        if len(M) == 2:
            return M[0][0] * M[1][1] - M[0][1] * M[1][0]
        return math.fsum(((-1) ** j) * M[0][j] * det([row[:j] + row[j + 1:] for row in M[1:]]) for j in range(3))

    d = det(G)
    scale = math.prod(G[i][i] for i in range(n))
    if not scale > 0 or abs(d) <= 1e-12 * scale:
        return None
    out = []
    for i in range(n):
        Mi = [row[:i] + [r[k]] + row[i + 1:] for k, row in enumerate(G)]
        out.append(det(Mi) / d)
    return out


def _candidates(E_lo, E_hi, y):
    """(sse, a_lo, a_hi, c) of the three shapes of tau = a_lo E_lo - a_hi E_hi + c whose
    amplitudes are >= 0 and that the core's form can carry (one term alone: c = -A of that term)."""
    n = len(y)
    ones = [1.0] * n
    out = []
    both = _solve([E_lo, [-v for v in E_hi], ones], y)
    if both and both[0] > 0 and both[1] > 0:
        out.append((both[0], both[1], both[2]))
    lo = _solve([E_lo, [-1.0] * n], y)          # a_lo E_lo - A_lo
    if lo and lo[0] > 0 and lo[1] > 0:
        out.append((lo[0], 0.0, -lo[1]))
    hi = _solve([[-v for v in E_hi], ones], y)   # -a_hi E_hi + A_hi
    if hi and hi[0] > 0 and hi[1] > 0:
        out.append((0.0, hi[0], hi[1]))
    out.append((0.0, 0.0, 0.0))                 # no curve: where the data cannot be restoring
    return [(math.fsum((a * u - b * v + c - t) ** 2 for u, v, t in zip(E_lo, E_hi, y)), a, b, c)
            for a, b, c in out]


def _core_form(k_lo, q_lo, a_lo, k_hi, q_hi, a_hi, c) -> dict:
    """a_lo e^{-k_lo (q - q_lo)} - a_hi e^{k_hi (q - q_hi)} + c in the core's form
    A_lo (e^{-k_lo (q - th_lo)} - 1) - A_hi (e^{k_hi (q - th_hi)} - 1), A >= 0."""
    if a_lo == 0 and a_hi == 0:
        return {k: 0.0 for k in ("curve_lo_moment", "curve_lo_rate", "curve_lo_angle", "curve_hi_moment",
                                 "curve_hi_rate", "curve_hi_angle")}
    if a_lo > 0 and a_hi > 0:
        A_lo = max(a_lo, a_hi - c)
        A_hi = A_lo + c
    elif a_lo > 0:
        A_lo, A_hi = -c, 0.0
    else:
        A_lo, A_hi = 0.0, c
    th_lo = q_lo + math.log(a_lo / A_lo) / k_lo if A_lo > 0 else 0.0
    th_hi = q_hi + math.log(A_hi / a_hi) / k_hi if A_hi > 0 else 0.0
    return {"curve_lo_moment": _round_sig(A_lo), "curve_lo_rate": k_lo if A_lo > 0 else 0.0,
            "curve_lo_angle": _round_sig(th_lo, 6), "curve_hi_moment": _round_sig(A_hi),
            "curve_hi_rate": k_hi if A_hi > 0 else 0.0, "curve_hi_angle": _round_sig(th_hi, 6)}


def fit_curve(q: list[float], y: list[float]) -> dict:
    """The two-exponential curve nearest the points (q, y): for every pair of rates on
    RATE_GRID the amplitudes (>= 0) and offset by least squares, the best kept (the first in
    grid order on a tie), amplitudes rounded to SIGNIFICANT digits; with its RMS residual
    after rounding."""
    q_lo, q_hi = q[0], q[-1]
    cols_lo = {k: [math.exp(-k * (a - q_lo)) for a in q] for k in RATE_GRID}
    cols_hi = {k: [math.exp(k * (a - q_hi)) for a in q] for k in RATE_GRID}
    best = (math.inf, None)
    for k_lo in RATE_GRID:
        for k_hi in RATE_GRID:
            for sse, a, b, c in _candidates(cols_lo[k_lo], cols_hi[k_hi], y):
                if sse < best[0] * (1.0 - 1e-9):        # a clear improvement only: ties keep the first
                    best = (sse, (k_lo, a, k_hi, b, c))
    k_lo, a, k_hi, b, c = best[1]
    curve = _core_form(k_lo, q_lo, a, k_hi, q_hi, b, c)
    fitted = [evaluate(curve, x) for x in q]
    rms = math.sqrt(math.fsum((f - t) ** 2 for f, t in zip(fitted, y)) / len(y))
    return {"curve": curve, "rms_Nm": rms, "max_abs_Nm": max(abs(f - t) for f, t in zip(fitted, y))}


def evaluate(curve: dict, q: float) -> float:
    """The curve's moment at q (N m), as the core computes it inside its exponent bound."""
    t = 0.0
    if curve["curve_lo_moment"]:
        t += curve["curve_lo_moment"] * (math.exp(-curve["curve_lo_rate"] * (q - curve["curve_lo_angle"])) - 1.0)
    if curve["curve_hi_moment"]:
        t -= curve["curve_hi_moment"] * (math.exp(curve["curve_hi_rate"] * (q - curve["curve_hi_angle"])) - 1.0)
    return t


def relaxed_muscle_moments(spec: dict, dof: str, q_values: list[float]) -> list[float]:
    """The model's own relaxed-muscle moment (N m) about `dof` at each angle: activations 0,
    every muscle balanced, gravity off, the joint elements removed, the other joints at q_pep."""
    import numpy as np

    from handsim.model import Model
    bare = copy.deepcopy(spec)
    for d in bare["dofs"]:
        d["stiffness"] = 0.0
        d["limit_stiffness"] = 0.0
    bare.pop("passive_elements", None)
    model = Model(bare)
    model.set_gravity(False)
    j = model.dof_names.index(dof)
    out = []
    for a in q_values:
        q = model.q_pep.copy()
        q[j] = a
        x = model.rest_state(q, np.zeros(model.nmus))
        f = model.residual(x, np.zeros(model.nx), np.zeros(model.nmus))
        out.append(float(-f[model.nq + j]))       # f = M qdd + B - tau: at rest tau = -f
    return out


def joint_curves(spec: dict) -> dict[str, dict]:
    """{DoF: {curve fields, 'source', 'fit'}} for every DoF with published static data."""
    points: dict[str, dict] = {}
    for dof, p in thumb_points().items():
        points[dof] = p
    kamper = kamper_points()
    for d in spec["dofs"]:
        name = d["name"]
        for prefix, p in kamper.items():
            if name.startswith(prefix) and name.endswith("_flexion") and name[len(prefix):-len("_flexion")].isdigit():
                digit = name[len(prefix):-len("_flexion")]
                note = "" if digit == "2" else f" (digit {digit}: the index's curve, no measurement of its own)"
                points[name] = {**p, "source": p["source"] + note}
    names = [d["name"] for d in spec["dofs"]]
    out = {}
    for dof in names:
        if dof not in points:
            continue
        p = points[dof]
        lo, hi = next(d["range"] for d in spec["dofs"] if d["name"] == dof)
        keep = [(a, t) for a, t in zip(p["q"], p["tau"]) if lo - 1e-9 <= a <= hi + 1e-9]
        q, tau = [k[0] for k in keep], [k[1] for k in keep]
        _check_points(f"{dof} data inside its range", q, tau)
        muscles = relaxed_muscle_moments(spec, dof, q) if p["whole_joint"] else [0.0] * len(q)
        target = [t - m for t, m in zip(tau, muscles)]
        fit = fit_curve(q, target)
        out[dof] = {**fit["curve"], "source": p["source"], "fit": {
            "form": "A_lo (exp(-k_lo (q - q_lo)) - 1) - A_hi (exp(k_hi (q - q_hi)) - 1), N m, q rad; "
                    "amplitudes >= 0 by least squares, rates on a 0.5 1/rad grid",
            "target": ("measured whole-joint moment minus the model's relaxed-muscle moment" if p["whole_joint"]
                       else "the authors' joint element as it is"),
            "angles_rad": [_round_sig(a, 6) for a in q],
            "measured_Nm": [_round_sig(t, 6) for t in tau],
            "relaxed_muscles_Nm": [_round_sig(m, 6) for m in muscles],
            "rms_residual_Nm": _round_sig(fit["rms_Nm"], 3),
            "max_residual_Nm": _round_sig(fit["max_abs_Nm"], 3)}}
    return out


def apply(spec: dict) -> dict:
    """The spec with every fitted curve in its DoF (and no eq-2 spring there); each DoF keeps
    the paper's eq-2 values in a ``paper`` block."""
    curves = joint_curves(spec)
    new = copy.deepcopy(spec)
    for d in new["dofs"]:
        d["paper"] = {"stiffness": d["stiffness"], "damping": d["damping"]}
        c = curves.get(d["name"])
        if c is not None and not (c["curve_lo_moment"] or c["curve_hi_moment"]):
            d["joint_curve_source"] = (f"no curve: the model's relaxed muscles alone exceed the measured moment "
                                       f"({c['source']}; fit residual {c['fit']['rms_residual_Nm']} N m RMS with "
                                       "no curve), so no restoring joint element can make up the difference; "
                                       "the paper's spring is kept")
            d["joint_curve_fit"] = c["fit"]
            continue
        if c is None:
            d["joint_curve_source"] = ("no curve: " + (
                "the wrist's measured passive moment is near zero over the model's whole range (Delp et al. 1996)"
                if d["name"] == "flexion" else
                "no usable static data for wrist deviation (Delp et al. 1996 give the ulnar value without its angle)"
                if d["name"] == "deviation" else
                "no published static data for MCP abduction: the paper's spring, assumed"))
            continue
        d.update({k: c[k] for k in c if k.startswith("curve_")})
        d["stiffness"] = 0.0
        d["joint_curve_source"] = c["source"]
        d["joint_curve_fit"] = c["fit"]
    return new

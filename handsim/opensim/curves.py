"""OpenSim's Millard2012EquilibriumMuscle curves fitted to the Chadwick et al. (2014) muscle.

Millard et al. (2013, J Biomech Eng 135(2):021005) build each of the muscle's four curves
from a few shape parameters as C2-continuous quintic Bezier segments, so none of them can be
Chadwick's law exactly (DESIGN, eq 4). Each fit states what it matches, over which range,
and its worst residual there (``Fit.residual``); ``tests/test_opensim_curves.py`` checks the
curves OpenSim builds from them against Chadwick's laws.

- active force-length: exp(-((l - 1)/W)^2) over l = 0.5..1.5 L_CEopt.
- force-velocity: Hill's hyperbola (A) concentric, Chadwick's eccentric branch (g_max)
  over -v_max..v_max; the isometric slope, both end slopes and the eccentric force at v_max
  are Chadwick's exactly, the rest fitted.
- tendon: k_SEE e^2 (F_max at strain u_max) as the strain at each force, 0.002..1 F_max.
- passive fibre: k_rel/W^2 (L_CE - PEE_slack)^2 relative to the force, from PEE_slack (where
  both start) to the stretch where it reaches FIBRE_FIT_TOP F_max: the range of a relaxed
  hand's muscles (their forces at rest and across the joints' ranges).

A relaxed muscle's force follows from its path length alone (fibre and tendon in series),
and at a relaxed hand's small forces the tendon's share is amplified (a strain error of
0.001 shifts the fibre by L_slack/L_CEopt times that), so the relaxed forces differ from
handsim's by more than either fit: tests/test_opensim.py measures them at random postures.

Every fit is a Levenberg-Marquardt run to tight tolerances from fixed starts, the best kept:
the same inputs give the same curves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq, least_squares

from handsim.opensim.support import require_opensim

ACTIVE_FIT = np.linspace(0.5, 1.5, 81)               # fibre length in L_CEopt
VELOCITY_FIT = np.linspace(-1.0, 1.0, 81)            # fibre velocity in v_max
TENDON_FIT = np.geomspace(0.002, 1.0, 40)            # tendon force in F_max
FIBRE_FIT_TOP = 0.2                                   # passive fibre force in F_max
FIBRE_FIT_POINTS = 61
# the passive fit weighs a force error against force + this floor (F_max): relative above it
FIBRE_FLOOR = 0.001
TOLERANCES = dict(xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=4000)


@dataclass(frozen=True)
class Fit:
    params: tuple          # the curve constructor's arguments, in its order
    residual: float        # worst residual over the fitted range, in `measure`
    measure: str


def _sigmoid(z: float) -> float:
    return 1.0 / (1.0 + math.exp(-z))


def _best(residual, starts) -> np.ndarray:
    best = None
    for p0 in starts:
        r = least_squares(residual, np.asarray(p0, float), method="lm", **TOLERANCES)
        if best is None or r.cost < best.cost:
            best = r
    return best.x


def _values(curve, xs) -> np.ndarray:
    return np.array([curve.calcValue(float(x)) for x in xs])


def _guarded(build, residual_of, n: int):
    """A residual function that maps parameters OpenSim refuses to a large constant."""
    def residual(p):
        try:
            curve = build(p)
        except RuntimeError:
            return np.full(n, 10.0)
        return residual_of(curve)
    return residual


# --- active force-length ---------------------------------------------------------------------
def _active_args(p) -> tuple:
    """ActiveForceLengthCurve(min, transition, max, shallow ascending slope, minimum value)
    within Millard's constraints: 0 < min < transition < 1 < max, 0 <= slope < 1; minimum 0
    (the damped equilibrium model that allows zero activation requires it)."""
    lo = _sigmoid(p[0])
    tr = lo + (1.0 - lo) * _sigmoid(p[1])
    return (lo, tr, 1.0 + math.exp(p[2]), 0.99 * _sigmoid(p[3]), 0.0)


@lru_cache(maxsize=None)
def active_force_length(W: float) -> Fit:
    osim = require_opensim()
    target = np.exp(-((ACTIVE_FIT - 1.0) / W) ** 2)
    res = _guarded(lambda p: osim.ActiveForceLengthCurve(*_active_args(p)),
                   lambda c: _values(c, ACTIVE_FIT) - target, ACTIVE_FIT.size)
    p = _best(res, [(-0.2, 0.0, -0.2, 0.0), (0.0, -1.0, 0.0, -2.0), (-1.0, 1.0, 0.5, 1.0)])
    return Fit(_active_args(p), float(np.abs(res(p)).max()), "F_max")


# --- force-velocity --------------------------------------------------------------------------
def chadwick_velocity(v, A: float, g_max: float) -> np.ndarray:
    """Chadwick's F2 with the fibre velocity v in v_max (DESIGN eq 4)."""
    v = np.asarray(v, float)
    c3 = A * (g_max - 1.0) / (A + 1.0)
    out = np.empty_like(v)
    conc = v < 0
    out[conc] = (1.0 + v[conc]) / (1.0 - v[conc] / A)
    out[~conc] = (g_max * v[~conc] + c3) / (v[~conc] + c3)
    return out


@lru_cache(maxsize=None)
def force_velocity(A: float, g_max: float) -> Fit:
    """ForceVelocityCurve(concentric slope at v_max, near v_max, isometric slope, eccentric
    slope at v_max, near v_max, eccentric force at v_max, concentric and eccentric curviness)."""
    osim = require_opensim()
    c3 = A * (g_max - 1.0) / (A + 1.0)
    iso = 1.0 + 1.0 / A                                  # both branches' slope at v = 0
    conc_end = 1.0 / (1.0 + 1.0 / A)                     # slope of (1 + v)/(1 - v/A) at v = -1
    ecc_force = (g_max + c3) / (1.0 + c3)
    ecc_end = (g_max - 1.0) * c3 / (1.0 + c3) ** 2
    target = chadwick_velocity(VELOCITY_FIT, A, g_max)

    def args(p):
        conc_near = conc_end + (1.0 - conc_end) * _sigmoid(p[0])
        ecc_near = ecc_end + (ecc_force - 1.0 - ecc_end) * _sigmoid(p[1])
        return (conc_end, conc_near, iso, ecc_end, ecc_near, ecc_force, _sigmoid(p[2]), _sigmoid(p[3]))

    res = _guarded(lambda p: osim.ForceVelocityCurve(*args(p)),
                   lambda c: _values(c, VELOCITY_FIT) - target, VELOCITY_FIT.size)
    p = _best(res, [(0.0, 0.0, 0.0, 0.0), (-1.0, -1.0, 1.0, 1.0), (1.0, 1.0, -1.0, -1.0)])
    return Fit(args(p), float(np.abs(res(p)).max()), "F_max")


# --- tendon ----------------------------------------------------------------------------------
def tendon_strain(curve, force: float, top: float = 1.0) -> float:
    """The strain at which the (increasing) tendon curve carries `force` (F_max), exactly."""
    return brentq(lambda e: curve.calcValue(1.0 + e) - force, 0.0, top, xtol=1e-15, rtol=4 * np.finfo(float).eps)


def _newton_strain(curve, force: float, e: float, steps: int = 4) -> float:
    """A few Newton steps on T(e) = force from Chadwick's strain (fast, for the fit)."""
    for _ in range(steps):
        v, d = curve.calcValue(1.0 + e), curve.calcDerivative(1.0 + e, 1)
        if d <= 0.0:
            break
        e = max(e - (v - force) / d, 1e-9)
    return e


@lru_cache(maxsize=None)
def tendon(u_max: float) -> Fit:
    """TendonForceLengthCurve(strain at F_max, stiffness there, force at the toe's end,
    curviness), fitted as the strain at each force of TENDON_FIT against Chadwick's
    u_max sqrt(F) (in u_max); the residual is the worst, each strain found exactly."""
    osim = require_opensim()
    strain = u_max * np.sqrt(TENDON_FIT)

    def args(p):
        e1 = u_max * math.exp(p[0])
        return (e1, (1.0 / e1) * (1.0 + math.exp(p[1])), 0.01 + 0.98 * _sigmoid(p[2]), _sigmoid(p[3]))

    def build(p):
        return osim.TendonForceLengthCurve(*args(p))

    res = _guarded(build, lambda c: np.array([_newton_strain(c, float(f), float(e)) for f, e in zip(TENDON_FIT, strain)])
                   / u_max - np.sqrt(TENDON_FIT), TENDON_FIT.size)
    p = _best(res, [(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, -1.0, 1.0), (0.0, 0.5, 1.0, 2.0)])
    c = build(p)
    exact = np.array([tendon_strain(c, float(f), 10.0 * u_max) for f in TENDON_FIT]) - strain
    return Fit(args(p), float(np.abs(exact).max() / u_max), "tendon strain, in u_max")


# --- passive fibre ---------------------------------------------------------------------------
@lru_cache(maxsize=None)
def passive_fibre_shape(W: float, k_rel: float) -> Fit:
    """FiberForceLengthCurve's shape for Chadwick's parallel element, as (stretch from
    PEE_slack to F_max, stiffness at low force, at F_max, curviness): the same for every
    PEE_slack, since OpenSim's curve moves with its strain at zero force."""
    osim = require_opensim()
    k_pee = k_rel / W ** 2
    x = np.linspace(0.0, math.sqrt(FIBRE_FIT_TOP / k_pee), FIBRE_FIT_POINTS)
    target = k_pee * x ** 2

    def args(p):
        span = math.exp(p[0]) / math.sqrt(k_pee)
        return (span, (1.0 / span) * 0.999 * _sigmoid(p[1]), (1.0 / span) * (1.0 + math.exp(p[2])), _sigmoid(p[3]))

    def build(p):
        span, k0, k1, c = args(p)
        return osim.FiberForceLengthCurve(0.0, span, k0, k1, c)

    res = _guarded(build, lambda c: (_values(c, 1.0 + x) - target) / (target + FIBRE_FLOOR), x.size)
    p = _best(res, [(0.0, 0.0, 0.0, 0.0), (0.3, -0.5, 0.5, 0.0), (-0.2, 0.5, -0.5, 1.0)])
    return Fit(args(p), float(np.abs(res(p)).max()), f"relative force (against force + {FIBRE_FLOOR} F_max)")


def passive_fibre(W: float, k_rel: float, pee_slack: float) -> tuple:
    """FiberForceLengthCurve's arguments for a muscle with this PEE_slack."""
    span, k0, k1, c = passive_fibre_shape(W, k_rel).params
    return (pee_slack - 1.0, pee_slack - 1.0 + span, k0, k1, c)

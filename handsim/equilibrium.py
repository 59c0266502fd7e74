"""Active equilibria (paper eq 8): a state x with f(x, 0, u) = 0 at a posture, for the
least or the most effort (sum of squared excitations), 0 <= u <= 1.

At rest every activation equals its excitation (a = u) and every contraction state is
fixed by its force balance, s = s(q, a) (solved in the core); what remains are the nq
multibody equations tau(q, u) = 0: gravity and the passive joint moments balanced by the
muscles. With extrinsic muscles only, a posture cannot always be held exactly, so the
search is lexicographic: first the smallest posture error that an equilibrium allows,
then the effort objective among equilibria that keep that error. A final Newton
iteration on q with u fixed makes the residual exact to round-off."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from .model import Model

EFFORTS = ("min", "max")


@dataclass
class Equilibrium:
    posture: str
    effort: str
    x: np.ndarray
    u: np.ndarray
    residual: float              # max |f(x, 0, u)|
    posture_error_deg: dict      # per DoF, reached minus target
    effort_value: float          # sum of squared excitations
    status: str                  # the optimiser's message, both phases
    success: bool

    def as_dict(self) -> dict:
        return {"posture": self.posture, "effort": self.effort, "x": self.x.tolist(), "u": self.u.tolist(),
                "residual": self.residual, "posture_error_deg": self.posture_error_deg,
                "effort_value": self.effort_value, "status": self.status, "success": self.success}


def posture_target(model: Model, posture) -> np.ndarray:
    """Joint angles of a named posture of the model (its JSON `postures`), or an array."""
    if isinstance(posture, str):
        postures = model.spec.get("postures", {})
        if posture not in postures:
            raise ValueError(f"unknown posture {posture!r}; the model has {', '.join(sorted(postures)) or 'none'}")
        target = model.q_pep.copy()
        for name, value in postures[posture].items():
            if name not in model.dof_names:
                raise ValueError(f"posture {posture!r} names an unknown DoF {name!r}")
            target[model.dof_names.index(name)] = value
        return target
    q = np.asarray(posture, dtype=float)
    if q.shape != (model.nq,):
        raise ValueError(f"a posture must have {model.nq} joint angles, got shape {q.shape}")
    return q


class _Balance:
    """tau(q, u) and its total derivatives with the contraction states eliminated."""

    def __init__(self, model: Model):
        self.m = model
        self._key = None

    def state(self, q, u):
        m = self.m
        x = np.zeros(m.nx)
        x[: m.nq] = q
        x[2 * m.nq: 2 * m.nq + m.nmus] = m.balance_muscles(q, u)
        x[2 * m.nq + m.nmus:] = u
        return x

    def evaluate(self, z):
        key = z.tobytes()
        if key == self._key:
            return self._val
        m = self.m
        nq, nm = m.nq, m.nmus
        q, u = z[:nq], np.clip(z[nq:], 0.0, 1.0)
        x = self.state(q, u)
        fx, _, _ = m.jacobians(x, np.zeros(m.nx), u)
        f = m.residual(x, np.zeros(m.nx), u)
        rows_mb = slice(nq, 2 * nq)
        rows_con = slice(2 * nq + nm, 2 * nq + 2 * nm)
        cols_q, cols_s, cols_a = slice(0, nq), slice(2 * nq, 2 * nq + nm), slice(2 * nq + nm, 2 * nq + 2 * nm)
        g_s = np.diag(fx[rows_con, cols_s])
        ds_dq = -fx[rows_con, cols_q] / g_s[:, None]
        ds_da = -np.diag(fx[rows_con, cols_a]) / g_s
        df_ds = fx[rows_mb, cols_s]
        dtau_dq = fx[rows_mb, cols_q] + df_ds @ ds_dq
        dtau_du = df_ds * ds_da[None, :] + fx[rows_mb, cols_a]
        self._key, self._val = key, (f[rows_mb], dtau_dq, dtau_du, x, f)
        return self._val


def _newton_polish(bal: _Balance, q, u, iterations=20):
    """Newton on q with u fixed until tau(q, u) = 0 to round-off."""
    nq = bal.m.nq
    for _ in range(iterations):
        tau, dq, _, _, _ = bal.evaluate(np.concatenate([q, u]))
        if np.abs(tau).max() < 1e-13:
            break
        try:
            step = np.linalg.solve(dq, -tau)
        except np.linalg.LinAlgError:
            break
        if np.abs(step).max() > 0.05:   # polishing only: a big step means no equilibrium nearby
            break
        q = q + step
    return q


def equilibrium(model: Model, posture, effort: str = "min", weights=None, name: str | None = None,
                maxiter: int = 300) -> Equilibrium:
    """The active equilibrium at `posture` (a name from the model's postures, or angles)
    for the least (effort='min') or the most ('max') sum of squared excitations."""
    if effort not in EFFORTS:
        raise ValueError(f"effort must be 'min' or 'max', got {effort!r}")
    target = posture_target(model, posture)
    label = name or (posture if isinstance(posture, str) else "custom")
    nq, nm = model.nq, model.nmus
    w = np.ones(nq) if weights is None else np.asarray(weights, float)
    bal = _Balance(model)
    # rows in N m differ by orders of magnitude between wrist and fingertips: scale them
    _, _, du0, _, _ = bal.evaluate(np.concatenate([target, np.full(nm, 0.2)]))
    row_scale = 1.0 / np.maximum(np.abs(du0).max(axis=1), 1e-6)

    def cons(z):
        return bal.evaluate(z)[0] * row_scale

    def cons_jac(z):
        _, dq, du, _, _ = bal.evaluate(z)
        return np.hstack([dq, du]) * row_scale[:, None]

    def err(z):
        d = z[:nq] - target
        return float(np.sum(w * d * d))

    def err_grad(z):
        g = np.zeros(nq + nm)
        g[:nq] = 2 * w * (z[:nq] - target)
        return g

    bounds = [tuple(r) for r in model.q_range] + [(0.0, 1.0)] * nm
    z0 = np.concatenate([np.clip(target, model.q_range[:, 0], model.q_range[:, 1]), np.full(nm, 0.2)])
    eq = {"type": "eq", "fun": cons, "jac": cons_jac}
    # phase 1: the closest posture that is an equilibrium (with a little effort penalty
    # so the excitations are defined)
    reg = 1e-8

    def phase1(z):
        return err(z) * 1e4 + reg * float(np.sum(z[nq:] ** 2))

    def phase1_grad(z):
        g = err_grad(z) * 1e4
        g[nq:] += 2 * reg * z[nq:]
        return g

    r1 = minimize(phase1, z0, jac=phase1_grad, bounds=bounds, constraints=[eq], method="SLSQP",
                  options={"maxiter": maxiter, "ftol": 1e-14})
    e_star = err(r1.x)
    # phase 2: the effort objective, keeping the posture error at (nearly) its minimum
    sign = 1.0 if effort == "min" else -1.0
    slack = max(1e-10, 1e-3 * e_star)
    keep = {"type": "ineq", "fun": lambda z: (e_star + slack - err(z)) * 1e4, "jac": lambda z: -err_grad(z) * 1e4}
    z_start = r1.x.copy()
    if effort == "max":
        z_start[nq:] = np.clip(z_start[nq:] + 0.3, 0, 1)
    r2 = minimize(lambda z: sign * float(np.sum(z[nq:] ** 2)),
                  z_start, jac=lambda z: np.concatenate([np.zeros(nq), 2 * sign * z[nq:]]),
                  bounds=bounds, constraints=[eq, keep], method="SLSQP",
                  options={"maxiter": maxiter, "ftol": 1e-12})
    best = r2.x if (r2.success or np.abs(cons(r2.x)).max() < np.abs(cons(r1.x)).max()) else r1.x
    u = np.clip(best[nq:], 0.0, 1.0)
    q = _newton_polish(bal, best[:nq].copy(), u)
    x = bal.state(q, u)
    f = model.residual(x, np.zeros(model.nx), u)
    perr = {n: float(np.degrees(q[i] - target[i])) for i, n in enumerate(model.dof_names)}
    return Equilibrium(posture=label, effort=effort, x=x, u=u, residual=float(np.abs(f).max()),
                       posture_error_deg=perr, effort_value=float(np.sum(u ** 2)),
                       status=f"posture: {r1.message}; effort: {r2.message}",
                       success=bool(np.abs(f).max() <= 1e-8))

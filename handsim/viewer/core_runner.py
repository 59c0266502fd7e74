"""The handsim core stepped directly (the ctypes Model) behind FmuDriver's interface, for
what the FMU cannot do yet: stretch reflexes (hs_reflex.c) on the extended state.

:class:`CoreDriver` keeps the FMU's semantics, so the simulation thread can hand a running
simulation over from the FMU without a jump: a communication step of H is
n = ceil(H / solver.h) internal steps of H / n with the excitations held, the change since
the last communication point entering the first internal step (u0 = previous, u1 = new);
a failed step leaves the state at the last good communication point (FmuStepError); a
reset starts at rest at the static equilibrium found from q0 with activations a0; a step
that would diverge is split as the FMU's solver.subdivide (on by default) splits it
(limits.FMU_HALVINGS halvings).

With the reflex on, the state is the extended one (Model.nxr: the plain state first, then
the reflex's lag states and references), begun from the plain state by Model.reflex_state
(nothing in transit, references at the current fibre lengths and forces: bumpless). Off
again, the plain model steps on its first nx entries. Reflex parameters set between steps
take effect at the next step. One thread (the simulation's) owns a driver.
"""
from __future__ import annotations

import math

import numpy as np

from handsim import limits
from handsim.model import CoreError

from .fmu_runner import FmuStepError

# Switched on with every gain 0, the reflex starts with these (a stretch reflex that is
# clearly there but stable at the default delay): said in the panel.
REFLEX_PRESET = {"gain_length": 1.0, "gain_velocity": 0.1}
REFLEX_GAINS = ("gain_length", "gain_velocity", "gain_force")


def internal_steps(H: float, h: float) -> int:
    """The FMU's rule: ceil(H / h), a ratio within 1e-9 of an integer counting as that integer."""
    r = H / h
    n = round(r)
    return max(1, int(n if abs(r - n) <= 1e-9 * max(1.0, r) else math.ceil(r)))


def with_preset(params: dict) -> dict:
    """The parameters to switch on with: REFLEX_PRESET's gains when every gain is 0."""
    out = dict(limits.REFLEX_DEFAULTS, **params)
    if all(out[g] == 0.0 for g in REFLEX_GAINS):
        out.update(REFLEX_PRESET)
    return out


class CoreDriver:
    """Steps `model` (a handsim.Model of its own: the driver sets its reflex and tip forces)
    as the FMU would, from state x (default: a reset to the start posture)."""

    def __init__(self, model, tips, q_start, solver_h: float, x=None, xdot=None, t: float = 0.0, u_prev=None):
        self.model = model
        self.path = None
        self.dof_names, self.muscle_names = model.dof_names, model.muscle_names
        self.tips = list(tips)
        self.q_start = np.asarray(q_start, float).copy()
        self.solver_h = float(solver_h)
        self.messages: list[str] = []
        self.time = float(t)
        self.u = np.zeros(model.nmus) if u_prev is None else np.clip(np.asarray(u_prev, float), 0.0, 1.0)
        self.u_prev = self.u.copy()
        self.reflex_on = False
        self.X = None                          # the extended state while the reflex is on
        self.Xdot = None
        self.added = 0.0                       # largest change of an excitation by the reflex, last step
        model.set_reflex(**{g: 0.0 for g in REFLEX_GAINS})
        model.set_max_halvings(limits.FMU_HALVINGS)     # the FMU's solver.subdivide default
        if x is None:
            self.reset()
        else:
            self.x = np.asarray(x, float).copy()
            self.xdot = np.zeros(model.nx) if xdot is None else np.asarray(xdot, float).copy()

    @classmethod
    def take_over(cls, fmu, model, u):
        """A driver that goes on from where `fmu` (an FmuDriver) is: the state from its
        outputs (Model.state_from_outputs), xdot the model's own at that state."""
        q, qd, a, f = fmu.outputs()
        x = model.state_from_outputs(q, qd, a, f)
        try:
            xdot = model.state_derivative(x, u)
        except CoreError:
            xdot = np.zeros(model.nx)
        return cls(model, fmu.tips, fmu.q_start, fmu.solver_h, x=x, xdot=xdot, t=fmu.time, u_prev=u)

    # --- the state ----------------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """The state stepped: the extended one while the reflex is on, else the plain one."""
        return self.X if self.reflex_on else self.x

    def set_reflex(self, on: bool, params: dict | None = None):
        """Reflex on (with `params`, names of limits.REFLEX_PARAMETERS) or off; between steps."""
        m = self.model
        if params:
            m.set_reflex(**params)
        if on and not self.reflex_on:
            self.X = m.reflex_state(self.x)
            self.Xdot = np.concatenate([self.xdot, np.zeros(m.nxr - m.nx)])
        elif not on and self.reflex_on:
            self.x, self.xdot = self.X[:m.nx].copy(), self.Xdot[:m.nx].copy()
            self.X = self.Xdot = None
            m.set_reflex(**{g: 0.0 for g in REFLEX_GAINS})
        self.reflex_on = bool(on)

    # --- FmuDriver's interface ------------------------------------------------------------
    def reset(self, q0=None, u=None, tip=None, a0=None):
        m = self.model
        q0 = self.q_start if q0 is None else np.asarray(q0, float)
        a0 = np.zeros(m.nmus) if a0 is None else np.clip(np.asarray(a0, float), 0.0, 1.0)
        try:
            x = m.static_equilibrium(q0, a0).x
        except CoreError as exc:
            raise FmuStepError(f"reset: {exc}") from None
        self.x, self.xdot = x, np.zeros(m.nx)
        self.set_inputs(np.zeros(m.nmus) if u is None else u, tip)
        self.u_prev = self.u.copy()
        self.time = 0.0
        if self.reflex_on:
            self.X = m.reflex_state(self.x)
            self.Xdot = np.zeros(m.nxr)

    def set_inputs(self, u, tip=None):
        self.u = np.clip(np.asarray(u, float), 0.0, 1.0)
        f = np.zeros((len(self.tips), 3)) if tip is None else np.asarray(tip, float).reshape(len(self.tips), 3)
        for name, force in zip(self.tips, f):
            self.model.set_tip_force(name, force)

    def do_step(self, H: float):
        m = self.model
        n = internal_steps(H, self.solver_h)
        table = np.vstack([self.u_prev, np.tile(self.u, (n, 1))])
        try:
            if self.reflex_on:
                X, Xd, _ = m.reflex_simulate_steps(self.X, self.Xdot, table, H / n, trajectory=False)
                self.added = float(np.max(np.abs(m.reflex_excitation(X, self.u) - self.u)))
                self.X, self.Xdot = X, Xd
                self.x = X[:m.nx]
            else:
                self.x, self.xdot, _ = m.simulate_steps(self.x, self.xdot, table, H / n, trajectory=False)
                self.added = 0.0
        except CoreError as exc:                # the state stays at the last good point
            raise FmuStepError(f"core step from t = {self.time:.3f} s: {exc}") from None
        self.u_prev = self.u.copy()
        self.time += H

    def outputs(self):
        q, qd, _, a = self.model.split(self.x)
        return q.copy(), qd.copy(), a.copy(), self.model.muscle_forces(self.x)

    def start_at(self, x, u, tip=None) -> bool:
        """Exactly at the rest state x (an equilibrium) with excitations u."""
        m = self.model
        x = np.asarray(x, float)
        if x.shape != (m.nx,):
            return False
        self.x, self.xdot = x.copy(), np.zeros(m.nx)
        self.set_inputs(u, tip)
        self.u_prev = self.u.copy()
        self.time = 0.0
        if self.reflex_on:
            self.X, self.Xdot = m.reflex_state(self.x), np.zeros(m.nxr)
        return True

    def close(self):
        pass

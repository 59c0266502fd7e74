"""The simulated operator: a person closing the loop through what they see.

Each control period h the operator

1. sees the hand as it was `delay` seconds ago (visual feedback delay: angles and angular
   velocities, the velocities standing for the motion a person perceives);
2. forms the error e = target - seen over the target's DoFs and asks for a joint velocity
   v = omega_c (e + omega_c r integral(e)) - kd qd_seen: a PI law whose crossover omega_c the
   operator adapts to its delay (omega_c = crossover / delay), the crossover model's rule that
   the loop behaves as omega_c exp(-s delay) / s near crossover (McRuer's human operator
   model), with a PI zero at omega_c r to take up static loads (gravity, joint curves);
3. turns v into joint moments through the internal model's joint damping, tau = b v (the
   hand's DoFs are damping-dominated at low activation: a moment moves a joint at a speed),
   and tau into EMG channel activity through the channels' moment arms: M = R(q*)^T diag(F_max)
   W (R the muscles' moment arms at the target posture q*, W the channel map's weights,
   muscles x channels), c = bias + M^T (M M^T + mu I)^-1 tau (a damped least-squares
   pattern), plus a balanced co-contraction c0 (no net moment on the target's DoFs), clipped
   to 0..1 (the clip is also the integral's anti-windup, with a wide bound);
4. passes c through a first-order low pass (limited bandwidth) and adds signal-dependent
   noise, c (1 + cv xi), xi standard normal per channel and period;
5. commands the muscles through the channel map (handsim.emg.channel_map: fewer channels than
   muscles; a muscle no channel drives keeps its hold value), exactly as an EMG user does.

The person does not know the passive structures, reflexes or short-range stiffness of the
variant being tested: the internal model is the base model's moment arms and F_max.

Parameters (OperatorParams), with their sources:

- delay 0.2 s: chosen, the middle of the 0.1-0.3 s the study sweeps; the critical
  tracking task finds the critical instability depends primarily on the operator's effective
  time delay (Jex, McDonnell, Phatak 1966, IEEE Trans Hum Factors Electron HFE-7(4):138-145,
  doi:10.1109/THFE.1966.232660, abstract).
- signal-dependent noise: Harris & Wolpert 1998 (Nature 394:780-784): the motor command is
  corrupted by noise whose SD increases linearly with the command's absolute level (a
  constant coefficient of variation; as Hamilton & Wolpert 2002, J Neurophysiol 87(5):2434,
  summarise it); Todorov & Jordan 2002 (Nat Neurosci 5:1226) use the same multiplicative
  noise in optimal feedback control. cv 0.1: chosen (no measured value read here), a
  moderate CV.
- bandwidth 2 Hz: chosen: the low pass's corner (12.6 rad/s) lies well above the crossover
  (2.5 rad/s at 0.2 s), so it limits what the operator can command without setting the loop's
  crossover.
- crossover 0.5 (omega_c = 2.5 rad/s at 0.2 s), integral ratio 2, bias 0, kd 0: chosen by a
  coarse tuning on hand24 at delay 0.2 s without co-contraction, repeated on the model with
  calibrated strength (F_max = PCSA x 62.5 N/cm2) and tendons: crossover 0.5 and 0.8, ratio 1
  and 2, noise 0 and 0.1 on the tac sequence, seed 0: crossover 0.5 with ratio 2 completed 7 of
  13 targets (mean 3.4 s), ratio 1 6 (5.5 s), crossover 0.8 4-6; then held fixed for every
  variant and delay: a person trained on one hand who meets another. An unbalanced bias is
  off: with the wrist's near-zero passive stiffness any imbalance of the channels drives it to
  a joint limit.
- cocontraction 0: a balanced co-contraction (mean channel activity, its net moment on the
  target's DoFs projected out) is what people use to stiffen a joint they cannot hold by
  feedback alone, but on this hand it does not help: chosen from 0, 0.02, 0.05, 0.1, 0.15, 0.25
  on hand24 at 0.2 s, seed 0, they completed 7, 5, 5, 3, 5 and 5 of 13 targets. (On the
  model's earlier, 2-3 times stronger muscles 0.1 and 0.15 were best, 8 of 13.)
- h 0.01 s: chosen: the control period and FMU communication step (a 100 Hz display).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from handsim.operator.targets import Target


@dataclass(frozen=True)
class OperatorParams:
    delay: float = 0.2            # s, visual feedback delay, chosen (module docstring; swept 0.1-0.3)
    crossover: float = 0.5        # omega_c * delay, chosen (module docstring)
    integral_ratio: float = 2.0   # r: the PI zero at omega_c * r, chosen (module docstring)
    kd: float = 0.0               # velocity feedback (dimensionless, on the seen velocity), chosen: off
    bias: float = 0.0             # channel activity at zero command (unbalanced), chosen: off
    cocontraction: float = 0.0    # mean activity of a balanced co-contraction (module docstring), chosen
    bandwidth_hz: float = 2.0     # low-pass corner of the command, chosen
    noise_cv: float = 0.1         # signal-dependent noise CV (Harris & Wolpert 1998 form), chosen value
    h: float = 0.01               # s, control period = FMU communication step, chosen
    integral_limit: float = 20.0  # rad s, a wide bound on each DoF's error integral, chosen
    damping_floor: float = 0.01   # N m s/rad: the internal model's least joint damping, chosen

    def __post_init__(self):
        for k in ("crossover", "integral_ratio", "kd", "bias", "cocontraction", "noise_cv", "integral_limit", "delay"):
            if not getattr(self, k) >= 0:
                raise ValueError(f"operator parameter {k} must be >= 0, got {getattr(self, k)}")
        for k in ("h", "bandwidth_hz", "damping_floor"):
            if not getattr(self, k) > 0:
                raise ValueError(f"operator parameter {k} must be > 0, got {getattr(self, k)}")

    @property
    def delay_steps(self) -> int:
        return int(round(self.delay / self.h))

    @property
    def omega_c(self) -> float:
        """The crossover frequency the operator adapts to its delay (rad/s): crossover / delay
        (with no delay, crossover / h)."""
        return self.crossover / max(self.delay, self.h)

    def with_(self, **kw) -> "OperatorParams":
        return replace(self, **kw)

    def to_dict(self) -> dict:
        return {**asdict(self), "omega_c": self.omega_c}


def channel_moments(moment_arms: np.ndarray, f_max: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """M (DoFs x channels): the joint moment (N m) per unit channel activity at full force,
    from the moment arms (muscles x DoFs, m), F_max (muscles, N) and the channel map's
    weights (muscles x channels)."""
    return moment_arms.T @ (f_max[:, None] * weights)


class SimulatedOperator:
    """The operator of the module docstring. `internal_model(q)` gives the moment arms
    (muscles x DoFs) at a posture; `bound_map` is a handsim.emg.channel_map.BoundMap."""

    def __init__(self, params: OperatorParams, bound_map, f_max, internal_model, dof_names, damping,
                 seed: int = 0):
        self.p = params
        self.map = bound_map
        self.f_max = np.asarray(f_max, dtype=float)
        self.internal_model = internal_model
        self.dof_names = list(dof_names)
        self.damping = np.maximum(np.asarray(damping, dtype=float), params.damping_floor)
        self.nch = bound_map.weights.shape[1]
        self.rng = np.random.default_rng(seed)
        self.last_activity = np.full(self.nch, params.bias)

    def reset(self, target: Target, q0, qd0=None):
        """Start a trial at q0 towards `target` (the internal model at the target posture)."""
        self.idx, self.goal, _ = target.arrays(self.dof_names)
        q_star = np.array(q0, dtype=float)
        q_star[self.idx] = self.goal
        M = channel_moments(self.internal_model(q_star), self.f_max, self.map.weights)[self.idx]
        # the least-squares channel pattern for a joint moment: a damped pseudo-inverse
        G = M @ M.T
        mu = 1e-3 * np.trace(G) / len(G)          # chosen: 0.1 % of the mean diagonal
        Ginv = np.linalg.inv(G + mu * np.eye(len(G)))
        self.P = M.T @ Ginv * self.damping[self.idx][None, :]
        # balanced co-contraction: the uniform pattern with its moment on the target's DoFs
        # projected out, the negative part dropped, scaled to the requested mean activity
        ones = np.ones(self.nch)
        c0 = np.clip(ones - M.T @ (Ginv @ (M @ ones)), 0.0, None)
        self.c0 = self.p.cocontraction * c0 / c0.mean() if c0.mean() > 0 else np.zeros(self.nch)
        qd0 = np.zeros_like(q_star) if qd0 is None else np.asarray(qd0, dtype=float)
        n = self.p.delay_steps + 1
        self.buf_q = [np.asarray(q0, dtype=float)[self.idx]] * n
        self.buf_qd = [qd0[self.idx]] * n
        self.integral = np.zeros(len(self.idx))
        self.c_filt = np.full(self.nch, self.p.bias)
        self.last_activity = self.c_filt.copy()

    def command(self, q, qd) -> np.ndarray:
        """Observe the hand now (q, qd at the current instant: seen after the delay) and return
        the muscles' excitations for the next control period."""
        p = self.p
        self.buf_q.append(np.asarray(q, dtype=float)[self.idx])
        self.buf_qd.append(np.asarray(qd, dtype=float)[self.idx])
        q_seen, qd_seen = self.buf_q.pop(0), self.buf_qd.pop(0)
        e = self.goal - q_seen
        self.integral = np.clip(self.integral + e * p.h, -p.integral_limit, p.integral_limit)
        wc = p.omega_c
        v = wc * (e + p.integral_ratio * wc * self.integral) - p.kd * qd_seen
        c = np.clip(p.bias + self.c0 + self.P @ v, 0.0, 1.0)
        # limited bandwidth: first-order low pass (exact discretisation of 1/(1 + s/w))
        alpha = 1.0 - np.exp(-2.0 * np.pi * p.bandwidth_hz * p.h)
        self.c_filt = self.c_filt + alpha * (c - self.c_filt)
        noisy = self.c_filt * (1.0 + p.noise_cv * self.rng.standard_normal(self.nch)) if p.noise_cv else self.c_filt
        self.last_activity = np.clip(noisy, 0.0, 1.0)
        return self.map.excitation(self.last_activity[None, :])[0]

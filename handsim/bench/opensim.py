"""OpenSim as a peer: the paper's test on the exported hand, OpenSim's Manager beside handsim.

``python -m handsim.bench.opensim`` builds the OpenSim model of the hand from the model file
(handsim.opensim.export: the same skeleton, eq-5 paths and eq-2 passive moments, proven
equal to 1e-9 by tests/test_opensim.py; its muscles Millard2012EquilibriumMuscle with curves
fitted to handsim's, or DeGrooteFregly2016Muscle with --muscle degroote), drives
every muscle with the paper's test (ramp 0 -> 1 over 0.2 s, hold to 1 s, then 0; 4 s) and
integrates it with OpenSim's Manager under several integrator settings, each capped in
wall time, then steps handsim's core through the same test in the same process. It prints,
per setting: whether it completed (or where and why it stopped), wall and CPU time per
simulated second, real-time factor, and the RMS joint-angle difference to handsim; and,
to show how much of that difference is the muscle model, the isometric muscle forces of
both muscle models at the start posture under full activation, handsim's own step error
(2.5 ms against 0.25 ms) and the spread between OpenSim's settings. Writes JSON, a plot and
the trajectories as .mot files.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from handsim.paths import BUILD_DIR
from handsim.excitation import PaperTest
from handsim.model import Model, ModelFileError, read_model_file
from handsim.opensim.export import (DEFAULT_ACTIVATION, DEFAULT_MUSCLE_MODEL, MUSCLE_MODELS, OPENSIM_MUSCLE_CLASS,
                                    ExportError, build_model)
from handsim.motion_files import write_mot
from handsim.opensim.support import OpenSimMissing, require_opensim
from handsim.atomic_file import save_figure, write_text

DEFAULT_OUT = BUILD_DIR / "opensim_peer"
CAP_S = 600.0                 # wall-time cap per OpenSim setting (10 minutes)
QUICK_DURATION, QUICK_CAP_S = 0.24, 10.0   # past the end of the ramp
HANDSIM_H = 2.5e-3            # the core's step here: 4 s and the 10 ms grid are whole numbers of steps
HANDSIM_FINE_H = 2.5e-4       # its own step error is measured against this
GRID = 0.01                   # output interval (a whole number of handsim steps)
DIVERGED_RAD = 2 * np.pi      # a joint angle beyond a full turn: the integration diverged
DROP_WIDTH = 1e-6             # the excitation's drop at 1 s, as a ramp this short
EXCITATION_FLOOR = 0.01      # what keeps DGF's explicit fibre velocity finite (a never reaches 0)


class Setting(NamedTuple):
    label: str
    method: str                 # Manager integrator
    accuracy: float | None      # None: the Manager's default, left unset
    floor: float = 0.0          # excitations max(u, floor), for OpenSim and handsim alike
    rigid_tendon: bool = False  # the muscles with ignore_tendon_compliance (no fibre state)

    @property
    def variant(self) -> tuple[float, bool]:
        return (self.floor, self.rigid_tendon)


SETTINGS = (
    Setting("default", "RungeKuttaMerson", None),
    Setting("RKMerson 1e-5", "RungeKuttaMerson", 1e-5),
    Setting("CPodes", "CPodes", None),
    Setting("CPodes 1e-5", "CPodes", 1e-5),
    Setting("CPodes u>=0.01", "CPodes", None, floor=EXCITATION_FLOOR),
    Setting("CPodes rigid tendon", "CPodes", None, rigid_tendon=True),
    Setting("default rigid tendon", "RungeKuttaMerson", None, rigid_tendon=True),
)


def _paper_test_function(osim, test: PaperTest, duration: float, floor: float = 0.0):
    """max(u(t), floor) of the paper's test as a piecewise-linear function."""
    f = osim.PiecewiseLinearFunction()
    pts = [(0.0, floor), (floor * test.ramp_end / test.level, floor), (test.ramp_end, test.level),
           (test.hold_end, test.level), (test.hold_end + DROP_WIDTH, floor), (max(duration, test.hold_end + 1.0), floor)]
    if floor == 0.0:
        del pts[1]
    for t, v in pts:
        f.addPoint(t, v)
    return f


class OpenSimHand:
    """The exported hand with the paper's test as prescribed controls, ready to integrate."""

    def __init__(self, spec: dict, duration: float, floor: float = 0.0, rigid_tendon: bool = False,
                 muscle_model: str = DEFAULT_MUSCLE_MODEL, q0=None):
        osim = self.osim = require_opensim()
        osim.Logger.setLevelString("error")
        self.spec, self.duration, self.muscle_model = spec, duration, muscle_model
        self.rest_activation = DEFAULT_ACTIVATION[muscle_model]
        # the model as written to an .osim and read back: what users load
        with tempfile.TemporaryDirectory(prefix="handsim-osim-") as tmp:
            built = build_model(spec, with_geometry=False, muscle_model=muscle_model)
            built.finalizeConnections()
            file = str(Path(tmp) / "hand.osim")
            built.printToXML(file)
            self.model = osim.Model(file)
        if rigid_tendon:
            muscles = self.model.updMuscles()
            for i in range(muscles.getSize()):
                muscles.get(i).set_ignore_tendon_compliance(True)
        pc = osim.PrescribedController()
        pc.setName("paper_test")
        test = PaperTest(1)
        muscles = self.model.updMuscles()
        for i in range(muscles.getSize()):
            pc.addActuator(muscles.get(i))
            pc.prescribeControlForActuator(muscles.get(i).getName(), _paper_test_function(osim, test, duration, floor))
        self.model.addController(pc)
        self.state = self.model.initSystem()
        cs = self.model.getCoordinateSet()
        self.coords = [cs.get(d["name"]) for d in spec["dofs"]]
        self.q0 = np.array([float(d["q_pep"]) for d in spec["dofs"]] if q0 is None else q0, float)
        self.muscles = [self.model.getMuscles().get(mu["name"]) for mu in spec["muscles"]]

    def start_state(self):
        """handsim's passive start (self.q0: the passive equilibrium near q_pep, set by run),
        at rest, activations at rest (0, or DGF's minimum), fibres in equilibrium."""
        st = self.osim.State(self.state)
        st.setTime(0.0)
        for c, v in zip(self.coords, self.q0):
            c.setValue(st, float(v), False)
            c.setSpeedValue(st, 0.0)
        for m in self.muscles:
            m.setActivation(st, self.rest_activation)
        self.model.equilibrateMuscles(st)
        return st

    def q(self, st) -> np.ndarray:
        return np.array([c.getValue(st) for c in self.coords])

    def isometric_forces(self, activation: float, q=None) -> np.ndarray:
        """Tendon forces (N) at the start posture (or q), at rest, fibres in equilibrium at
        `activation`."""
        st = self.start_state()
        if q is not None:
            for c, v in zip(self.coords, q):
                c.setValue(st, float(v), False)
        for m in self.muscles:
            m.setActivation(st, activation)
        self.model.equilibrateMuscles(st)
        self.model.realizeDynamics(st)
        return np.array([m.getTendonForce(st) for m in self.muscles])

    def simulate(self, method: str, accuracy, cap_s: float, grid: float, progress: bool = True) -> dict:
        osim = self.osim
        st = self.start_state()
        man = osim.Manager(self.model)
        man.setIntegratorMethod(getattr(osim.Manager, f"IntegratorMethod_{method}"))
        if accuracy is not None:
            man.setIntegratorAccuracy(float(accuracy))
        man.initialize(st)
        n = int(round(self.duration / grid))
        times, qs = [0.0], [self.q(st)]
        out = {"integrator": method, "accuracy": accuracy if accuracy is not None else "Manager default (unset)",
               "completed": False, "stopped_by": None}
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=n, desc=f"OpenSim {method} {accuracy or ''}".strip(), leave=False, unit="grid")
        w0, c0 = time.perf_counter(), time.process_time()
        try:
            for k in range(1, n + 1):
                t = k * grid
                try:
                    s = man.integrate(t)
                except RuntimeError as exc:
                    out["stopped_by"] = "integrator failure: " + " ".join(str(exc).split())[:400]
                    break
                times.append(t)
                qs.append(self.q(s))
                if bar is not None:
                    bar.update(1)
                if not np.all(np.isfinite(qs[-1])) or np.abs(qs[-1]).max() > DIVERGED_RAD:
                    # no joint of a hand turns a full circle: a larger angle is a diverged integration
                    what = "non-finite" if not np.all(np.isfinite(qs[-1])) else f"beyond {DIVERGED_RAD:.4g} rad"
                    out["stopped_by"] = f"diverged: joint angles {what} at {t:g} s"
                    times.pop()
                    qs.pop()
                    break
                if time.perf_counter() - w0 > cap_s and k < n:
                    out["stopped_by"] = f"wall-time cap of {cap_s:g} s"
                    break
            else:
                out["completed"] = True
        finally:
            if bar is not None:
                bar.close()
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        reached = times[-1]
        out.update({"reached_s": reached, "wall_s": wall, "cpu_s": cpu,
                    "wall_per_sim_s": wall / reached if reached > 0 else None,
                    "cpu_per_sim_s": cpu / reached if reached > 0 else None,
                    "real_time_factor": reached / cpu if cpu > 0 else None,
                    "t": times, "q": np.array(qs)})
        return out


RELAXED_POSTURES, RELAXED_SEED = 10, 24       # random postures across the ranges, besides q0 and q_pep
RELAXED_TAUT_N = 0.1                          # relative differences are taken above this handsim force


def relaxed_forces(hand: OpenSimHand, model: Model, q0) -> dict:
    """Every muscle's relaxed force (at rest, fibres balanced; activation 0, DGF its minimum)
    in both, at the passive start, at q_pep and at random postures across the joints' ranges."""
    rng = np.random.default_rng(RELAXED_SEED)
    lo, hi = model.q_range[:, 0], model.q_range[:, 1]
    postures = [np.asarray(q0, float), model.q_pep] + [rng.uniform(lo, hi) for _ in range(RELAXED_POSTURES)]
    f_os = np.array([hand.isometric_forces(hand.rest_activation, q) for q in postures])
    f_hs = np.array([model.muscle_outputs(model.rest_state(q))[1] for q in postures])
    taut = f_hs > RELAXED_TAUT_N
    rel = (f_os - f_hs)[taut] / f_hs[taut]
    slack = f_hs <= RELAXED_TAUT_N
    return {"postures": f"the passive start, q_pep and {RELAXED_POSTURES} uniform random postures across the ranges "
                        f"(seed {RELAXED_SEED})",
            "activation_opensim": hand.rest_activation, "max_abs_difference_N": float(np.abs(f_os - f_hs).max()),
            "handsim_max_N": float(f_hs.max()),
            "taut": {"above_N": RELAXED_TAUT_N, "count": int(taut.sum()),
                     "relative_difference": {"median": float(np.median(rel)), "p5": float(np.percentile(rel, 5)),
                                             "p95": float(np.percentile(rel, 95)), "min": float(rel.min()),
                                             "max": float(rel.max())}},
            "slack": {"count": int(slack.sum()), "opensim_max_N": float(f_os[slack].max()) if slack.any() else 0.0}}


def handsim_run(model: Model, duration: float, h: float, repetitions: int = 5, floor: float = 0.0) -> dict:
    """The paper's test stepped by the core from the passive start; timed over repetitions."""
    n = int(round(duration / h))
    test = PaperTest(model.nmus)
    u = np.maximum(np.array([test(k * h) for k in range(n + 1)]), floor)
    x0, xd0 = model.passive_start(), np.zeros(model.nx)
    cpu, wall = [], []
    for _ in range(repetitions):
        w0, c0 = time.perf_counter(), time.process_time()
        _, _, traj = model.simulate_steps(x0, xd0, u, h)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    q = np.vstack([x0[: model.nq], traj[:, : model.nq]])
    c, w = float(np.median(cpu)), float(np.median(wall))
    return {"h": h, "steps": n, "repetitions": repetitions, "cpu_s": c, "wall_s": w,
            "cpu_per_sim_s": c / duration, "wall_per_sim_s": w / duration,
            "real_time_factor": duration / c if c > 0 else None, "completed": True,
            "t": np.arange(n + 1) * h, "q": q}


def _on_grid(t, q, grid_t) -> np.ndarray:
    """Rows of q at the grid times (which are a subset of t)."""
    idx = np.rint(np.asarray(grid_t) / (t[1] - t[0])).astype(int)
    if np.max(np.abs(t[idx] - grid_t)) > 1e-9:
        raise ValueError("grid times are not on the trajectory's steps")
    return q[idx]


def rms_deg(a, b) -> float:
    return float(np.degrees(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2))))


def run(model_name: str = "hand24", quick: bool = False, cap_s: float | None = None,
        settings=SETTINGS, progress: bool = True, log=lambda msg: None,
        muscle_model: str = DEFAULT_MUSCLE_MODEL) -> dict:
    opensim = require_opensim()          # before any work: a missing OpenSim is a clear message
    spec, path = read_model_file(model_name)
    duration = QUICK_DURATION if quick else PaperTest.duration
    cap = cap_s if cap_s is not None else (QUICK_CAP_S if quick else CAP_S)
    model = Model(spec, path)
    r = {"model": spec["name"], "quick": quick, "duration_s": duration, "cap_s": cap, "grid_s": GRID,
         "opensim_version": opensim.GetVersion(), "muscle_model": muscle_model, "opensim_muscle": OPENSIM_MUSCLE_CLASS[muscle_model],
         "timing": "process CPU time and wall time; the machine may be shared"}
    log("handsim core")
    hs = handsim_run(model, duration, HANDSIM_H)
    fine = handsim_run(model, duration, HANDSIM_FINE_H, repetitions=1)
    grid_t = np.arange(int(round(duration / GRID)) + 1) * GRID
    hs_q = _on_grid(hs["t"], hs["q"], grid_t)
    fine_q = _on_grid(fine["t"], fine["q"], grid_t)
    r["handsim"] = {k: v for k, v in hs.items() if k not in ("t", "q")}
    r["handsim"]["step_error_rms_deg"] = rms_deg(hs_q, fine_q)
    r["handsim"]["step_error_against_h"] = HANDSIM_FINE_H
    log("OpenSim model")
    # both start from handsim's passive start: the passive equilibrium near q_pep
    x = model.passive_start()
    q0 = x[: model.nq]
    hands = {(0.0, False): OpenSimHand(spec, duration, muscle_model=muscle_model, q0=q0)}
    hand = hands[(0.0, False)]
    f_os = hand.isometric_forces(1.0)
    # at rest (the start of the test): Millard's curves are slack where Chadwick's are; DGF's
    # passive fibre curve is not zero at L_opt and its activation cannot be 0
    rest_os = hand.isometric_forces(hand.rest_activation)
    rest_hs = model.muscle_outputs(model.rest_state(q0))[1]
    diff = rest_os - rest_hs
    r["rest_forces_N"] = {"posture": "passive start (the passive equilibrium near q_pep), at rest",
                          "opensim": {"activation": hand.rest_activation, "min": float(rest_os.min()), "max": float(rest_os.max())},
                          "handsim": {"activation": 0.0, "min": float(rest_hs.min()), "max": float(rest_hs.max())},
                          "max_abs_difference": float(np.abs(diff).max()),
                          "per_muscle": {mu["name"]: {"handsim": float(a), "opensim": float(b)}
                                         for mu, a, b in zip(spec["muscles"], rest_hs, rest_os)}}
    r["relaxed_forces"] = relaxed_forces(hand, model, q0)
    s1 = model.balance_muscles(q0, np.ones(model.nmus))
    x1 = np.concatenate([q0, np.zeros(model.nq), s1, np.ones(model.nmus)])
    f_hs = model.muscle_outputs(x1)[1]
    ratio = f_os / f_hs
    r["isometric_full_activation"] = {
        "posture": "passive start (the passive equilibrium near q_pep), at rest, a = 1",
        "force_ratio_opensim_over_handsim": {"median": float(np.median(ratio)), "min": float(ratio.min()),
                                              "max": float(ratio.max())},
        "per_muscle_N": {mu["name"]: {"handsim": float(a), "opensim": float(b)}
                         for mu, a, b in zip(spec["muscles"], f_hs, f_os)}}
    runs, trajectories = {}, {"handsim": (grid_t, hs_q)}
    handsim_q = {0.0: hs_q}
    for st in settings:
        if st.variant not in hands:
            hands[st.variant] = OpenSimHand(spec, duration, st.floor, st.rigid_tendon, muscle_model, q0)
        if st.floor not in handsim_q:          # handsim on the same floored excitations
            run_f = handsim_run(model, duration, HANDSIM_H, repetitions=1, floor=st.floor)
            handsim_q[st.floor] = _on_grid(run_f["t"], run_f["q"], grid_t)
            trajectories[f"handsim u>={st.floor:g}"] = (grid_t, handsim_q[st.floor])
        log(f"OpenSim {st.label}: {st.method}, accuracy {st.accuracy or 'default'}, cap {cap:g} s")
        o = hands[st.variant].simulate(st.method, st.accuracy, cap, GRID, progress=progress)
        o.update({"excitation_floor": st.floor, "rigid_tendon": st.rigid_tendon})
        t_os, q_os = np.asarray(o.pop("t")), o.pop("q")
        m = len(t_os)
        ref = handsim_q[st.floor][:m]
        o["rms_vs_handsim_deg"] = rms_deg(q_os, ref)
        o["max_abs_vs_handsim_deg"] = float(np.degrees(np.max(np.abs(q_os - ref))))
        runs[st.label] = o
        trajectories[st.label] = (t_os, q_os)
    r["opensim"] = runs
    done = [k for k, v in runs.items() if v["completed"]]
    if done:
        r["most_favourable"] = min(done, key=lambda k: runs[k]["cpu_s"])
    # the same model under two integrators, over the time both reached: the integrators' share
    spread = {}
    for i, a in enumerate(settings):
        for b in settings[i + 1:]:
            m = min(len(trajectories[a.label][0]), len(trajectories[b.label][0]))
            if a.variant == b.variant and m > 1:
                spread[f"{a.label} vs {b.label}"] = {"until_s": float(trajectories[a.label][0][m - 1]),
                                                     "rms_deg": rms_deg(trajectories[a.label][1][:m], trajectories[b.label][1][:m])}
    r["integrator_spread"] = spread
    r["_trajectories"] = trajectories
    return r


def lines(r: dict) -> list[str]:
    out = [f"OpenSim {r['opensim_version']} peer: the paper's test on {r['model']}, {r['duration_s']:g} s simulated"
           f"{' (quick)' if r['quick'] else ''}, cap {r['cap_s']:g} s wall per setting",
           f"{'run':<30}{'done':>6}{'reached s':>11}{'wall/sim s':>12}{'cpu/sim s':>11}{'RT factor':>11}{'RMS vs handsim':>16}"]
    h = r["handsim"]
    out.append(f"{'handsim h=' + format(h['h'] * 1e3, 'g') + ' ms':<30}{'yes':>6}{r['duration_s']:>11.3f}"
               f"{h['wall_per_sim_s']:>12.4g}{h['cpu_per_sim_s']:>11.4g}{h['real_time_factor']:>11.4g}{'-':>16}")
    for k, o in r["opensim"].items():
        out.append(f"{'OpenSim ' + k:<30}{'yes' if o['completed'] else 'no':>6}{o['reached_s']:>11.3f}"
                   f"{o['wall_per_sim_s'] or float('nan'):>12.4g}{o['cpu_per_sim_s'] or float('nan'):>11.4g}"
                   f"{o['real_time_factor'] or float('nan'):>11.4g}"
                   + (f"{o['rms_vs_handsim_deg']:>13.3f} deg" if o["reached_s"] > 0 else f"{'-':>16}"))
        if o["stopped_by"]:
            out.append(f"    stopped at {o['reached_s']:.3f} s: {o['stopped_by']}")
    if "most_favourable" in r:
        best = r["most_favourable"]
        sp = r["opensim"][best]["cpu_per_sim_s"] / h["cpu_per_sim_s"]
        out.append(f"most favourable OpenSim setting: {best}; handsim is {sp:.0f}x faster in CPU time per simulated second")
    for k, v in r["integrator_spread"].items():
        out.append(f"integrator spread, {k}: {v['rms_deg']:.3f} deg RMS up to {v['until_s']:.2f} s")
    iso = r["isometric_full_activation"]["force_ratio_opensim_over_handsim"]
    out.append(f"handsim's own step error (h={h['h'] * 1e3:g} ms vs {h['step_error_against_h'] * 1e3:g} ms): "
               f"{h['step_error_rms_deg']:.3f} deg RMS")
    out.append(f"muscle models at the start posture, a = 1: OpenSim {r['opensim_muscle']} force / handsim Chadwick force median "
               f"{iso['median']:.3f} (range {iso['min']:.3f}..{iso['max']:.3f}); skeleton, paths and passive "
               f"moments are the same to 1e-9, so beyond the integrators' share the trajectory difference is "
               f"the muscle model")
    rf = r["rest_forces_N"]
    out.append(f"muscle forces at rest at the start: OpenSim {rf['opensim']['min']:.3f}..{rf['opensim']['max']:.3f} N "
               f"(a = {rf['opensim']['activation']:g}), handsim {rf['handsim']['min']:.3f}..{rf['handsim']['max']:.3f} N (a = 0); "
               f"largest difference {rf['max_abs_difference']:.3f} N")
    rx = r["relaxed_forces"]
    rd = rx["taut"]["relative_difference"]
    out.append(f"relaxed muscle forces over {rx['postures']}: largest difference {rx['max_abs_difference_N']:.3f} N "
               f"(handsim's largest force {rx['handsim_max_N']:.3g} N); above {rx['taut']['above_N']:g} N "
               f"({rx['taut']['count']} cases) OpenSim / handsim - 1 median {rd['median']:+.3f}, 5-95 % "
               f"{rd['p5']:+.3f}..{rd['p95']:+.3f}, range {rd['min']:+.3f}..{rd['max']:+.3f}; where handsim's are "
               f"slack OpenSim's at most {rx['slack']['opensim_max_N']:.3f} N")
    return out


def plot(r: dict, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spec, _ = read_model_file(r["model"])
    names = [d["name"] for d in spec["dofs"]]
    show = [n for n in ("flexion", "deviation", "mcp2_flexion", "pm2_flexion", "cmc_flexion", "mp_flexion") if n in names]
    fig, axes = plt.subplots(len(show), 1, figsize=(8, 1.8 * len(show)), sharex=True)
    for ax, n in zip(np.atleast_1d(axes), show):
        j = names.index(n)
        for label, (t, q) in r["_trajectories"].items():
            if len(t) < 3:            # a run that stopped at once has nothing to draw
                continue
            ours = label.startswith("handsim")
            ax.plot(t, np.degrees(q[:, j]), label=label, lw=1.5 if ours else 1.0, ls="-" if ours else "--")
        ax.set_ylabel(f"{n}\n(deg)", fontsize=8)
    np.atleast_1d(axes)[0].legend(fontsize=7, ncol=4)
    np.atleast_1d(axes)[-1].set_xlabel("time (s)")
    fig.suptitle(f"paper's test: handsim vs OpenSim ({r['model']})", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def mot_name(label: str) -> str:
    """A file name for a run's trajectory: 'CPodes u>=0.01' -> 'CPodes_u_0.01.mot'."""
    return re.sub(r"[^A-Za-z0-9.-]+", "_", label).strip("_") + ".mot"


def write_outputs(r: dict, out_dir: Path) -> list[Path]:
    """JSON of the figures, the plot, and every trajectory as a .mot for the exported model."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    spec, _ = read_model_file(r["model"])
    names = [d["name"] for d in spec["dofs"]]
    written = []
    for label, (t, q) in r["_trajectories"].items():
        written.append(write_mot(out_dir / mot_name(label), t, names, q, name=f"{r['model']}_{label}".replace(' ', '_')))
    data = {k: v for k, v in r.items() if k != "_trajectories"}
    write_text(out_dir / "bench_opensim.json", json.dumps(data, indent=1))
    written.append(out_dir / "bench_opensim.json")
    written.append(plot(r, out_dir / "bench_opensim.png"))
    return written


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m handsim.bench.opensim",
                                description="The paper's test in OpenSim (exported hand) beside handsim: "
                                            "completion, time per simulated second, trajectory differences.")
    p.add_argument("--model", default="hand24", help="model name or JSON path (default hand24)")
    p.add_argument("--quick", action="store_true", help=f"{QUICK_DURATION:g} s simulated, {QUICK_CAP_S:g} s cap per setting")
    p.add_argument("--cap", type=float, default=None, help=f"wall-time cap per OpenSim setting, s (default {CAP_S:g})")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"directory for JSON, plot and .mot files (default {DEFAULT_OUT})")
    labels = [s.label for s in SETTINGS]
    p.add_argument("--settings", default=",".join(labels),
                   help=f"comma-separated OpenSim settings to run (default all: {', '.join(labels)})")
    p.add_argument("--muscle", choices=MUSCLE_MODELS, default=DEFAULT_MUSCLE_MODEL,
                   help=f"the exported model's OpenSim muscle (default {DEFAULT_MUSCLE_MODEL})")
    p.add_argument("--quiet", action="store_true", help="no progress bars or messages")
    args = p.parse_args(argv)
    if args.cap is not None and not args.cap > 0:
        p.error(f"--cap must be positive, got {args.cap}")
    chosen = [x.strip() for x in args.settings.split(",") if x.strip()]
    unknown = [x for x in chosen if x not in labels]
    if unknown or not chosen:
        p.error(f"--settings: unknown {', '.join(unknown) or '(none given)'}; choose from {', '.join(labels)}")
    log = (lambda msg: None) if args.quiet else (lambda msg: print(f"[bench_opensim] {msg}", file=sys.stderr, flush=True))
    try:
        r = run(args.model, args.quick, args.cap, settings=[x for x in SETTINGS if x.label in chosen],
                progress=not args.quiet, log=log, muscle_model=args.muscle)
    except (OpenSimMissing, ModelFileError, ExportError) as exc:
        print(f"bench_opensim: {exc}", file=sys.stderr)
        return 2
    print("\n".join(lines(r)))
    for f in write_outputs(r, args.out):
        print(f"wrote {f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The core in single precision, an experiment: the float build (hs_model.h's hs_real =
float, ``-DHS_REAL_FLOAT -fsingle-precision-constant``) against the double build, on the
paper's test, on this machine and on bare-metal Cortex-M (docs/embedded.md).

On this machine both builds are compiled from the same sources with the same flags (the
core's CFLAGS; the float build's flags added) as shared libraries and driven through
ctypes with float32 or float64 arrays (:class:`Core`). What is measured:

- the paper's test (the passive start, then every excitation ramped 0 -> 1 over 0-0.2 s,
  held to 1 s, released; 4 s) at a step h: the joint angles of the float build against the
  double build's (RMS and largest difference over all angles and steps) and both against
  the stiff reference (scipy's Radau on the double model, handsim.studies.sweep), which puts
  the rounding error beside the method's own error;
- the passive start: the equilibrium's residual each build reaches;
- the largest stable step of each build with the criterion of the paper's step sweep
  (handsim.studies.sweep: the core completes every step and the RMS error against the
  reference stays below 5 deg), refined by bisection between the largest stable h of a
  grid and the next;
- the Jacobian check of tests/test_core.py (exact Jacobians against central differences of
  the residual, each row relative to its largest entry, passing if one of two difference
  steps agrees to 1e-5) on the float build, at the double check's steps and at steps
  suited to float (FLOAT_STEPS), and the float build's exact Jacobians against the double
  build's.

``python -m handsim.embedded --float32`` runs it with the Cortex-M7 and Cortex-M4F runs
(:func:`embedded_runs`) and writes the JSON (build/embedded/embedded_float32.json, or --json;
the committed one is docs/results/embedded_float32.json).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from handsim.core import build as c_compile
from handsim.embedded.build import FLOAT32_FLAGS
from handsim.paths import BUILD_DIR

HS_OK = 0
PRECISIONS = {"float64": np.float64, "float32": np.float32}
STABLE_RMS_DEG = 5.0                 # handsim.studies.sweep.STABLE_RMS_DEG
JACOBIAN_RTOL = 1e-5                 # tests/helpers.assert_rowwise_close's default
# the double check's finite-difference steps (tests/helpers.check_jacobians) ...
DOUBLE_STEPS = {"x": (1e-5, 1e-7), "xdot": (1e-3, 1e-5), "u": (1e-5, 1e-7)}
# ... and steps suited to float: round-off of a residual of float's precision (eps = 6e-8
# relative) over the step against the central difference's truncation error (step^2): the
# best step is near eps^(1/3) = 4e-3 of the variable's scale
# (1e-2 and 1e-3 bracket it); for xdot also 1e3: the multibody rows are linear in the
# accelerations (M qdd), so a large step has no truncation error there, and it is needed: the
# distal links' inertias (1e-7..1e-5 kg m^2) times any small step are below float's rounding
# of their rows' moments, so at 1e-2 those rows' differences are zero or a few ulps
FLOAT_STEPS = {"x": (1e-2, 1e-3), "xdot": (1e3, 1e-2, 1e-3), "u": (1e-2, 1e-3)}


class CoreError(RuntimeError):
    def __init__(self, what: str, code: int):
        super().__init__(f"{what}: core error {code}")
        self.code = code


def build_library(spec: dict, precision: str, out_dir: Path | None = None, defines=()) -> Path:
    """The core and `spec`'s tables as a shared library of `precision` (cached by content);
    `defines` (NAME=VALUE) are further settings of the core (e.g. HS_EQ_TOL_F)."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}")
    from handsim.core import codegen
    from handsim import limits

    tables = codegen.generate_tables(spec)
    flags = [*c_compile.CFLAGS, f"-D{c_compile.EXPORT_CORE_DEFINE}"]
    if precision == "float32":
        flags += [f for f in FLOAT32_FLAGS if f != "-Wdouble-promotion"]
    flags += [f"-D{d}" for d in defines]
    sources = [c_compile.C_SOURCES / s for s in c_compile.CORE_SOURCES]
    h = hashlib.sha256(tables.encode() + limits.header().encode() + " ".join(flags).encode())
    for s in sources + [c_compile.C_SOURCES / x for x in c_compile.CORE_HEADERS]:
        h.update(s.read_bytes())
    out_dir = Path(out_dir) if out_dir is not None else BUILD_DIR / "embedded" / "float32-host"
    lib = out_dir / f"libhandsim_{spec['name']}_{precision}_{h.hexdigest()[:12]}.so"
    if lib.is_file():
        return lib
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="hs-float32-") as tmp:
        tab = c_compile.write_tables(spec, Path(tmp), tables)
        fd, part = tempfile.mkstemp(suffix=".so", dir=out_dir)
        os.close(fd)
        cmd = [c_compile.compiler(), *flags, "-shared", "-o", part, f"-I{c_compile.C_SOURCES}", f"-I{tmp}",
               *map(str, sources), str(tab), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            os.unlink(part)
            raise c_compile.CompileError(f"compiling the {precision} core failed:\n{proc.stderr.strip()}")
        os.replace(part, lib)
    return lib


class _ModelHead(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p), ("guid", ctypes.c_char_p), ("nq", ctypes.c_int),
                ("nmus", ctypes.c_int), ("nx", ctypes.c_int)]


class Core:
    """One instance of a core library of either precision, through ctypes; arrays in and out
    are numpy arrays of the library's dtype (inputs are converted to it: a double state given
    to the float build is rounded to float first)."""

    def __init__(self, spec: dict, precision: str = "float32", out_dir: Path | None = None, defines=()):
        self.precision, self.dtype = precision, PRECISIONS[precision]
        self.lib = ctypes.CDLL(str(build_library(spec, precision, out_dir, defines)))
        real = ctypes.c_float if precision == "float32" else ctypes.c_double
        P = ctypes.c_void_p
        L = self.lib
        L.hs_model_get.restype = P
        L.hs_data_size.restype = ctypes.c_size_t
        for f, args in {"hs_data_init": [P, P], "hs_passive_start": [P, P, P, P],
                        "hs_step": [P, P, P, P, P, P, real], "hs_simulate": [P, P, P, P, P, ctypes.c_int, real, P],
                        "hs_residual": [P, P, P, P, P, P], "hs_jacobians": [P, P, P, P, P, P, P, P, P],
                        "hs_rest_state": [P, P, P, P, P],
                        "hs_static_equilibrium": [P, P, P, P, P, P, P]}.items():
            getattr(L, f).argtypes = args
            getattr(L, f).restype = ctypes.c_int
        self.m = L.hs_model_get()
        head = _ModelHead.from_address(self.m)
        self.nq, self.nmus, self.nx = head.nq, head.nmus, head.nx
        self._data = np.zeros(L.hs_data_size() // 8 + 2, dtype=np.float64)   # 8-byte aligned
        self.d = self._data.ctypes.data
        self._check(L.hs_data_init(self.m, self.d), "hs_data_init")

    @staticmethod
    def _check(rc: int, what: str):
        if rc != HS_OK:
            raise CoreError(what, rc)

    def arr(self, v, n=None) -> np.ndarray:
        a = np.ascontiguousarray(np.asarray(v, dtype=self.dtype))
        if n is not None and a.size != n:
            raise ValueError(f"expected {n} values, got {a.size}")
        return a

    @staticmethod
    def _p(a):
        return None if a is None else a.ctypes.data

    def passive_start(self) -> np.ndarray:
        x = np.zeros(self.nx, self.dtype)
        self._check(self.lib.hs_passive_start(self.m, self.d, None, self._p(x)), "hs_passive_start")
        return x

    def static_equilibrium(self, q=None, a=None):
        """x, iterations and the residual (max |multibody row|, N m) of hs_static_equilibrium."""
        x = np.zeros(self.nx, self.dtype)
        it = ctypes.c_int(0)
        res = np.zeros(1, self.dtype)
        qa = None if q is None else self.arr(q, self.nq)
        aa = None if a is None else self.arr(a, self.nmus)
        self._check(self.lib.hs_static_equilibrium(self.m, self.d, self._p(qa), self._p(aa), self._p(x),
                                                   ctypes.byref(it), self._p(res)), "hs_static_equilibrium")
        return x, it.value, float(res[0])

    def rest_state(self, q) -> np.ndarray:
        x = np.zeros(self.nx, self.dtype)
        qa = self.arr(q, self.nq)
        self._check(self.lib.hs_rest_state(self.m, self.d, self._p(qa), None, self._p(x)), "hs_rest_state")
        return x

    def simulate(self, x0, u_table, h: float) -> np.ndarray:
        """States after each step ((len(u_table) - 1, nx)) from x0 at rest; CoreError (with
        .steps_done) if a step fails."""
        x = self.arr(x0, self.nx).copy()
        xd = np.zeros(self.nx, self.dtype)
        u = self.arr(u_table)
        n = u.shape[0] - 1
        traj = np.full((n, self.nx), np.nan, self.dtype)
        rc = self.lib.hs_simulate(self.m, self.d, self._p(x), self._p(xd), self._p(u), n, h, self._p(traj))
        if rc != HS_OK:
            err = CoreError(f"hs_simulate (h = {h:g} s)", rc)
            err.trajectory = traj
            raise err
        return traj

    def residual(self, x, xdot, u) -> np.ndarray:
        f = np.zeros(self.nx, self.dtype)
        xa, xda, ua = self.arr(x, self.nx), self.arr(xdot, self.nx), self.arr(u, self.nmus)
        self._check(self.lib.hs_residual(self.m, self.d, self._p(xa), self._p(xda), self._p(ua), self._p(f)),
                    "hs_residual")
        return f

    def jacobians(self, x, xdot, u):
        nx, nm = self.nx, self.nmus
        fx, fxd, fu = np.zeros((nx, nx), self.dtype), np.zeros((nx, nx), self.dtype), np.zeros((nx, nm), self.dtype)
        xa, xda, ua = self.arr(x, nx), self.arr(xdot, nx), self.arr(u, nm)
        self._check(self.lib.hs_jacobians(self.m, self.d, self._p(xa), self._p(xda), self._p(ua), None,
                                          self._p(fx), self._p(fxd), self._p(fu)), "hs_jacobians")
        return fx, fxd, fu


# ---- the paper's test --------------------------------------------------------------------

def paper_u_table(nmus: int, h: float, duration: float = 4.0) -> np.ndarray:
    """The excitations on the paper sweep's grid (handsim.studies.sweep.grid: t_k = k h for
    the whole steps of h in the duration), (n + 1) x nmus (handsim.excitation.PaperTest)."""
    from handsim.excitation import PaperTest
    from handsim.studies.sweep import grid

    exc = PaperTest(nmus)
    return np.array([exc(t) for t in grid(h, duration)])


def run_paper_test(core: Core, h: float, duration: float = 4.0, x0=None):
    """(angles (n + 1, nq) from the start, error or None): the paper's test on `core`."""
    x0 = core.passive_start() if x0 is None else core.arr(x0, core.nx)
    u = paper_u_table(core.nmus, h, duration)
    try:
        traj = core.simulate(x0, u, h)
        err = None
    except CoreError as exc:
        traj, err = exc.trajectory, exc
    q = np.vstack([x0[None, : core.nq], traj[:, : core.nq]]).astype(np.float64)
    return q, err


def angle_errors(q, q_ref) -> dict:
    d = np.asarray(q, float) - np.asarray(q_ref, float)
    return {"rms_deg": float(np.degrees(np.sqrt(np.mean(d ** 2)))), "max_deg": float(np.degrees(np.abs(d).max())),
            "max_rad": float(np.abs(d).max())}


class Reference:
    """The stiff reference of the paper's test (double model, Radau): angles at any grid."""

    def __init__(self, spec: dict, duration: float = 4.0, rtol: float = 1e-9):
        from handsim.excitation import PaperTest
        from handsim.model import Model
        from handsim.studies.sweep import DenseReference

        self.model = Model(spec)
        self.dense = DenseReference(self.model, PaperTest(self.model.nmus), duration, rtol=rtol)
        self.duration = duration

    def angles(self, h: float) -> np.ndarray:
        from handsim.studies.sweep import grid

        return self.dense(grid(h, self.duration))[:, : self.model.nq]


def is_stable(core: Core, ref: Reference, h: float) -> dict:
    """The paper sweep's criterion at h: every step done and RMS against the reference < 5 deg."""
    q, err = run_paper_test(core, h, ref.duration)
    if err is not None:
        done = int(np.isfinite(q).all(axis=1).sum()) - 1
        return {"h": h, "stable": False, "failure": f"core error {err.code} after {done} steps"}
    e = angle_errors(q, ref.angles(h))
    ok = e["rms_deg"] < STABLE_RMS_DEG
    return {"h": h, "stable": bool(ok), "rms_deg": e["rms_deg"],
            "failure": "" if ok else f"RMS {e['rms_deg']:.3g} deg >= {STABLE_RMS_DEG:g} deg"}


def largest_stable_step(core: Core, ref: Reference, grid=None, bisections: int = 8) -> dict:
    """The largest stable h of a log grid (every smaller one stable), then bisected towards
    the first unstable grid point."""
    grid = np.geomspace(1e-3, 2e-2, 14) if grid is None else np.asarray(grid, float)
    points, lo, hi = [], None, None
    for h in grid:
        p = is_stable(core, ref, float(h))
        points.append(p)
        if p["stable"]:
            lo = p
        else:
            hi = p
            break
    if lo is None:
        return {"max_stable_h": None, "grid": points, "bisection": []}
    bis = []
    if hi is not None:
        for _ in range(bisections):
            p = is_stable(core, ref, 0.5 * (lo["h"] + hi["h"]))
            bis.append(p)
            lo, hi = (p, hi) if p["stable"] else (lo, p)
    return {"max_stable_h": lo["h"], "rms_at_max_stable_deg": lo["rms_deg"],
            "first_unstable_h": None if hi is None else hi["h"],
            "failure_at_first_unstable": None if hi is None else hi["failure"], "grid": points, "bisection": bis}


# ---- the Jacobian check ------------------------------------------------------------------

def random_states(model, rng, n: int) -> list:
    """tests/helpers.random_states (double, handsim.Model `model`): joints beyond their range,
    shortening and lengthening muscles, activations at 0 and 1."""
    out = []
    base = model.passive_start(equilibrium=False)
    lo, hi = model.q_range[:, 0], model.q_range[:, 1]
    nq, nm = model.nq, model.nmus
    for k in range(n):
        x = base.copy()
        span = hi - lo
        x[:nq] = rng.uniform(lo - 0.15 * span, hi + 0.15 * span)
        x[nq: 2 * nq] = rng.normal(0, 2.0, nq)
        x[2 * nq: 2 * nq + nm] = model.passive_start(x[:nq], equilibrium=False)[2 * nq: 2 * nq + nm] * rng.uniform(0.9, 1.1, nm)
        x[2 * nq + nm:] = rng.choice([0.0, 1.0, 0.3], nm) if k % 2 == 0 else rng.uniform(0, 1, nm)
        xdot = rng.normal(0, 1.0, model.nx)
        xdot[2 * nq: 2 * nq + nm] = rng.choice([-1.0, 1.0], nm) * rng.uniform(0.05, 3.0, nm)
        out.append((x, xdot, rng.uniform(0, 1, nm)))
    return out


def _central(fun, v, eps, dtype):
    cols = []
    for k in range(len(v)):
        vp, vm = v.copy(), v.copy()
        vp[k] += eps
        vm[k] -= eps
        # the step as it is in the arguments (vp[k] - vm[k] after rounding), not as asked; a
        # step lost in the rounding (1e-7 on an angle of order 1, in float) gives no difference
        step = float(vp[k]) - float(vm[k])
        cols.append((fun(vp).astype(np.float64) - fun(vm).astype(np.float64)) / step if step
                    else np.full(len(fun(v)), np.nan))
    return np.array(cols).T


def rowwise_error(exact, fds, lost=None) -> float:
    """tests/helpers.assert_rowwise_close's measure: each row's error relative to that row's
    largest entry, the best of the difference steps per row; the largest over rows. With
    `lost` (a list), the rows whose differences are zero at every step while the exact row is
    not (the row's change over the step is below the residual's rounding: float's fate for
    the inertia of the distal links, 1e-6 kg m^2, against moments of order 1 N m) are left
    out and their indices appended to it."""
    exact = np.asarray(exact, np.float64)
    errs = []
    for fd in fds:
        scale = np.maximum(np.abs(fd).max(axis=1, keepdims=True), 1e-12 * np.abs(fd).max())
        with np.errstate(invalid="ignore", divide="ignore"):
            errs.append(np.nan_to_num(np.abs(exact - fd) / scale, nan=np.inf))
    best = np.argmin([e.max(axis=1) for e in errs], axis=0)
    worst = 0.0
    for r, b in enumerate(best):
        if lost is not None and all(not fd[r].any() for fd in fds) and exact[r].any():
            lost.append(r)
            continue
        worst = max(worst, float(errs[b][r].max()))
    return worst


def jacobian_check(core: Core, states, steps: dict, skip_lost: bool = False) -> dict:
    """Largest rowwise error of each block over `states` (x, xdot, u) at `steps`; with
    skip_lost, the rows lost in the residual's rounding left out (rowwise_error) and counted
    under "lost_rows" (per block, over the states)."""
    out = {"df/dx": 0.0, "df/dxdot": 0.0, "df/du": 0.0}
    lost = {k: [] for k in out}
    for x, xdot, u in states:
        x, xdot, u = core.arr(x), core.arr(xdot), core.arr(u)
        fx, fxd, fu = core.jacobians(x, xdot, u)
        dt = core.dtype
        for k, exact, fun, v, st in (("df/dx", fx, lambda v: core.residual(v, xdot, u), x, steps["x"]),
                                     ("df/dxdot", fxd, lambda v: core.residual(x, v, u), xdot, steps["xdot"]),
                                     ("df/du", fu, lambda v: core.residual(x, xdot, v), u, steps["u"])):
            fds = [_central(fun, v, e, dt) for e in st]
            out[k] = max(out[k], rowwise_error(exact, fds, lost[k] if skip_lost else None))
    if skip_lost:
        out["lost_rows"] = {k: len(v) for k, v in lost.items()}
    return out


def jacobians_against(core: Core, other: Core, states) -> dict:
    """Largest rowwise difference of core's exact Jacobians from other's at the same points
    (the points as core sees them, rounded to its precision)."""
    out = {"df/dx": 0.0, "df/dxdot": 0.0, "df/du": 0.0}
    for x, xdot, u in states:
        x, xdot, u = core.arr(x), core.arr(xdot), core.arr(u)
        a, b = core.jacobians(x, xdot, u), other.jacobians(x, xdot, u)
        for k, A, B in zip(out, a, b):
            out[k] = max(out[k], rowwise_error(A, [np.asarray(B, np.float64)]))
    return out


# ---- the study ---------------------------------------------------------------------------

# the bare-metal runs: (target, precision); each compared with the native build of its own
# precision (the same program, glibc's libm) and with the native double build
EMBEDDED_RUNS = (("native", "float64"), ("native", "float32"), ("cortex-m7", "float64"), ("cortex-m7", "float32"),
                 ("cortex-m4f", "float32"), ("cortex-m4f", "float64"))
# M4F-class parts: single issue, so CPI 1 is their best case; 2 assumed for float divides and
# square roots (14 cycles each on the Cortex-M4F) and memory; clocks of such parts (120 MHz:
# many M33s; 180 MHz: the fast M4Fs)
M4F_CPI_RANGE = (1.0, 2.0)
M4F_CLOCKS_HZ = (120e6, 180e6)
SCAN_H = tuple(float(v) for v in np.geomspace(1e-3, 1.4e-2, 15))


def _equilibria(d: Core, f: Core) -> dict:
    xd, itd, rd = d.static_equilibrium()
    xf, itf, rf = f.static_equilibrium()
    return {"float64": {"iterations": itd, "residual_Nm": rd}, "float32": {"iterations": itf, "residual_Nm": rf},
            "max_abs_dq_rad": float(np.abs(xf[: d.nq].astype(float) - xd[: d.nq]).max())}


def _paper_runs(d: Core, f: Core, ref: Reference, hs) -> list:
    out = []
    for h in hs:
        qd, ed = run_paper_test(d, h, ref.duration)
        qf, ef = run_paper_test(f, h, ref.duration)
        e = {"h": h, "float64_error": None if ed is None else ed.code, "float32_error": None if ef is None else ef.code}
        if ed is None and ef is None:
            r = ref.angles(h)
            e.update({"float32_vs_float64": angle_errors(qf, qd), "float64_vs_reference": angle_errors(qd, r),
                      "float32_vs_reference": angle_errors(qf, r)})
        out.append(e)
    return out


def _jacobians(spec: dict, d: Core, f: Core, n: int = 4, seed: int = 2) -> dict:
    from handsim.model import Model

    states = random_states(Model(spec), np.random.default_rng(seed), n)

    def finite(r):      # JSON: None where a row had no usable step (lost in float's rounding)
        return {k: (v if not isinstance(v, float) or np.isfinite(v) else None) for k, v in r.items()}

    return {"states": n, "seed": seed, "rtol_of_the_double_check": JACOBIAN_RTOL,
            "steps_double": DOUBLE_STEPS, "steps_float": FLOAT_STEPS,
            "float64_at_double_steps": finite(jacobian_check(d, states, DOUBLE_STEPS)),
            "float32_at_double_steps": finite(jacobian_check(f, states, DOUBLE_STEPS)),
            "float32_at_float_steps": finite(jacobian_check(f, states, FLOAT_STEPS, skip_lost=True)),
            "float32_exact_vs_float64_exact": finite(jacobians_against(f, d, states))}


def embedded_runs(spec: dict, out: Path, h: float, duration: float, solver_h: float, runs=EMBEDDED_RUNS,
                  progress=None) -> dict:
    """The example (the paper's test) of each (target, precision): footprint, stack,
    instructions per step and the angles against the native builds."""
    from handsim.embedded import report, stack
    from handsim.embedded.build import build
    from handsim.embedded.run import run
    from handsim.embedded.targets import TARGETS

    res, got = {}, {}
    for name, prec in runs:
        if progress:
            progress(f"{spec['name']} {name} {prec}")
        t = TARGETS[name]
        b = build(spec, t, Path(out) / f"{name}-{spec['name']}-{prec}", h, duration, precision=prec)
        r = run(b, t)
        got[name, prec] = r
        e = {"target": name, "precision": prec, "real_bytes": r.real_bytes, "steps": r.steps}
        if t.bare_metal:
            fp = report.footprint(b.program)
            sb = stack.bound([f for f in b.stack_files if f.suffix == ".ci"], "hs_step")
            ins = report.instructions(r)
            cpi, clocks = (M4F_CPI_RANGE, M4F_CLOCKS_HZ) if name == "cortex-m4f" else (report.CPI_RANGE,
                                                                                    report.CLOCKS_HZ[name])
            est = []
            for hz in clocks:
                lo, hi = (ins["mean"] * c / hz for c in cpi)
                est.append({"clock_hz": hz, "cpi_range": list(cpi), "step_us": [1e6 * lo, 1e6 * hi],
                            "real_time_factor": [solver_h / hi, solver_h / lo], "solver_h": solver_h})
            e.update({"flash_bytes": fp.flash_bytes, "static_ram_bytes": fp.static_ram_bytes,
                      "stack_high_water_bytes": r.stack_bytes, "stack_bound_hs_step_bytes": sb.bytes,
                      "instructions_per_step": ins, "estimates": est})
        for ref_prec in sorted({prec, "float64"}):
            base = got.get(("native", ref_prec))
            if base is not None and (name, prec) != ("native", ref_prec):
                c = report.compare(r, base)
                e[f"vs_native_{ref_prec}"] = {"max_abs_dq_rad": c.max_abs_dq_rad, "identical": c.identical}
        res[f"{name}/{prec}"] = e
    return res


def study(models=("hand24", "hand37"), h: float = 0.003, embedded_duration: float = 1.0,
          out: Path | None = None, embedded: bool = True, progress: bool = True) -> dict:
    """Everything the module's docstring lists, for each model: the JSON of
    docs/results/embedded_float32.json."""
    from tqdm import tqdm

    from handsim import limits
    from handsim.model import read_model_file

    out = Path(out) if out is not None else BUILD_DIR / "embedded"
    result = {"command": "python -m handsim.embedded --float32 --models " + ",".join(models)
                         + f" --h {h!r} --duration {embedded_duration!r}" + ("" if embedded else " --host-only"),
              "h": h, "paper_test_s": 4.0, "embedded_duration_s": embedded_duration,
              "stable_criterion": f"every step done and RMS against the stiff reference < {STABLE_RMS_DEG:g} deg "
                                  "(handsim.studies.sweep); largest stable h of a log grid over 1-20 ms, then "
                                  "8 bisections towards the first unstable grid point",
              "float32_flags": list(FLOAT32_FLAGS), "models": {}}
    bar = tqdm(total=len(models) * (6 + (len(EMBEDDED_RUNS) if embedded else 0)), desc="float32",
               disable=not progress)

    def tick(label):
        bar.set_postfix_str(label)
        bar.update(1)

    for name in models:
        spec, _ = read_model_file(name)
        solver_h = float(spec.get("solver", {}).get("h_default", limits.DEFAULT_SOLVER_H))
        d, f = Core(spec, "float64"), Core(spec, "float32")
        entry = {"solver_h": solver_h, "equilibrium": _equilibria(d, f)}
        tick(f"{name} reference")
        ref = Reference(spec, 4.0)
        tick(f"{name} paper test")
        entry["paper_test"] = _paper_runs(d, f, ref, sorted({h, solver_h}))
        tick(f"{name} scan")
        entry["scan"] = _paper_runs(d, f, ref, SCAN_H)
        tick(f"{name} stable step float64")
        entry["stable_step"] = {"float64": largest_stable_step(d, ref)}
        tick(f"{name} stable step float32")
        entry["stable_step"]["float32"] = largest_stable_step(f, ref)
        tick(f"{name} Jacobians")
        entry["jacobians"] = _jacobians(spec, d, f)
        if embedded:
            entry["embedded"] = embedded_runs(spec, out / "float32", h, embedded_duration, solver_h, progress=tick)
        result["models"][name] = entry
    bar.close()
    return result


def summary(result: dict) -> str:
    """The study's figures as the command prints them (docs/embedded.md shows them through
    handsim.embedded.float32_tables)."""
    lines = []
    for name, e in result["models"].items():
        eq = e["equilibrium"]
        lines.append(f"{name}: passive start residual {eq['float64']['residual_Nm']:.1e} N m (double, "
                     f"{eq['float64']['iterations']} iterations), {eq['float32']['residual_Nm']:.1e} N m (float, "
                     f"{eq['float32']['iterations']}); angles differ by {eq['max_abs_dq_rad']:.1e} rad")
        for p in e["paper_test"]:
            if "float32_vs_float64" not in p:
                lines.append(f"  h = {p['h'] * 1e3:g} ms: double error {p['float64_error']}, float error {p['float32_error']}")
                continue
            fd, dr, fr = p["float32_vs_float64"], p["float64_vs_reference"], p["float32_vs_reference"]
            lines.append(f"  paper test h = {p['h'] * 1e3:g} ms: float vs double RMS {fd['rms_deg']:.1e} deg, max "
                         f"{fd['max_deg']:.1e} deg; vs the stiff reference RMS {dr['rms_deg']:.3f} deg (double), "
                         f"{fr['rms_deg']:.3f} deg (float)")
        sc = [p for p in e["scan"] if "float32_vs_float64" in p]
        if sc:
            worst = max(sc, key=lambda p: p["float32_vs_float64"]["max_deg"])
            lines.append(f"  scan over {len(e['scan'])} h in 1-14 ms ({len(sc)} run in both): float vs double RMS "
                         f"{min(p['float32_vs_float64']['rms_deg'] for p in sc):.1e}-"
                         f"{max(p['float32_vs_float64']['rms_deg'] for p in sc):.1e} deg, largest difference "
                         f"{worst['float32_vs_float64']['max_deg']:.2g} deg at h = {worst['h'] * 1e3:.3g} ms")
        for prec, s in e["stable_step"].items():
            if s["max_stable_h"] is None:
                lines.append(f"  {prec}: no stable h on the grid")
                continue
            lines.append(f"  {prec}: largest stable h {s['max_stable_h'] * 1e3:.3f} ms (RMS {s['rms_at_max_stable_deg']:.2f} "
                         f"deg there); first unstable {s['first_unstable_h'] * 1e3:.3f} ms: {s['failure_at_first_unstable']}"
                         if s.get("first_unstable_h") else
                         f"  {prec}: stable over the whole grid (to {s['max_stable_h'] * 1e3:.3g} ms)")
        j = e["jacobians"]
        for k in ("float64_at_double_steps", "float32_at_double_steps", "float32_at_float_steps",
                  "float32_exact_vs_float64_exact"):
            lost = j[k].get("lost_rows")
            lines.append(f"  Jacobians {k}: " + ", ".join(f"{b} " + ("no usable step" if v is None else f"{v:.1e}")
                                                  for b, v in j[k].items() if b != "lost_rows")
                         + (" (rows lost in the residual's rounding, left out: "
                            + ", ".join(f"{b} {n}" for b, n in lost.items()) + ")" if lost else ""))
        for key, r in e.get("embedded", {}).items():
            if "instructions_per_step" not in r:
                continue
            ins = r["instructions_per_step"]["mean"]
            vs = "; ".join(f"vs native {p[10:]} {v['max_abs_dq_rad']:.1e} rad" + (" (bit for bit)" if v["identical"] else "")
                           for p, v in r.items() if p.startswith("vs_native_"))
            est = "; ".join(f"{x['step_us'][0]:.0f}-{x['step_us'][1]:.0f} us at {x['clock_hz'] / 1e6:.0f} MHz"
                            for x in r["estimates"])
            lines.append(f"  {key}: {ins / 1e3:.0f} k instructions per step ({est}), flash {r['flash_bytes'] / 1024:.0f} KB, "
                         f"static RAM {r['static_ram_bytes'] / 1024:.0f} KB, stack {r['stack_high_water_bytes'] / 1024:.1f} KB; {vs}")
    return "\n".join(lines)

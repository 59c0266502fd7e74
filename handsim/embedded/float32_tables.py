"""The single-precision study's figures as the docs page shows them (through ``handsim
readme-figures``), every number from its JSON (``python -m handsim.embedded --float32``)."""
from __future__ import annotations

TARGETS = (("cortex-m7/float64", "Cortex-M7, double"), ("cortex-m7/float32", "Cortex-M7, float"),
           ("cortex-m4f/float32", "Cortex-M4F, float"), ("cortex-m4f/float64", "Cortex-M4F, double (in software)"))


def _outcome(code) -> str:
    """A run's outcome: 'ran', or the core's error name for its code."""
    if code is None:
        return "ran"
    from handsim.limits import ERROR_CODE
    names = {v: k for k, v in ERROR_CODE.items()}
    return f"refused ({names.get(int(code), code)})"


def _models(res: dict) -> list[str]:
    return list(res["models"])


def passive_start(res: dict) -> str:
    parts = []
    for name, e in res["models"].items():
        eq = e["equilibrium"]
        parts.append(f"{name}: float {eq['float32']['residual_Nm']:.1e} N m in {eq['float32']['iterations']} Newton "
                     f"iterations (double {eq['float64']['residual_Nm']:.0e} N m in {eq['float64']['iterations']}), its "
                     f"angles {eq['max_abs_dq_rad']:.0e} rad from the double build's")
    return "**The passive start**: " + "; ".join(parts) + "."


def paper_table(res: dict) -> str:
    out = ["| model | h | float vs double: RMS / max | double vs reference (RMS) | float vs reference (RMS) |",
           "|---|---|---|---|---|"]
    for name, e in res["models"].items():
        for p in e["paper_test"]:
            h = f"{p['h'] * 1e3:g} ms" + (" (solver.h)" if abs(p["h"] - e["solver_h"]) < 1e-12 else "")
            if "float32_vs_float64" not in p:
                out.append(f"| {name} | {h} | double {_outcome(p['float64_error'])}, float "
                           f"{_outcome(p['float32_error'])} | | |")
                continue
            fd, dr, fr = p["float32_vs_float64"], p["float64_vs_reference"], p["float32_vs_reference"]
            out.append(f"| {name} | {h} | {fd['rms_deg']:.1e} deg / {fd['max_deg']:.2g} deg | {dr['rms_deg']:.3f} deg | "
                       f"{fr['rms_deg']:.3f} deg |")
    return "\n".join(out)


def steps(res: dict) -> str:
    """The scan over steps and the largest stable step, per model."""
    out = []
    for name, e in res["models"].items():
        sc = [p for p in e["scan"] if "float32_vs_float64" in p]
        refused = [p for p in e["scan"] if "float32_vs_float64" not in p]
        s = f"- {name}: of {len(e['scan'])} steps from {e['scan'][0]['h'] * 1e3:g} to {e['scan'][-1]['h'] * 1e3:g} ms, "
        if sc:
            worst = max(sc, key=lambda p: p["float32_vs_float64"]["max_deg"])
            small = [p for p in sc if p["h"] <= 0.004 + 1e-12]
            s += (f"{len(sc)} ran in both precisions; up to 4 ms the largest float-double difference is "
                  f"{max(p['float32_vs_float64']['max_deg'] for p in small):.2g} deg" if small else f"{len(sc)} ran in both")
            s += f", the largest of all {worst['float32_vs_float64']['max_deg']:.2g} deg at {worst['h'] * 1e3:.3g} ms"
        if refused:
            s += (f"; {len(refused)} refused (a diverged step) in "
                  + ("both" if all(p["float64_error"] and p["float32_error"] for p in refused) else "one or both")
                  + " builds (" + ", ".join(f"{p['h'] * 1e3:.3g}" for p in refused) + " ms)")
        st = []
        for prec, label in (("float64", "double"), ("float32", "float")):
            x = e["stable_step"][prec]
            if x["max_stable_h"] is None:
                st.append(f"{label} none")
            else:
                st.append(f"{label} {x['max_stable_h'] * 1e3:.3f} ms"
                          + (f" (first unstable {x['first_unstable_h'] * 1e3:.3f} ms)" if x.get("first_unstable_h") else ""))
        out.append(s + "; largest stable step " + ", ".join(st) + ".")
    return "\n".join(out)


def jacobian_table(res: dict) -> str:
    blocks = ("df/dx", "df/dxdot", "df/du")
    rows = (("float64_at_double_steps", "double, the check's steps"), ("float32_at_double_steps", "float, the same steps"),
            ("float32_at_float_steps", "float, steps for float"),
            ("float32_exact_vs_float64_exact", "float's exact Jacobians against double's, at the same points"))
    out = ["| | model | " + " | ".join(blocks) + " |", "|---|---|" + "---|" * len(blocks)]
    for key, label in rows:
        for name, e in res["models"].items():
            j = e["jacobians"][key]
            out.append(f"| {label} | {name} | " + " | ".join("no usable step" if j.get(b) is None else f"{j[b]:.1e}"
                                                        for b in blocks) + " |")
    return "\n".join(out)


def processors_table(res: dict) -> str:
    names = _models(res)
    out = [f"| target, precision ({' / '.join(names)}) | instructions per step | flash | static RAM | stack | "
           "estimated step | real-time factor at solver.h | angles vs this machine |", "|---|---|---|---|---|---|---|---|"]
    for key, label in TARGETS:
        runs = [res["models"][n]["embedded"].get(key) for n in names]
        if not all(r and "instructions_per_step" in r for r in runs):
            continue

        def each(f):
            return " / ".join(f(r) for r in runs)

        parts = []
        for i, e0 in enumerate(runs[0]["estimates"]):
            ms = max(r["estimates"][i]["step_us"][1] for r in runs) >= 1000.0
            scale, unit = (1e3, "ms") if ms else (1.0, "us")
            parts.append(" / ".join("%.3g-%.3g" % (r["estimates"][i]["step_us"][0] / scale,
                                                   r["estimates"][i]["step_us"][1] / scale) for r in runs)
                         + f" {unit} at {e0['clock_hz'] / 1e6:.0f} MHz")
        est = "; ".join(parts)
        rtf = "; ".join(" / ".join(f"{r['estimates'][i]['real_time_factor'][0]:.2g}-{r['estimates'][i]['real_time_factor'][1]:.2g}x"
                                   for r in runs) + f" at {runs[0]['estimates'][i]['clock_hz'] / 1e6:.0f} MHz"
                        for i in range(len(runs[0]["estimates"])))
        vs = []
        for other in ("float32", "float64"):
            k = f"vs_native_{other}"
            if all(k in r for r in runs):
                vs.append(("bit for bit the " + other.replace("float32", "float").replace("float64", "double")
                           + " build here") if all(r[k]["identical"] for r in runs) else
                          each(lambda r: f"{r[k]['max_abs_dq_rad']:.1e}") + " rad from the "
                          + other.replace("float32", "float").replace("float64", "double") + " build here")
        ins = each(lambda r: "%.0f k" % (r["instructions_per_step"]["mean"] / 1e3))
        flash = each(lambda r: "%.0f" % (r["flash_bytes"] / 1024))
        ram = each(lambda r: "%.0f" % (r["static_ram_bytes"] / 1024))
        stk = each(lambda r: "%.1f" % (r["stack_high_water_bytes"] / 1024))
        out.append(f"| {label} | {ins} | {flash} KB | {ram} KB | {stk} KB | {est} | {rtf} | {'; '.join(vs)} |")
    return "\n".join(out)

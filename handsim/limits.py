"""The core's fixed sizes, its step-splitting rule, the fingertip names and the error codes:
one table for the C core, the FMI glue, the Python binding and the analysis.

The C side gets them from the header this module writes (`hs_limits.h`, generated at build
time next to the model tables, like them never edited by hand); Python imports them from
here. `python -m handsim.limits` prints the header."""
from __future__ import annotations

import sys

# Sizes fixed at compile time, so that one instance of the core is one flat struct.
SIZES = {
    "HS_MAX_DOF": (32, "hinge DoFs (links) of one model"),
    "HS_MAX_MUS": (64, "muscles of one model"),
    "HS_MAX_CROSS": (10, "DoFs crossed by one muscle"),
    "HS_MAX_FACTORS": (6, "variables in one term of a path polynomial"),
    "HS_MAX_EXP": (6, "largest exponent in a path polynomial"),
    "HS_MAX_HALVINGS": (8, "deepest subdivision of one step the core accepts"),
    "HS_MAX_ELEMENTS": (64, "passive elastic elements (ligaments, extensor-apparatus bands) of one model"),
    "HS_MAX_ELEM_CROSS": (3, "DoFs crossed by one passive element"),
}
MAX_DOF, MAX_MUS, MAX_CROSS, MAX_FACTORS, MAX_EXP, MAX_HALVINGS, MAX_ELEMENTS, MAX_ELEM_CROSS = (
    v for v, _ in SIZES.values())

# Step subdivision: a step that moves a joint or a contraction state by more than this has
# left the region one linearisation describes (a tendon going slack, a joint reaching its
# limit within the step) and is redone as two half steps.
SPLIT_DQ = 0.1        # rad
SPLIT_DS = 0.1        # optimal fibre lengths
FMU_HALVINGS = 6      # the FMU's solver.subdivide = true: split at most this deep
# The bounds of a plausible state: the stepper rejects a step whose new state leaves them
# (HS_ERR_DIVERGED), and the FMU refuses a serialized state outside them.
PLAUSIBLE = {
    "HS_PLAUSIBLE_Q_MARGIN": (3.0, "rad beyond either end of a joint's range"),
    "HS_PLAUSIBLE_QD": (1e4, "rad/s: largest |joint velocity|"),
    "HS_PLAUSIBLE_S_MAX": (10.0, "contraction states lie in (0, this)"),
    "HS_PLAUSIBLE_A_MIN": (-1.0, "activations lie in [this, HS_PLAUSIBLE_A_MAX]"),
    "HS_PLAUSIBLE_A_MAX": (2.0, "(the linearised step may overshoot [0, 1] a little)"),
    "HS_PLAUSIBLE_REFLEX": (1e3, "largest |reflex state| (an excitation, a fibre length, a force in F_max)"),
    "HS_PLAUSIBLE_SRS": (20.0, "short-range stiffness references (fibre lengths, L_CEopt) lie in (0, this)"),
}

# Stretch reflexes (hs_reflex.c): per muscle, excitation = sat(command + z), z the last of
# REFLEX_STAGES first-order lags (delay / REFLEX_STAGES each) of the sensed signal
#   y = gain_length (s - r_s) + gain_velocity ds/dt - gain_force (F/F_max - r_F),
# r_s, r_F following s and F/F_max through a first-order filter of t_ref. One table for the
# core's checks, the FMU's reflex.* parameters and the Python API: (name, start, min, max,
# unit, what it is). Gains 0 (the default) switch the reflex off: the plain model, bit for bit.
REFLEX_STAGES = 4
REFLEX_PARAMETERS = (
    ("gain_length", 0.0, 0.0, 100.0, "1",
     "spindle length gain: excitation per optimal fibre length of stretch beyond the reference"),
    ("gain_velocity", 0.0, 0.0, 10.0, "s",
     "spindle velocity gain: excitation per optimal fibre length per second of lengthening"),
    ("gain_force", 0.0, -10.0, 10.0, "1",
     "tendon-organ gain: excitation removed per F_max of tension above the reference "
     "(> 0 autogenic inhibition, < 0 positive force feedback)"),
    ("delay", 0.025, 0.001, 0.2, "s",
     "loop delay (mean delay of the lag chain); hand short-latency stretch reflexes ~0.025-0.03 s, "
     "shorter values are for analysis only"),
    ("t_ref", 0.5, 0.01, 1000.0, "s",
     "time constant of the filter the length and force references follow (slow: the reflex resists "
     "perturbations, not voluntary motion, which the reference follows)"),
)
REFLEX_NAMES = tuple(p[0] for p in REFLEX_PARAMETERS)
REFLEX_DEFAULTS = {p[0]: p[1] for p in REFLEX_PARAMETERS}
REFLEX_RANGES = {p[0]: (p[2], p[3]) for p in REFLEX_PARAMETERS}
# The reflex's excitation is command + reflex signal, saturated C1-smoothly: exactly the
# identity on [0, 1] (a command alone is never changed), bending over this width outside to
# the floor -width/2 and the ceiling 1 + width/2 (the activation rate of eq 3 stays positive).
REFLEX_SATURATION_WIDTH = 0.02

# Muscle short-range stiffness (hs_srs.c; off by default): per muscle, a force in parallel with
# the contractile element, in units of F_max,
#   F_srs = stiffness * a * F1(L_CE) * phi(L_CE - l_ref),
# a F1 the active isometric force (activation times the force-length factor), L_CE and l_ref
# in optimal fibre lengths, phi the stretch limited at +critical_stretch (lengthening) and at
# -min(critical_stretch, 1/stiffness) (shortening: a release takes at most the active force
# away; ours, an assumption), C1 over SRS_SMOOTHING times the smaller limit on either side of each; l_ref follows
# L_CE through a first-order filter of t_ref. One table for the core's checks, the FMU's
# muscle.srs_* parameters and the Python API: (name, start, min, max, unit, what it is).
# Sources of the start values (the primary full texts were not readable here; each number was
# checked against the quotation in a stored secondary literature summary, as noted):
# - stiffness 280: De Groote, Allen & Ting 2017, J Biomech 55:71-77 (doi 10.1016/j.jbiomech.
#   2017.02.008, https://pmc.ncbi.nlm.nih.gov/articles/PMC5436583: title, volume, pages and its
#   "dynamic model of muscle short-range stiffness to augment a Hill-type muscle model" read
#   there), F_SRS = gamma F_M0 a f_L(l) dl for 0 < dl < delta, "gamma = 280", which "is about ten
#   times higher" than Cui et al.'s whole-muscle value (the summary's quotation). Cui, Perreault,
#   Maas & Sandercock 2008, J Biomech 41:1945-1952 (https://pmc.ncbi.nlm.nih.gov/articles/
#   PMC2488157: its abstract read there: "a force-dependent active stiffness connected in series
#   with a constant passive stiffness"): K_M = gamma P / l_F with gamma = 23.4 +- 2.4 for whole
#   feline muscle-tendon units (the summary's quotation). With the model's own compliant tendon
#   in series, the fibre-level 280 is the consistent value; 23.4 is in range for a lumped one.
# - critical_stretch 5.7e-3: De Groote et al. 2017 (the summary's quotation: "delta = 5.7 x
#   10^-3", Getz, Cooke & Lehman 1998's critical stretch of 7.7 nm per half-sarcomere on a
#   1.35 um half-sarcomere; checked: 7.7 / 1350 = 5.70e-3). De Groote hold the force at
#   gamma F_M0 a f_L delta beyond delta (our plateau) and set it 0 in shortening; here the law is
#   two-sided (Cui et al.'s abstract-level statement that the initial response to "short, quick
#   stretches or releases" is linear: https://pmc.ncbi.nlm.nih.gov/articles/PMC2488157), so that
#   the element has its stiffness at rest, where a linearisation sees it.
# - t_ref 1.0 s: ours, an approximation: De Groote's reference is the fibre length at the
#   perturbation's onset, held over the response (no time constant). A filter of about 1 s
#   follows the recovery of short-range stiffness after a stretch, "recovery runs at about 1/s"
#   (Campbell & Moss 2000, J Physiol 525:531-548, as the same summary quotes it; not checked in
#   the primary text), and is slow against a perturbation (the element resists it) and fast
#   against holding a posture (it carries no force at rest).
# - SRS_SMOOTHING 0.25: ours (no source): the width of the C1 blends, so that the Jacobian is
#   continuous; the law is exactly linear up to 0.75 critical_stretch and exactly flat beyond
#   1.25 critical_stretch.
# Off (muscle.srs false, the default): the plain model, bit for bit.
SRS_PARAMETERS = (
    ("stiffness", 280.0, 0.0, 1000.0, "1",
     "short-range stiffness per unit active force: F_max per optimal fibre length of stretch, per unit "
     "a F1 (De Groote et al. 2017: 280; Cui et al. 2008's whole-muscle value 23.4)"),
    ("critical_stretch", 5.7e-3, 1e-4, 0.05, "1",
     "stretch (optimal fibre lengths) beyond which the element yields: its force stays at the plateau "
     "(De Groote et al. 2017: 5.7e-3)"),
    ("t_ref", 1.0, 0.001, 1000.0, "s",
     "time constant of the filter the element's reference length follows the fibre through (ours, "
     "approximate: the ~1 s recovery of short-range stiffness)"),
)
SRS_NAMES = tuple(p[0] for p in SRS_PARAMETERS)
SRS_DEFAULTS = {p[0]: p[1] for p in SRS_PARAMETERS}
SRS_RANGES = {p[0]: (p[2], p[3]) for p in SRS_PARAMETERS}
SRS_SMOOTHING = 0.25

# The fingertips that can take an external force, in the order of the core's tip index.
FINGERTIPS = ("thumb", "index", "middle", "ring", "little")
AXES = ("x", "y", "z")        # components of a tip force or position, base frame

# The core's return codes: (C name, value, what it means).
ERRORS = (
    ("HS_OK", 0, "no error"),
    ("HS_ERR_MODEL", -1, "the model tables are inconsistent"),
    ("HS_ERR_NONFINITE", -2, "a non-finite number in the input or the result"),
    ("HS_ERR_SINGULAR", -3, "the step's linear system is singular"),
    ("HS_ERR_RANGE", -4, "an argument outside its domain (h <= 0, a contraction state <= 0, a tip index, ...)"),
    ("HS_ERR_NOCONVERGE", -5, "an iterative solve did not converge"),
    ("HS_ERR_DIVERGED", -6, "the step diverged: the new state left any physiological range"),
)
ERROR_CODE = {name: code for name, code, _ in ERRORS}


def error_text(code: int) -> str:
    """What a core return code means."""
    for _, c, text in ERRORS:
        if c == code:
            return text
    return "unknown error"


def c_string(s: str) -> str:
    if any(c in s for c in '"\\\n') or not s.isprintable():
        raise ValueError(f"{s!r} cannot be written as a C string")
    return f'"{s}"'


def header(max_mus: int | None = None) -> str:
    """The C header hs_limits.h. `max_mus` raises HS_MAX_MUS (the benchmark's scaling
    models have more muscles than the product's bound)."""
    sizes = dict(SIZES)
    if max_mus is not None:
        sizes["HS_MAX_MUS"] = (int(max_mus), SIZES["HS_MAX_MUS"][1])
    width = max(len(n) for n in [*sizes, *ERROR_CODE]) + 1
    out = ["/* Generated by handsim.limits: do not edit. The core's sizes, step-splitting rule,",
           " * fingertips and return codes. */",
           "#ifndef HS_LIMITS_H", "#define HS_LIMITS_H", ""]
    out += [f"#define {n:<{width}}{v}  /* {text} */" for n, (v, text) in sizes.items()]
    out += ["", f"#define {'HS_NTIP':<{width}}{len(FINGERTIPS)}  /* fingertips: "
            f"{', '.join(f'{i} {t}' for i, t in enumerate(FINGERTIPS))} */",
            f"#define {'HS_SPLIT_DQ':<{width}}{SPLIT_DQ!r}  /* rad: a step moving a joint further is split */",
            f"#define {'HS_SPLIT_DS':<{width}}{SPLIT_DS!r}  /* optimal fibre lengths, likewise */",
            f"#define {'HS_FMU_HALVINGS':<{width}}{FMU_HALVINGS}  /* the FMU's solver.subdivide depth */", "",
            "/* a state no hand can reach: a step ending outside these has diverged */",
            *[f"#define {n} {v!r}  /* {text} */" for n, (v, text) in PLAUSIBLE.items()], "",
            f"#define {'HS_REFLEX_STAGES':<{width}}{REFLEX_STAGES}  /* lag stages of the reflex delay */",
            f"#define {'HS_REFLEX_NPAR':<{width}}{len(REFLEX_PARAMETERS)}  /* reflex parameters, in this order: */",
            f"#define {'HS_REFLEX_SAT_WIDTH':<{width}} {REFLEX_SATURATION_WIDTH!r}  /* excitation saturation width */"]
    for k, (name, start, lo, hi, unit, _) in enumerate(REFLEX_PARAMETERS):
        up = name.upper()
        out += [f"#define HS_REFLEX_{up} {k}",
                f"#define HS_REFLEX_{up}_START {start!r}",
                f"#define HS_REFLEX_{up}_MIN {lo!r}",
                f"#define HS_REFLEX_{up}_MAX {hi!r}  /* {unit} */"]
    out += ["static const char *const hs_reflex_names[HS_REFLEX_NPAR] = {",
            *[f"    {c_string(p[0])}," for p in REFLEX_PARAMETERS], "};",
            f"static const double hs_reflex_min[HS_REFLEX_NPAR] = {{{', '.join(repr(p[2]) for p in REFLEX_PARAMETERS)}}};",
            f"static const double hs_reflex_max[HS_REFLEX_NPAR] = {{{', '.join(repr(p[3]) for p in REFLEX_PARAMETERS)}}};",
            f"static const double hs_reflex_start[HS_REFLEX_NPAR] = {{{', '.join(repr(p[1]) for p in REFLEX_PARAMETERS)}}};",
            ""]
    out += [f"#define {'HS_SRS_NPAR':<{width}}{len(SRS_PARAMETERS)}  /* short-range stiffness parameters: */",
            f"#define {'HS_SRS_SMOOTHING':<{width}}{SRS_SMOOTHING!r}  /* blend half-width / the smaller limit */"]
    for k, (name, start, lo, hi, unit, _) in enumerate(SRS_PARAMETERS):
        up = name.upper()
        out += [f"#define HS_SRS_{up} {k}",
                f"#define HS_SRS_{up}_START {start!r}",
                f"#define HS_SRS_{up}_MIN {lo!r}",
                f"#define HS_SRS_{up}_MAX {hi!r}  /* {unit} */"]
    out += ["static const char *const hs_srs_names[HS_SRS_NPAR] = {",
            *[f"    {c_string(p[0])}," for p in SRS_PARAMETERS], "};",
            f"static const double hs_srs_min[HS_SRS_NPAR] = {{{', '.join(repr(p[2]) for p in SRS_PARAMETERS)}}};",
            f"static const double hs_srs_max[HS_SRS_NPAR] = {{{', '.join(repr(p[3]) for p in SRS_PARAMETERS)}}};",
            f"static const double hs_srs_start[HS_SRS_NPAR] = {{{', '.join(repr(p[1]) for p in SRS_PARAMETERS)}}};",
            ""]
    out += [f"#define {n:<{width}}{'(%d)' % c if c < 0 else c}  /* {text} */" for n, c, text in ERRORS]
    out += ["", "/* What a return code means (for messages). */",
            "static inline const char *hs_error_string(int code) {", "    switch (code) {"]
    out += [f"    case {n}: return {c_string(text)};" for n, _, text in ERRORS]
    out += ["    default: return \"unknown error\";", "    }", "}", "",
            "#endif", ""]
    return "\n".join(out)


def main(argv=None) -> int:
    sys.stdout.write(header())
    return 0


# the FMU's limits (its variables' min/max, checks in the glue: hs_fmu_config.h)
MAX_SOLVER_H = 0.05          # s: the largest internal step the FMU accepts
STRENGTH_RANGE = (0.01, 10.0)  # strength factors: from all but paralysed to beyond any training
Q0_MARGIN = 0.1             # rad: a start angle may lie this far outside its joint's range, where the
                            # range's limit spring acts (500 N m/rad^2 x 0.1^2 = 5 N m: no equilibrium lies further)
MIN_SOLVER_H = 1e-5          # s: the smallest (100 000 steps per simulated second, still ~1x real time)
TIME_TOLERANCE = 1e-9        # relative: doStep's time must match the FMU's within this
MAX_INTERNAL_STEPS = 100_000    # per doStep (about 1.5 s of CPU): a longer doStep is refused, it would hang the master

# The FMU's internal step. A model file's solver.h_default is the one measured for that model
# (the derivation writes it from MEASURED_SOLVER_H: the largest h up to which the paper's test
# through the FMU stays within 0.5 deg RMS of the stiff reference, `handsim choose-step`);
# DEFAULT_SOLVER_H is used for a model file without one (hand37, structure variants): an
# earlier measurement on hand24 (0.12 deg at 3 ms, 0.44 at 6 ms, 0.53 at 7 ms); on the hand37 of
# calibrated strength and tendons choose-step gives 0.32 deg at 6 ms (7 ms: 0.47, 8 ms: 2.64).
DEFAULT_SOLVER_H = 6e-3
MEASURED_SOLVER_H = {
    "hand24": (9e-3, "handsim choose-step (calibrated strength and tendons): RMS error of the paper's test through "
                     "the FMU against the stiff reference 0.13 deg at 3 ms, 0.18 at 4 ms, 0.26 at 6 ms, 0.43 at 8 ms, "
                     "0.496 at 9 ms, 1.99 at 10 ms; 9 ms: the largest h with every step up to it within 0.5 deg"),
    # the paper's variant (handsim.model.file.paper_variant takes its own, not its base's)
    "hand24-paper": (7e-3, "handsim choose-step --model hand24-paper: RMS error of the paper's test through the FMU "
                           "against the stiff reference 0.18 deg at 3 ms, 0.35 at 6 ms, 0.48 at 7 ms, 6.83 at 8 ms, "
                           "7.09 at 9 ms; 7 ms: the largest h with every step up to it within 0.5 deg"),
}

if __name__ == "__main__":
    sys.exit(main())

"""The `handsim` command: one subcommand per job users run.

    handsim derive | fmu | paper | bench | view | replay | stream | ...  [options]

Each subcommand is the `main(argv)` of one module, which also runs as
`python -m handsim.<module>`; `handsim <job> --help` shows its options. The table below is
the one list of jobs: a new job adds a row here and a `main` in its module."""
from __future__ import annotations

import importlib
import sys

# subcommand -> (module whose main(argv) runs it, one-line description)
JOBS = {
    "derive": ("handsim.derive.__main__", "derive the model JSON from myo-sim (handsim/data/<model>.json)"),
    "fmu": ("handsim.fmu.cli", "build the FMI 2.0 (or, with --fmi 3, 3.0) co-simulation FMU of a model"),
    "paper": ("handsim.paper.__main__", "reproduce the paper: figures, tables, report.md, results.json"),
    "bench": ("handsim.bench.cli", "measure the step, the FMU and the peers; print the table"),
    "view": ("handsim.viewer.__main__", "serve the browser viewer on localhost"),
    "choose-step": ("handsim.studies.choose_step", "the FMU's solver.h against the stiff reference"),
    "readme-figures": ("handsim.readme_figures", "write (or --check) the README's result tables"),
    "replay": ("handsim.emg.replay", "EMG recording (CSV, EDF/BDF, C3D) -> joint angles (.mot, .sto, CSV, plots)"),
    "stream": ("handsim.emg.stream", "EMG from a Lab Streaming Layer stream -> the hand -> an LSL motion stream"),
    "calibrate": ("handsim.emg.calibrate", "rest and MVC trials (live LSL or files) -> the channel map's calibration"),
    "emg-synth": ("handsim.emg.synth", "synthetic EMG (clearly labelled) over LSL or to a file"),
    "bench-stream": ("handsim.bench.stream", "streaming latency and cost per chunk"),
    "export-osim": ("handsim.opensim.export", "the model as an OpenSim .osim with bone meshes"),
    "osim-motion": ("handsim.opensim.motion", "the paper's test as an OpenSim .mot for the exported model"),
    "bench-opensim": ("handsim.bench.opensim", "OpenSim beside handsim on the paper's test"),
    "strength": ("handsim.studies.strength", "maximum isometric wrist moments and fingertip forces against human data"),
    "strength-calibration": ("handsim.studies.strength_calibration", "the specific tension that gives a human wrist, tendons derived again"),
    "passive-start": ("handsim.studies.passive_start", "where the passive start lies and how far it moved from q_pep"),
    "tendon-slack": ("handsim.studies.tendon_slack", "tendon slack calibrated to a resting tension: rest posture, tenodesis, joint fits"),
    "platforms": ("handsim.fmu.platforms", "the platforms build_fmu.py --platforms builds for"),
    "check-fmu": ("handsim.fmu.binaries", "check an FMU's binaries: format, exports, oldest OS, fmpy's validator"),
    "cross-check": ("handsim.fmu.cross_check", "the paper's test through the ARM builds under qemu-user"),
    "controller-fmu": ("handsim.ssp.controller_fmu", "build the posture controller FMU (HandPD.fmu: LQR or PD)"),
    "sensitivity": ("handsim.studies.sensitivity.__main__", "global sensitivity of the equilibria's stability (Dask, SALib)"),
    "ssp-example": ("handsim.ssp.example", "HandSim + HandPD as an SSP system, run in ecos and fmpy, compared"),
    "hand-function": ("handsim.studies.hand_function", "tenodesis, power grip and lateral pinch (McFarland et al. 2023) beside ARMS and MyoHand"),
    "srs": ("handsim.studies.srs", "muscle short-range stiffness off and on: stability, the fingertip pulse, the step's cost"),
    "damping": ("handsim.studies.damping", "how the joints' damping sets each equilibrium's instability, at its own state"),
    "srs-stiffness": ("handsim.studies.srs_stiffness", "joint stiffness with short-range stiffness against human values; its yield"),
    "embedded": ("handsim.embedded.__main__", "the core for Cortex-M7 (bare metal) and Cortex-A53, run under qemu"),
    "operator": ("handsim.operator.__main__", "a simulated operator runs the TAC test on the FMU; --study: every variant against delay"),
}


def usage() -> str:
    width = max(map(len, JOBS))
    rows = "\n".join(f"  {name:<{width}}  {text}" for name, (_, text) in JOBS.items())
    return f"usage: handsim <job> [options]   (handsim <job> --help for its options; handsim --version)\n\njobs:\n{rows}\n"


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "--version":
        from handsim import __version__
        print(f"handsim {__version__}")
        return 0
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0 if argv else 2
    job, rest = argv[0], argv[1:]
    if job not in JOBS:
        print(f"handsim: unknown job {job!r}\n\n{usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(JOBS[job][0])
    return int(module.main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())

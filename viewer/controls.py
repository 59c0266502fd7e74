"""The GUI panel: simulation buttons, speed, readouts, posture presets, excitation
sliders (grouped by the muscles' names), fingertip force, activations.

Every element is server-wide (viser's server.gui), so every open tab shows and drives
the same simulation. Callbacks only call the simulation's thread-safe setters; the
periodic refresh() (from the app's loop) and show_stability()/show_plot() (from the
stability thread) write the readouts. Readouts are "Label: value unit" lines, stable
enough to be read back from the page.
"""
from __future__ import annotations

import numpy as np

from .names import digit_dofs, muscle_groups
from .readouts import AT_REST_DEG_S
from .simulation import COMM_STEP, SPEEDS

LOCAL_NOTE = ("Linearization at the current state. At an equilibrium these are the paper's "
              "eigenvalues (eq 9-10); away from an equilibrium this linearization is only local: it "
              "describes the motion near the current state for a short time.")
PATHS_NOTE = ("Muscle paths are not drawn: the model gives each muscle's length as a polynomial of "
              "the joint angles (eq 5), without path points. Activations are shown here as bars.")
TIP_RANGE = 20.0   # N


def _lines(*lines: str) -> str:
    return "  \n".join(lines)


def _fmt(v: float, unit: str, digits: int = 3) -> str:
    if not np.isfinite(v):
        return "inf" if v > 0 else "n/a"
    return f"{v:.{digits}g} {unit}".strip()


class Controls:
    def __init__(self, server, model, sim, presets, fmu_name: str):
        self.server, self.model, self.sim, self.presets = server, model, sim, presets
        self._last_u_rev = -1
        self._last_act = None
        self._preset_message = ""
        gui = server.gui
        gui.configure_theme(control_width="large", show_logo=False, dark_mode=False)
        gui.set_panel_label(f"handsim: {model.name}")
        gui.add_markdown(f"**{model.name}**: {model.nq} DoF, {model.nmus} muscles, stepped by `{fmu_name}` "
                         "through FMI 2.0 co-simulation. Base frame: z up along the forearm, x anterior.")

        # --- simulation -------------------------------------------------------------
        with gui.add_folder("Simulation"):
            self.run = gui.add_button_group("Run", ("Play", "Pause", "Reset"),
                                            hint="the one simulation every open tab shares; Reset: back to rest "
                                                 "at the start posture, time 0 (excitations kept)")
            self.excite = gui.add_button_group("Excitations", ("All to zero", "Paper test"),
                                               hint="Paper test: reset, then every excitation 0 -> 1 over 0.2 s, "
                                                    "held to 1 s, then 0 (paper section 2.2)")
            self.speed = gui.add_dropdown("Speed", tuple(SPEEDS), initial_value="real time")
            self.status = gui.add_markdown("Status: starting")
            self.timing = gui.add_markdown("Simulated time: 0.00 s")

        # --- readouts ---------------------------------------------------------------
        with gui.add_folder("Stability"):
            self.stability = gui.add_markdown("MRE: (computing)")
            self.eig_image = gui.add_image(np.full((270, 340, 3), 255, np.uint8), format="png")
            gui.add_markdown(f"*{LOCAL_NOTE}*")
        self.digits = digit_dofs(model.dof_names)
        with gui.add_folder("Joint angles"):
            names = tuple(self.digits)
            self.digit = gui.add_dropdown("Digit", names, initial_value="middle" if "middle" in names else names[0])
            self.angles = gui.add_markdown("")

        # --- presets ----------------------------------------------------------------
        with gui.add_folder("Posture presets"):
            self.preset_status = gui.add_markdown("")
            self.preset_groups = {}
            if presets.postures:
                for effort, label in (("min", "Min effort"), ("max", "Max effort")):
                    g = gui.add_button_group(label, tuple(presets.postures),
                                             hint=f"start at the {label.lower()} equilibrium of the posture (paused)")
                    g.on_click(self._preset_handler(effort))
                    self.preset_groups[effort] = g
            gui.add_markdown("*A preset sets the excitations and the state to the equilibrium "
                             "(paper eq 8) of the posture, then pauses.*")

        # --- excitations ------------------------------------------------------------
        index = {n: i for i, n in enumerate(model.muscle_names)}
        order = [None] * model.nmus
        with gui.add_folder("Excitations"):
            for group, muscles in muscle_groups(model.muscle_names).items():
                with gui.add_folder(group.capitalize(), expand_by_default=True):
                    for name in muscles:
                        s = gui.add_slider(name, min=0.0, max=1.0, step=0.001, initial_value=0.0,
                                           hint=f"excitation of {name} (0 to 1)")
                        s.on_update(self._slider_handler(index[name]))
                        order[index[name]] = s
        self.sliders = order                 # in model order

        # --- fingertip force --------------------------------------------------------
        tips = tuple(sim.fmu.tips)
        with gui.add_folder("Fingertip force", expand_by_default=False):
            if tips:
                self.tip = gui.add_dropdown("Fingertip", tips, initial_value="index" if "index" in tips else tips[0])
                self.tip_xyz = [gui.add_slider(f"F{a} (N)", min=-TIP_RANGE, max=TIP_RANGE, step=0.1, initial_value=0.0)
                                for a in "xyz"]
                self.tip_zero = gui.add_button("Zero force")
                gui.add_markdown("*Base frame: x anterior, y to the left, z up along the forearm. "
                                 "The red line ends at the fingertip.*")
                for h in [self.tip, *self.tip_xyz]:
                    h.on_update(lambda _e: self._apply_tip())
                self.tip_zero.on_click(lambda _e: self._zero_tip())
            else:
                self.tip, self.tip_xyz = None, []
                gui.add_markdown("This FMU has no fingertip-force inputs.")

        with gui.add_folder("Activations", expand_by_default=False):
            self.activations = gui.add_markdown("")
            gui.add_markdown(f"*{PATHS_NOTE}*")

        self.run.on_click(self._on_run)
        self.excite.on_click(self._on_excite)
        self.speed.on_update(lambda e: sim.set_speed(SPEEDS[e.target.value]))

    # --- callbacks -------------------------------------------------------------------
    def _slider_handler(self, i: int):
        def handler(event):
            if event.client is None:        # set by refresh() to follow the simulation
                return
            self.sim.set_excitation(i, event.target.value)
        return handler

    def _preset_handler(self, effort: str):
        def handler(event):
            posture = event.target.value
            eq = self.presets.get(posture, effort)
            if eq is None:
                self._preset_message = (f"Posture {posture}, {effort} effort: not available yet "
                                        f"({self.presets.status})")
                return
            self._preset_message = ""
            self.sim.start_at(eq["x"], eq["u"], f"posture {posture}, {effort} effort")
        return handler

    def _on_run(self, event):
        what = event.target.value
        if what == "Reset":
            self.sim.reset()
        else:
            self.sim.play(what == "Play")

    def _on_excite(self, event):
        if event.target.value == "Paper test":
            self.sim.paper_test()
        else:
            self.sim.set_excitations(np.zeros(self.model.nmus))

    def _apply_tip(self):
        if self.tip is None:
            return
        k = self.sim.fmu.tips.index(self.tip.value)
        self.sim.set_tip_force(k, [h.value for h in self.tip_xyz])

    def _zero_tip(self):
        for h in self.tip_xyz:
            h.value = 0.0
        self._apply_tip()

    def tip_force(self):
        """(fingertip name, force (3,)) in effect, for the scene."""
        if self.tip is None:
            return None, None
        return self.tip.value, np.array([h.value for h in self.tip_xyz])

    # --- periodic updates ----------------------------------------------------------
    def refresh(self, snap):
        """Time, status, angles, activations, presets; sliders follow the simulation when
        it set the excitations itself (paper test, preset, all to zero)."""
        if snap.error:
            status = (f"Status: FMU error, paused at the last good state (t = {snap.t:.3f} s). "
                      f"Press Play to retry from there or Reset to start over. FMU message: {snap.error}")
        elif snap.paper_test is not None:
            status = f"Status: paper test running, {snap.paper_test:.2f} s of 4 s"
        else:
            status = "Status: running" if snap.playing else "Status: paused"
            if snap.note:
                status += f" ({snap.note})"
        if self.status.content != status:
            self.status.content = status
        self._set(self.timing, _lines(f"Simulated time: {snap.t:.2f} s",
                                      f"Real-time factor: {snap.rtf:.2f}",
                                      f"doStep: {snap.step_ms:.2f} ms wall time per "
                                      f"{1000 * COMM_STEP:.0f} ms simulated"))
        idx = self.digits.get(self.digit.value, [])
        self._set(self.angles, _lines(*[f"{self.model.dof_names[i]}: {np.degrees(snap.q[i]):.1f}°" for i in idx]))
        if snap.u_rev != self._last_u_rev:
            self._last_u_rev = snap.u_rev
            for s, v in zip(self.sliders, snap.u):
                s.value = round(float(v), 6)
        act = np.round(snap.activation, 2)
        if self._last_act is None or np.any(act != self._last_act):
            self._last_act = act
            rows = [f"{n:<5} {'#' * int(round(20 * a)):<20} {a:4.2f}" for n, a in zip(self.model.muscle_names, act)]
            self.activations.content = "```\n" + "\n".join(rows) + "\n```"
        p = self.presets
        if not p.postures:
            text = "Presets: this model has no named postures."
        elif p.ready:
            text = "Presets: ready"
        else:
            text = f"Presets: {p.status} (equilibria are computed once in the background and cached)"
        if self._preset_message:
            text += "  \n" + self._preset_message
        if self.preset_status.content != text:
            self.preset_status.content = text

    def show_stability(self, r):
        if r.error:
            text = _lines(f"MRE: n/a ({r.error})", LOCAL_NOTE)
        else:
            dom = ", ".join(f"{d} {100 * w:.0f}%" for d, w in r.dominant)
            rest = ("at rest (near an equilibrium)" if r.max_speed_deg_s < AT_REST_DEG_S
                    else "moving: the linearization is only local")
            text = _lines(f"MRE: {r.mre:.3f} 1/s",
                          f"Time constant: {_fmt(r.time_constant, 's') if r.mre > 0 else 'none (no unstable mode)'}",
                          f"Unstable eigenvalues: {r.n_unstable}",
                          f"Most unstable mode: {dom or 'n/a'}",
                          f"State: {rest}, at t = {r.t:.2f} s (max joint speed {r.max_speed_deg_s:.1f} °/s)")
        self._set(self.stability, text)

    @staticmethod
    def _set(markdown, text: str):
        if markdown.content != text:
            markdown.content = text

    def show_plot(self, image):
        self.eig_image.image = image

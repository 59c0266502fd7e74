"""The viewer application: wires the FMU, the simulation thread, the scene, the GUI,
the stability thread and the presets together, and runs the frame loop.

Threads: viser's server; the simulation (FMU stepping, paced); the stability readouts;
the presets (waiting for their helper process); and the caller's thread, which runs
the frame loop: ~30 scene updates per second and GUI readouts 4 times per second.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

from .simulation import COMM_STEP

FRAME_RATE = 30.0      # scene updates per second (at most: unchanged frames are not sent)
GUI_PERIOD = 0.25      # s between GUI readout refreshes


@dataclass
class Options:
    host: str = "127.0.0.1"
    port: int = 8080
    fmu: Path = Path("build/HandSim.fmu")
    model: str = "hand24"
    mesh_cell: float = 0.001        # m; 0: full-resolution meshes
    verbose: bool = False


class App:
    def __init__(self, opts: Options, model, fmu, preset_table=None):
        import viser

        import handsim

        from .controls import Controls
        from .equilibria import Presets
        from .readouts import StabilityThread
        from .scene import HandScene
        from .simulation import Simulation

        self.opts = opts
        self.model = model
        self.sim = Simulation(fmu)
        self.server = viser.ViserServer(host=opts.host, port=opts.port, label=f"handsim {model.name}", verbose=False)
        if self.server.get_port() != opts.port:      # viser moves on to the next free port: we do not
            self.server.stop()
            self.sim.fmu.close()
            raise OSError(f"port {opts.port} is in use: pass --port")
        self.presets = Presets(model, table=preset_table)
        self.scene = HandScene(self.server, handsim.Model(model.spec, model.path), opts.mesh_cell)
        self.controls = Controls(self.server, model, self.sim, self.presets, Path(opts.fmu).name)
        self.stability = StabilityThread(handsim.Model(model.spec, model.path), self.sim,
                                         on_readout=self.controls.show_stability, on_plot=self.controls.show_plot)
        self.frames = 0

    @property
    def url(self) -> str:
        host = self.opts.host
        shown = "localhost" if host in ("0.0.0.0", "::", "") else host
        if ":" in shown:
            shown = f"[{shown}]"
        return f"http://{shown}:{self.server.get_port()}"

    def run(self):
        """Until Ctrl-C (KeyboardInterrupt) or SIGTERM (turned into one by the caller)."""
        self.sim.start()
        self.stability.start()
        self.presets.start()
        print(f"handsim viewer: {self.url}  ({self.model.name}, {self.opts.fmu}, {self.scene.n_faces} triangles; "
              "Ctrl-C to stop)", flush=True)
        period = 1.0 / FRAME_RATE
        next_frame = time.perf_counter()
        next_gui = next_log = last_log = next_frame
        frames_log, stab_log = 0, 0
        try:
            while True:
                snap = self.sim.snapshot()
                tip, force = self.controls.tip_force()
                if self.scene.update(snap.q, tip, force):     # only frames that changed are sent
                    self.frames += 1
                    frames_log += 1
                now = time.perf_counter()
                if now >= next_gui:
                    self.controls.refresh(snap)
                    next_gui = now + GUI_PERIOD
                if self.opts.verbose and now >= next_log:
                    dt = now - last_log
                    if dt > 0 and next_log > last_log:
                        n_stab = self.stability.count - stab_log
                        print(f"t = {snap.t:7.2f} s  real-time factor {snap.rtf:5.2f}  frame rate "
                              f"{frames_log / dt:5.1f} fps  stability readouts {n_stab / dt:4.1f}/s  "
                              f"doStep {snap.step_ms:.2f} ms wall per {1000 * COMM_STEP:.0f} ms  "
                              f"{'playing' if snap.playing else 'paused'}", flush=True)
                    frames_log, stab_log, last_log = 0, self.stability.count, now
                    next_log = now + 1.0
                next_frame += period
                delay = next_frame - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                else:
                    next_frame = time.perf_counter()
        except KeyboardInterrupt:
            pass
        finally:
            self.close()

    def close(self):
        print("handsim viewer: stopping", file=sys.stderr, flush=True)
        self.presets.stop()
        self.stability.stop()
        self.sim.stop()
        try:
            self.server.stop()
        except Exception:  # noqa: BLE001 - shutting down
            pass

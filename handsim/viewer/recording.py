"""Recording a run in the viewer, exporting it, and replaying a recording.

:class:`Recording` collects every communication step of the simulation (time, joint
angles, excitations, activations, forces) while it records. export() writes it with the
project's motion-file writer (handsim.motion_files): an OpenSim .mot of the joint angles
(degrees, columns named as the DoFs) and a CSV with every column (angles in radians,
`u.<muscle>`, `a.<muscle>`, `F.<muscle>` in N). :class:`Replay` reads a .mot or such a CSV
back and gives the posture (and, from a CSV, activations and forces) at any time of it, for
the time slider.
"""
from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np

from handsim import motion_files


class Recording:
    def __init__(self, dof_names, muscle_names):
        self.dofs, self.muscles = list(dof_names), list(muscle_names)
        self._lock = threading.Lock()
        self._rows: list[tuple] = []
        self.active = False

    def __call__(self, snap):
        """One stepped snapshot (from the simulation thread)."""
        if self.active:
            with self._lock:
                self._rows.append((snap.t, snap.q.copy(), snap.u.copy(), snap.activation.copy(), snap.force.copy()))

    def start(self):
        with self._lock:
            self._rows = []
        self.active = True

    def stop(self):
        self.active = False

    def __len__(self) -> int:
        return len(self._rows)

    @property
    def duration(self) -> float:
        with self._lock:
            return self._rows[-1][0] - self._rows[0][0] if len(self._rows) > 1 else 0.0

    def arrays(self):
        with self._lock:
            rows = list(self._rows)
        if not rows:
            raise motion_files.MotionFileError("nothing recorded yet: press Record, then Stop")
        t = np.array([r[0] for r in rows])
        return t, *(np.array([r[k] for r in rows]) for k in (1, 2, 3, 4))

    def export(self, directory: Path, stem: str | None = None) -> tuple[Path, Path]:
        """(the .mot, the CSV) written into `directory` (made if missing)."""
        t, q, u, a, f = self.arrays()
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        stem = stem or time.strftime("handsim-%Y%m%d-%H%M%S")
        mot = motion_files.write_mot(directory / f"{stem}.mot", t, self.dofs, q, name=stem)
        names = [*self.dofs, *(f"u.{m}" for m in self.muscles), *(f"a.{m}" for m in self.muscles),
                 *(f"F.{m}" for m in self.muscles)]
        csv = motion_files.write_csv(directory / f"{stem}.csv", t, names, np.hstack([q, u, a, f]))
        return mot, csv


class Replay:
    """A recorded run read back: posture(t) for any t in [t0, t1] (linear between samples)."""

    def __init__(self, path, dof_names, muscle_names):
        m = motion_files.read_motion(path)
        self.path = Path(path)
        missing = [d for d in dof_names if d not in m.names]
        if missing:
            raise motion_files.MotionFileError(f"{self.path.name} has no column for the DoF(s) {', '.join(missing)} "
                                               "of this model")
        if len(m.time) < 1:
            raise motion_files.MotionFileError(f"{self.path.name} has no rows")
        q = np.column_stack([m.column(d) for d in dof_names])
        self.q = np.radians(q) if m.in_degrees else q
        self.t = m.time

        def block(prefix):
            cols = [f"{prefix}.{n}" for n in muscle_names]
            return np.column_stack([m.column(c) for c in cols]) if all(c in m.names for c in cols) else None

        self.u, self.a, self.f = block("u"), block("a"), block("F")

    @property
    def t0(self) -> float:
        return float(self.t[0])

    @property
    def t1(self) -> float:
        return float(self.t[-1])

    def _at(self, values, t):
        if values is None:
            return None
        return np.array([np.interp(t, self.t, values[:, j]) for j in range(values.shape[1])])

    def at(self, t: float):
        """(q, activation or None, force or None, excitation or None) at time t."""
        return self._at(self.q, t), self._at(self.a, t), self._at(self.f, t), self._at(self.u, t)

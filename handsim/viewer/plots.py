"""Time plots in the panel (viser's uPlot charts), scrolling over the last WINDOW seconds
of simulated time: the chosen digit's joint angles, the excitations and activations of a
chosen muscle group, and the MRE of the stability readouts.

:class:`History` keeps the samples (the frame loop adds a snapshot per frame, the stability
thread each readout); :class:`Plots` draws them when the panel refreshes. A chart is made
anew only when its series change (another digit or group), otherwise only its data is sent.
"""
from __future__ import annotations

import threading
from collections import deque

import numpy as np

WINDOW = 10.0             # s of simulated time shown
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2",
          "#7f7f7f", "#bcbd22")


class History:
    def __init__(self):
        self._lock = threading.Lock()
        self.samples: deque = deque()     # (t, q, u, a)
        self.mre: deque = deque()         # (t, mre)
        self.count = 0                    # samples ever added (the plots "receive data")

    def clear(self):
        with self._lock:
            self.samples.clear()
            self.mre.clear()

    def add(self, snap):
        with self._lock:
            if self.samples and snap.t < self.samples[-1][0]:     # time went back (reset): start over
                self.samples.clear()
                self.mre.clear()
            if self.samples and snap.t == self.samples[-1][0]:
                return
            self.samples.append((snap.t, snap.q, snap.u, snap.activation))
            self.count += 1
            while self.samples and snap.t - self.samples[0][0] > WINDOW:
                self.samples.popleft()

    def add_mre(self, t: float, mre: float):
        with self._lock:
            if np.isfinite(mre):
                self.mre.append((t, mre))
            while self.mre and t - self.mre[0][0] > WINDOW:
                self.mre.popleft()

    def arrays(self):
        with self._lock:
            s, m = list(self.samples), list(self.mre)
        if not s:
            return None
        return (np.array([x[0] for x in s]), np.array([x[1] for x in s]), np.array([x[2] for x in s]),
                np.array([x[3] for x in s]), np.array([x[0] for x in m]), np.array([x[1] for x in m]))


def _series(labels, dashes=None):
    out = [{"label": "t (s)"}]
    for i, lab in enumerate(labels):
        s = {"label": lab, "stroke": COLORS[i % len(COLORS)], "width": 1.5}
        if dashes and dashes[i]:
            s["dash"] = [4, 3]
        out.append(s)
    return tuple(out)


class Chart:
    """One uPlot chart whose series may change (then it is made anew in its place)."""

    def __init__(self, gui, folder, title: str, y_label: str, height: int = 150):
        self.gui, self.folder, self.title, self.y_label, self.height = gui, folder, title, y_label, height
        self.handle = None
        self.key = None
        self.sent = 0                       # data updates sent

    def show(self, key, labels, x, ys, dashes=None):
        data = (np.asarray(x, float), *(np.asarray(y, float) for y in ys))
        if key != self.key or self.handle is None:
            order = None
            if self.handle is not None:             # the new chart takes the old one's place
                order = self.handle.order
                self.handle.remove()
            with self.folder:
                self.handle = self.gui.add_uplot(data, _series(labels, dashes), title=self.title,
                                                 height=self.height, axes=({}, {"label": self.y_label}),
                                                 scales={"x": {"time": False}}, order=order)
            self.key = key
        else:
            self.handle.data = data
        self.sent += 1

    def remove(self):
        if self.handle is not None:
            try:
                self.handle.remove()
            except Exception:  # noqa: BLE001 - already gone with its folder
                pass
            self.handle = None


class Plots:
    """The charts of one model's panel (made inside the current GUI folder)."""

    def __init__(self, gui, folder, model, groups: dict, digits: dict, history: History):
        self.gui, self.model, self.groups, self.digits, self.history = gui, model, groups, digits, history
        self.index = {n: i for i, n in enumerate(model.muscle_names)}
        names = tuple(groups)
        self.group = gui.add_dropdown("Muscle group", names, initial_value=names[0],
                                      hint="whose excitations (dashed) and activations (solid) are plotted")
        self.angles = Chart(gui, folder, "joint angles of the chosen digit", "deg")
        self.muscles = Chart(gui, folder, "excitation (dashed), activation", "0..1")
        self.mre = Chart(gui, folder, "MRE (stability readouts)", "1/s", height=120)

    def refresh(self, digit: str):
        arr = self.history.arrays()
        if arr is None or len(arr[0]) < 2:
            return
        t, q, u, a, tm, mre = arr
        idx = self.digits.get(digit, [])
        self.angles.show(("angles", digit), [self.model.dof_names[i] for i in idx], t,
                         [np.degrees(q[:, i]) for i in idx])
        group = self.group.value
        mus = [self.index[n] for n in self.groups.get(group, [])]
        labels = [f"u {self.model.muscle_names[k]}" for k in mus] + [f"a {self.model.muscle_names[k]}" for k in mus]
        self.muscles.show(("muscles", group), labels, t, [u[:, k] for k in mus] + [a[:, k] for k in mus],
                          dashes=[True] * len(mus) + [False] * len(mus))
        if len(tm) >= 2:
            self.mre.show(("mre",), ["MRE"], tm, [mre])

    def remove(self):
        for c in (self.angles, self.muscles, self.mre):
            c.remove()

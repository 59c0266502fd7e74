"""Muscle paths as drawable polylines: the sites and wrapping surfaces of MuJoCo's MyoHand
tendons (handsim/data/muscle_paths/<model>.json, written by ``python -m handsim.derive.path_points``)
posed by the model's own kinematics (Model.body_poses).

A path is a chain of sites; between two sites a sphere or cylinder may stand in the way.
The path then wraps around it the way MuJoCo wraps a spatial tendon: in the surface's
cross-section (a cylinder's, or the plane through a sphere's centre and both end points)
the path leaves each end along its tangent to the circle, on the side the side site marks
(without one, the side with the shorter chord); it wraps only if the straight segment would
pass through the circle or, with a side site, on the other side of it (a side site inside
the surface instead makes the path touch the circle at one point); a cylinder's path is
a helix, its height shared in proportion to the lengths. The arc is drawn with points every
ARC_STEP radians, so the drawn length falls short of the true one by less than
r * theta^3 / (24 n^2) (under 0.1 mm for a 10 mm radius).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

ARC_STEP = 0.2          # rad between drawn points on a wrapped arc
_TINY = 1e-15

DATA_DIR = Path(__file__).resolve().parent / "data"


class PathFileError(ValueError):
    pass


def paths_file(model_name: str) -> Path:
    return DATA_DIR / "muscle_paths" / f"{model_name}.json"


def load_paths(model_name: str, muscle_names) -> dict:
    """The path file of model `model_name`, checked against its muscles."""
    path = paths_file(model_name)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise PathFileError(f"no muscle path file {path.name} for {model_name}: write it with "
                            f"`python -m handsim.derive.path_points --model {model_name}`") from None
    except json.JSONDecodeError as exc:
        raise PathFileError(f"{path.name} is not valid JSON ({exc})") from None
    have = [m["name"] for m in data.get("muscles", [])]
    if have != list(muscle_names):
        missing = sorted(set(muscle_names) - set(have))
        extra = sorted(set(have) - set(muscle_names))
        raise PathFileError(f"{path.name} does not match the model's muscles (missing {missing}, extra {extra}): "
                            f"rewrite it with `python -m handsim.derive.path_points --model {model_name}`")
    return data


def _segments_cross(a0, a1, b0, b1) -> bool:
    """Do the 2D segments a0-a1 and b0-b1 cross?"""
    da, db = a1 - a0, b1 - b0
    det = db[1] * da[0] - db[0] * da[1]
    if abs(det) < _TINY:
        return False
    s = (db[0] * (a0[1] - b0[1]) - db[1] * (a0[0] - b0[0])) / det
    t = (da[0] * (a0[1] - b0[1]) - da[1] * (a0[0] - b0[0])) / det
    return 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0


def wrap_circle(e0, e1, r, side=None):
    """The path from e0 to e1 (2D, circle of radius r at the origin) around the circle:
    (tangent point at e0, tangent point at e1, signed arc angle from the first to the second)
    or None where the straight segment is the path."""
    n0, n1 = e0 @ e0, e1 @ e1
    if n0 < r * r or n1 < r * r or r < _TINY:
        return None
    d = e1 - e0
    dd = d @ d
    if dd < _TINY:
        return None
    a = min(max(-(d @ e0) / dd, 0.0), 1.0)
    near = e0 + a * d                      # the segment's point nearest the centre
    if near @ near > r * r and (side is None or side @ near >= 0):
        return None
    s0, s1 = np.sqrt(n0 - r * r), np.sqrt(n1 - r * r)
    best = None
    for sgn in (1.0, -1.0):
        t0 = np.array([e0[0] * r * r + sgn * r * e0[1] * s0, e0[1] * r * r - sgn * r * e0[0] * s0]) / n0
        t1 = np.array([e1[0] * r * r - sgn * r * e1[1] * s1, e1[1] * r * r + sgn * r * e1[0] * s1]) / n1
        if side is not None:
            m = t0 + t1
            score = (m / max(_norm(m), _TINY)) @ side
        else:
            score = -((t0 - t1) @ (t0 - t1))
        if _segments_cross(e0, t0, e1, t1):
            score = -1e4
        if best is None or score > best[0]:
            best = (score, sgn, t0, t1)
    _, sgn, t0, t1 = best
    if _segments_cross(e0, t0, e1, t1):
        return None
    # the arc runs from t0 to t1 the way the tangents turn: sgn = +1 clockwise, -1 counter-clockwise
    ang = np.arccos(np.clip((t0 @ t1) / (r * r), -1.0, 1.0))
    cross = t0[0] * t1[1] - t0[1] * t1[0]              # > 0: t1 is counter-clockwise of t0
    ccw = sgn < 0
    if (cross > 0) != ccw and ang > 0:
        ang = 2 * np.pi - ang
    return t0, t1, ang if ccw else -ang


def wrap_inside(e0, e1, r):
    """The path from e0 to e1 (2D) that must touch the circle of radius r from inside its
    side (a side site inside the surface): the point t of the circle, between the two ends'
    directions, where |e0 - t| + |t - e1| is least (equal angles of incidence), or None
    where the straight segment already passes through the circle."""
    l0, l1 = math.hypot(*e0), math.hypot(*e1)
    if l0 <= r or l1 <= r or r < _TINY:
        return None
    d = e1 - e0
    dd = d @ d
    if dd > _TINY:
        a = -(d @ e0) / dd
        if 0 < a < 1 and math.hypot(*(e0 + a * d)) <= r:
            return None
    a0, a1 = math.atan2(e0[1], e0[0]), math.atan2(e1[1], e1[0])
    span = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi      # the short way round, |span| < pi

    def cost(th):
        c, s = r * math.cos(th), r * math.sin(th)
        return math.hypot(e0[0] - c, e0[1] - s) + math.hypot(e1[0] - c, e1[1] - s)

    lo, hi = a0, a0 + span                                     # golden-section search
    g = (math.sqrt(5) - 1) / 2
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = cost(x1), cost(x2)
    while abs(hi - lo) > 1e-10:
        if f1 < f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - g * (hi - lo)
            f1 = cost(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + g * (hi - lo)
            f2 = cost(x2)
    th = 0.5 * (lo + hi)
    t = np.array([r * math.cos(th), r * math.sin(th)])
    return t, t, 0.0


def _norm(v) -> float:
    return math.sqrt(float(v @ v))


def _cross(a, b) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def wrap_points(x0, x1, centre, R, radius, cylinder: bool, side=None):
    """The wrapped part of the path from x0 to x1 (3D, base frame) around a sphere or a
    cylinder (z axis of R) at `centre`: the points on the surface from the first tangent
    point to the second (k, 3), or None if the path is straight."""
    p0, p1 = R.T @ (x0 - centre), R.T @ (x1 - centre)
    if _norm(p0) < _TINY or _norm(p1) < _TINY:
        return None
    if cylinder:
        ax0, ax1 = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    else:
        ax0 = p0 / _norm(p0)
        normal = _cross(p0, p1)
        if _norm(normal) < _TINY:
            i = int(np.argmax(np.abs(ax0)))
            other = np.ones(3)
            other[i] = 0.0
            normal = _cross(ax0, other)
        normal = normal / _norm(normal)
        ax1 = _cross(normal, ax0)
        ax1 = ax1 / _norm(ax1)
    d0, d1 = np.array([p0 @ ax0, p0 @ ax1]), np.array([p1 @ ax0, p1 @ ax1])
    sd = None
    if side is not None:
        s = R.T @ (side - centre)
        inside = _norm(s) < radius              # MuJoCo's test: the 3D distance
        sd = np.array([s @ ax0, s @ ax1])
        sd = sd / max(_norm(sd), _TINY) * radius
    w = wrap_inside(d0, d1, radius) if side is not None and inside else wrap_circle(d0, d1, radius, sd)
    if w is None:
        return None
    t0, t1, ang = w
    n = max(2, int(np.ceil(abs(ang) / ARC_STEP)) + 1)
    phi = np.linspace(0.0, ang, n)
    c, s_ = np.cos(phi), np.sin(phi)
    pts2 = np.stack([c * t0[0] - s_ * t0[1], s_ * t0[0] + c * t0[1]], axis=1)
    local = pts2[:, :1] * ax0 + pts2[:, 1:] * ax1
    if cylinder:
        l0, l1 = _norm(d0 - t0), _norm(d1 - t1)
        arc = abs(ang) * radius
        total = l0 + arc + l1
        z = p0[2] + (p1[2] - p0[2]) * (l0 + arc * np.linspace(0.0, 1.0, n)) / total
        local = local.copy()
        local[:, 2] = z
    return local @ R.T + centre


class MuscleGeometry:
    """Polylines of every muscle at a posture, from a path file (see load_paths).

    Every site and surface of every muscle is placed in one vectorised step per posture
    (the viewer calls this each frame); only the wraps are computed one by one."""

    def __init__(self, model, data: dict | None = None):
        self.model = model
        # a variant (handsim.structures) has its base's muscles and bones: its base's paths
        base = model.spec.get("structures", {}).get("base", model.name)
        data = data if data is not None else load_paths(base, model.muscle_names)
        self.names = [m["name"] for m in data["muscles"]]
        self.paths = data["muscles"]
        self.bodies = [b["name"] for b in model.spec.get("bodies", [])]
        slot = {name: i + 1 for i, name in enumerate(self.bodies)}    # 0: the base frame

        def slot_of(body):
            if body is not None and body not in slot:
                raise PathFileError(f"the path file names body {body!r}, which the model does not have")
            return 0 if body is None else slot[body]

        points, bodies = [], []          # every site, side site and surface centre
        rots, rot_bodies = [], []        # every surface's axes
        self.plan = []                   # per muscle: [("site", i) | ("wrap", centre i, rot i, side i, r, cyl)]
        for m in self.paths:
            steps, pending = [], None
            for el in m["path"]:
                if el["kind"] == "site":
                    points.append(el["pos"])
                    bodies.append(slot_of(el["body"]))
                    if pending is not None:
                        steps.append(pending)
                    steps.append(("site", len(points) - 1))
                    pending = None
                else:
                    points.append(el["pos"])
                    bodies.append(slot_of(el["body"]))
                    c = len(points) - 1
                    rots.append(np.asarray(el["rot"], float).reshape(3, 3))
                    rot_bodies.append(slot_of(el["body"]))
                    side = None
                    if el.get("side") is not None:
                        points.append(el["side"]["pos"])
                        bodies.append(slot_of(el["side"]["body"]))
                        side = len(points) - 1
                    pending = ("wrap", c, len(rots) - 1, side, float(el["radius"]), el["kind"] == "cylinder")
            self.plan.append(steps)
        self._pos = np.asarray(points, float)
        self._body = np.asarray(bodies, int)
        self._rot = np.asarray(rots, float).reshape(-1, 3, 3)
        self._rot_body = np.asarray(rot_bodies, int)

    def polylines(self, q) -> list[np.ndarray]:
        """One (k, 3) array of points in the base frame per muscle, at joint angles q."""
        poses = self.model.body_poses(q)
        P = np.zeros((len(self.bodies) + 1, 3))
        R = np.empty((len(self.bodies) + 1, 3, 3))
        R[0] = np.eye(3)
        for i, name in enumerate(self.bodies):
            P[i + 1], R[i + 1] = poses[name]
        world = P[self._body] + np.einsum("nij,nj->ni", R[self._body], self._pos)
        axes = np.einsum("nij,njk->nik", R[self._rot_body], self._rot)
        out = []
        for steps in self.plan:
            pts = []
            pending = None
            for st in steps:
                if st[0] == "site":
                    x = world[st[1]]
                    if pending is not None and pts:
                        _, c, r_i, side, radius, cyl = pending
                        w = wrap_points(pts[-1], x, world[c], axes[r_i], radius, cyl,
                                        None if side is None else world[side])
                        if w is not None:
                            pts.extend(w)
                    pts.append(x)
                    pending = None
                else:
                    pending = st
            out.append(np.array(pts))
        return out


def polyline_length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())

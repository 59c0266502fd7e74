"""The browser viewer end to end: `python -m viewer` in a subprocess on a free port,
driven by Debian's chromium (headless, software WebGL) through Playwright's Python API.

Readouts are read back from the page's text ("MRE: 3.21 1/s", "md3_flexion: 12.3°"),
slider values from the sliders' aria-valuenow. Needs /usr/bin/chromium (Debian's
package `chromium`). The model is the one under test (conftest: hand24 unless
HANDSIM_TEST_MODEL says otherwise) with its FMU built for the session.
"""
from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import handsim

REPO = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
                 "--disable-background-networking", "--disable-component-update", "--no-first-run",
                 "--disable-sync", "--disable-dev-shm-usage"]
NUMBER = r"(-?\d+(?:\.\d+)?(?:e[+-]?\d+)?)"

pytestmark = pytest.mark.slow


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --- fixtures ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def model(hand_spec):
    return handsim.Model(*hand_spec)


@pytest.fixture(scope="module")
def presets(model):
    """{(posture, effort): {"x", "u"}}: the model's equilibria through the viewer's own
    loader (cached_equilibria), computed here first so the viewer finds them cached."""
    from viewer.equilibria import compute, posture_names

    assert posture_names(model.spec), f"{model.name} has no named postures"
    return compute(model)


@pytest.fixture(scope="module")
def viewer(hand_spec, hand_fmu, presets):
    """(URL, log lines) of a running viewer; at the end it must stop cleanly on Ctrl-C."""
    port = free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "viewer", "--port", str(port), "--fmu", str(hand_fmu),
                             "--model", str(hand_spec[1]), "--verbose"], cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    found = threading.Event()

    def reader():
        for line in proc.stdout:
            lines.append(line.rstrip())
            if "handsim viewer: http" in line:
                found.set()

    threading.Thread(target=reader, daemon=True).start()
    if not found.wait(90) or proc.poll() is not None:
        proc.kill()
        pytest.fail("the viewer did not start:\n" + "\n".join(lines[-20:]))
    url = re.search(r"handsim viewer: (http://\S+)", "\n".join(lines)).group(1)
    yield url, lines
    proc.send_signal(signal.SIGINT)
    try:
        rc = proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("the viewer did not stop within 15 s of Ctrl-C")
    assert rc == 0, "\n".join(lines[-20:])


@pytest.fixture(scope="module")
def browser():
    if not os.path.exists(CHROMIUM):
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def page(browser, viewer):
    pg = browser.new_page(viewport={"width": 960, "height": 640})
    pg.goto(viewer[0])
    pg.wait_for_selector("canvas", state="attached", timeout=30_000)
    wait_for(lambda: readout(pg, "MRE") is not None, 30, "the first stability readout")
    yield pg
    pg.close()


# --- reading and driving the page ---------------------------------------------------------

def wait_for(cond, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = cond()
        if value:
            return value
        time.sleep(0.2)
    pytest.fail(f"timed out after {timeout} s waiting for {what}")


def page_text(pg) -> str:
    return pg.inner_text("body")


def readout(pg, label: str, text: str | None = None):
    m = re.search(rf"^{re.escape(label)}: {NUMBER}", text or page_text(pg), re.M)
    return float(m.group(1)) if m else None


def _row(label: str) -> str:
    return f"//label[normalize-space()='{label}']/ancestor::div[contains(@class,'mantine-Flex-root')][1]"


def set_slider(pg, label: str, value: float):
    box = pg.locator(f"xpath={_row(label)}//input[contains(@class,'mantine-NumberInput-input')]")
    box.fill(f"{value:g}")
    box.press("Enter")


def slider_value(pg, label: str) -> float:
    return float(pg.locator(f"xpath={_row(label)}//*[@role='slider']").get_attribute("aria-valuenow"))


def click_in_group(pg, label: str, button: str):
    pg.locator(f"xpath={_row(label)}//button[normalize-space()='{button}']").click()


# --- tests --------------------------------------------------------------------------------

def test_flexor_slider_flexes_the_finger_and_moves_the_eigenvalues(page, viewer, browser, tmp_path):
    text = page_text(page)
    for label in ("Simulated time", "Real-time factor", "MRE", "Time constant", "Unstable eigenvalues"):
        assert re.search(rf"^{label}: ", text, re.M), f"no '{label}:' readout on the page"
    assert "only local" in text                               # the caveat of the linearization
    assert readout(page, "Real-time factor", text) > 0.5
    before = {d: readout(page, d, text) for d in ("mcp3_flexion", "pm3_flexion", "md3_flexion")}
    mre_before = readout(page, "MRE", text)
    t_before = readout(page, "Simulated time", text)

    set_slider(page, "FDPM", 1.0)
    wait_for(lambda: readout(page, "md3_flexion") - before["md3_flexion"] > 20.0, 20, "the middle finger to flex")
    time.sleep(1.0)                                           # a readout after the slider moved
    text = page_text(page)
    after = {d: readout(page, d, text) for d in before}
    assert slider_value(page, "FDPM") == pytest.approx(1.0)
    assert all(after[d] > before[d] for d in ("pm3_flexion", "md3_flexion")), (before, after)
    assert readout(page, "MRE", text) != mre_before
    assert readout(page, "Simulated time", text) > t_before
    page.screenshot(path=str(tmp_path / "viewer.png"))

    # a second tab sees the same simulation; closing it does not stop it
    other = browser.new_page(viewport={"width": 640, "height": 480})
    other.goto(viewer[0])
    other.wait_for_selector("canvas", state="attached", timeout=30_000)
    wait_for(lambda: readout(other, "md3_flexion") is not None, 20, "the readouts in a second tab")
    assert slider_value(other, "FDPM") == pytest.approx(1.0)
    assert abs(readout(other, "md3_flexion") - readout(page, "md3_flexion")) < 5.0
    other.close()
    t_closed = readout(page, "Simulated time")
    wait_for(lambda: readout(page, "Simulated time") > t_closed + 0.5, 10, "the simulation to go on")

    set_slider(page, "FDPM", 0.0)
    log = "\n".join(viewer[1])
    assert re.search(r"real-time factor +\d", log) and "fps" in log   # --verbose


def test_posture_preset_sets_the_equilibrium_excitations(page, presets, model):
    from handsim.linearize import linearize, stability

    expected = presets
    wait_for(lambda: "Presets: ready" in page_text(page), 60, "the posture presets")
    posture, effort = sorted(expected)[0]
    click_in_group(page, "Max effort" if effort == "max" else "Min effort", posture)
    x, u = expected[(posture, effort)]["x"], expected[(posture, effort)]["u"]

    def matches():
        return all(abs(slider_value(page, n) - u[i]) < 1.5e-3 for i, n in enumerate(model.muscle_names))

    wait_for(matches, 10, f"the sliders to take the excitations of posture {posture}, {effort} effort")
    time.sleep(1.0)                                           # a stability readout at that state
    text = page_text(page)
    assert f"posture {posture}, {effort} effort: at the equilibrium state" in text
    assert "Status: paused" in text
    for d in ("mcp3_flexion", "pm3_flexion", "md3_flexion"):  # the state is the equilibrium's
        assert readout(page, d, text) == pytest.approx(np.degrees(x[model.dof_names.index(d)]), abs=0.06)
    mre = stability(linearize(model, x, u), model).mre
    assert readout(page, "MRE", text) == pytest.approx(mre, rel=1e-3, abs=1e-3)


def test_start_errors_are_one_line_with_exit_code_2(tmp_path, hand_spec, hand_fmu):
    bad = tmp_path / "broken.fmu"
    bad.write_bytes(b"not a zip")
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen(1)
    port = busy.getsockname()[1]
    fmu, free = ["--fmu", str(hand_fmu)], ["--port", str(free_port())]
    cases = {
        "missing": (["--fmu", str(tmp_path / "missing.fmu"), *free], r"missing\.fmu not found: run `"),
        "invalid": (["--fmu", str(bad), *free], r"broken\.fmu is not a valid FMU .*: rebuild it with `"),
        "busy port": ([*fmu, "--port", str(port)], rf"port {port} is in use: pass --port"),
        "no presets": ([*fmu, *free, "--equilibria", str(tmp_path / "no.json")],
                       r"no\.json not found: write it with `python -m viewer\.equilibria --out "),
    }
    try:
        procs = {k: subprocess.Popen([sys.executable, "-m", "viewer", "--model", str(hand_spec[1]), *a], cwd=REPO,
                                     stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True) for k, (a, _) in cases.items()}
        results = {k: p.communicate(timeout=60) + (p.returncode,) for k, p in procs.items()}
    finally:
        busy.close()
    for k, (out, err, rc) in results.items():
        assert rc == 2, f"{k}: exit code {rc}\n{out}\n{err}"
        lines = err.strip().splitlines()
        assert len(lines) == 1, f"{k}: not one line:\n{err}"
        assert re.search(cases[k][1], lines[0]), f"{k}: {lines[0]}"


class StubFmu:
    """Stands in for viewer.fmu.FmuDriver: a 1-DoF, 2-muscle 'FMU' whose steps fail from
    t = fail_at on (as the FMU does, it stays at the last good point)."""

    dof_names, muscle_names, tips, solver_h = ("a",), ("M1", "M2"), ("index",), 0.001

    def __init__(self, fail_at=float("inf")):
        self.time, self.fail_at, self.closed = 0.0, fail_at, False

    def reset(self, q0=None, u=None, tip=None):
        self.time = 0.0

    def set_inputs(self, u, tip=None):
        self.u = np.array(u)

    def do_step(self, H):
        from viewer.fmu import FmuStepError

        if self.time + H > self.fail_at + 1e-12:
            raise FmuStepError(f"fmi2DoStep: diverged at t = {self.time:.2f} s")
        self.time += H

    def outputs(self):
        return np.array([self.time]), np.zeros(1), np.zeros(2), np.zeros(2)

    def set_state(self, x, u, t=0.0):
        return True

    def close(self):
        self.closed = True


def test_simulation_pauses_on_an_fmu_error_and_resumes_after_reset():
    from viewer.simulation import Simulation

    sim = Simulation(StubFmu(fail_at=0.05))
    sim.set_speed(None)
    sim.start()
    try:
        wait_for(lambda: sim.snapshot().error, 5, "the step error")
        snap = sim.snapshot()
        assert not snap.playing and snap.t == pytest.approx(0.05)
        assert "diverged at t = 0.05 s" in snap.error and "smaller steps" in snap.error
        sim.reset()
        wait_for(lambda: sim.snapshot().t < 0.05 and sim.snapshot().error is None, 5, "the reset")
        sim.fmu.fail_at = float("inf")
        sim.play(True)
        wait_for(lambda: sim.snapshot().t > 0.2, 5, "the simulation to go on")
    finally:
        sim.stop()
    assert sim.fmu.closed


def test_simulation_holds_the_chosen_pace():
    from viewer.simulation import Simulation

    sim = Simulation(StubFmu())
    sim.set_speed(0.25)
    sim.start()
    try:
        time.sleep(1.0)
        t = sim.snapshot().t
        rtf = sim.snapshot().rtf
    finally:
        sim.stop()
    assert 0.18 <= t <= 0.3, t
    assert rtf == pytest.approx(0.25, abs=0.05)


def test_bones_are_posed_by_the_models_own_kinematics(model):
    """Merging the bones per link and posing the links gives every vertex where
    Model.body_poses puts its bone."""
    import trimesh

    from viewer.scene import link_meshes, meshes_dir

    q = model.q_pep + np.random.default_rng(1).uniform(-0.3, 0.3, model.nq)
    pos, rot = model.link_poses(q)
    poses = model.body_poses(q)
    for lm in link_meshes(model.spec, cell=0.0):
        world = lm.vertices if lm.link < 0 else lm.vertices @ rot[lm.link].T + pos[lm.link]
        expected = []
        for b in model.spec["bodies"]:
            if b["link"] != lm.link:
                continue
            p, R = poses[b["name"]]
            for m in b["meshes"]:
                v = trimesh.load(os.path.join(meshes_dir(), m["file"]), force="mesh", process=False).vertices
                v = (v * m["scale"]) @ np.reshape(m["rot"], (3, 3)).T + m["pos"]
                expected.append(v @ R.T + p)
        np.testing.assert_allclose(world, np.vstack(expected), atol=1e-12)


def test_muscle_groups_come_from_the_names():
    from viewer.names import digit_dofs, muscle_groups

    groups = muscle_groups(handsim.load_model("hand24").muscle_names)
    assert groups["wrist"] == ["ECRL", "ECRB", "ECU", "FCR", "FCU", "PL"]
    assert groups["thumb"] == ["EPL", "EPB", "FPL", "APL"]
    assert len(groups["finger flexors"]) == 8 and len(groups["finger extensors"]) == 6
    assert "intrinsic" not in groups
    assert muscle_groups(["FDPM", "OP", "LU_RB2"])["intrinsic"] == ["OP", "LU_RB2"]
    digits = digit_dofs(handsim.load_model("hand24").dof_names)
    assert [len(digits[d]) for d in ("wrist", "thumb", "index", "little")] == [2, 4, 4, 4]


"""The browser viewer end to end: `python -m viewer` in a subprocess on a free port,
driven by Debian's chromium (headless, software WebGL) through Playwright's Python API.

Readouts are read back from the page's text ("MRE: 3.21 1/s", "md3_flexion: 12.3°"),
slider values from the sliders' aria-valuenow. Needs /usr/bin/chromium (Debian's
package `chromium`). The model is the one under test (conftest: hand24 unless
HANDSIM_TEST_MODEL says otherwise) with its FMU built for the session; the viewer's FMU
directory (--fmu-dir) is a temporary one holding the FMUs of hand24 and hand37, for the
model switch.
"""
from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import zipfile
from pathlib import Path

import lsl_loopback  # noqa: F401  (LSL on loopback only, before pylsl is first used)
import numpy as np
import pytest

import handsim
from handsim.fmu import package as fmu_package
from handsim.model import read_model_file

from helpers import seed_equilibria_cache, shared_fmu

REPO = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
                 "--disable-background-networking", "--disable-component-update", "--no-first-run",
                 "--disable-sync", "--disable-dev-shm-usage"]
NUMBER = r"(-?\d+(?:\.\d+)?(?:e[+-]?\d+)?)"
SWITCH_MODELS = ("hand24", "hand37")      # the models in the viewer's FMU directory
STRUCTURE = "orl"                         # with the model under test: the variant in that directory
# How long a test waits for a state it needs (a readout, a drawn frame, a process to start
# or stop) before it fails. Every wait ends as soon as the state is there, so the limit
# costs a fast machine nothing; it is this long for a loaded one, where the viewer, chromium
# drawing WebGL in software and this process share two cores with whatever else runs: there
# one screenshot of the canvas takes seconds, the page half a minute to load, and a 20 s
# wait for the muscles to be drawn has run out.
WAIT_LIMIT = 120.0
POLL = 0.2                                # s between two looks at the state waited for
# Scene updates per second the viewers under test send (the default is 30): chromium draws
# WebGL in software here, and every frame costs the viewer, the page's main thread (which
# every Playwright call waits for) and the GPU process; what the tests check is there at
# any frame rate, and with bone meshes of 5 mm cells (MESH_CELL_MM; the default is 1 mm)
FRAME_RATE = 10.0
MESH_CELL_MM = 5.0

pytestmark = pytest.mark.slow


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --- fixtures ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def viewer_model(hand_spec):
    """A core instance of its own for the checks beside the running viewer."""
    return handsim.Model(*hand_spec)


@pytest.fixture(scope="module")
def presets(viewer_model, tmp_path_factory):
    """{(posture, effort): {"x", "u"}}: the model's equilibria through the viewer's own
    loader (cached_equilibria), computed here first so the viewer finds them cached."""
    from handsim.viewer.equilibria import compute, posture_names

    assert posture_names(viewer_model.spec), f"{viewer_model.name} has no named postures"
    seed_equilibria_cache(tmp_path_factory, viewer_model.path)   # the session's, computed once
    return compute(viewer_model)


@pytest.fixture(scope="module")
def fmu_dir(hand_spec, hand_fmu, tmp_path_factory) -> Path:
    """A directory with the FMUs of hand24 and hand37 under the viewer's names (HandSim.fmu,
    HandSim37.fmu): the session's FMU for the model under test; for the other, the session's
    (helpers.shared_fmu, built this session); and the FMU of the model under test with
    STRUCTURE (built here)."""
    from handsim.viewer.models import fmu_name

    out = tmp_path_factory.mktemp("fmu_dir")
    for name in SWITCH_MODELS:
        spec, path = read_model_file(name)
        target = out / fmu_name(spec)
        if spec["name"] == hand_spec[0]["name"]:
            shutil.copy(hand_fmu, target)
        else:
            shutil.copy(shared_fmu(tmp_path_factory, path), target)
    variant, _ = read_model_file(f"{hand_spec[0]['name']}+{STRUCTURE}")
    fmu_package.package_fmu(variant, out / fmu_name(variant))
    return out


@pytest.fixture(scope="module")
def record_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("recordings")


@pytest.fixture(scope="module")
def viewer(hand_spec, hand_fmu, fmu_dir, presets, record_dir):
    """(URL, log lines) of a running viewer; at the end it must stop cleanly on Ctrl-C."""
    port = free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # a shell that runs the tests as a background job has them ignore Ctrl-C, and the viewer
    # would inherit that: it is started able to get the Ctrl-C it is stopped with
    ignored = signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    if ignored:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "handsim.viewer", "--port", str(port), "--fmu", str(hand_fmu),
                                 "--frame-rate", str(FRAME_RATE), "--mesh-cell", str(MESH_CELL_MM),
                                 "--fmu-dir", str(fmu_dir), "--model", str(hand_spec[1]), "--verbose",
                                 "--record-dir", str(record_dir)], cwd=REPO, env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    finally:
        if ignored:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
    lines: list[str] = []
    found = threading.Event()

    def reader():
        for line in proc.stdout:
            lines.append(line.rstrip())
            if "handsim viewer: http" in line:
                found.set()

    threading.Thread(target=reader, daemon=True).start()
    if not found.wait(WAIT_LIMIT) or proc.poll() is not None:
        proc.kill()
        pytest.fail(f"the viewer did not start within {WAIT_LIMIT:.0f} s:\n" + "\n".join(lines[-20:]))
    url = re.search(r"handsim viewer: (http://\S+)", "\n".join(lines)).group(1)
    yield url, lines
    proc.send_signal(signal.SIGINT)
    try:
        rc = proc.wait(timeout=WAIT_LIMIT)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail(f"the viewer did not stop within {WAIT_LIMIT:.0f} s of Ctrl-C:\n" + "\n".join(lines[-20:]))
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
    pg = open_page(browser, viewer[0], 960, 640)
    wait_for(lambda: readout(pg, "MRE") is not None, "the first stability readout",
             lambda: shown(pg, "MRE", "Status", "Simulated time"))
    yield pg
    pg.close()


# --- reading and driving the page ---------------------------------------------------------

def wait_for(cond, what: str, seen=None):
    """cond()'s first true value, looked for every POLL s. After WAIT_LIMIT s the test
    fails with what it waited for (`what`) and what it saw last: seen() (a string) if
    given, else cond()'s last value."""
    end = time.monotonic() + WAIT_LIMIT
    while True:
        value = cond()
        if value:
            return value
        if time.monotonic() >= end:
            break
        time.sleep(POLL)
    last = seen() if seen is not None else repr(value)
    pytest.fail(f"timed out after {WAIT_LIMIT:.0f} s waiting for {what}; last seen: {last}")


def open_page(browser, url: str, width: int, height: int):
    """A new tab on `url` with its canvas there; Playwright's own waits (clicks, fills,
    screenshots) get WAIT_LIMIT too."""
    pg = browser.new_page(viewport={"width": width, "height": height})
    pg.set_default_timeout(1000 * WAIT_LIMIT)
    pg.goto(url)
    pg.wait_for_selector("canvas", state="attached")
    return pg


def page_text(pg) -> str:
    return pg.inner_text("body")


def readout(pg, label: str, text: str | None = None):
    m = re.search(rf"^{re.escape(label)}: {NUMBER}", text or page_text(pg), re.M)
    return float(m.group(1)) if m else None


def value(pg, label: str, text: str | None = None) -> float:
    """readout() as a number to compare: NaN (never true in a comparison) while it is not shown."""
    v = readout(pg, label, text)
    return float("nan") if v is None else v


def shown(pg, *starts: str) -> str:
    """The page's lines that start with one of `starts`, for a wait's message."""
    lines = [x for x in page_text(pg).splitlines() if x.startswith(starts)]
    return "; ".join(lines) if lines else f"no line starting with {' or '.join(starts)}"


def stability_time(pg, text: str | None = None) -> float:
    """The simulated time of the state the stability readout is of (NaN while none)."""
    m = re.search(rf"^State: .*, at t = {NUMBER} s", text or page_text(pg), re.M)
    return float(m.group(1)) if m else float("nan")


def logged(log: list[str], start: int, pattern: str):
    """The first line of the viewer's log from line `start` on that matches `pattern`."""
    return next((m for line in log[start:] if (m := re.search(pattern, line))), None)


def _row(label: str) -> str:
    return f"//label[normalize-space()='{label}']/ancestor::div[contains(@class,'mantine-Flex-root')][1]"


def set_slider(pg, label: str, value: float):
    box = pg.locator(f"xpath={_row(label)}//input[contains(@class,'mantine-NumberInput-input')]")
    box.fill(f"{value:g}")
    box.press("Enter")


_SLIDERS_JS = """() => Array.from(document.querySelectorAll('[role=slider]')).map(s => {
    for (let row = s.closest('.mantine-Flex-root'); row; row = row.parentElement.closest('.mantine-Flex-root')) {
        const label = row.querySelector('label');
        if (label) return [label.textContent.trim(), s.getAttribute('aria-valuenow')];
    }
    return ['', s.getAttribute('aria-valuenow')];
})"""


def slider_values(pg) -> dict[str, float]:
    """{label: value (aria-valuenow)} of every slider on the page, read in one evaluation:
    one round trip to the page's main thread (busy drawing) instead of one per slider."""
    values: dict[str, float] = {}
    for label, v in pg.evaluate(_SLIDERS_JS):
        if v is not None:
            values.setdefault(label, float(v))       # the first of a label, as a locator finds it
    return values


def slider_value(pg, label: str) -> float:
    """The value of the slider `label`, once it is on the page."""
    return wait_for(lambda: (lambda v: v if label in v else None)(slider_values(pg)),
                    f"a slider labelled {label!r}", lambda: f"sliders {', '.join(slider_values(pg))}")[label]


def click_in_group(pg, label: str, button: str):
    pg.locator(f"xpath={_row(label)}//button[normalize-space()='{button}']").click()


def _combobox(pg, label: str):
    return pg.locator(f"xpath={_row(label)}//input[@role='combobox']")


def choose(pg, label: str, option: str):
    """Pick the option of the dropdown `label` whose text is `option` (or starts with
    `option` and a space: "hand37 (FMU out of date)")."""
    _combobox(pg, label).click()
    pg.get_by_role("option").filter(has_text=re.compile(rf"^{re.escape(option)}(\s|$)")).first.click()


def dropdown_value(pg, label: str) -> str:
    return _combobox(pg, label).input_value()


def slider_labels(pg) -> list[str]:
    """The labels of every slider on the page (excitations and fingertip force)."""
    return [label for label, _ in pg.evaluate(_SLIDERS_JS)]


def excitation_sliders(pg) -> list[str]:
    """The labels of the excitation sliders (every slider but the fingertip force's, the
    replay's time and the stretch reflex's parameters)."""
    from handsim.limits import REFLEX_NAMES

    reflex = "|".join(REFLEX_NAMES)
    return [x for x in slider_labels(pg)
            if not re.fullmatch(rf"F[xyz] \(N\)|Replay time \(s\)|(?:{reflex})(?: \(s\))?", x)]


# --- tests --------------------------------------------------------------------------------

def test_flexor_slider_flexes_the_finger_and_moves_the_eigenvalues(page, viewer, browser, tmp_path):
    text = page_text(page)
    for label in ("Simulated time", "Real-time factor", "MRE", "Time constant", "Unstable eigenvalues"):
        assert re.search(rf"^{label}: ", text, re.M), f"no '{label}:' readout on the page"
    assert "only local" in text                               # the caveat of the linearization
    # the factor is over the last second: it dips while a loaded machine holds the simulation back
    wait_for(lambda: value(page, "Real-time factor") > 0.5, "a real-time factor above 0.5",
             lambda: shown(page, "Real-time factor", "doStep", "Status"))
    text = page_text(page)
    before = {d: readout(page, d, text) for d in ("mcp3_flexion", "pm3_flexion", "md3_flexion")}
    mre_before = readout(page, "MRE", text)
    t_before = readout(page, "Simulated time", text)

    set_slider(page, "FDPM", 1.0)
    wait_for(lambda: value(page, "md3_flexion") - before["md3_flexion"] > 20.0,
             f"the middle finger to flex by 20° from md3_flexion {before['md3_flexion']}°",
             lambda: shown(page, "md3_flexion", "Simulated time", "Status"))
    t_flexed = value(page, "Simulated time")
    # the stability thread linearises at its own pace: a readout of a state after the flexion
    wait_for(lambda: stability_time(page) >= t_flexed, f"a stability readout of the state at t >= {t_flexed} s",
             lambda: shown(page, "State", "MRE", "Simulated time"))
    text = page_text(page)
    after = {d: readout(page, d, text) for d in before}
    assert slider_value(page, "FDPM") == pytest.approx(1.0)
    assert all(after[d] > before[d] for d in ("pm3_flexion", "md3_flexion")), (before, after)
    assert readout(page, "Simulated time", text) > t_before
    # the flexed finger's linearisation has other eigenvalues: the MRE moves (its 3 decimals can
    # coincide in one readout, so the readouts are watched until one differs)
    wait_for(lambda: (lambda m: m is not None and m != mre_before)(readout(page, "MRE")),
             f"an MRE readout other than {mre_before} 1/s after the flexion", lambda: shown(page, "MRE", "State"))
    page.screenshot(path=str(tmp_path / "viewer.png"))

    # a second tab sees the same simulation; closing it does not stop it
    other = open_page(browser, viewer[0], 640, 480)
    wait_for(lambda: readout(other, "md3_flexion") is not None, "the readouts in a second tab",
             lambda: shown(other, "md3_flexion", "Status"))
    assert slider_value(other, "FDPM") == pytest.approx(1.0)
    # each tab shows the readouts as it gets them: the same simulation, once both have caught up
    wait_for(lambda: abs(value(other, "md3_flexion") - value(page, "md3_flexion")) < 5.0,
             "the two tabs to show md3_flexion within 5°",
             lambda: f"first tab {shown(page, 'md3_flexion')}, second tab {shown(other, 'md3_flexion')}")
    other.close()
    t_closed = value(page, "Simulated time")
    wait_for(lambda: value(page, "Simulated time") > t_closed + 0.5,
             f"the simulation to go on past t = {t_closed + 0.5:.2f} s after the second tab closed",
             lambda: shown(page, "Simulated time", "Status"))

    set_slider(page, "FDPM", 0.0)
    log = "\n".join(viewer[1])
    assert re.search(r"real-time factor +\d", log) and "fps" in log   # --verbose
    assert re.search(r"muscles on, plots \d+ samples", log)


def canvas_colors(pg):
    """(muscle-blue, muscle-red) pixel counts of the 3D view."""
    import io

    from matplotlib import image

    rgb = image.imread(io.BytesIO(pg.locator("canvas").first.screenshot()), format="png")[:, :, :3] * 255
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    blue = (b > r + 50) & (b > g + 30)
    red = (r > g + 80) & (r > b + 80)
    return int(blue.sum()), int(red.sum())


def _checkbox(pg, label: str):
    return pg.locator(f"xpath={_row(label)}//input[@type='checkbox']")


def test_muscles_are_drawn_and_turn_red_as_they_activate(page, viewer, viewer_model):
    """The muscles are in the 3D view (blue at rest), hiding them takes them away, and
    excitation sliders moved while the simulation runs turn those muscles red; the picked
    muscle's values are shown."""
    click_in_group(page, "Run", "Play")
    wait_for(lambda: "Picked muscle: none" in page_text(page), "the muscle panel",
             lambda: shown(page, "Picked muscle", "Status"))
    # the browser draws what the server sends at its own pace (much slower on a loaded
    # machine): the picture without muscles is taken once the page shows a readout the
    # viewer sent after it had hidden them (one connection: the page gets them in order)
    log, start = viewer[1], len(viewer[1])
    _checkbox(page, "Show muscles").uncheck()                       # hidden: the scene without them
    hidden = wait_for(lambda: logged(log, start, rf"^t = +{NUMBER} s .* muscles off"),
                      "the viewer to log its muscles hidden", lambda: log[-1] if log else "no log line")
    t_hidden = float(hidden.group(1))
    wait_for(lambda: value(page, "Simulated time") > t_hidden + 0.015,
             f"the page to show a simulated time after t = {t_hidden} s (the muscles hidden by then)",
             lambda: shown(page, "Simulated time", "Status"))
    blue_off, _ = canvas_colors(page)
    start = len(log)
    _checkbox(page, "Show muscles").check()
    wait_for(lambda: logged(log, start, r" muscles on,"), "the viewer to log its muscles shown again",
             lambda: log[-1] if log else "no log line")
    blue_on, red_on = wait_for(lambda: (lambda c: c if c[0] > blue_off + 2000 else None)(canvas_colors(page)),
                               f"blue muscles in the 3D view (more than {blue_off + 2000} blue pixels; without "
                               f"them {blue_off})", lambda: f"(blue, red) pixels {canvas_colors(page)}; the "
                                                        f"viewer's log: {log[-1]}")
    flexors = [m for m in ("FDPM", "FDSM", "FDPI", "FDSI", "FCR", "FCU") if m in viewer_model.muscle_names]
    for m in flexors:
        set_slider(page, m, 1.0)
    wait_for(lambda: (lambda v: all(v.get(m) == pytest.approx(1.0) for m in flexors))(slider_values(page)),
             f"the sliders of {', '.join(flexors)} at 1",
             lambda: (lambda v: ", ".join(f"{m} {v.get(m)}" for m in flexors))(slider_values(page)))
    choose(page, "Muscle", "FDPM")
    wait_for(lambda: value(page, "Activation") > 0.9, "FDPM's activation above 0.9",
             lambda: shown(page, "Activation", "Excitation", "Simulated time", "Picked", "Status"))
    text = page_text(page)
    assert "Picked muscle: FDPM" in text and readout(page, "Excitation", text) == pytest.approx(1.0)
    assert readout(page, "Force", text) > 1.0
    # active muscles are red: once the page has drawn them so
    blue_ex, red_ex = wait_for(lambda: (lambda c: c if c[1] > red_on + 500 else None)(canvas_colors(page)),
                               f"the active muscles red in the 3D view (more than {red_on + 500} red pixels; at "
                               f"rest {red_on})", lambda: "(blue, red) pixels %s" % (canvas_colors(page),))
    assert red_ex > red_on + 500, (red_on, red_ex)
    for m in flexors:
        set_slider(page, m, 0.0)
    choose(page, "Muscle", "none")


def test_plots_receive_and_scroll_the_data(page):
    """Three uPlot charts (joint angles, excitations and activations, MRE) in the panel,
    drawing new data as the simulation runs."""
    click_in_group(page, "Run", "Play")
    charts = page.locator(".uplot")
    wait_for(lambda: charts.count() >= 3, "the three charts", lambda: f"{charts.count()} charts")
    def legends():
        return " ".join(page.locator(".uplot .u-legend").all_inner_texts())

    assert "u ECRL" in legends() and "md3_flexion" in legends() and "MRE" in legends(), legends()
    choose(page, "Muscle group", "finger flexors")              # another group: its own series
    wait_for(lambda: "u FDPM" in legends() and "a FDPM" in legends(), "the finger flexors' series", legends)
    assert "u ECRL" not in legends()
    t_first = value(page, "Simulated time")
    first = [charts.nth(i).locator("canvas").first.screenshot() for i in range(3)]
    unchanged = set(range(3))

    def all_changed():              # every chart drawn anew since `first` (each looked at until it is)
        for i in sorted(unchanged):
            if charts.nth(i).locator("canvas").first.screenshot() != first[i]:
                unchanged.discard(i)
        return not unchanged

    wait_for(all_changed, "every chart to change as time goes on",
             lambda: f"charts {sorted(unchanged)} (of 0-2) unchanged since t = {t_first} s; now "
                     f"{shown(page, 'Simulated time', 'Status')}")


def test_recording_exports_a_mot_that_reloads_and_replays(page, viewer_model, record_dir):
    from handsim import motion_files

    click_in_group(page, "Run", "Play")
    click_in_group(page, "Record", "Start")
    set_slider(page, "EDCM", 1.0)                   # the middle finger extends while recorded
    # 2 s of simulated time recorded (slower than real time on a loaded machine)
    wait_for(lambda: (m := re.search(rf"^Recording: \d+ steps \({NUMBER} s\) \.\.\.", page_text(page), re.M))
             and float(m.group(1)) >= 2.0, "a recording of 2 s going on", lambda: shown(page, "Recording", "Status"))
    click_in_group(page, "Record", "Export")
    mot = Path(wait_for(lambda: re.search(r"Exported: (\S+\.mot)", page_text(page)), "the export",
                        lambda: shown(page, "Recording", "Exported", "Export failed")).group(1))
    set_slider(page, "EDCM", 0.0)
    assert mot.parent == record_dir and mot.with_suffix(".csv").is_file()
    m = motion_files.read_motion(mot)
    assert m.in_degrees and m.names == list(viewer_model.dof_names) and len(m.time) > 100
    assert np.all(np.diff(m.time) > 0)
    table = motion_files.read_motion(mot.with_suffix(".csv"))
    np.testing.assert_allclose(np.degrees(table.column("md3_flexion")), m.column("md3_flexion"), atol=1e-6)

    click_in_group(page, "Replay", "Load")
    wait_for(lambda: f"Replaying {mot.name}" in page_text(page), f"the replay of {mot.name}",
             lambda: shown(page, "Replaying", "Cannot replay", "Recording", "Status"))
    assert "Status: paused" in page_text(page)
    shown = ("mcp3_flexion", "pm3_flexion", "md3_flexion")        # the middle finger's readouts
    dof = max(shown, key=lambda d: abs(m.column(d)[-1] - m.column(d)[0]))
    assert abs(m.column(dof)[-1] - m.column(dof)[0]) > 2.0, "the recorded finger did not move"
    for t in (m.time[0], m.time[len(m.time) // 2], m.time[-1]):
        t = round(float(t), 2)
        set_slider(page, "Replay time (s)", t)
        want = np.interp(t, m.time, m.column(dof))
        wait_for(lambda: abs(value(page, dof) - want) < 0.06, f"the replayed posture at {t:.2f} s ({dof} {want:.2f}°)",
                 lambda: shown(page, dof, "Replay at"))
    click_in_group(page, "Replay", "Back to live")
    click_in_group(page, "Run", "Play")


def test_posture_preset_sets_the_equilibrium_excitations(page, presets, viewer_model):
    from handsim.linearize import linearize, stability

    expected = presets
    wait_for(lambda: "Presets: ready" in page_text(page), "the posture presets", lambda: shown(page, "Presets"))
    posture, effort = sorted(expected)[0]
    before = shown(page, "State")                             # the stability readout's state, before
    click_in_group(page, "Max effort" if effort == "max" else "Min effort", posture)
    x, u = expected[(posture, effort)]["x"], expected[(posture, effort)]["u"]

    def matches():
        v = slider_values(page)
        return all(abs(v.get(n, np.nan) - u[i]) < 1.5e-3 for i, n in enumerate(viewer_model.muscle_names))

    wait_for(matches, f"the sliders to take the excitations of posture {posture}, {effort} effort",
             lambda: (lambda v: "sliders " + ", ".join(f"{n} {v.get(n, np.nan):.4f} (want {u[i]:.4f})"
                                                      for i, n in enumerate(viewer_model.muscle_names)))(
                 slider_values(page)))

    checked = ("mcp3_flexion", "pm3_flexion", "md3_flexion")

    def at_equilibrium():           # paused there (time 0), with a stability readout of that state
        text = page_text(page)
        # the joint readouts are separate GUI elements that the browser may draw a moment after
        # the status line: wait for them too (each must be within its display rounding)
        return ("at the equilibrium state" in text and readout(page, "Simulated time", text) == 0.0
                and stability_time(page, text) == 0.0 and shown(page, "State") != before
                and all(abs(value(page, d, text) - np.degrees(x[viewer_model.dof_names.index(d)])) <= 0.06
                        for d in checked))

    wait_for(at_equilibrium, f"a stability readout of the equilibrium of posture {posture}, {effort} effort",
             lambda: shown(page, "Status", "Simulated time", "State", "MRE", *checked))
    text = page_text(page)
    assert f"posture {posture}, {effort} effort: at the equilibrium state" in text
    assert "Status: paused" in text
    for d in checked:  # the state is the equilibrium's
        assert readout(page, d, text) == pytest.approx(np.degrees(x[viewer_model.dof_names.index(d)]), abs=0.06)
    mre = stability(linearize(viewer_model, x, u), viewer_model).mre
    assert readout(page, "MRE", text) == pytest.approx(mre, rel=1e-3, abs=1e-3)


def test_model_switch_rebuilds_the_sliders_and_steps_the_other_fmu(page, viewer, browser, viewer_model, fmu_dir):
    """Switch to the other model in the page (a second tab follows), drive an intrinsic
    muscle of hand37 (set while paused at rest, then Play), switch back; a model whose FMU
    went stale is refused on the status line, with the command that rebuilds it."""
    other = "hand37" if viewer_model.name != "hand37" else "hand24"
    spec37, _ = read_model_file("hand37")
    muscles = {viewer_model.name: list(viewer_model.muscle_names)}
    muscles[other] = [m["name"] for m in read_model_file(other)[0]["muscles"]]
    n37 = len(spec37["muscles"])
    assert n37 == 37 and "RI2" in muscles["hand37"]

    def shows(pg, name):
        return sorted(excitation_sliders(pg)) == sorted(muscles[name]) and dropdown_value(pg, "Model") == name

    def showing(pg):
        sliders = excitation_sliders(pg)
        return (f"Model {dropdown_value(pg, 'Model')!r}, {len(sliders)} excitation sliders "
                f"({', '.join(sliders[:3])}, ...); {shown(pg, 'Status')}")

    click_in_group(page, "Run", "Pause")          # a still hand renders fast in a second tab
    second = open_page(browser, viewer[0], 640, 480)
    try:
        wait_for(lambda: shows(second, viewer_model.name), f"the {viewer_model.name} sliders in a second tab",
                 lambda: showing(second))
        choose(page, "Model", other)
        wait_for(lambda: shows(page, other), f"the {other} sliders", lambda: showing(page))
        wait_for(lambda: shows(second, other), f"the second tab to show {other}", lambda: showing(second))
    finally:
        second.close()
    wait_for(lambda: "Status: paused" in page_text(page), "the new model to start paused",
             lambda: shown(page, "Status"))
    text = page_text(page)
    assert f"{other} at rest at its start posture; press Play" in text
    assert readout(page, "Simulated time", text) == 0.0
    other_fmu = fmu_package.default_output(read_model_file(other)[0]).name
    assert f"{other}: {viewer_model.nq} DoF, {len(muscles[other])} muscles, stepped by {other_fmu}" in text
    assert ("Intrinsic" in text) == (other == "hand37")
    assert re.search(rf"switched to {other} \(\S*{re.escape(other_fmu)}, paused at rest, scene kept\)",
                     "\n".join(viewer[1]))            # the same bones: the scene is not rebuilt

    if other == "hand37":     # an intrinsic muscle moves the joints: RI3 flexes the middle finger's MCP
        before = readout(page, "mcp3_flexion", text)
        set_slider(page, "RI3", 1.0)
        click_in_group(page, "Run", "Play")
        # towards its range end (90 deg); the passive start already has the MCP flexed
        target = min(before + 30.0, 0.5 * (before + 90.0))
        wait_for(lambda: value(page, "mcp3_flexion") > target, f"RI3 to flex the MCP joint past {target:.1f}°",
                 lambda: shown(page, "mcp3_flexion", "Simulated time", "Status"))
        assert slider_value(page, "RI3") == pytest.approx(1.0)
        assert readout(page, "Simulated time") > 0.0

    choose(page, "Model", viewer_model.name)
    wait_for(lambda: shows(page, viewer_model.name), f"the {viewer_model.name} sliders again", lambda: showing(page))
    assert ("RI2" in excitation_sliders(page)) == (viewer_model.name == "hand37")
    wait_for(lambda: "Presets: ready" in page_text(page), "the first model's presets, kept",
             lambda: shown(page, "Presets"))

    # the other model's FMU goes stale (another model's FMU in its place): refused, with the command
    target = fmu_dir / fmu_package.default_output(read_model_file(other)[0]).name
    keep = target.with_suffix(".kept")
    target.rename(keep)
    try:
        stale = next(f for f in fmu_dir.glob("HandSim*.fmu") if f != target)
        shutil.copy(stale, target)
        wait_for(lambda: f"{other} is unavailable" in page_text(page), f"{other} to be listed as unavailable",
                 lambda: shown(page, f"{other} is", "Variants without"))
        choose(page, "Model", other)
        pattern = (rf"Cannot switch to {other}: \S*{target.name} does not match {other} \(it was built from "
                   rf"{viewer_model.name}\): run `?python build_fmu\.py --model {other} --output \S*{target.name}")
        wait_for(lambda: re.search(pattern, page_text(page)), "the refusal on the status line",
                 lambda: shown(page, "Status"))
        assert dropdown_value(page, "Model") == viewer_model.name
        assert sorted(excitation_sliders(page)) == sorted(muscles[viewer_model.name])
    finally:
        keep.replace(target)
    wait_for(lambda: f"{other} is unavailable" not in page_text(page), f"{other} to be available again",
             lambda: shown(page, f"{other} is"))
    click_in_group(page, "Run", "Play")
    wait_for(lambda: "Status: running" in page_text(page), "the simulation to run again",
             lambda: shown(page, "Status"))


def test_model_variants_are_listed_and_a_variant_runs_with_the_stretch_reflex(page, viewer_model):
    """Model variants lists every base's variants with their descriptions from the data file;
    the variant whose FMU is in the viewer's directory runs once chosen; the stretch reflex
    switches on mid-run (the FMU's reflex.*, with the preset gains), acts (it changes the
    excitations the muscles receive), and switches off again."""
    from handsim import structures
    from handsim.viewer.models import first_sentence, fmu_name, structure_sets

    variant = f"{viewer_model.name}+{STRUCTURE}"
    listed = [structures.variant_name(b, parts) for b in SWITCH_MODELS for parts in structure_sets()]
    about = first_sentence(structures.data()[STRUCTURE]["description"])
    page.get_by_text("Model variants", exact=True).click()           # the folder opens

    def shows_list():
        text = page_text(page)
        return all(re.search(rf"^{re.escape(v)} \(", text, re.M) for v in listed) and about in text

    wait_for(shows_list, "every variant with its description under Model variants",
             lambda: "listed: " + "; ".join(v for v in listed
                                            if re.search(rf"^{re.escape(v)} \(", page_text(page), re.M)))
    assert re.search(rf"^{re.escape(variant)} \(available\): \[{STRUCTURE}\] {re.escape(about)}",
                     page_text(page), re.M)
    page.get_by_text("Model variants", exact=True).click()

    choose(page, "Model", variant)
    wait_for(lambda: dropdown_value(page, "Model") == variant and f"{variant} at rest" in page_text(page),
             f"the switch to {variant}", lambda: f"Model {dropdown_value(page, 'Model')!r}; {shown(page, 'Status')}")
    text = page_text(page)
    spec, _ = read_model_file(variant)
    assert f"{variant}: {viewer_model.nq} DoF, {viewer_model.nmus} muscles, stepped by {fmu_name(spec)}" in text
    assert f"with {STRUCTURE}: [{STRUCTURE}] {about}" in text            # the running model's description
    assert "Reflex: off, the plain model" in text
    before = readout(page, "pm3_flexion", text)
    set_slider(page, "FDPM", 1.0)
    click_in_group(page, "Run", "Play")
    wait_for(lambda: value(page, "pm3_flexion") > before + 5.0, f"FDPM to flex the PIP in {variant} past "
             f"{before + 5.0:.1f}°", lambda: shown(page, "pm3_flexion", "Simulated time", "Status"))

    _checkbox(page, "Reflex on").click()
    on = "Reflex: on, gain_length 1, gain_velocity 0.1"
    wait_for(lambda: on in page_text(page), f"the reflex to switch on ({on!r})", lambda: shown(page, "Reflex"))
    text = page_text(page)
    assert "Reflex active: yes" in text
    assert slider_value(page, "gain_length") == pytest.approx(1.0)         # the preset, shown
    assert slider_value(page, "gain_velocity (s)") == pytest.approx(0.1)
    t_on = readout(page, "Simulated time", text)
    set_slider(page, "FDPM", 0.0)                   # the finger extends: the flexors stretch, the reflex acts
    wait_for(lambda: value(page, "Reflex excitation change") > 1e-3,
             "the reflex to act (a reflex excitation change above 0.001)",
             lambda: shown(page, "Reflex", "Simulated time", "Status"))
    assert readout(page, "Simulated time") > t_on

    _checkbox(page, "Reflex on").click()
    off = "Reflex: off, the plain model"
    wait_for(lambda: off in page_text(page), "the reflex to switch off", lambda: shown(page, "Reflex"))
    t_off = value(page, "Simulated time")
    wait_for(lambda: value(page, "Simulated time") > t_off + 0.2,
             f"the plain model to step on past t = {t_off + 0.2:.2f} s",
             lambda: shown(page, "Simulated time", "Status"))
    click_in_group(page, "Run", "Reset")
    wait_for(lambda: value(page, "Simulated time") < t_off, f"the reset (a simulated time below {t_off} s)",
             lambda: shown(page, "Simulated time", "Status"))
    assert "Reflex: off, the plain model" in page_text(page)

    choose(page, "Model", viewer_model.name)           # back, done (not only chosen) before the test ends
    wait_for(lambda: f"{viewer_model.name} at rest at its start posture" in page_text(page),
             f"the switch back to {viewer_model.name}", lambda: shown(page, "Status"))
    assert sorted(excitation_sliders(page)) == sorted(viewer_model.muscle_names)


class ExcitationSource:
    """An LSL outlet of excitations (double precision, labelled by muscle), pushed at 100 Hz
    from a thread until stop()."""

    def __init__(self, name: str, labels, values):
        import pylsl

        info = pylsl.StreamInfo(name, "Excitation", len(labels), 100.0, pylsl.cf_double64,
                                lsl_loopback.unique("exc-src"))
        chans = info.desc().append_child("channels")
        for lab in labels:
            chans.append_child("channel").append_child_value("label", lab)
        self.outlet, self.values = pylsl.StreamOutlet(info), np.asarray(values, float)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.wait(0.01):
            self.outlet.push_sample(self.values.tolist())

    def stop(self):
        self._stop.set()
        self._thread.join()
        self.outlet = None              # the stream's source goes away


def test_live_mode_follows_an_lsl_excitation_stream(browser, hand_spec, hand_fmu, presets):
    """--live-excitation: the simulation's excitations are the stream's (labels in another
    order than the model's), the sliders show them and cannot be moved, the latency is on
    screen; when the stream stops the page says "stream lost", the excitations are released,
    the simulation goes on, and a new stream of that name is followed again."""
    from handsim.viewer.app import App, Options
    from handsim.viewer.fmu_runner import ViewerFmu
    from handsim.viewer.models import Catalog, how_to_build

    spec, path = hand_spec
    model = handsim.Model(spec, path)
    names = list(model.muscle_names)
    labels = names[::-1]
    values = np.random.default_rng(4).uniform(0.05, 0.6, len(names))
    expected = np.array([values[labels.index(n)] for n in names])
    stream = lsl_loopback.unique("excitations")
    # the source, the viewer and the browser driver share this process: on a loaded machine the
    # source's 100 Hz pushes can pause for longer than the viewer's default 0.5 s silence limit
    opts = Options(port=free_port(), fmu=hand_fmu, model=str(path), live_excitation=stream, live_timeout=2.0,
                   frame_rate=FRAME_RATE, mesh_cell=MESH_CELL_MM / 1000.0)
    fmu = ViewerFmu(Path(hand_fmu), model, how_to_build(spec, path, hand_fmu))
    app = App(opts, model, fmu, presets, Catalog(None, start_spec_path=path, start_fmu=hand_fmu))
    runner = threading.Thread(target=app.run, daemon=True)
    runner.start()
    source = ExcitationSource(stream, labels, values)
    pg = None
    try:
        wait_for(lambda: np.array_equal(app.sim.snapshot().u, expected), "the simulation to take the stream's "
                 "excitations", lambda: f"u = {app.sim.snapshot().u.round(3)} (want {expected.round(3)}); "
                                        f"{app.live.readout()[0]}")
        pg = open_page(browser, app.url, 960, 640)

        def sliders_show_stream():
            v = slider_values(pg)
            return all(abs(v.get(n, np.nan) - expected[i]) < 1.5e-3 for i, n in enumerate(names))

        def sliders_seen():
            v = slider_values(pg)
            return ", ".join(f"{n} {v.get(n, np.nan):.4f} (stream {expected[i]:.4f})" for i, n in enumerate(names))

        wait_for(sliders_show_stream, "the sliders to show the streamed excitations", sliders_seen)
        thumb = pg.locator(f"xpath={_row(names[0])}//*[@role='slider']")
        assert thumb.get_attribute("aria-disabled") == "true", "a live slider can be moved"
        edits = []                      # what the slider's handler handed to the simulation
        set_excitation = app.sim.set_excitation
        app.sim.set_excitation = lambda i, v: (set_excitation(i, v), edits.append((i, v)))
        set_slider(pg, names[0], 0.95)             # its number box: the stream's value stays
        # the page sends 0.95, or (when the viewer's refresh reached the box first) the stream's value
        wait_for(lambda: any(i == 0 for i, _ in edits),
                 f"the viewer to hand the edit of {names[0]}'s number box to the simulation",
                 lambda: f"edits {edits}")
        seq = app.sim.snapshot().seq
        wait_for(lambda: app.sim.snapshot().seq > seq + 1, "two simulation steps after the edit",
                 lambda: f"snapshot {app.sim.snapshot().seq} (edit at {seq}); {shown(pg, 'Status')}")
        assert np.array_equal(app.sim.snapshot().u, expected)
        wait_for(sliders_show_stream, "the slider to show the stream's value again", sliders_seen)
        assert "Model" not in [lab for lab in page_labels(pg)], "live mode offers a model switch"
        lat = wait_for(lambda: readout(pg, "Live latency"), "the live latency readout",
                       lambda: shown(pg, "Live"))
        assert 0 < lat < 200, lat                  # ms: loopback LSL at 100 Hz
        assert "Live input (excitation): live" in page_text(pg)
        t_live = app.sim.snapshot().t

        source.stop()
        wait_for(lambda: "stream lost" in page_text(pg), "the page to say the stream is lost",
                 lambda: shown(pg, "Live"))
        assert "Live latency: n/a" in page_text(pg)
        wait_for(lambda: not app.sim.snapshot().u.any(), "the excitations to be released",
                 lambda: f"u = {app.sim.snapshot().u.round(3)}")
        t_lost = app.sim.snapshot().t
        assert t_lost > t_live and runner.is_alive()
        wait_for(lambda: app.sim.snapshot().t > t_lost + 0.3, "the simulation to go on without a stream",
                 lambda: f"t = {app.sim.snapshot().t:.3f} s (lost at {t_lost:.3f} s); {shown(pg, 'Status')}")

        source = ExcitationSource(stream, labels, values[::-1])      # a new source of that name
        wait_for(lambda: np.array_equal(app.sim.snapshot().u, expected[::-1]), "the new stream to be followed",
                 lambda: f"u = {app.sim.snapshot().u.round(3)} (want {expected[::-1].round(3)}); "
                         f"{app.live.readout()[0]}")
        wait_for(lambda: "Live input (excitation): live" in page_text(pg), "the page to show it live",
                 lambda: shown(pg, "Live"))
    finally:
        if pg is not None:
            pg.close()
        source.stop()
        app.stop()
        runner.join(WAIT_LIMIT)
    assert not runner.is_alive(), f"the viewer did not stop within {WAIT_LIMIT:.0f} s"


def test_live_emg_follows_the_synthetic_source(viewer_model):
    """--live-emg: the synthetic EMG source over LSL, through handsim.emg's pipeline and the
    synthetic channel map, gives live excitations with a latency readout."""
    from handsim.viewer.live import EmgFollower, Live

    name = lsl_loopback.unique("emg")
    src = subprocess.Popen([sys.executable, "-m", "handsim.emg.synth", "--lsl", "--name", name, "--duration", "8"],
                           env=lsl_loopback.env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    live = Live(EmgFollower(name, viewer_model.muscle_names, REPO / "handsim/data/synthetic_emg_map.toml"), "EMG")
    live.start()
    try:
        wait_for(lambda: "live:" in live.readout()[0], "the EMG stream to be followed", lambda: live.readout()[0])
        wait_for(lambda: live.excitations().max() > 0 and readout(None, "Live latency", live.readout()[1]),
                 "excitations and a latency", lambda: f"largest excitation {live.excitations().max():.3f}; "
                                                      f"{live.readout()[1]}")
        assert 0 < readout(None, "Live latency", live.readout()[1]) < 500
    finally:
        live.stop()
        src.kill()
        src.wait()


def page_labels(pg) -> list[str]:
    return [x.strip() for x in pg.locator("label").all_inner_texts()]


def test_live_and_pace_options_are_checked_before_start(hand_fmu, hand_spec, tmp_path):
    from handsim.viewer.__main__ import main

    base = ["--fmu", str(hand_fmu), "--model", str(hand_spec[1]), "--port", str(free_port())]
    for extra, words in ((["--live-emg", "x"], "--live-emg needs --live-map"),
                         (["--live-excitation", "x", "--live-emg", "y"], "follow one stream"),
                         (["--live-excitation", "x", "--live-map", "m.toml"], "--live-map is for --live-emg"),
                         (["--live-emg", "x", "--live-map", str(tmp_path / "none.toml")], "--live-map: no file"),
                         (["--live-excitation", "x", "--live-timeout", "0"], "--live-timeout must be > 0"),
                         (["--frame-rate", "0"], "--frame-rate must be from 1 to 60 per second, got 0"),
                         (["--frame-rate", "nan"], "--frame-rate must be from 1 to 60 per second, got nan")):
        p = subprocess.run([sys.executable, "-m", "handsim.viewer", *base, *extra], cwd=REPO, capture_output=True,
                           text=True, timeout=WAIT_LIMIT)
        assert p.returncode == 2 and words in p.stderr, (extra, p.stderr)


def test_catalog_finds_the_models_and_checks_their_fmus(tmp_path, hand_spec, hand_fmu):
    from handsim.paths import BUILD_DIR, DATA_DIR
    from handsim.viewer.models import Catalog, fmu_name, how_to_build
    from handsim.viewer.scene import skeleton_key

    spec, path = hand_spec
    name = spec["name"]
    shutil.copy(hand_fmu, tmp_path / fmu_name(spec))
    fake = "hand37" if name != "hand37" else "hand24"          # an FMU that claims the name, stale
    with zipfile.ZipFile(tmp_path / fmu_name(read_model_file(fake)[0]), "w") as z:
        z.writestr("modelDescription.xml", f'<fmiModelDescription modelName="{fake}" guid="{{0}}"/>')
    (tmp_path / "data").mkdir()
    for n in SWITCH_MODELS:
        shutil.copy(read_model_file(n)[1], tmp_path / "data" / f"{n}.json")
    (tmp_path / "data" / "notes.json").write_text("[]")         # not a model: not listed
    cat = Catalog(tmp_path, data_dir=tmp_path / "data")
    assert [n for n, e in cat.entries.items() if not e.structures] == ["hand24", "hand37"]
    assert cat.entries[name].available and cat.entries[name].label() == name
    e = cat.entries[fake]
    assert not e.available and e.label() == f"{fake} (FMU out of date)"
    assert re.fullmatch(rf"\S*{fmu_name(e.spec)} does not match {fake} \(it was built from an older or changed "
                        rf"{fake}\.json\): run `python build_fmu\.py --model \S*{fake}\.json --output \S*`", e.problem)
    (tmp_path / fmu_name(e.spec)).unlink()
    e = cat.get(fake)                                           # checked again: the file went
    assert e.label() == f"{fake} (FMU missing)" and " not found: run `python build_fmu.py" in e.problem
    assert cat.get(fake, rescan=False).label(current=True) == fake
    # --fmu overrides the start model's FMU only; build/'s FMUs are built by `make fmu`
    cat = Catalog(tmp_path, start_spec_path=path, start_fmu=hand_fmu)
    assert cat.entries[name].fmu_path == hand_fmu and cat.entries[fake].fmu_path.parent == tmp_path
    for n in SWITCH_MODELS:
        s, p = read_model_file(n)
        assert how_to_build(s, p, BUILD_DIR / fmu_name(s)) == "make fmu"
        other_dir = how_to_build(s, DATA_DIR / f"{n}.json", tmp_path / "x.fmu")
        assert other_dir.startswith(f"python build_fmu.py --model {n} --output ")
    # the models share their bones: a switch between them keeps the scene
    assert len({skeleton_key(read_model_file(n)[0]) for n in SWITCH_MODELS}) == 1
    moved = read_model_file("hand24")[0]
    moved = dict(moved, dofs=[dict(d, pos=[0.01, 0.02, 0.03]) if i == 3 else d for i, d in enumerate(moved["dofs"])])
    assert skeleton_key(moved) != skeleton_key(read_model_file("hand24")[0])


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
                       r"no\.json not found: write it with `python -m handsim\.viewer\.equilibria --out "),
        "no FMU directory": ([*fmu, *free, "--fmu-dir", str(tmp_path / "nodir")],
                             r"nodir is not a directory: pass --fmu-dir"),
    }
    try:
        procs = {k: subprocess.Popen([sys.executable, "-m", "viewer", "--model", str(hand_spec[1]), *a], cwd=REPO,
                                     stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True) for k, (a, _) in cases.items()}
        results = {k: p.communicate(timeout=WAIT_LIMIT) + (p.returncode,) for k, p in procs.items()}
    finally:
        busy.close()
    for k, (out, err, rc) in results.items():
        assert rc == 2, f"{k}: exit code {rc}\n{out}\n{err}"
        lines = err.strip().splitlines()
        assert len(lines) == 1, f"{k}: not one line:\n{err}"
        assert re.search(cases[k][1], lines[0]), f"{k}: {lines[0]}"


class StubFmu:
    """Stands in for handsim.viewer.fmu_runner.ViewerFmu: a 1-DoF, 2-muscle 'FMU' whose steps fail from
    t = fail_at on (as the FMU does, it stays at the last good point)."""

    dof_names, muscle_names, tips, solver_h = ("a",), ("M1", "M2"), ("index",), 0.001
    has_reflex = False           # an FMU built before the reflex.* parameters

    def __init__(self, fail_at=float("inf")):
        self.time, self.fail_at, self.closed = 0.0, fail_at, False

    def reset(self, q0=None, u=None, tip=None, a0=None):
        self.time = 0.0

    def set_inputs(self, u, tip=None):
        self.u = np.array(u)

    def do_step(self, H):
        from handsim.fmu.instance import FmuStepError

        if self.time + H > self.fail_at + 1e-12:
            raise FmuStepError(f"fmi2DoStep: diverged at t = {self.time:.2f} s")
        self.time += H

    def outputs(self):
        return np.array([self.time]), np.zeros(1), np.zeros(2), np.zeros(2)

    def start_at(self, x, u, tip=None):
        self.time = 0.0
        return True

    def close(self):
        self.closed = True


def test_simulation_pauses_on_an_fmu_error_and_resumes_after_reset():
    from handsim.viewer.simulation import Simulation

    sim = Simulation(StubFmu(fail_at=0.05))
    sim.set_speed(None)
    sim.start()
    try:
        wait_for(lambda: sim.snapshot().error, "the step error", lambda: f"t = {sim.snapshot().t:.3f} s, no error")
        snap = sim.snapshot()
        assert not snap.playing and snap.t == pytest.approx(0.05)
        assert "diverged at t = 0.05 s" in snap.error and "smaller steps" in snap.error
        sim.reset()
        wait_for(lambda: sim.snapshot().t < 0.05 and sim.snapshot().error is None, "the reset",
                 lambda: f"t = {sim.snapshot().t:.3f} s, error {sim.snapshot().error!r}")
        sim.fmu.fail_at = float("inf")
        sim.play(True)
        wait_for(lambda: sim.snapshot().t > 0.2, "the simulation to go on past t = 0.2 s",
                 lambda: f"t = {sim.snapshot().t:.3f} s, playing {sim.snapshot().playing}")
    finally:
        sim.stop()
    assert sim.fmu.closed


def test_simulation_holds_the_chosen_pace():
    from handsim.viewer.simulation import Simulation

    sim = Simulation(StubFmu())
    sim.set_speed(0.25)
    sim.start()

    def clock():                    # (wall time, simulated time) read together
        return time.perf_counter(), sim.snapshot().t

    try:
        wait_for(lambda: sim.snapshot().t > 0.0, "the first step", lambda: f"t = {sim.snapshot().t} s")
        wall0, t0 = clock()
        # a quarter of a second simulated: 1 s of wall time at the pace asked for; the pace is
        # simulated over wall time between two readings, however long the wait for the second
        wall1, t1 = wait_for(lambda: (lambda c: c if c[1] >= t0 + 0.25 else None)(clock()),
                             f"0.25 s simulated after t = {t0:.2f} s",
                             lambda: f"t = {sim.snapshot().t:.3f} s after {time.perf_counter() - wall0:.1f} s")
        rtf = sim.snapshot().rtf
    finally:
        sim.stop()
    pace = (t1 - t0) / (wall1 - wall0)
    assert 0.18 <= pace <= 0.3, (pace, t1 - t0, wall1 - wall0)
    assert rtf == pytest.approx(0.25, abs=0.05)


def test_bones_are_posed_by_the_models_own_kinematics(viewer_model):
    """Merging the bones per link and posing the links gives every vertex where
    Model.body_poses puts its bone."""
    import trimesh

    from handsim.viewer.scene import link_meshes, meshes_dir

    q = viewer_model.q_pep + np.random.default_rng(1).uniform(-0.3, 0.3, viewer_model.nq)
    pos, rot = viewer_model.link_poses(q)
    poses = viewer_model.body_poses(q)
    for lm in link_meshes(viewer_model.spec, cell=0.0):
        world = lm.vertices if lm.link < 0 else lm.vertices @ rot[lm.link].T + pos[lm.link]
        expected = []
        for b in viewer_model.spec["bodies"]:
            if b["link"] != lm.link:
                continue
            p, R = poses[b["name"]]
            for m in b["meshes"]:
                v = trimesh.load(os.path.join(meshes_dir(), m["file"]), force="mesh", process=False).vertices
                v = (v * m["scale"]) @ np.reshape(m["rot"], (3, 3)).T + m["pos"]
                expected.append(v @ R.T + p)
        np.testing.assert_allclose(world, np.vstack(expected), atol=1e-12)


def test_muscle_groups_come_from_the_names():
    from handsim.viewer.names import digit_dofs, muscle_groups

    groups = muscle_groups(handsim.load_model("hand24").muscle_names)
    assert groups["wrist"] == ["ECRL", "ECRB", "ECU", "FCR", "FCU", "PL"]
    assert groups["thumb"] == ["EPL", "EPB", "FPL", "APL"]
    assert len(groups["finger flexors"]) == 8 and len(groups["finger extensors"]) == 6
    assert "intrinsic" not in groups
    assert muscle_groups(["FDPM", "OP", "LU_RB2"])["intrinsic"] == ["OP", "LU_RB2"]
    digits = digit_dofs(handsim.load_model("hand24").dof_names)
    assert [len(digits[d]) for d in ("wrist", "thumb", "index", "little")] == [2, 4, 4, 4]



def test_fallback_solver_step_is_the_fmus_default(hand_fmu, hand_spec):
    """The viewer paces itself by the FMU's solver.h: its start value (the model's own
    default), and for an FMU that gives none, the default an FMU has when its model file
    sets none (limits.DEFAULT_SOLVER_H)."""
    import fmpy
    from handsim import limits
    from handsim.core import codegen
    from handsim.viewer.fmu_runner import solver_step
    assert solver_step({}) == solver_step({"solver.h": None}) == limits.DEFAULT_SOLVER_H
    assert codegen.solver_step({"name": "x"}) == limits.DEFAULT_SOLVER_H
    md = fmpy.read_model_description(str(hand_fmu))
    start = {v.name: v.start for v in md.modelVariables}
    assert solver_step(start) == float(start["solver.h"]) == codegen.solver_step(hand_spec[0])


def test_catalog_lists_every_variant_with_its_description_and_each_loads(tmp_path):
    """Each base alone, each passive structure alone and all of them; every listed model
    loads by its name with load_model (the same spec, so the same GUID and FMU name), and
    its description is its structures' text from the data file."""
    from handsim import structures
    from handsim.viewer.models import Catalog, structure_sets

    cat = Catalog(tmp_path)                                    # no FMUs: every model unavailable
    expected = [structures.variant_name(b, parts) for b in SWITCH_MODELS for parts in structure_sets()]
    assert list(cat.entries) == expected
    assert "hand24+orl+ligaments+extensor" in expected and "hand37+extensor" in expected
    data = structures.data()
    texts = {"orl": [data["orl"]["description"]], "extensor": [data["extensor"]["description"]],
             "ligaments": [data["volar_plates"]["description"], data["mcp_collaterals"]["description"]]}
    for name, e in cat.entries.items():
        model = handsim.load_model(name)
        assert model.name == name and model.guid == e.guid
        assert e.fmu_path.name == fmu_package.default_output(model.spec).name
        assert e.short == "FMU missing" and f"run `{e.how}`" in e.problem
        assert e.description and e.summary
        if not e.structures:
            assert "without passive structures" in e.description
        # the FMU directory is not build/: the command names the file
        assert e.how == f"python build_fmu.py --model {name} --output {e.fmu_path}"
        if not e.structures:
            continue
        for s in e.structures:
            for text in texts[s]:
                assert text in e.description, f"{name}: the {s} description is not the data file's"
        assert all(text not in e.description for s in texts if s not in e.structures for text in texts[s])
    # a variant given as the start model is its own entry, with the FMU given for it
    spec, path = read_model_file("hand24+orl")
    cat = Catalog(tmp_path, start_spec_path=path, start_fmu=tmp_path / "mine.fmu", start_structures=("orl",))
    assert cat.start_name == "hand24+orl" and cat.entries["hand24+orl"].fmu_path == tmp_path / "mine.fmu"
    assert cat.entries["hand24"].fmu_path == tmp_path / "HandSim.fmu"


def test_the_reflex_switches_on_and_off_in_the_running_fmu(hand_spec, hand_fmu):
    """Switching the reflex on mid-run sets the FMU's reflex.* without a jump (the preset
    gains when every gain is 0) and the reflex then changes what the muscles receive;
    parameters apply at the next step; a reset keeps them; off is every gain 0 again."""
    from handsim.limits import REFLEX_NAMES
    from handsim.viewer.fmu_runner import ViewerFmu
    from handsim.viewer.simulation import REFLEX_PRESET, Simulation

    spec, path = hand_spec
    model = handsim.Model(spec, path)
    u = np.zeros(model.nmus)
    u[[i for i, n in enumerate(model.muscle_names) if n.startswith("FD")]] = 0.4
    sim = Simulation(ViewerFmu(hand_fmu, model, "make fmu"))
    fmu = sim.fmu
    assert sim.reflex_supported
    vr = [fmu.vr[f"reflex.{n}"] for n in REFLEX_NAMES]
    sim.set_speed(None)
    sim.set_excitations(u)
    sim.start()
    try:
        wait_for(lambda: sim.snapshot().t > 0.2, "the FMU to step past t = 0.2 s",
                 lambda: f"t = {sim.snapshot().t:.3f} s, error {sim.snapshot().error!r}")
        sim.play(False)
        wait_for(lambda: not sim.snapshot().playing, "the pause", lambda: "still playing")
        before = sim.snapshot()
        assert not before.reflex and not before.reflex_active
        sim.set_reflex(True, {"gain_length": 0.0, "gain_velocity": 0.0, "gain_force": 0.0})
        wait_for(lambda: sim.snapshot().reflex, "the reflex to switch on", lambda: "the snapshot says off")
        snap = sim.snapshot()
        assert snap.t == before.t and snap.reflex_active
        np.testing.assert_allclose(snap.q, before.q, rtol=0, atol=1e-12)        # bumpless
        got = dict(zip(REFLEX_NAMES, fmu._slave.getReal(vr)))
        assert {k: got[k] for k in REFLEX_PRESET} == REFLEX_PRESET             # in the FMU itself
        assert snap.reflex_added < 1e-9                                         # nothing in transit yet
        sim.set_excitations(np.zeros(model.nmus))                               # the flexors let go: stretch
        sim.play(True)
        wait_for(lambda: sim.snapshot().reflex_added > 1e-3, "the reflex to change the excitations by 0.001",
                 lambda: f"reflex_added {sim.snapshot().reflex_added:.2g} at t = {sim.snapshot().t:.3f} s")
        sim.set_reflex(True, {"gain_length": 2.0, "gain_velocity": 0.1, "delay": 0.03})
        wait_for(lambda: dict(zip(REFLEX_NAMES, fmu._slave.getReal(vr)))["delay"] == 0.03, "the new gains in the FMU",
                 lambda: f"{dict(zip(REFLEX_NAMES, fmu._slave.getReal(vr)))}")
        sim.play(False)
        sim.reset()
        wait_for(lambda: sim.snapshot().t == 0.0, "the reset to t = 0", lambda: f"t = {sim.snapshot().t:.3f} s")
        assert dict(zip(REFLEX_NAMES, fmu._slave.getReal(vr)))["gain_length"] == 2.0   # kept over the reset
        sim.set_reflex(False)
        wait_for(lambda: not sim.snapshot().reflex, "the reflex to switch off", lambda: "the snapshot says on")
        got = dict(zip(REFLEX_NAMES, fmu._slave.getReal(vr)))
        assert all(got[g] == 0.0 for g in ("gain_length", "gain_velocity", "gain_force"))
        assert not sim.snapshot().reflex_active and sim.snapshot().reflex_added == 0.0
    finally:
        sim.stop()


def test_a_discarded_step_is_undone_and_the_next_step_runs(hand_fmu, hand_spec):
    """A communication step too long for the FMU's internal step limit is discarded (FMI 2.0:
    StepFailed, no further doStep until a state is set): the runner restores the state of the
    last good point, so the simulation steps on from there."""
    from handsim.fmu.instance import FmuStepError
    from handsim.viewer.fmu_runner import ViewerFmu

    spec, path = hand_spec
    fmu = ViewerFmu(Path(hand_fmu), handsim.Model(spec, path), "make fmu")
    try:
        fmu.reset()
        fmu.do_step(0.01)
        q_good = fmu.outputs()[0].copy()
        with pytest.raises(FmuStepError, match="internal steps"):
            fmu.do_step(1000.0)
        assert fmu.time == pytest.approx(0.01) and np.array_equal(fmu.outputs()[0], q_good)
        fmu.do_step(0.01)
        assert fmu.time == pytest.approx(0.02)
    finally:
        fmu.close()

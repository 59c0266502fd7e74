"""python -m handsim.viewer.screenshot [--out docs/viewer.png] [--model hand24]: the README's
picture of the viewer, made the same way every time.

Starts the viewer on a free port, opens it in Debian's chromium (headless, software WebGL,
through Playwright), picks FDPM and the finger flexors' plot, lets the plots fill for a few
seconds at rest, excites the finger flexors (and a little of two extensors), folds away the
long folders so the muscle panel and the plots show, and once FDPM is active writes the
window as a PNG (atomically).
"""
from __future__ import annotations

import argparse
import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--no-first-run", "--disable-dev-shm-usage"]
EXCITE = {"FDPM": 1.0, "FDSM": 0.8, "FDPI": 0.7, "FDPR": 0.7, "FDSI": 0.5, "EDCM": 0.3, "ECRL": 0.4}
FOLD = ("Stability", "Posture presets", "Excitations", "Joint angles", "Simulation")
AFTER = 1.5                # s after FDPM's activation passes 0.9: the plots show the step


def _row(label: str) -> str:
    return f"//label[normalize-space()='{label}']/ancestor::div[contains(@class,'mantine-Flex-root')][1]"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _activated(text: str, level: float = 0.9) -> bool:
    m = re.search(r"^Activation: ([0-9.]+)", text, re.M)
    return m is not None and float(m.group(1)) >= level


def shoot(out: Path, model: str, fmu: str | None, settle: float = 6.0, size=(1500, 1250)) -> Path:
    from playwright.sync_api import sync_playwright

    from handsim.atomic_file import atomic_path

    if not os.path.exists(CHROMIUM):
        raise SystemExit(f"{CHROMIUM} is missing: install Debian's chromium (apt-get install chromium)")
    port = _free_port()
    cmd = [sys.executable, "-m", "handsim.viewer", "--port", str(port), "--model", model]
    if fmu:
        cmd += ["--fmu", fmu]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    lines: list[str] = []
    up = threading.Event()

    def read():
        for line in proc.stdout:
            lines.append(line.rstrip())
            if "handsim viewer: http" in line:
                up.set()

    threading.Thread(target=read, daemon=True).start()
    try:
        if not up.wait(120) or proc.poll() is not None:
            raise SystemExit("the viewer did not start:\n" + "\n".join(lines[-10:]))
        url = re.search(r"handsim viewer: (http://\S+)", "\n".join(lines)).group(1)
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
            page = browser.new_page(viewport={"width": size[0], "height": size[1]})
            page.goto(url)
            page.wait_for_selector(".uplot", state="attached", timeout=60_000)
            page.locator(f"xpath={_row('Muscle')}//input[@role='combobox']").click()
            page.get_by_role("option", name="FDPM", exact=True).click()
            page.locator(f"xpath={_row('Muscle group')}//input[@role='combobox']").click()
            page.get_by_role("option", name="finger flexors", exact=True).click()
            time.sleep(settle)              # the plots fill at rest
            for name, value in EXCITE.items():
                box = page.locator(f"xpath={_row(name)}//input[contains(@class,'mantine-NumberInput-input')]")
                if box.count():
                    box.fill(f"{value:g}")
                    box.press("Enter")
            for title in FOLD:              # fold the long folders: the muscles and plots show
                page.locator(f"xpath=//*[not(self::label)][normalize-space(text())='{title}']").first.click()
            close = page.locator(".mantine-Notification-closeButton")   # the software-WebGL notice
            for i in range(close.count()):
                close.nth(i).click()
            t0 = time.monotonic()
            while not _activated(page.inner_text("body")):                 # FDPM active
                if time.monotonic() - t0 > 60:
                    raise SystemExit("the muscles did not activate in the viewer")
                time.sleep(0.1)
            time.sleep(AFTER)
            out.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(out) as tmp:
                page.screenshot(path=str(tmp), type="png")
            browser.close()
    finally:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m handsim.viewer.screenshot", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("docs/viewer.png"))
    ap.add_argument("--model", default="hand24")
    ap.add_argument("--fmu", default=None, help="the model's FMU (default: the viewer's)")
    args = ap.parse_args(argv)
    print(f"wrote {shoot(args.out, args.model, args.fmu)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Notebook 04's explorer, used as a person uses it: JupyterLab in headless Chromium, run all, drag a slider.

The test starts JupyterLab on a free port in a temporary folder holding a copy of notebook 04 with small
parameters injected (as the other notebook tests do), opens it in headless Chromium (Debian's ``chromium``
package, driven by the ``playwright`` Python package; no browser download), runs all cells from the Run
menu, drags the first explorer's x slider and checks that

* every code cell ran and none shows an error output (read back from the notebook JupyterLab saved),
* the explorer's trame view shows different pixels after the drag than before.

It skips when Chromium or playwright is missing, and fails instead under ``CI=true``. Screenshots of the
notebook and of the view before and after the drag are written to ``HEARTKIT_SCREENSHOTS`` when set.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from nbrun import ROOT, inject_parameters
from test_notebook_04 import SMALL

NOTEBOOK = "04_exploring_handle_deformation.ipynb"


def _need(what: str, why: str):
    if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        pytest.fail(f"{what} is missing under CI=true: {why}")
    pytest.skip(f"{what} is missing: {why}")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_http(url: str, proc, timeout: float):
    import urllib.request

    t0 = time.time()
    while time.time() - t0 < timeout:
        if proc.poll() is not None:
            raise RuntimeError(f"jupyter lab exited with {proc.returncode}:\n{proc.stdout.read()[-3000:]}")
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                if r.status == 200:
                    return
        except Exception:
            time.sleep(0.3)
    raise TimeoutError(f"jupyter lab did not answer at {url} within {timeout:.0f} s")


def _pixels(png: bytes):
    import io

    import numpy as np
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def _changed(before: bytes, after: bytes) -> float:
    """Share of pixels that differ visibly between two screenshots of the same element."""
    a, b = _pixels(before), _pixels(after)
    if a.shape != b.shape:
        return 1.0
    return float((abs(a - b).sum(axis=2) > 30).mean())


def _run_all(page):
    """Run > Run All Cells, as a person does; tried again if no cell starts (a menu opened too early)."""
    started = """() => [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')]
                         .some(e => /\\[(\\*|\\d+)\\]/.test(e.textContent))"""
    for _ in range(3):
        page.locator(".lm-MenuBar-itemLabel", has_text="Run").first.click()
        page.locator(".lm-Menu-item", has_text="Run All Cells").first.click()
        try:
            page.wait_for_function(started, timeout=10_000, polling=200)
            return
        except Exception:
            page.keyboard.press("Escape")
    raise AssertionError("Run > Run All Cells started no cell")


@contextlib.contextmanager
def _screenshot_on_failure(folder):
    pages = []
    try:
        yield pages
    except Exception:
        if folder and pages:
            try:
                pages[0].screenshot(path=str(folder / "failure.png"), full_page=False)
            except Exception:
                pass
        raise


@pytest.mark.notebook
def test_explorer_in_jupyterlab_moves_the_view():
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        _need("chromium", "install Debian's package: apt-get install -y chromium")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _need("playwright", "pip install playwright (the dev extra); no browser download is needed")
    jupyter = Path(sys.executable).with_name("jupyter")
    if not jupyter.exists():
        _need("jupyter", f"no jupyter next to {sys.executable}")
    import nbformat

    shots = Path(os.environ["HEARTKIT_SCREENSHOTS"]) if os.environ.get("HEARTKIT_SCREENSHOTS") else None
    if shots:
        shots.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="heartkit_lab_") as d:
        work = Path(d)
        nb = inject_parameters(nbformat.read(ROOT / "notebooks" / NOTEBOOK, as_version=4),
                               {**SMALL, "RESULTS": str(work / "results")})
        nbformat.write(nb, work / NOTEBOOK)
        # every cell in the page (JupyterLab otherwise renders only the cells near the viewport)
        settings = work / ".jupyter" / "lab" / "user-settings" / "@jupyterlab" / "notebook-extension"
        settings.mkdir(parents=True)
        (settings / "tracker.jupyterlab-settings").write_text('{"windowingMode": "none"}')
        port, token = _free_port(), secrets.token_hex(16)
        env = {k: v for k, v in os.environ.items() if k not in ("HEARTKIT_FAST", "HEARTKIT_STATIC", "MPLBACKEND")}
        env.update(VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow", HEARTKIT_NO_PROGRESS="1",
                   JUPYTER_CONFIG_DIR=str(work / ".jupyter"), JUPYTER_RUNTIME_DIR=str(work / ".runtime"))
        lab = subprocess.Popen(
            [str(jupyter), "lab", "--no-browser", f"--port={port}", "--ip=127.0.0.1", f"--ServerApp.token={token}",
             f"--ServerApp.root_dir={work}", "--ServerApp.open_browser=False", "--LabApp.news_url=",
             "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"]
            + (["--allow-root"] if hasattr(os, "geteuid") and os.geteuid() == 0 else []),
            cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            _wait_http(f"http://127.0.0.1:{port}/api/status?token={token}", lab, 60)
            with sync_playwright() as pw, _screenshot_on_failure(shots) as holder:
                browser = pw.chromium.launch(executable_path=chromium, headless=True,
                                             args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
                page = browser.new_page(viewport={"width": 1400, "height": 1000})
                holder.append(page)
                page.goto(f"http://127.0.0.1:{port}/lab/tree/{NOTEBOOK}?token={token}&reset")
                page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=60_000)
                page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']", timeout=60_000)
                page.wait_for_selector("text=Python 3 (ipykernel) | Idle", timeout=60_000)
                _run_all(page)
                n_code = sum(c.cell_type == "code" for c in nb.cells)
                page.on("dialog", lambda dlg: dlg.dismiss())
                # every code cell has run when every input prompt shows a number ("[*]" while running)
                page.wait_for_function(
                    """n => { const p = [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')]
                                 .map(e => e.textContent.trim());
                              return p.length === n && p.every(t => /^\\[\\d+\\]:$/.test(t)); }""",
                    arg=n_code, timeout=120_000, polling=500)
                # the first explorer: a panel with sliders and a trame view (an iframe)
                panel = page.locator(".jp-OutputArea-output .widget-vbox:has(iframe)").first
                panel.scroll_into_view_if_needed()
                view = panel.locator("iframe").first
                view.wait_for(state="visible", timeout=30_000)
                frame = view.content_frame
                frame.locator("canvas, img").first.wait_for(state="visible", timeout=30_000)
                page.wait_for_timeout(1000)
                before = view.screenshot()
                if shots:
                    (shots / "view_before.png").write_bytes(before)
                    page.screenshot(path=str(shots / "notebook.png"), full_page=False)
                slider = panel.locator(".widget-slider:has-text('x (R)') .noUi-handle, "
                                       ".widget-slider:has-text('x (R)') .slider-handle").first
                box = slider.bounding_box()
                assert box, "the explorer's x slider is not on the page"
                x0, y0 = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
                page.mouse.move(x0, y0)
                page.mouse.down()
                for i in range(1, 11):
                    page.mouse.move(x0 + 9 * i, y0)
                    page.wait_for_timeout(30)
                page.mouse.up()
                t0 = time.time()                      # the view streams a new frame once the kernel has rendered
                after = view.screenshot()
                while _changed(before, after) < 0.002 and time.time() - t0 < 10:
                    page.wait_for_timeout(250)
                    after = view.screenshot()
                if shots:
                    (shots / "view_after.png").write_bytes(after)
                    page.screenshot(path=str(shots / "notebook_after.png"), full_page=False)
                status = panel.locator(".widget-html code").first.inner_text()
                page.keyboard.press("Control+s")
                page.wait_for_timeout(1000)
                browser.close()
            changed = _changed(before, after)
            assert changed > 0.002, f"the trame view did not change after the drag ({changed:.2%} of pixels); {status}"
            assert "offset (0.00, 0.00, 0.00)" not in status, status
            saved = nbformat.read(work / NOTEBOOK, as_version=4)
            errors = [o for c in saved.cells if c.cell_type == "code" for o in c.get("outputs", [])
                      if o.get("output_type") == "error"]
            assert not errors, f"error output: {errors[0].get('ename')}: {errors[0].get('evalue')}"
            assert all(c.get("execution_count") for c in saved.cells if c.cell_type == "code")
        finally:
            lab.terminate()
            try:
                lab.wait(timeout=10)
            except subprocess.TimeoutExpired:
                lab.kill()

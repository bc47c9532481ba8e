"""The course notebooks used as a person uses them: JupyterLab in headless Chromium, run all, look (and drag).

``test_notebook_in_jupyterlab_offline[NN]`` starts JupyterLab on a free port in a temporary folder holding a copy
of notebook ``NN`` with the small parameters its own test module injects (``SMALL`` of
``tests/test_notebook_NN.py``, plus the output folder 04 and 08 are given there, here in the temporary folder),
opens it in headless Chromium (Debian's ``chromium`` package, driven by the ``playwright`` Python package; no
browser download), runs all cells from the Run menu and checks that

* no Python process reaches the network: JupyterLab's server and the notebook's kernel run with the socket
  guard of ``tests/netguard`` (:func:`nbrun.guarded_env`), which fails any non-loopback connection or name
  look-up and logs it, and the log is empty at the end; Chromium resolves no host but this machine and no
  page or frame requests a non-loopback URL (JupyterLab's news and update check are switched off, and its
  extension manager is the read-only one, which never asks PyPI);
* every code cell runs: Run All stops at a cell that fails, and the test then fails with what the page shows;
  a cell may take up to ``CELL_TIMEOUT`` s (the notebooks run *without* ``HEARTKIT_FAST``, so their views are
  live trame views and not pictures);
* every trame view (each iframe in an output area; at least one in notebook 04, any number in the others)
  renders: scrolled into view, its canvas or image inside the iframe is visible, and neither a screenshot of
  the view nor the picture it shows (the topmost loaded ``<img>`` at its centre, where trame's server-side
  rendering streams its frames, else the topmost ``<canvas>``; the view's toolbar floats above it, so the
  screenshot alone is never uniform) is blank: the standard deviation of its RGB pixels is above 2 grey
  levels (within 30 s of scrolling to it);
* after every view has been scrolled into view (the offline failure that trame-vtklocal's WebAssembly
  download caused printed its traceback only then) no output area in the page shows a traceback, an error or
  anything written to stderr;
* in the notebook JupyterLab saved, every code cell ran and none has an error output, a stderr stream or a
  printed traceback (:func:`nbrun.problems`).

Notebook 04 has one more step, after the views: its first explorer's trame view shows different pixels after
dragging the explorer's x slider than before, and the page still shows no traceback, error or stderr.

Which notebooks run is chosen by ``HEARTKIT_BROWSER_NOTEBOOKS``: unset (CI) only ``04``; ``all`` every one of
``01`` to ``08``; or a comma-separated list (``01,05``). The others are skipped. A cell index in a failure
message counts the cells of the copy, where the injected parameters cell follows the cell tagged
``parameters`` (the message names its index).

Chromium, playwright or JupyterLab missing makes the test fail with the command that installs it; with
``HEARTKIT_NO_BROWSER=1`` it is skipped on purpose instead (with that message when something is missing).
When ``HEARTKIT_SCREENSHOTS`` is set, screenshots go to its subfolder ``nbNN``: the notebook once it ran, every
view and the picture it shows (``view_<i>.png``, ``view_<i>_img.png``) with the page around it, the page on a
failure (``failure.png``), and for notebook 04 the first view before and after the drag.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

import pytest

from _browser import browser_tools, launch, need, no_browser
from nbrun import ROOT, guarded_env, inject_parameters, network_attempts, problems

NUMBERS = ("01", "02", "03", "04", "05", "06", "07", "08", "09", "10")
DEFAULT = ("04",)  # what runs when HEARTKIT_BROWSER_NOTEBOOKS is unset (CI)
MIN_VIEWS = {"04": 1}  # trame views a notebook must show at least (0 when not listed)
#: what a notebook's own test module injects besides its SMALL: the folders it writes to (here in ``work``)
EXTRA = {"08": lambda work: {"OUT": str(work / "out")}}
CELL_TIMEOUT = 900  # s: the longest a cell may run (the small parameters take ~30-120 s a notebook under nbclient)
BLANK_STD = 2.0  # grey levels: a view whose screenshot varies less than this shows nothing


def _selected() -> tuple:
    """The notebook numbers ``HEARTKIT_BROWSER_NOTEBOOKS`` asks for (:data:`DEFAULT` when it is unset or empty)."""
    raw = os.environ.get("HEARTKIT_BROWSER_NOTEBOOKS", "").strip()
    if not raw:
        return DEFAULT
    if raw.lower() == "all":
        return NUMBERS
    picked = tuple(x.strip().zfill(2) for x in raw.split(",") if x.strip())
    unknown = [x for x in picked if x not in NUMBERS]
    if unknown:
        pytest.fail(f"HEARTKIT_BROWSER_NOTEBOOKS={raw!r}: no notebook {', '.join(unknown)}; "
                    f"give 'all' or numbers among {', '.join(NUMBERS)}", pytrace=False)
    return picked


def _notebook(number: str) -> str:
    """The file name of course notebook ``number`` under ``notebooks/``."""
    found = sorted(p.name for p in (ROOT / "notebooks").glob(f"{number}_*.ipynb"))
    assert len(found) == 1, f"expected one notebooks/{number}_*.ipynb, found {found}"
    return found[0]


def _parameters(number: str, work: Path) -> dict:
    """The small parameters notebook ``number``'s own test module injects (``SMALL``), its output folders in
    ``work``."""
    small = importlib.import_module(f"test_notebook_{number}").SMALL
    return {**small, **EXTRA.get(number, lambda work: {})(work)}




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


def _blank(png: bytes) -> bool:
    """True when a screenshot shows nothing: its RGB pixels vary by no more than ``BLANK_STD`` grey levels."""
    return float(_pixels(png).std()) <= BLANK_STD


def _changed(before: bytes, after: bytes) -> float:
    """Share of pixels that differ visibly between two screenshots of the same element."""
    a, b = _pixels(before), _pixels(after)
    if a.shape != b.shape:
        return 1.0
    return float((abs(a - b).sum(axis=2) > 30).mean())


def _local_url(url: str) -> bool:
    """True for URLs that stay on this machine (loopback http/ws, data:, blob:, about:, chrome internals)."""
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https", "ws", "wss"):
        return True
    host = (parts.hostname or "").lower()
    return host in ("localhost", "127.0.0.1", "::1", "[::1]") or host.startswith("127.") or host.endswith(".localhost")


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


#: every output area in the page that shows a traceback, an error or stderr text (one line each)
_DOM_PROBLEMS = """() => {
    const cells = [...document.querySelectorAll('.jp-Notebook .jp-Cell')];
    const where = e => { const c = e.closest('.jp-Cell'); return c ? `cell ${cells.indexOf(c)}` : 'outside a cell'; };
    const found = new Map();
    const sel = ['.jp-OutputArea-output[data-mime-type="application/vnd.jupyter.stderr"]',
                 '.jp-OutputArea-output [data-mime-type="application/vnd.jupyter.stderr"]',
                 '.jp-RenderedText[data-mime-type="application/vnd.jupyter.stderr"]',
                 '.jp-OutputArea-output.jp-OutputArea-executeResult.jp-mod-error'];
    for (const e of document.querySelectorAll(sel.join(','))) {
        const o = e.closest('.jp-OutputArea-output') || e;
        found.set(o, `${where(o)}: stderr/error output: ${o.innerText.trim().slice(0, 800)}`);
    }
    for (const e of document.querySelectorAll('.jp-RenderedText')) {
        if (/Traceback/.test(e.innerText)) {
            const o = e.closest('.jp-OutputArea-output') || e;
            if (!found.has(o)) found.set(o, `${where(o)}: traceback: ${o.innerText.trim().slice(0, 800)}`);
        }
    }
    return [...found.values()];
}"""


#: the picture a trame view shows, as "IMG|" or "CANVAS|" and a PNG data URL, or null when none is loaded yet:
#: the topmost <img> at the centre of the view, else the topmost <canvas> there. trame's server-side rendering
#: streams its frames into an <img> under vtk.js's (transparent) canvas, and its toolbar floats above both, so
#: a screenshot of the whole view is never uniform, while this picture is when nothing was rendered
_RENDERING = """() => {
    const at = document.elementsFromPoint(innerWidth / 2, innerHeight / 2);
    const hit = at.find(e => e.tagName === 'IMG') || at.find(e => e.tagName === 'CANVAS');
    if (!hit) return null;
    if (hit.tagName === 'IMG' && !(hit.complete && hit.naturalWidth > 0)) return null;
    if (hit.tagName === 'CANVAS' && !(hit.width > 0 && hit.height > 0)) return null;
    const c = document.createElement('canvas');
    c.width = hit.naturalWidth || hit.width; c.height = hit.naturalHeight || hit.height;
    c.getContext('2d').drawImage(hit, 0, 0, c.width, c.height);
    return `${hit.tagName}|` + c.toDataURL('image/png');
}"""


def _rendering(view):
    """``(kind, png)`` of the picture inside a trame view's iframe (:data:`_RENDERING`), or ``(None, None)``."""
    import base64

    got = view.element_handle().content_frame().evaluate(_RENDERING)
    if not got:
        return None, None
    kind, url = got.split("|", 1)
    return kind.lower(), base64.b64decode(url.split(",", 1)[1])


def _wait_rendered(view, timeout: float = 30.0):
    """``(screenshot of the view, kind, picture inside it)`` once the picture shows something, or as they
    are after ``timeout`` s."""
    t0 = time.time()
    while True:
        kind, pic = _rendering(view)
        if (pic is not None and not _blank(pic)) or time.time() - t0 > timeout:
            return view.screenshot(), kind, pic
        time.sleep(0.5)


#: how far Run All got: code cells in the page, those showing a number, those queued or running ("[*]"),
#: and the kernel's status as the notebook's execution indicator shows it
_PROGRESS = """() => {
    const p = [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')].map(e => e.textContent.trim());
    const ind = document.querySelector('.jp-Notebook-ExecutionIndicator');
    return {total: p.length, done: p.filter(t => /^\\[\\d+\\]:$/.test(t)).length,
            queued: p.filter(t => t.includes('*')).length, kernel: ind ? ind.getAttribute('data-status') : null,
            first_not_run: [...document.querySelectorAll('.jp-Notebook .jp-Cell')].findIndex(c =>
                c.classList.contains('jp-CodeCell') &&
                !/^\\[\\d+\\]:$/.test((c.querySelector('.jp-InputPrompt') || {}).textContent?.trim() || ''))};
}"""


@dataclass
class LabSession:
    """A notebook copy served by JupyterLab and open in a headless Chromium page (:func:`jupyterlab_session`)."""

    page: object  # playwright's Page
    nb: object  # the notebook as written for JupyterLab (parameters injected, no outputs)
    path: Path  # that copy, which JupyterLab saves back
    shots: Path | None  # where screenshots go (None: nowhere)
    injected: int  # index of the injected parameters cell among the copy's cells
    ran_s: float = field(default=0.0)  # seconds from Run All to the last cell's end

    def shot(self, name: str, png: bytes | None = None):
        """Save ``png`` (else a screenshot of the page) as ``name`` in :attr:`shots`, when set."""
        if self.shots:
            if png is None:
                self.page.screenshot(path=str(self.shots / name), full_page=False)
            else:
                (self.shots / name).write_bytes(png)

    def where(self) -> str:
        return f"cell indices count the injected parameters cell, cell {self.injected}"

    def dom_problems(self) -> list:
        """Every output area in the page that shows a traceback, an error or stderr text (:data:`_DOM_PROBLEMS`)."""
        return self.page.evaluate(_DOM_PROBLEMS)

    def run_all(self, cell_timeout: float = CELL_TIMEOUT) -> float:
        """Run > Run All Cells and wait for every code cell to show its number; fails when Run All stops at a
        failing cell, when the kernel dies or when a cell runs longer than ``cell_timeout`` s. Returns seconds."""
        n_code = sum(c.cell_type == "code" for c in self.nb.cells)
        t0 = time.time()
        _run_all(self.page)
        self.page.on("dialog", lambda dlg: dlg.dismiss())
        done, progress_t, stopped_t = -1, time.time(), None
        while True:
            p = self.page.evaluate(_PROGRESS)
            now = time.time()
            if p["total"] == n_code and p["done"] == n_code:
                break
            if p["done"] != done:
                done, progress_t = p["done"], now
            if p["kernel"] in ("dead", "restarting", "autorestarting", "terminating"):
                self.shot("failure.png")
                raise AssertionError(f"the kernel died (status {p['kernel']}) after {p['done']} of {n_code} code "
                                     f"cells, at cell {p['first_not_run']} ({self.where()})")
            if p["queued"] == 0 and p["kernel"] == "idle":  # Run All stops at a failing cell
                stopped_t = stopped_t or now
                if now - stopped_t > 5:
                    self.shot("failure.png")
                    shown = self.dom_problems()
                    raise AssertionError(
                        f"Run All stopped after {p['done']} of {n_code} code cells; cell {p['first_not_run']} did not "
                        f"run ({self.where()}); the page shows:\n" + ("\n".join(shown) or "(no error output)"))
            else:
                stopped_t = None
            if now - progress_t > cell_timeout:
                self.shot("failure.png")
                raise AssertionError(f"cell {p['first_not_run']} ran for more than {cell_timeout:.0f} s "
                                     f"({p['done']} of {n_code} code cells done; {self.where()})")
            self.page.wait_for_timeout(1000)
        self.ran_s = time.time() - t0
        self.shot("notebook.png")
        return self.ran_s

    def check_views(self, min_views: int = 0) -> int:
        """Scroll every trame view (an iframe in an output area) into view and fail when one shows nothing, when
        fewer than ``min_views`` are there, or when the page then shows a traceback, an error or stderr.
        Returns the number of views."""
        page = self.page
        views = page.locator(".jp-OutputArea-output iframe")
        n_views = views.count()
        assert n_views >= min_views, (f"{n_views} trame views (iframes) in the notebook's output areas, "
                                      f"expected at least {min_views}")
        blank = []
        for i in range(n_views):
            view = views.nth(i)
            view.scroll_into_view_if_needed()
            try:
                view.wait_for(state="visible", timeout=30_000)
                view.content_frame.locator("canvas, img").first.wait_for(state="visible", timeout=30_000)
            except Exception as e:  # noqa: BLE001 - reported with the others below
                self.shot(f"notebook_view_{i}.png")
                blank.append(f"view {i}: no visible <canvas> or <img> within 30 s ({type(e).__name__})")
                continue
            png, kind, pic = _wait_rendered(view)
            self.shot(f"view_{i}.png", png)
            if pic is not None:
                self.shot(f"view_{i}_{kind}.png", pic)
            self.shot(f"notebook_view_{i}.png")
            if _blank(png):
                blank.append(f"view {i}: its screenshot (std {float(_pixels(png).std()):.2f} grey levels)")
            elif pic is None:
                blank.append(f"view {i}: no loaded <img> or <canvas> at its centre")
            elif _blank(pic):
                blank.append(f"view {i}: the {kind} it shows (std {float(_pixels(pic).std()):.2f} grey levels)")
        page.wait_for_timeout(2000)  # what a view's server prints once the view connected reaches the page
        shown = self.dom_problems()
        assert not blank, f"{len(blank)} of {n_views} trame views are blank: " + ", ".join(blank)
        assert not shown, f"the page shows ({self.where()}):\n" + "\n".join(shown)
        return n_views

    def save(self, timeout: float = 30.0):
        """Save the notebook from JupyterLab (Ctrl+S, else File > Save Notebook) and return it as saved, once
        every code cell in the file has its execution count."""
        import nbformat

        def _saved():
            try:
                nb = nbformat.read(self.path, as_version=4)
            except Exception:  # noqa: BLE001 - half written
                return None
            return nb if all(c.get("execution_count") for c in nb.cells if c.cell_type == "code") else None

        self.page.keyboard.press("Control+s")
        t0, menu = time.time(), False
        while (nb := _saved()) is None:
            if time.time() - t0 > timeout:
                raise AssertionError(f"JupyterLab did not save the run notebook within {timeout:.0f} s")
            if not menu and time.time() - t0 > 10:
                menu = True
                self.page.keyboard.press("Escape")
                self.page.locator(".lm-MenuBar-itemLabel", has_text="File").first.click()
                self.page.locator(".lm-Menu-itemLabel", has_text="Save Notebook").first.click()
            self.page.wait_for_timeout(500)
        return nb


@contextlib.contextmanager
def jupyterlab_session(work: Path, notebook: str, parameters: dict, shots: Path | None = None):
    """JupyterLab serving ``work/<notebook>`` (a copy of ``notebooks/<notebook>`` with ``parameters`` injected
    after its cell tagged ``parameters``, outputs cleared) and a headless Chromium page open on it, the kernel
    idle: yields a :class:`LabSession`.

    The server and the kernel run without ``HEARTKIT_FAST`` (live trame views) and with the network guard;
    Chromium resolves no host but this machine. On leaving, the browser and the server stop, and (when nothing
    failed) the test fails on any network attempt by the server, the kernel or the page."""
    chromium, sync_playwright = browser_tools()
    jupyter = Path(sys.executable).with_name("jupyter")
    if not jupyter.exists() or shutil.which("jupyter-lab", path=str(jupyter.parent)) is None:
        need(f"jupyterlab (no jupyter lab next to {sys.executable})", "`pip install jupyterlab` (the notebooks extra)")
    if no_browser():
        pytest.skip(f"HEARTKIT_NO_BROWSER={os.environ['HEARTKIT_NO_BROWSER']}: the browser test is skipped on purpose")
    import nbformat

    if shots:
        shots.mkdir(parents=True, exist_ok=True)
    netlog = work / "network.log"
    nb = inject_parameters(nbformat.read(ROOT / "notebooks" / notebook, as_version=4), parameters)
    for c in nb.cells:
        if c.cell_type == "code":
            c.outputs, c.execution_count = [], None
    injected = next(i for i, c in enumerate(nb.cells) if "injected-parameters" in c.metadata.get("tags", []))
    nbformat.write(nb, work / notebook)
    # every cell in the page (JupyterLab otherwise renders only the cells near the viewport)
    settings = work / ".jupyter" / "lab" / "user-settings" / "@jupyterlab" / "notebook-extension"
    settings.mkdir(parents=True)
    (settings / "tracker.jupyterlab-settings").write_text('{"windowingMode": "none"}')
    # no "notified about official Jupyter news?" toast over the page, and never a news or update request
    settings = settings.parent / "apputils-extension"
    settings.mkdir(parents=True)
    (settings / "notification.jupyterlab-settings").write_text('{"fetchNews": "false", "checkForUpdates": false}')
    port, token = _free_port(), secrets.token_hex(16)
    env = {k: v for k, v in os.environ.items() if k not in ("HEARTKIT_FAST", "HEARTKIT_STATIC", "MPLBACKEND")}
    env.update(VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow", HEARTKIT_NO_PROGRESS="1",
               JUPYTER_CONFIG_DIR=str(work / ".jupyter"), JUPYTER_RUNTIME_DIR=str(work / ".runtime"))
    env = guarded_env(env, netlog)  # the server and the kernel it starts: no connection leaves the machine
    lab = subprocess.Popen(
        [str(jupyter), "lab", "--no-browser", f"--port={port}", "--ip=127.0.0.1", f"--ServerApp.token={token}",
         f"--ServerApp.root_dir={work}", "--ServerApp.open_browser=False", "--LabApp.news_url=",
         "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate", "--LabApp.extension_manager=readonly"]
        + (["--allow-root"] if hasattr(os, "geteuid") and os.geteuid() == 0 else []),
        cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    browser_net: list[str] = []  # non-loopback URLs the page or its frames asked for

    def _note(url: str):
        if not _local_url(url):
            browser_net.append(url)

    try:
        _wait_http(f"http://127.0.0.1:{port}/api/status?token={token}", lab, 60)
        with sync_playwright() as pw:
            browser = launch(pw, chromium)
            try:
                context = browser.new_context(viewport={"width": 1400, "height": 1000})
                context.on("request", lambda r: _note(r.url))
                page = context.new_page()
                page.on("websocket", lambda ws: _note(ws.url))
                session = LabSession(page=page, nb=nb, path=work / notebook, shots=shots, injected=injected)
                try:
                    page.goto(f"http://127.0.0.1:{port}/lab/tree/{notebook}?token={token}&reset")
                    page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=60_000)
                    page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']", timeout=60_000)
                    page.wait_for_selector("text=Python 3 (ipykernel) | Idle", timeout=60_000)
                    yield session
                except BaseException:
                    if shots and not (shots / "failure.png").exists():
                        with contextlib.suppress(Exception):
                            session.shot("failure.png")
                    raise
            finally:
                browser.close()
    finally:
        lab.terminate()
        try:
            lab.wait(timeout=10)
        except subprocess.TimeoutExpired:
            lab.kill()
        for line in network_attempts(netlog) + browser_net:  # shown with a failure raised above
            print("network:", line)
    tried = network_attempts(netlog)
    assert not tried, f"{len(tried)} network attempts by JupyterLab or the kernel:\n" + "\n".join(tried)
    assert not browser_net, f"the page asked for {len(browser_net)} non-loopback URLs:\n" + "\n".join(browser_net)


def _drag_first_explorer(lab: LabSession):
    """Drag the x slider of the first explorer (a panel with sliders and a trame view) of notebook 04:
    ``(share of the view's pixels that changed, the explorer's status line, what the page shows then)``."""
    page = lab.page
    panel = page.locator(".jp-OutputArea-output .widget-vbox:has(iframe)").first
    panel.scroll_into_view_if_needed()
    view = panel.locator("iframe").first
    view.content_frame.locator("canvas, img").first.wait_for(state="visible", timeout=30_000)
    page.wait_for_timeout(1000)
    before = _wait_rendered(view)[0]
    lab.shot("view_before.png", before)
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
    t0 = time.time()  # the view streams a new frame once the kernel has rendered
    after = view.screenshot()
    while _changed(before, after) < 0.002 and time.time() - t0 < 10:
        page.wait_for_timeout(250)
        after = view.screenshot()
    lab.shot("view_after.png", after)
    lab.shot("notebook_after.png")
    status = panel.locator(".widget-html code").first.inner_text()
    return _changed(before, after), status, lab.dom_problems()


@pytest.mark.notebook
@pytest.mark.parametrize("number", NUMBERS)
def test_notebook_in_jupyterlab_offline(number):
    if number not in _selected():
        pytest.skip("set HEARTKIT_BROWSER_NOTEBOOKS=all to run it")
    shots = os.environ.get("HEARTKIT_SCREENSHOTS")
    shots = Path(shots) / f"nb{number}" if shots else None
    name = _notebook(number)
    t0 = time.time()
    with tempfile.TemporaryDirectory(prefix="heartkit_lab_") as d:
        work = Path(d)
        with jupyterlab_session(work, name, _parameters(number, work), shots) as lab:
            ran = lab.run_all()
            n_views = lab.check_views(MIN_VIEWS.get(number, 0))
            drag = _drag_first_explorer(lab) if number == "04" else None
            saved = lab.save()
        if drag is not None:
            changed, status, shown = drag
            assert changed > 0.002, f"the trame view did not change after the drag ({changed:.2%} of pixels); {status}"
            assert "offset (0.00, 0.00, 0.00)" not in status, status
            assert not shown, f"after the drag, the page shows ({lab.where()}):\n" + "\n".join(shown)
        bad = problems(saved)
        assert not bad, f"the saved notebook shows ({lab.where()}):\n" + "\n".join(bad)
    print(f"notebook {number}: {n_views} trame views rendered; Run All took {ran:.0f} s, "
          f"{time.time() - t0:.0f} s in all")

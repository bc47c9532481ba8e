"""The course site (``make course``, ``scripts/build_course.py``) works offline in a browser.

The site is taken from ``HEARTKIT_COURSE_SITE`` (a folder that ``build_course.py`` wrote: ``make course-ci``
renders the notebooks that ``make test``'s notebook tests executed into ``build/course`` and runs this test on it),
or built here with ``--small`` when ``HEARTKIT_COURSE_BUILD=1``; otherwise the test is skipped. It is served on a free loopback port and every page is opened in headless Chromium (Debian's
``chromium``, driven by the ``playwright`` package, as in ``tests/test_notebook_04_browser.py``), which resolves no
host but this machine. The test checks that

* the build succeeded and made a page for every notebook and worked solutions in ``notebooks/``, every
  ``docs/*.md`` and the study report;
* no page or anything it loads asks for a non-loopback URL, and no local request fails or answers >= 400;
* every ``<img>`` of every page loaded (``naturalWidth > 0``), and every notebook page shows at least one (a
  worked solutions page may have none);
* no formula shows raw TeX (a ``\\command`` left in the MathML), and no page loads a script;
* every link from one page to another ``.html`` of the site leads to a file that exists;
* the index and the study report also show their pictures opened from disk (``file://``).

Chromium or playwright missing makes the test fail with the command that installs it (``HEARTKIT_NO_BROWSER=1``
skips it on purpose, as for the other browser test).
"""

from __future__ import annotations

import functools
import http.server
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

from _browser import browser_tools, launch, need, no_browser
from nbrun import ROOT

BUILD_TIMEOUT = 1500  # s: the small build of every notebook and its solutions (about 10 min on 2 shared cores)

#: every <img> of the page: its source (shortened) and whether it loaded
_IMAGES = """() => [...document.images].map(i => ({src: (i.currentSrc || i.src).slice(0, 120),
                                                  ok: i.complete && i.naturalWidth > 0}))"""
#: formulas whose MathML still holds a TeX command (the converter did not read it)
_RAW_TEX = """() => [...document.querySelectorAll('math')].map(m => m.textContent)
                    .filter(t => /\\\\[a-zA-Z]+/.test(t)).slice(0, 5)"""


def _local_url(url: str) -> bool:
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https", "ws", "wss"):
        return True
    host = (parts.hostname or "").lower()
    return host in ("localhost", "127.0.0.1", "::1") or host.startswith("127.")



@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    given = os.environ.get("HEARTKIT_COURSE_SITE", "").strip()
    if given:
        path = Path(given).resolve()
        assert (path / "index.html").is_file(), f"HEARTKIT_COURSE_SITE={given}: no index.html there"
        return path
    if os.environ.get("HEARTKIT_COURSE_BUILD", "0") in ("", "0"):
        # building executes every notebook again (~10 min on 2 cores): `make course-ci` (CI runs it after
        # `make test`) renders the notebooks the notebook tests executed and runs this test on that site
        pytest.skip("the course site is checked by `make course-ci` (or set HEARTKIT_COURSE_SITE, or "
                    "HEARTKIT_COURSE_BUILD=1 to build one here)")
    out = tmp_path_factory.mktemp("course") / "site"
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "build_course.py"), "--small", "--out", str(out)],
                          capture_output=True, text=True, timeout=BUILD_TIMEOUT, cwd=ROOT)
    secs = time.perf_counter() - t0
    assert proc.returncode == 0, f"the course build failed after {secs:.0f} s:\n{proc.stdout[-6000:]}\n{proc.stderr[-8000:]}"
    print(f"course site built with --small in {secs:.0f} s")
    return out


@pytest.fixture(scope="module")
def server(site):
    handler = functools.partial(_QuietHandler, directory=str(site))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{httpd.server_address[1]}"
    finally:
        httpd.shutdown()
        httpd.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):  # no request log in the test output
        pass


def _expected_pages() -> list:
    """The pages a full build makes (relative to the site): notebooks, solutions, docs, the study report."""
    pages = ["index.html"]
    pages += [str(p.relative_to(ROOT).with_suffix(".html")) for p in sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))]
    pages += [str(p.relative_to(ROOT).with_suffix(".html"))
              for p in sorted((ROOT / "notebooks" / "solutions").glob("[0-9][0-9]_*.ipynb"))]
    pages += [str(p.relative_to(ROOT).with_suffix(".html")) for p in sorted((ROOT / "docs").glob("*.md"))]
    pages += [str(p.relative_to(ROOT).with_suffix(".html")) for p in sorted((ROOT / "results" / "study").glob("*.md"))]
    return pages


@pytest.mark.slow
@pytest.mark.timeout(BUILD_TIMEOUT + 300)  # make test's --timeout=900 is shorter than the build
def test_course_site_offline_in_chromium(site, server):
    chromium, sync_playwright = browser_tools()
    if no_browser():
        pytest.skip("HEARTKIT_NO_BROWSER is set: the browser test is skipped on purpose")

    pages = sorted(str(p.relative_to(site)) for p in site.rglob("*.html"))
    problems: list[str] = [f"the site has no page {p}" for p in _expected_pages() if p not in pages]
    outside: list[str] = []
    for rel in pages:  # links between pages lead somewhere (checked on disk, before the browser)
        doc = (site / rel).read_text()
        if re.search(r"<script\b", doc, re.I):
            problems.append(f"{rel}: has a <script>")
        for href in re.findall(r'<a\b[^>]*?\shref="([^"#?]+\.html)[^"]*"', doc):
            if not re.match(r"^[a-z]+:", href) and not (site / rel).parent.joinpath(unquote(href)).resolve().is_file():
                problems.append(f"{rel}: a link to {href}, which is not in the site")

    with sync_playwright() as pw:
        browser = launch(pw, chromium)
        try:
            context = browser.new_context(viewport={"width": 1280, "height": 900})
            current = {"page": ""}

            def on_request(r):
                if not _local_url(r.url):
                    outside.append(f"{current['page']}: {r.url}")

            def on_response(r):
                if r.status >= 400:
                    problems.append(f"{current['page']}: {r.url} answered {r.status}")

            context.on("request", on_request)
            context.on("response", on_response)
            context.on("requestfailed", lambda r: problems.append(f"{current['page']}: {r.url} failed "
                                                                   f"({r.failure})") if _local_url(r.url) else None)
            page = context.new_page()
            for rel in pages:
                current["page"] = rel
                page.goto(f"{server}/{rel}", wait_until="load", timeout=60_000)
                images = page.evaluate(_IMAGES)
                broken = [i["src"] for i in images if not i["ok"]]
                if broken:
                    problems.append(f"{rel}: {len(broken)} of {len(images)} images did not load: {broken[:3]}")
                if re.fullmatch(r"notebooks/\d\d_[^/]+\.html", rel) and not images:
                    problems.append(f"{rel}: a notebook page without a single figure")
                raw = page.evaluate(_RAW_TEX)
                if raw:
                    problems.append(f"{rel}: formulas showing raw TeX: {raw}")
            for rel in ("index.html", "results/study/report.html"):  # from disk as well
                current["page"] = f"file://{rel}"
                page.goto((site / rel).as_uri(), wait_until="load")
                broken = [i["src"] for i in page.evaluate(_IMAGES) if not i["ok"]]
                if broken:
                    problems.append(f"file://{rel}: images did not load: {broken[:3]}")
        finally:
            browser.close()
    assert not outside, f"{len(outside)} requests left this machine:\n" + "\n".join(outside[:20])
    assert not problems, f"{len(problems)} problems:\n" + "\n".join(problems[:40])

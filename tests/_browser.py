"""What the browser tests need (Debian's chromium driven by the playwright package; no browser download), and
the one way they fail or skip when it is missing."""

from __future__ import annotations

import os
import shutil

import pytest

SKIP_HINT = "or set HEARTKIT_NO_BROWSER=1 to skip the browser test on purpose"


def no_browser() -> bool:
    """``HEARTKIT_NO_BROWSER`` asks to skip the browser tests."""
    return os.environ.get("HEARTKIT_NO_BROWSER", "0") not in ("", "0")


def need(what: str, install: str):
    """Fail because ``what`` is missing (skip instead when HEARTKIT_NO_BROWSER=1 asks for it)."""
    msg = f"{what} is missing: install it with {install}, {SKIP_HINT}"
    if no_browser():
        pytest.skip(msg)
    pytest.fail(msg, pytrace=False)


def browser_tools():
    """``(chromium executable, playwright's sync_playwright)``, or a failure that names the install command."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        need("chromium", "`apt-get install -y chromium` (Debian)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        need("playwright", "`pip install playwright` (the dev extra; no browser download is needed)")
    return chromium, sync_playwright


#: Chromium's flags in every browser test: headless on a server, and no host resolves but this machine
LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
               "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE localhost, EXCLUDE 127.0.0.1"]


def launch(pw, chromium: str):
    """A headless Chromium (``executable_path=chromium``) that reaches only this machine."""
    return pw.chromium.launch(executable_path=chromium, headless=True, args=LAUNCH_ARGS)

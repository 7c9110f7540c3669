"""Debian's chromium driven by Playwright: the page's screenshot, and the helpers the lab tests share.

Playwright's own browser download cannot work on a closed network, so the
system chromium is launched through ``executable_path`` with the flags that
keep it from calling out (:data:`CHROMIUM_ARGS`).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

#: Where Debian's ``chromium`` package puts the browser; ``COILBOT_CHROMIUM`` overrides it.
CHROMIUM = "/usr/bin/chromium"
#: Headless, no sandbox (containers run it as root), no GPU, and no background connections
#: (a closed network refuses them, which stalls start-up otherwise).
CHROMIUM_ARGS = ("--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run")
INSTALL_HINT = "apt-get update && apt-get install -y chromium (as root; `make browser-tools` does it)"


def chromium_path() -> str:
    """The chromium executable: ``COILBOT_CHROMIUM``, else :data:`CHROMIUM`."""
    return os.environ.get("COILBOT_CHROMIUM", CHROMIUM)


def browser_missing() -> str | None:
    """Why no browser can be driven here (what to install), or None when one can."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright package is missing: pip install 'coilbot[test]' (or pip install playwright)"
    path = chromium_path()
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        return f"no chromium at {path}: {INSTALL_HINT}"
    return None


def launch_chromium(playwright):
    """A headless chromium from a running ``sync_playwright()``."""
    return playwright.chromium.launch(executable_path=chromium_path(), headless=True, args=list(CHROMIUM_ARGS))


def wait_until(page, expression: str, *, timeout: float = 15.0, poll: float = 0.02):
    """Poll the JavaScript ``expression`` in ``page`` until it is truthy; return its value.

    Playwright's ``wait_for_function`` evaluates a string with ``eval``, which the page's
    Content-Security-Policy forbids; ``page.evaluate`` is not subject to it.
    """
    deadline = time.monotonic() + timeout
    while True:
        value = page.evaluate(f"() => ({expression})")
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"after {timeout} s the page still has ({expression}) == {value!r}")
        time.sleep(poll)


def open_page(browser, url: str, *, viewport=(1280, 860), timeout: float = 20.0):
    """A new page (own context: own viewer) at ``url``, once it is connected and has drawn a frame."""
    context = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]})
    page = context.new_page()
    page.goto(url)
    wait_until(page, "window.coilbotLab && window.coilbotLab.connected && window.coilbotLab.framesDrawn > 0",
               timeout=timeout)
    return page


def claim_control(page, timeout: float = 5.0) -> None:
    """Press Claim (unless this page controls already) and wait until the server says it does."""
    mine = "window.coilbotLab.controller !== null && window.coilbotLab.controller === window.coilbotLab.you"
    if page.evaluate(f"() => {mine}"):
        return
    page.click("#claim")
    wait_until(page, mine, timeout=timeout)


def click_waypoint(page, number: int) -> None:
    """Click waypoint ``number`` (paper state) on the camera view, as an operator would."""
    u, v, width, height = page.evaluate(
        "n => { const c = window.coilbotLab.config; const w = c.waypoints[n - 1];"
        " return [w[1], w[2], c.frame[0], c.frame[1]]; }", number)
    canvas = page.locator("#camera")
    box = canvas.bounding_box()
    canvas.click(position={"x": u * box["width"] / width, "y": v * box["height"] / height})


def screenshot(out_png, *, n: int = 11, start: int | None = None, goal: int | None = None, seconds: float = 4.0,
               seed: int = 0) -> Path | None:
    """Write a PNG of the dashboard during a run on the virtual rig; None (and a line on stderr) without a browser.

    A session on the simulated rig is served on a free local port; a headless
    chromium opens the page, claims control, clicks ``goal`` (default the
    centre of coil (1, 1)) and Start, and the page is captured ``seconds``
    later, mid-run.
    """
    from coilbot.files import atomic_path
    from coilbot.lab.rig import virtual_rig
    from coilbot.lab.server import LabServer
    from coilbot.lab.session import LabSession
    from coilbot.layout import Lattice
    from coilbot.mdp.builders import paper_goal

    reason = browser_missing()
    if reason is not None:
        sys.stderr.write(f"coilbot lab: screenshot skipped: {reason}\n")
        return None
    from playwright.sync_api import sync_playwright

    goal = Lattice(n).waypoint_number(*paper_goal(n)) if goal is None else goal
    with LabSession(virtual_rig(n, start, seed=seed)) as session, LabServer(session) as server:
        with sync_playwright() as pw:
            browser = launch_chromium(pw)
            try:
                page = open_page(browser, server.url)
                claim_control(page)
                click_waypoint(page, goal)
                wait_until(page, f"window.coilbotLab.state.robots[0].goal === {int(goal)}")
                page.click("#start")
                wait_until(page, "window.coilbotLab.state.mode === 'running'")
                time.sleep(seconds)
                with atomic_path(out_png) as tmp:
                    page.screenshot(path=str(tmp))
            finally:
                browser.close()
    return Path(out_png)

"""Fixtures of the lab tests: one session on the virtual rig, one server and one browser per module.

The browser is Debian's chromium driven by Playwright.  When it (or the
Python packages) is missing the tests fail with what to install: ``make
test`` installs chromium; ``COILBOT_SKIP_BROWSER=1`` skips the browser
tests on purpose (the same rule as the firmware tests' ``COILBOT_SKIP_AVR``).
"""

from __future__ import annotations

import pytest
from lab_helpers import need_browser, need_lab_extra


@pytest.fixture(scope="module")
def session():
    from coilbot.lab.rig import virtual_rig
    from coilbot.lab.session import LabSession

    # Twice real time: a move takes about 0.6 s of wall time.
    with LabSession(virtual_rig(11, start=138, seed=0), speed=2.0) as s:
        yield s


@pytest.fixture(scope="module")
def server(session):
    need_lab_extra()
    from coilbot.lab.server import LabServer

    srv = LabServer(session).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def browser():
    need_browser()
    from playwright.sync_api import sync_playwright

    from coilbot.lab.browser import launch_chromium

    with sync_playwright() as pw:
        b = launch_chromium(pw)
        yield b
        b.close()

"""Helpers of the lab tests (what to install, waiting, the virtual board's registers)."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest


def need_lab_extra() -> None:
    """Fail (never skip) when the lab's server packages are missing."""
    try:
        import fastapi  # noqa: F401
        import uvicorn  # noqa: F401
        import websockets  # noqa: F401
    except ImportError as exc:
        pytest.fail(f"the lab needs its extra: pip install -e '.[lab,test]' ({exc})")


def need_browser() -> None:
    """Fail: `make test` installs chromium.  Skip only when the caller opted out (COILBOT_SKIP_BROWSER=1)."""
    from coilbot.lab.browser import browser_missing

    reason = browser_missing()
    if reason is None:
        return
    if os.environ.get("COILBOT_SKIP_BROWSER") == "1":
        pytest.skip(reason + " (COILBOT_SKIP_BROWSER=1)")
    pytest.fail(reason + "; or set COILBOT_SKIP_BROWSER=1 to skip the browser checks on purpose")


def wait_for(predicate, timeout: float = 30.0, what: str = "condition"):
    """Poll ``predicate()`` until it is truthy; return its value."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.02)


def energised(session) -> bool:
    """Some coil carries current, read from the virtual board's chip registers."""
    return bool(np.any(session.rig.virtual.currents() != 0))


def settle(session) -> None:
    """Leave the session idle: stop latched off, no run going, coils off."""
    session.reset()
    session.pause()
    wait_for(lambda: session.snapshot()["mode"] != "running" and not energised(session), what="the run to hold")


def moves_away(lattice, state: int, actions) -> int:
    """The state reached from ``state`` by the moves ``actions``."""
    point = lattice.waypoint_point(state)
    for a in actions:
        point = lattice.step(*point, a)
    return lattice.waypoint_number(*point)


def far_waypoint(lattice, state: int) -> int:
    """The centre of coil (1, 1) or of coil (n, n), whichever is more moves from ``state``."""
    r, c = lattice.waypoint_point(state)
    corners = [lattice.coil_centre(1, 1), lattice.coil_centre(lattice.n, lattice.n)]
    far = max(corners, key=lambda p: max(abs(p[0] - r), abs(p[1] - c)))
    return lattice.waypoint_number(*far)


def straight_line(lattice, state: int, k: int) -> tuple[str, int]:
    """A diagonal action and the waypoint ``k`` such moves from ``state``, off the outer ring of the lattice."""
    r, c = lattice.waypoint_point(state)
    for action in ("NW", "NE", "SE", "SW"):
        dr, dc = {"NW": (-1, -1), "NE": (-1, 1), "SE": (1, 1), "SW": (1, -1)}[action]
        if 1 <= r + k * dr <= lattice.size - 2 and 1 <= c + k * dc <= lattice.size - 2:
            return action, lattice.waypoint_number(r + k * dr, c + k * dc)
    raise AssertionError(f"no waypoint {k} moves from {state} in a straight line")


def waypoint_moves_away(lattice, state: int, k: int) -> int:
    """A waypoint ``k`` diagonal moves from ``state`` in one direction, off the outer ring of the lattice."""
    return straight_line(lattice, state, k)[1]


def drive_to_far_goal(session) -> int:
    """Settle, then start a run to :func:`far_waypoint` and wait until the coils carry current; return the goal."""
    settle(session)
    goal = far_waypoint(session.rig.lattice, session.snapshot()["robots"][0]["state"])
    session.set_goal(0, goal)
    session.start()
    wait_for(lambda: energised(session), what="the coils to carry current")
    return goal

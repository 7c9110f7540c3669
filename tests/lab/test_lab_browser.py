"""The dashboard in a real browser (Debian's chromium through Playwright) on the virtual rig.

One session, one server and one browser for the whole module; the tests run
in file order and the server restart comes last.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from lab_helpers import energised, far_waypoint, moves_away, settle, wait_for, waypoint_moves_away

from coilbot.lab.browser import claim_control, click_waypoint, open_page, wait_until


@pytest.fixture(scope="module")
def page(browser, server):
    return open_page(browser, server.url)


def status_cell(page) -> str:
    return page.locator("#robot-0 td.status").inner_text()


def test_clicking_a_waypoint_sets_the_goal_and_the_robot_reaches_it(session, page):
    lat = session.rig.lattice
    claim_control(page)
    start = session.snapshot()["robots"][0]["state"]
    goal = moves_away(lat, start, ["NW", "NW"])
    click_waypoint(page, goal)
    # The click reached the server: the session's goal is the clicked waypoint, and the page draws it.
    wait_until(page, f"window.coilbotLab.state.robots[0].goal === {goal}")
    assert page.evaluate("() => window.coilbotLab.lastAck.command") == "goal"
    assert page.locator("#robot-0 td").nth(2).inner_text() == str(goal)
    page.click("#start")
    # The run ends when the loop observes the robot on its goal: the page shows the run reached ...
    wait_until(page, "['reached', 'failed', 'stopped'].includes(document.querySelector('#mode').textContent)",
               timeout=60)
    assert page.locator("#mode").inner_text() == "reached", page.locator("#message").inner_text()
    assert page.locator("#message").inner_text() == f"robot 0 reached state {goal}"
    # ... and the robot's row says so.
    assert status_cell(page) == "reached"
    assert page.locator("#robot-0 td").nth(1).inner_text() == str(goal)
    # The simulated magnet itself sits on the goal, not only the tracker's estimate.
    true_xy = session.rig.truth()
    assert lat.waypoint_number(*lat.nearest_waypoint(true_xy)) == goal
    assert np.linalg.norm(true_xy - lat.position(*lat.waypoint_point(goal))) < 0.5e-3
    assert not energised(session)  # the loop switched the coils off at the goal
    # The finished run downloads from the page: the CSV of `coilbot run --log`, from the start to the goal ...
    with page.expect_download() as download:
        page.click("#csv")
    rows = open(download.value.path(), encoding="utf-8").read().splitlines()
    assert rows == session.run_csv().splitlines()
    assert rows[0].startswith("step,time_s,state")
    assert rows[1].split(",")[2] == str(start) and rows[-1].split(",")[2] == str(goal)
    # ... and the video, one frame per step.
    with page.expect_download() as download:
        page.click("#video")
    assert download.value.suggested_filename == "run.avi"
    assert open(download.value.path(), "rb").read(4) == b"RIFF"


def test_a_second_viewer_sees_the_same_state_and_cannot_control(session, browser, server, page):
    settle(session)
    claim_control(page)
    second = open_page(browser, server.url)
    try:
        first_id, second_id = (p.evaluate("() => window.coilbotLab.you") for p in (page, second))
        assert first_id != second_id
        wait_until(second, f"window.coilbotLab.controller === {first_id} && window.coilbotLab.viewers === 2")
        # Same state: an idle rig, so both pages hold the same robot, goal and mode.
        seq = session.snapshot()["seq"]
        for p in (page, second):
            wait_until(p, f"window.coilbotLab.state.seq > {seq}")
        keys = "s => [s.mode, s.robots[0].state, s.robots[0].goal, s.robots[0].status, s.run.id]"
        a, b = (p.evaluate(f"() => ({keys})(window.coilbotLab.state)") for p in (page, second))
        assert a == b
        assert second.locator("#robot-0 td").nth(1).inner_text() == page.locator("#robot-0 td").nth(1).inner_text()
        # Cannot control: its controls are disabled, and what it can still send is refused by the server.
        assert second.locator("#start").is_disabled() and second.locator("[data-action=NE]").is_disabled()
        goal_before = session.snapshot()["robots"][0]["goal"]
        other = moves_away(session.rig.lattice, session.snapshot()["robots"][0]["state"], ["SE"])
        click_waypoint(second, other)
        wait_until(second, "window.coilbotLab.lastError && window.coilbotLab.lastError.command === 'goal'")
        assert "claim control first" in second.evaluate("() => window.coilbotLab.lastError.error")
        second.click("#claim")
        wait_until(second, "window.coilbotLab.lastError.command === 'claim'")
        assert f"viewer {first_id} holds control" in second.evaluate("() => window.coilbotLab.lastError.error")
        time.sleep(0.3)
        assert session.snapshot()["robots"][0]["goal"] == goal_before
        assert server.hub.controller == first_id
    finally:
        second.context.close()
    # The viewer left: one page watches again.
    wait_until(page, "window.coilbotLab.viewers === 1")


def stop_once(session, page, changes, lock) -> float:
    """Start a run to a far goal, press the stop once the coils carry current; return click-to-all-off, s."""
    lat = session.rig.lattice
    far = far_waypoint(lat, session.snapshot()["robots"][0]["state"])
    click_waypoint(page, far)
    wait_until(page, f"window.coilbotLab.state.robots[0].goal === {far}")
    page.evaluate("() => { window.coilbotLab.estopReply = null; }")
    page.click("#start")
    wait_for(lambda: energised(session), what="the coils to carry current")
    before = time.time()
    page.click("#estop")
    wait_for(lambda: page.evaluate("() => window.coilbotLab.estopReply"), what="the stop's reply")
    clicked = page.evaluate("() => window.coilbotLab.estopClickedAt") / 1e3  # epoch seconds, as time.time()
    with lock:
        off = [t for t, all_off in changes if all_off and t >= before]
    assert off, "the registers never showed every coil off"
    assert not energised(session)
    reply = page.evaluate("() => window.coilbotLab.estopReply")
    assert reply["acked"] is True and reply["energised_coils"] == 0
    assert "ALL_OFF acknowledged by the board" in page.locator("#estop-info").inner_text()
    assert "0 coils energised" in page.locator("#estop-info").inner_text()
    return off[0] - clicked


def test_the_emergency_stop_switches_every_coil_off_within_100_ms(session, page):
    settle(session)
    claim_control(page)
    # Every change of the coil currents, as the virtual board reads them from its chip registers.
    changes: list[tuple[float, bool]] = []
    board = session.rig.virtual
    forward = board.on_change
    lock = threading.Lock()

    def record(currents):
        with lock:
            changes.append((time.time(), not np.any(currents)))
        forward(currents)

    board.on_change = record
    try:
        delays = []
        for _ in range(3):
            delays.append(stop_once(session, page, changes, lock))
            # Latched: the loop does not switch anything back on until Reset.
            time.sleep(0.5)
            assert not energised(session) and session.snapshot()["mode"] == "stopped"
            wait_until(page, "window.coilbotLab.state.mode === 'stopped'")
            page.click("#reset")
            wait_until(page, "window.coilbotLab.state.mode === 'idle'")
        shown = ", ".join(f"{d * 1e3:.1f}" for d in delays)
        print(f"\nemergency stop, click to every coil off in the registers: {shown} ms")
        assert all(d > -0.005 for d in delays), shown  # the two clocks are the same system clock
        # The median of three: one stop delayed by another process on a crowded machine does not decide.
        assert sorted(delays)[1] < 0.100, f"click to every coil off: {shown} ms"
    finally:
        board.on_change = forward
        session.reset()


# In the page: open a WebSocket to /ws with the query ``q``; resolve to what happened first.
SOCKET_JS = """q => new Promise(done => {
  const ws = new WebSocket(`ws://${location.host}/ws${q}`);
  ws.onopen = () => { ws.close(); done("open"); };
  ws.onclose = () => done("closed");
})"""

# In the page: a second socket with the page's token sends each text (or, for null, a binary frame)
# and resolves to the error replies, in order.
MALFORMED_JS = """texts => new Promise(done => {
  const ws = new WebSocket(`ws://${location.host}/ws${location.search}`), errors = [];
  ws.onopen = () => texts.forEach(t => ws.send(t === null ? new Uint8Array([0, 1, 2]) : t));
  ws.onmessage = ev => {
    if (typeof ev.data !== "string") return;
    const doc = JSON.parse(ev.data);
    if (doc.type === "error") errors.push(doc.error);
    if (errors.length === texts.length) { ws.close(); done(errors); }
  };
})"""


def test_from_the_browser_a_bad_token_is_refused_and_malformed_messages_leave_the_run_going(session, page, server):
    settle(session)
    # HTTP and WebSocket, from the page's own origin: no token or a wrong one, refused (401), nothing served.
    bad = server.token[:-1] + ("A" if server.token[-1] != "A" else "B")
    for query in ("", f"?token={bad}"):
        assert page.evaluate("q => fetch('/api/state' + q).then(r => r.status)", query) == 401
        assert page.evaluate(SOCKET_JS, query) == "closed"
    assert page.evaluate(SOCKET_JS, f"?token={server.token}") == "open"
    # Malformed messages while a run goes: each refused with a reason; the run reaches its goal.
    claim_control(page)
    goal = waypoint_moves_away(session.rig.lattice, session.snapshot()["robots"][0]["state"], 3)
    click_waypoint(page, goal)
    wait_until(page, f"window.coilbotLab.state.robots[0].goal === {goal}")
    page.click("#start")
    wait_for(lambda: energised(session), what="the coils to carry current")
    texts = ["not json", '{"type": "fly"}', '{"type": "goal", "robot": 0, "waypoint": "85"}', "x" * 2000, None]
    errors = page.evaluate(MALFORMED_JS, texts)
    assert [e.split(" (")[0].split(":")[0] for e in errors[:3]] == ["malformed command"] * 3, errors
    assert "at most 1024 bytes" in errors[3] and "binary messages are refused" in errors[4], errors
    assert session.snapshot()["robots"][0]["goal"] == goal
    wait_until(page, "document.querySelector('#mode').textContent === 'reached'", timeout=60)
    assert session.snapshot()["robots"][0]["state"] == goal


def test_the_page_reconnects_by_itself_after_the_server_restarts(session, page, server):
    from coilbot.lab.server import LabServer

    page.evaluate("() => { window.sameDocument = true; }")  # gone if the page reloaded
    first = page.evaluate("() => window.coilbotLab.instance")
    server.stop()
    wait_until(page, "!window.coilbotLab.connected", timeout=15)
    restarted = LabServer(session, server.token, port=server.port).start()
    try:
        wait_until(page, f"window.coilbotLab.connected && window.coilbotLab.instance !== {first!r}", timeout=20)
        frames = page.evaluate("() => window.coilbotLab.framesDrawn")
        wait_until(page, f"window.coilbotLab.framesDrawn > {frames + 3}")
        assert page.evaluate("() => window.sameDocument") is True
        assert page.evaluate("() => window.coilbotLab.instance") == restarted.hub.instance
        assert page.locator("#conn").inner_text() == "connected"
    finally:
        restarted.stop()

"""The lab server without a browser: the token gate, malformed commands, a viewer that never reads.

One session and one server for the module (HTTP through urllib, WebSockets through the
``websockets`` client).
"""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request

import pytest
from lab_helpers import drive_to_far_goal, energised, settle, wait_for, waypoint_moves_away

PATHS = ["/", "/lab.js", "/lab.css", "/api/config", "/api/state", "/api/run.csv", "/api/run.avi"]


def http(server, path: str, *, method: str = "GET", token: str | None = None, header: str | None = None):
    """``(status, body)`` of one request; ``token`` goes in the query, ``header`` in Authorization."""
    url = server.base + path + ("" if token is None else f"?token={token}")
    req = urllib.request.Request(url, method=method, data=b"" if method == "POST" else None)
    if header is not None:
        req.add_header("Authorization", header)
    try:
        with urllib.request.urlopen(req, timeout=10) as resp:
            return resp.status, resp.read()
    except urllib.error.HTTPError as err:
        return err.code, err.read()


def wrong(token: str) -> str:
    return token[:-1] + ("A" if token[-1] != "A" else "B")


def ws_url(server, token: str | None) -> str:
    return f"ws://127.0.0.1:{server.port}/ws" + ("" if token is None else f"?token={token}")


def connect(server, token=None, **kwargs):
    from websockets.sync.client import connect as ws_connect

    return ws_connect(ws_url(server, server.token if token is None else token), open_timeout=10, **kwargs)


def reply(ws, timeout: float = 10.0) -> dict:
    """The next ``ack`` or ``error`` on ``ws`` (frames and states in between are skipped)."""
    deadline = time.monotonic() + timeout
    while True:
        msg = ws.recv(timeout=max(deadline - time.monotonic(), 0.01))
        if isinstance(msg, str):
            doc = json.loads(msg)
            if doc["type"] in ("ack", "error"):
                return doc


def drain(ws) -> None:
    """Read ``ws`` until it closes (ConnectionClosed) or stays silent for 10 s (TimeoutError)."""
    while True:
        ws.recv(timeout=10)


def command(ws, doc) -> dict:
    ws.send(doc if isinstance(doc, (str, bytes)) else json.dumps(doc))
    return reply(ws)


@pytest.mark.parametrize("path", PATHS)
def test_http_without_the_token_is_refused_and_with_it_served(server, path):
    assert http(server, path)[0] == 401
    assert http(server, path, token=wrong(server.token))[0] == 401
    assert http(server, path, header=f"Bearer {wrong(server.token)}")[0] == 401
    ok = 404 if path == "/api/run.avi" else 200  # no run recorded yet: past the gate, nothing to send
    assert http(server, path, token=server.token)[0] == ok
    assert http(server, path, header=f"Bearer {server.token}")[0] == ok


def test_a_refused_emergency_stop_does_nothing(session, server):
    drive_to_far_goal(session)
    try:
        for kw in ({}, {"token": wrong(server.token)}, {"header": "Bearer nope"}):
            status, body = http(server, "/api/estop", method="POST", **kw)
            assert status == 401 and b"token" in body
        assert energised(session)
        snap = session.snapshot()
        assert snap["mode"] == "running" and not snap["latched"] and snap["estop"] is None
    finally:
        settle(session)


def test_websocket_without_the_token_is_refused(server):
    from websockets.exceptions import InvalidStatus

    viewers = server.hub.roles()["viewers"]
    for token in ("", wrong(server.token), "x"):
        with pytest.raises(InvalidStatus) as err:
            connect(server, token=token)
        assert err.value.response.status_code == 401
    from websockets.sync.client import connect as ws_connect

    with pytest.raises(InvalidStatus) as err:  # no token parameter at all
        ws_connect(ws_url(server, None), open_timeout=10)
    assert err.value.response.status_code == 401
    # Right token, but a browser page of another origin: refused too.
    with pytest.raises(InvalidStatus) as err:
        connect(server, origin="http://evil.example")
    assert err.value.response.status_code == 401
    assert server.hub.roles()["viewers"] == viewers
    with connect(server) as ws:
        hello = json.loads(ws.recv(timeout=10))
        assert hello["type"] == "hello" and hello["config"]["n"] == 11


MALFORMED = [
    ("not json", "malformed command"),
    ("[1, 2]", "malformed command"),
    ("{}", "malformed command"),
    ('{"type": "fly"}', "malformed command"),
    ('{"type": "goal", "robot": 0}', "malformed command (goal.waypoint"),
    ('{"type": "goal", "robot": "0", "waypoint": 85}', "malformed command (goal.robot"),
    ('{"type": "goal", "robot": 0, "waypoint": 85.5}', "malformed command (goal.waypoint"),
    ('{"type": "goal", "robot": 0, "waypoint": 85, "speed": 9}', "malformed command (goal.speed"),
    ('{"type": "jog", "robot": 0, "action": "N"}', "malformed command (jog.action"),
    ('{"type": "estop"}', "malformed command"),  # the stop has its own path: POST /api/estop
    ('{"type": "goal", "robot": 3, "waypoint": 85}', "robot must be an integer in 0..0"),
    ('{"type": "goal", "robot": 0, "waypoint": 9999}', "waypoint state must be an integer in 1..265"),
    ('{"type": "jog", "robot": 0, "action": "NE"}', "a run is going: press Pause before jogging"),
    ('{"type": "goal", "robot": 0, "waypoint": 85}' + " " * 1100, "commands are at most 1024 bytes"),
    (b"\x00\x01binary", "binary messages are refused"),
]


def test_malformed_messages_are_refused_and_the_run_goes_on(session, server):
    from websockets.exceptions import ConnectionClosed

    settle(session)
    goal = waypoint_moves_away(session.rig.lattice, session.snapshot()["robots"][0]["state"], 8)
    with connect(server) as ws:
        assert command(ws, {"type": "claim"}) == {"type": "ack", "command": "claim"}
        assert command(ws, {"type": "goal", "robot": 0, "waypoint": goal})["type"] == "ack"
        assert command(ws, {"type": "start"})["type"] == "ack"
        wait_for(lambda: energised(session), what="the run to drive the coils")
        for text, expected in MALFORMED:
            answer = command(ws, text)
            assert answer["type"] == "error" and expected in answer["error"], (text, answer)
            time.sleep(0.06)  # stay under the rate limit
        # A frame over the server's 64 KiB cap closes that connection (1009), nothing else.
        with connect(server) as big:
            big.send("x" * 70_000)
            with pytest.raises(ConnectionClosed) as closed:
                drain(big)
            assert closed.value.rcvd.code == 1009
        # A burst over the rate limit is refused message by message.
        for _ in range(25):
            ws.send(json.dumps({"type": "goal", "robot": 0, "waypoint": goal}))
        answers = [reply(ws) for _ in range(25)]
        assert sum(a["type"] == "error" and "messages a second" in a["error"] for a in answers) >= 4
        # The run went on: still running towards the same goal, this client still controls, the loop
        # publishes, and the robot gets there.
        snap = session.snapshot()
        assert snap["mode"] in ("running", "reached") and snap["robots"][0]["goal"] == goal
        assert server.hub.controller is not None
        seq = snap["seq"]
        wait_for(lambda: session.snapshot()["seq"] > seq + 5, what="new frames")
        wait_for(lambda: session.snapshot()["mode"] == "reached", timeout=90, what="the robot to reach the goal")
        assert session.snapshot()["robots"][0]["state"] == goal
        assert command(ws, {"type": "release"})["type"] == "ack"


def stalled_viewer(server):
    """A WebSocket viewer that completes the handshake and then never reads a byte."""
    import base64
    import os
    import socket

    sock = socket.socket()
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1024)
    sock.connect(("127.0.0.1", server.port))
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall(f"GET /ws?token={server.token} HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\nUpgrade: websocket\r\n"
                 f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n".encode())
    assert sock.recv(12) == b"HTTP/1.1 101"
    return sock


def test_a_viewer_that_never_reads_stalls_neither_the_loop_nor_the_others(session, server):
    settle(session)
    known = set(server.hub.clients)
    sock = stalled_viewer(server)
    try:
        stalled = wait_for(lambda: [c for i, c in server.hub.clients.items() if i not in known], what="the viewer")[0]
        # Its socket buffers fill up and the server's sends to it block: it falls behind, the loop does not.
        wait_for(lambda: stalled.last_seq > 0, what="the first frame to the viewer")
        wait_for(lambda: session.latest()[0] - stalled.last_seq > 20, timeout=60, what="the viewer to fall behind")
        behind = stalled.last_seq
        with connect(server) as ws:
            assert command(ws, {"type": "claim"})["type"] == "ack"
            goal = waypoint_moves_away(session.rig.lattice, session.snapshot()["robots"][0]["state"], 2)
            assert command(ws, {"type": "goal", "robot": 0, "waypoint": goal})["type"] == "ack"
            assert command(ws, {"type": "start"})["type"] == "ack"
            # A reading viewer gets the whole run, frame after frame, up to the goal.
            frames, modes = 0, []
            deadline = time.monotonic() + 60
            while "reached" not in modes and time.monotonic() < deadline:
                msg = ws.recv(timeout=10)
                if isinstance(msg, bytes):
                    frames += 1 if "running" in modes else 0
                    assert msg[:2] == b"\xff\xd8"  # a JPEG
                elif json.loads(msg)["type"] == "state":
                    mode = json.loads(msg)["mode"]
                    if mode == "running" or modes:  # states published before the start may say "reached"
                        modes.append(mode)
            assert "reached" in modes and frames > 5
            assert command(ws, {"type": "release"})["type"] == "ack"
        assert session.loop_alive()
        assert stalled.last_seq - behind <= 2  # still stuck: nothing was queued up for it
    finally:
        sock.close()

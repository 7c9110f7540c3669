"""The lab's web server: the page, one WebSocket per viewer, and the emergency-stop endpoint.

Routes (every one needs the token, as ``?token=``, ``Authorization: Bearer``
or ``X-Coilbot-Token``; without it HTTP answers 401 and a WebSocket
handshake is refused with 401, before any route runs):

- ``GET /``, ``/lab.js``, ``/lab.css``: the page (vanilla JS and canvas, no
  build step, nothing fetched from elsewhere);
- ``WS /ws``: on connect a ``hello`` (config, your viewer id, the server
  instance), then per published frame a JSON ``state`` text message and the
  JPEG as a binary message (a state without a frame when the camera fails
  or the stop is pressed); a slow viewer skips frames, never delays the
  others or the loop.  Commands are JSON text, checked against a schema:
  ``claim``, ``release``, ``goal`` (robot, waypoint), ``start``, ``pause``,
  ``jog`` (robot, action), ``reset``; each gets an ``ack`` or an ``error``;
- ``POST /api/estop``: the emergency stop, its own request: the event loop
  calls :meth:`LabSession.estop` (ALL_OFF sent directly) as soon as it
  reads it, never queued behind frames, commands or the loop thread; any
  viewer may press it;
- ``GET /api/config``, ``/api/state``, ``/api/run.csv``, ``/api/run.avi``.

Control: many watch, one controls.  The first viewer to ``claim`` holds
control until it sends ``release`` or disconnects (a vanished browser is
noticed by the WebSocket ping within about 15 s); there is no forced
takeover, so two operators never fight over a moving robot.

Refused without touching the run: binary messages, text over
:data:`MAX_MESSAGE_BYTES` (the connection stays; frames over
:data:`WS_MAX_SIZE` close it with 1009), more than :data:`RATE_LIMIT`
messages a second, anything that is not one of the commands above.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import json
import secrets
import socket
import threading
import time
from importlib import resources
from typing import Annotated, Literal, Union
from urllib.parse import parse_qs, urlsplit

from fastapi import FastAPI, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from coilbot.errors import BadInput

#: Largest command accepted, bytes of UTF-8 (the longest real one is about 60).
MAX_MESSAGE_BYTES = 1024
#: Largest WebSocket frame the server reads at all; larger ones close the connection.
WS_MAX_SIZE = 64 * 1024
#: Commands per second per connection.
RATE_LIMIT = 20
#: Security headers of every HTTP response: nothing from elsewhere, the token never leaves in a Referer.
SECURITY_HEADERS = {
    "Cache-Control": "no-store",
    "Referrer-Policy": "no-referrer",
    "X-Content-Type-Options": "nosniff",
    "Content-Security-Policy": "default-src 'self'; img-src 'self' blob: data:; connect-src 'self'; "
                               "frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
}


def check_token(token: str) -> str:
    """``token`` if it is at least 16 URL-safe characters (it goes into URLs unescaped)."""
    import re

    if not re.fullmatch(r"[A-Za-z0-9_-]{16,256}", token or ""):
        raise BadInput(f"--token must be 16 to 256 characters of A-Z a-z 0-9 _ -, got {len(token or '')} characters "
                       "(leave it out for a random one)")
    return token


def presented_token(scope) -> str | None:
    """The token a request carries: query ``token``, ``Authorization: Bearer``, or ``X-Coilbot-Token``."""
    query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
    if query.get("token"):
        return query["token"][0]
    headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
    auth = headers.get("authorization", "")
    if auth.lower().startswith("bearer "):
        return auth[7:].strip()
    return headers.get("x-coilbot-token")


class TokenGate:
    """ASGI middleware: a request without the right token never reaches the app (HTTP 401, WebSocket 401/403)."""

    def __init__(self, app, token: str):
        self.app = app
        self._token = token.encode()

    def _allowed(self, scope) -> bool:
        got = presented_token(scope)
        return got is not None and secrets.compare_digest(got.encode("utf-8", "replace"), self._token)

    async def __call__(self, scope, receive, send) -> None:
        """Pass the request on when it carries the token (and a WebSocket its own origin), else answer 401."""
        if scope["type"] not in ("http", "websocket") or self._allowed(scope) and _same_origin(scope):
            await self.app(scope, receive, send)
            return
        denial = JSONResponse({"detail": "missing or wrong token: open the URL coilbot lab printed"}, status_code=401,
                              headers={"WWW-Authenticate": "Bearer", **SECURITY_HEADERS})
        if scope["type"] == "http":
            await denial(scope, receive, send)
            return
        ws = WebSocket(scope, receive, send)
        if "websocket.http.response" in scope.get("extensions", {}):
            await ws.send_denial_response(denial)
        else:
            await ws.close(code=1008)  # the server answers the handshake with 403


def _same_origin(scope) -> bool:
    """A browser's WebSocket must come from the page's own origin (clients without Origin pass)."""
    if scope["type"] != "websocket":
        return True
    headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
    origin = headers.get("origin")
    return origin is None or urlsplit(origin).netloc == headers.get("host")


def _command_adapter():
    class _Msg(BaseModel):
        model_config = ConfigDict(extra="forbid", strict=True)

    class Claim(_Msg):
        type: Literal["claim"]

    class Release(_Msg):
        type: Literal["release"]

    class Start(_Msg):
        type: Literal["start"]

    class Pause(_Msg):
        type: Literal["pause"]

    class Reset(_Msg):
        type: Literal["reset"]

    class Goal(_Msg):
        type: Literal["goal"]
        robot: Annotated[int, Field(ge=0, le=1023)]
        waypoint: Annotated[int, Field(ge=1, le=10**6)]

    class Jog(_Msg):
        type: Literal["jog"]
        robot: Annotated[int, Field(ge=0, le=1023)]
        action: Literal["NE", "SE", "SW", "NW"]

    union = Union[Claim, Release, Start, Pause, Reset, Goal, Jog]  # noqa: UP007 - a discriminated union
    return TypeAdapter(Annotated[union, Field(discriminator="type")])


class _Client:
    def __init__(self, cid: int, ws):
        self.id = cid
        self.ws = ws
        self.wake = asyncio.Event()
        # Replies wait here for the sender task; a viewer that sends but never reads loses the oldest.
        self.outbox: collections.deque[str] = collections.deque(maxlen=64)
        self.last_seq = 0
        self.recent: collections.deque[float] = collections.deque()


class Hub:
    """Viewers of one session: who controls, what each is sent, what their commands do."""

    def __init__(self, session):
        self.session = session
        self.instance = secrets.token_hex(4)
        self.clients: dict[int, _Client] = {}
        self.controller: int | None = None
        self._next_id = 1
        self._loop: asyncio.AbstractEventLoop | None = None
        self._unsubscribe = None
        self._commands = _command_adapter()

    # -- viewers ---------------------------------------------------------------------

    def join(self, ws) -> _Client:
        """Register a new viewer on WebSocket ``ws``; return its client record."""
        client = _Client(self._next_id, ws)
        self._next_id += 1
        self.clients[client.id] = client
        if self._unsubscribe is None:
            self._loop = asyncio.get_running_loop()
            self._unsubscribe = self.session.subscribe(self._frame_published)
        self.send(client, {"type": "hello", "you": client.id, "instance": self.instance,
                           "config": self.session.config(), **self.roles()})
        self._broadcast_roles()
        client.wake.set()
        return client

    def leave(self, client: _Client) -> None:
        """Forget ``client``; control is released when it held it."""
        self.clients.pop(client.id, None)
        if self.controller == client.id:
            self.controller = None
        if not self.clients and self._unsubscribe is not None:
            self._unsubscribe()
            self._unsubscribe = None
        self._broadcast_roles()

    def roles(self) -> dict:
        """``{"controller": id or None, "viewers": count}``."""
        return {"controller": self.controller, "viewers": len(self.clients)}

    def _frame_published(self, seq: int) -> None:
        # Called in the loop thread: hand over to the event loop and return at once.
        self._loop.call_soon_threadsafe(self.wake_all)

    def wake_all(self) -> None:
        """Wake every viewer's sender: a new state or frame is published."""
        for c in list(self.clients.values()):
            c.wake.set()

    def send(self, client: _Client, doc: dict) -> None:
        """Queue the reply ``doc`` for ``client`` (sent before the next frame)."""
        client.outbox.append(json.dumps(doc, allow_nan=False))
        client.wake.set()

    def _broadcast_roles(self) -> None:
        for c in list(self.clients.values()):
            self.send(c, {"type": "roles", **self.roles()})

    async def pump(self, client: _Client) -> None:
        """Send ``client`` its replies, then the newest frame; older frames it had no time for are skipped."""
        while True:
            await client.wake.wait()
            client.wake.clear()
            while client.outbox:
                await client.ws.send_text(client.outbox.popleft())
            seq, state, jpeg = self.session.latest()
            if seq > client.last_seq:
                client.last_seq = seq
                await client.ws.send_text(state)
                if jpeg:
                    await client.ws.send_bytes(jpeg)

    # -- commands ----------------------------------------------------------------------

    def handle(self, client: _Client, message: dict) -> dict:
        """Check and apply one WebSocket message; return the ``ack`` or ``error`` for its sender."""
        if message.get("bytes") is not None:
            return _error("binary messages are refused: send commands as JSON text")
        text = message.get("text") or ""
        size = len(text.encode("utf-8", "replace"))
        if size > MAX_MESSAGE_BYTES:
            return _error(f"message of {size} bytes refused: commands are at most {MAX_MESSAGE_BYTES} bytes")
        now = time.monotonic()
        while client.recent and now - client.recent[0] > 1.0:
            client.recent.popleft()
        if len(client.recent) >= RATE_LIMIT:
            return _error(f"more than {RATE_LIMIT} messages a second: refused")
        client.recent.append(now)
        try:
            cmd = self._commands.validate_json(text)
        except ValidationError as exc:
            first = exc.errors()[0]
            where = ".".join(str(p) for p in first.get("loc", ())) or "message"
            return _error(f"malformed command ({where}: {first.get('msg')}); expected JSON like "
                          '{"type": "goal", "robot": 0, "waypoint": 85}')
        return self._apply(client, cmd)

    def _apply(self, client: _Client, cmd) -> dict:
        kind = cmd.type
        if kind == "claim":
            if self.controller not in (None, client.id):
                return _error(f"viewer {self.controller} holds control; it must release it (or leave) first", kind)
            self.controller = client.id
            self._broadcast_roles()
            return {"type": "ack", "command": kind}
        if kind == "release":
            if self.controller != client.id:
                return _error("you do not hold control", kind)
            self.controller = None
            self._broadcast_roles()
            return {"type": "ack", "command": kind}
        if self.controller != client.id:
            holder = "nobody holds it" if self.controller is None else f"viewer {self.controller} holds it"
            return _error(f"you are watching: claim control first ({holder})", kind)
        s = self.session
        actions = {"goal": lambda: s.set_goal(cmd.robot, cmd.waypoint), "start": s.start, "pause": s.pause,
                   "jog": lambda: s.jog(cmd.robot, cmd.action), "reset": s.reset}
        try:
            actions[kind]()
        except BadInput as exc:
            return _error(str(exc), kind)
        return {"type": "ack", "command": kind}


def _error(text: str, command: str | None = None) -> dict:
    return {"type": "error", "command": command, "error": text}


def _static(name: str) -> str:
    return resources.files("coilbot.lab").joinpath("static", name).read_text(encoding="utf-8")


def create_app(session, token: str):
    """The ASGI app serving ``session``, behind :class:`TokenGate`; returns ``(app, hub)``."""
    check_token(token)
    hub = Hub(session)
    app = FastAPI(docs_url=None, redoc_url=None, openapi_url=None)
    page = {name: _static(name) for name in ("index.html", "lab.js", "lab.css")}

    @app.middleware("http")
    async def _headers(request, call_next):
        response = await call_next(request)
        response.headers.update(SECURITY_HEADERS)
        return response

    app.add_middleware(TokenGate, token=token)  # added last: outermost, before any route or middleware

    @app.get("/")
    def index():
        return HTMLResponse(page["index.html"].replace("__TOKEN__", token))

    @app.get("/lab.js")
    def script():
        return Response(page["lab.js"], media_type="text/javascript")

    @app.get("/lab.css")
    def style():
        return Response(page["lab.css"], media_type="text/css")

    @app.get("/api/config")
    def config():
        return session.config()

    @app.get("/api/state")
    def state():
        return {**session.snapshot(), **hub.roles(), "instance": hub.instance}

    @app.post("/api/estop")
    async def estop():
        # Called in the event loop itself, not handed to a worker thread: one thread wake-up less
        # between the click and ALL_OFF, and nothing else is served until the coils are off.
        return session.estop()

    @app.get("/api/run.csv")
    def run_csv():
        return Response(session.run_csv(), media_type="text/csv",
                        headers={"Content-Disposition": 'attachment; filename="run.csv"'})

    @app.get("/api/run.avi")
    def run_video():
        path = session.run_video()
        if path is None:
            return JSONResponse({"detail": "no run recorded yet: start a run or jog first"}, status_code=404)
        return FileResponse(path, media_type="video/x-msvideo", filename="run.avi")

    @app.websocket("/ws")
    async def ws(websocket: WebSocket):
        await websocket.accept()
        client = hub.join(websocket)
        sender = asyncio.create_task(hub.pump(client))
        try:
            while True:
                message = await websocket.receive()
                if message["type"] == "websocket.disconnect":
                    break
                hub.send(client, hub.handle(client, message))
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            hub.leave(client)
            sender.cancel()
            with contextlib.suppress(BaseException):  # its end (cancelled, or the socket gone) is expected
                await sender

    return app, hub


def bind_socket(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (0: any free port); BadInput when it cannot be had."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise BadInput(f"cannot listen on {host}:{port}: {exc.strerror}; pick another --http-port or --host") from None
    sock.listen(64)
    return sock


def uvicorn_server(app):
    """A uvicorn server for ``app`` with the lab's WebSocket limits (no access log)."""
    import uvicorn

    config = uvicorn.Config(app, ws_max_size=WS_MAX_SIZE, ws_ping_interval=5.0, ws_ping_timeout=10.0,
                            log_level="warning", access_log=False, lifespan="off", timeout_graceful_shutdown=2)
    return uvicorn.Server(config)


class LabServer:
    """Serve a session from a background thread (tests, screenshots, benchmarks).

    The CLI runs the same server in its main thread instead, so Ctrl-C stops it.
    """

    def __init__(self, session, token: str | None = None, *, host: str = "127.0.0.1", port: int = 0):
        self.token = check_token(token) if token else secrets.token_urlsafe(24)
        self.host = host
        self.sock = bind_socket(host, port)
        self.port = self.sock.getsockname()[1]
        self.app, self.hub = create_app(session, self.token)
        self.server = uvicorn_server(self.app)
        self._thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True,
                                        name="coilbot-lab-web")

    @property
    def base(self) -> str:
        """``http://HOST:PORT`` of the running server, without the token."""
        return f"http://{self.host}:{self.port}"

    @property
    def url(self) -> str:
        """The page's address, token included."""
        return f"{self.base}/?token={self.token}"

    def start(self, timeout: float = 10.0) -> LabServer:
        """Serve from a background thread; return once it listens (``timeout`` s at most)."""
        self._thread.start()
        deadline = time.monotonic() + timeout
        while not self.server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError(f"the lab server did not start on {self.base}")
            time.sleep(0.01)
        return self

    def stop(self) -> None:
        """Shut the server down and wait for its thread (the session stays open)."""
        self.server.should_exit = True
        self._thread.join(timeout=10)
        self.sock.close()

    def __enter__(self) -> LabServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

"""The lab's control side: one rig, the loop thread that drives it, and what an operator may ask.

:class:`LabSession` is the only object the web server talks to.  It owns
the :class:`~coilbot.lab.rig.Rig` and one loop thread, which does
everything that touches the camera, the tracker and the coils:

- between runs it reads a frame every ``1 / fps`` s, tracks the robot and
  publishes the frame and a state document (:meth:`LabSession.latest`);
- on Start it calls :func:`coilbot.control.loop.run_loop` with the
  value-iteration policy of the goal; the loop's waits are sliced into
  frame periods, so the view keeps updating while a move's phases act;
- on Jog it runs the same loop for one move.

The web side only records requests (:meth:`set_goal`, :meth:`start`,
:meth:`pause`, :meth:`jog`, :meth:`reset`) under a lock; they take effect
at the next step boundary, so a browser never blocks the loop.  Pause lets
the move in progress finish: the robot stops on a waypoint.  A supervisor
thread stops the coils when the loop has produced no frame for
:data:`STALL_S` seconds while they are on.

The emergency stop is the exception: :meth:`estop` runs in the caller's
thread, latches a flag and sends ALL_OFF itself.  Every coil write of the
loop goes through :class:`_GuardedBoard`, which holds the same lock and
checks the flag, so no frame can re-energise a coil after the stop; the
latch holds until :meth:`reset`.  Coils are switched off when a run ends,
when the loop thread exits for any reason, and when the session closes.

Robots are indexed 0..R-1 in every request and in the state document; the
single-robot closed loop behind it has R = 1.
"""

from __future__ import annotations

import collections
import dataclasses
import json
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput, CoilbotError, HardwareError
from coilbot.lab.rig import Rig
from coilbot.layout import WAYPOINT_ACTIONS

#: Modes of a session, in the order an operator meets them.
MODES = ("idle", "running", "paused", "reached", "stopped", "failed")
#: Seconds between frames while nobody watches: the robot is still tracked, at less cost.
UNWATCHED_PERIOD = 0.5
#: Seconds without a frame, coils on, before the supervisor stops them (a frame is due every 0.5 s at most).
STALL_S = 2.0
#: Moves a jog may make (STAY moves nothing).
JOG_ACTIONS = tuple(a for a in WAYPOINT_ACTIONS if a != "STAY")


class _Interrupted(Exception):
    """Raised inside the loop to end a run early: pause, a new goal, the emergency stop, close."""


@dataclasses.dataclass
class _RobotView:
    """What the last frame showed of one robot."""

    state: int | None = None
    point: tuple[int, int] | None = None
    xy_mm: tuple[float, float] | None = None
    pixel: tuple[float, float] | None = None
    offset_mm: float | None = None
    camera_error_mm: float | None = None


class _GuardedBoard:
    """The board as :func:`run_loop` sees it: writes wait for, and are refused after, an emergency stop."""

    def __init__(self, session: LabSession):
        self._session = session

    def set_currents(self, currents) -> None:
        s = self._session
        with s._board_lock:
            if s._latched or s._closing.is_set():
                raise _Interrupted
            s.rig.board.set_currents(currents)
            s._commanded = np.asarray(currents, dtype=float).copy()

    def all_off(self) -> None:
        s = self._session
        with s._board_lock:
            if s._board_closed:
                return
            s.rig.board.all_off()
            s._commanded = np.zeros_like(s._commanded)


def board_pixels(calibration, xy, z: float) -> np.ndarray:
    """Pixels where board points ``xy`` (metres, shape (m, 2)) at height ``z`` appear; shape (m, 2)."""
    import cv2

    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    obj = np.column_stack([xy, np.full(len(xy), z)])
    rvec, _ = cv2.Rodrigues(calibration.R)
    pts, _ = cv2.projectPoints(obj.reshape(-1, 1, 3), rvec, calibration.t, calibration.K, calibration.dist)
    return pts.reshape(-1, 2)


class LabSession:
    """A rig, its loop thread, and the operator's requests; see the module docstring.

    Parameters
    ----------
    rig : Rig
        Opened; the session closes it.
    fps : float
        Frames read, tracked and published per second.
    speed : float
        Simulated seconds per wall-clock second (simulation only; 1 on hardware).
    max_steps : int
        Moves of one run before it gives up.
    jpeg_quality : int
        Quality of the published frames (OpenCV, 1..100).
    policy : callable
        ``policy(n, goal) -> (state -> action)``; default value iteration of the waypoint MDP.
    """

    n_robots = 1

    def __init__(self, rig: Rig, *, fps: float = 12.0, speed: float = 1.0, max_steps: int = 60,
                 jpeg_quality: int = 75, policy: Callable | None = None):
        from coilbot.control.loop import dp_policy
        from coilbot.experiments.closed_loop import Recorder

        fps = _checks.in_range(fps, "fps", 0.0, 60.0, lo_open=True)
        speed = _checks.in_range(speed, "speed", 0.0, 20.0 if rig.simulated else 1.0, lo_open=True,
                                 fix="simulated seconds per second; real hardware runs at 1")
        if not rig.simulated and speed != 1.0:
            _checks.fail("speed", "1 on hardware", speed)
        self.rig = rig
        self.fps, self.speed = fps, speed
        self.max_steps = _checks.positive_int(max_steps, "max_steps")
        self.jpeg_quality = _checks.integer(jpeg_quality, "jpeg_quality", minimum=1, maximum=100)
        self._make_policy = policy or dp_policy
        self._recorder_type = Recorder
        n = rig.lattice.n
        self._lock = threading.Lock()  # session state; never held while taking _board_lock
        self._board_lock = threading.Lock()  # every coil write and the emergency stop
        self._publish_lock = threading.Lock()
        self._closing = threading.Event()
        self._latched = False
        self._board_closed = False
        self._mode, self._message = "idle", "click a waypoint to set the goal, then Start"
        self._goals: list[int | None] = [None] * self.n_robots
        self._jogs: collections.deque = collections.deque()
        self._robots = [_RobotView() for _ in range(self.n_robots)]
        self._commanded = np.zeros((n, n))
        self._estop_info: dict | None = None
        self._policies: dict[int, Callable] = {}
        self._log: list = []
        self._recorder = Recorder()
        self._run_id, self._run_t0, self._t = 0, 0.0, 0.0
        self._deadline = time.monotonic()
        self._last_frame = self._last_tick = self._last_work = 0.0
        self._timing: dict = {"period_ms": None, "work_ms": None}
        self._physics_cpu = self._view_cpu = 0.0
        self._seq = 0
        self._published: tuple[int, str, bytes] = (0, "{}", b"")
        self._subscribers: list[Callable[[int], None]] = []
        self._thread: threading.Thread | None = None
        self._supervisor: threading.Thread | None = None
        self._tmp = tempfile.TemporaryDirectory(prefix="coilbot-lab-")
        self._config: dict | None = None

    # -- life cycle ------------------------------------------------------------------

    def open(self) -> LabSession:
        """Plan once (the first plan pays the planner's start-up), publish a frame, start the loop thread."""
        from coilbot.mdp.builders import paper_goal

        lat = self.rig.lattice
        self._policy(lat.waypoint_number(*paper_goal(lat.n)))
        frame = self.rig.camera.read()
        self._config = self._build_config(frame.shape)
        self._view_tick(frame)
        self._thread = threading.Thread(target=self._loop, name="coilbot-lab-loop", daemon=True)
        self._thread.start()
        self._supervisor = threading.Thread(target=self._supervise, name="coilbot-lab-supervisor", daemon=True)
        self._supervisor.start()
        return self

    def close(self) -> None:
        """Stop the loop thread, switch every coil off and close the rig; idempotent."""
        self._closing.set()
        for thread in (self._thread, self._supervisor):
            if thread is not None:
                thread.join(timeout=10)
        try:
            _GuardedBoard(self).all_off()
        except CoilbotError:
            pass  # the rig's close retries ALL_OFF, and the watchdog backs it up
        finally:
            with self._board_lock:
                self._board_closed = True
            self.rig.close()
            self._tmp.cleanup()

    def __enter__(self) -> LabSession:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    # -- requests (any thread; quick) ---------------------------------------------------

    def _robot(self, robot) -> int:
        return _checks.integer(robot, "robot", minimum=0, maximum=self.n_robots - 1,
                               fix=f"robots are numbered 0..{self.n_robots - 1}")

    def set_goal(self, robot: int, waypoint: int) -> None:
        """Make ``waypoint`` (paper state number) the goal of ``robot``; a running robot turns to it."""
        robot = self._robot(robot)
        self.rig.lattice.waypoint_point(waypoint)  # BadInput unless a waypoint state of this board
        with self._lock:
            self._goals[robot] = int(waypoint)
            if self._mode != "running":
                self._message = f"goal of robot {robot}: state {waypoint}; press Start"

    def start(self) -> None:
        """Run every robot to its goal (continue a paused run, else begin a new one)."""
        with self._lock:
            if self._latched:
                raise BadInput("the emergency stop is latched: press Reset first")
            if any(g is None for g in self._goals):
                raise BadInput("set a goal first: click a waypoint on the camera view")
            if self._mode == "running":
                return
            if self._mode != "paused":
                self._new_run()
            self._mode, self._message = "running", "running"

    def pause(self) -> None:
        """Hold after the move in progress (the coils go off when it ends)."""
        with self._lock:
            if self._mode == "running":
                self._mode, self._message = "paused", "paused: the move in progress finishes first"

    def jog(self, robot: int, action: str) -> None:
        """One move of ``robot`` (NE, SE, SW or NW), when no run is going."""
        robot = self._robot(robot)
        _checks.choice(action, "jog action", JOG_ACTIONS)
        lat = self.rig.lattice
        with self._lock:
            if self._latched:
                raise BadInput("the emergency stop is latched: press Reset first")
            if self._mode == "running":
                raise BadInput("a run is going: press Pause before jogging")
            if len(self._jogs) >= 4:
                raise BadInput("four jogs are queued already; wait for them")
            point = self._robots[robot].point
            if point is None:
                raise BadInput(f"robot {robot} is not in view; cannot jog it")
            r, c = lat.step(*point, action)
            if not lat.contains(r, c):
                raise BadInput(f"{action} from state {self._robots[robot].state} leaves the board")
            if not self._log:
                self._new_run()
            self._jogs.append((robot, action, lat.waypoint_number(r, c)))

    def reset(self) -> None:
        """Re-arm after an emergency stop (the coils stay off until the next Start or Jog)."""
        with self._lock:
            if self._board_closed:
                raise BadInput("the board link failed during the emergency stop; restart coilbot lab")
            if self._latched:
                self._latched = False
                self._mode, self._message = "idle", "re-armed after the emergency stop"

    def estop(self, cause: str = "") -> dict:
        """Switch every coil off now, from the calling thread; return the board's confirmation.

        ``cause`` is said in the message (the operator's stop has none).

        Returns
        -------
        dict
            ``acked`` (the board acknowledged ALL_OFF), ``ack_ms`` (this call to the acknowledgement,
            including any wait for a coil frame in flight),
            ``energised_coils`` (STATUS read after it; 0 when all are off), ``time`` (epoch s),
            ``error`` (None, or what failed).
        """
        t0 = time.perf_counter()
        with self._board_lock:
            with self._lock:
                self._latched = True
                self._jogs.clear()
            acked, acked_at, energised, error = False, None, None, None
            if not self._board_closed:
                try:
                    self.rig.board.all_off()
                    acked, acked_at = True, time.perf_counter()
                    self._commanded = np.zeros_like(self._commanded)
                    energised = self.rig.board.status().energised_coils
                except CoilbotError as exc:
                    error = str(exc)
                if not acked:
                    # Close the link: the firmware watchdog switches every coil off 0.5 s after the last frame.
                    self._board_closed = True
                    try:
                        self.rig.board.close()
                    except CoilbotError:
                        pass
            else:
                error = "the board link is closed"
        ack_ms = None if acked_at is None else round((acked_at - t0) * 1e3, 3)
        info = {"acked": acked, "ack_ms": ack_ms, "energised_coils": energised,
                "time": time.time(), "error": error}
        with self._lock:
            self._estop_info = info
            self._mode = "stopped"
            stop = f"emergency stop ({cause})" if cause else "emergency stop"
            self._message = (f"{stop}: ALL_OFF acknowledged by the board" if acked else
                             f"{stop}: NO acknowledgement; link closed, the watchdog switches the coils off")
        self._publish(b"")  # every viewer sees the stop now, not at the next frame
        return info

    # -- what the web side reads ---------------------------------------------------------

    def config(self) -> dict:
        """Static facts for the page: board, robots, frame size, waypoint pixels, limits."""
        return dict(self._config or {})

    def latest(self) -> tuple[int, str, bytes]:
        """The last published ``(sequence number, state JSON, JPEG frame)``."""
        return self._published

    def snapshot(self) -> dict:
        """The last published state document."""
        return json.loads(self._published[1])

    def subscribe(self, callback: Callable[[int], None]) -> Callable[[], None]:
        """Call ``callback(seq)`` from the loop thread after each publication; return the unsubscriber.

        Errors in the callback are swallowed: a viewer never stops the loop.
        """
        with self._lock:
            self._subscribers = [*self._subscribers, callback]

        def unsubscribe() -> None:
            with self._lock:
                self._subscribers = [s for s in self._subscribers if s is not callback]

        return unsubscribe

    def run_log(self) -> list:
        """The step log (:class:`coilbot.control.loop.StepLog`) of the current run."""
        with self._lock:
            return list(self._log)

    def run_csv(self) -> str:
        """The current run as the CSV of ``coilbot run --log``."""
        from coilbot.experiments.closed_loop import log_csv

        return log_csv(self.run_log())

    def run_video(self) -> Path | None:
        """Write the current run's video (MJPG AVI, one frame per step, as ``run --log``); None before any step."""
        rec = self._recorder_type()
        with self._lock:
            rec.frames = list(self._recorder.frames)
            run_id = self._run_id
        return rec.write_video(Path(self._tmp.name) / f"run-{run_id}.avi")

    def loop_alive(self) -> bool:
        """Whether the loop thread runs."""
        return self._thread is not None and self._thread.is_alive()

    # -- the loop thread -------------------------------------------------------------------

    def _loop(self) -> None:
        try:
            while not self._closing.is_set():
                try:
                    job = self._next_job()
                    if job is None:
                        self._idle()
                    else:
                        self._run_job(job)
                except _Interrupted:
                    pass
                except Exception as exc:  # noqa: BLE001 - the loop outlives any one failure
                    with self._lock:
                        self._mode, self._message = "failed", f"{type(exc).__name__}: {exc}"
                    self._publish(b"")  # the state goes out even when no frame can
                    self._closing.wait(0.5)
        finally:
            try:
                _GuardedBoard(self).all_off()
            except CoilbotError:
                pass

    def _supervise(self) -> None:
        """Stop the coils when the loop thread stops producing frames while they are on.

        The board's keep-alive runs in its own thread, so the firmware watchdog only
        catches a dead process; a loop stuck in a camera read would hold the last phase's
        currents for ever.
        """
        while not self._closing.wait(STALL_S / 10):
            stalled = time.monotonic() - self._last_frame
            if stalled > STALL_S and not self._latched and not self._board_closed and np.any(self._commanded):
                self.estop(f"the loop produced no frame for {stalled:.1f} s")

    def _next_job(self):
        with self._lock:
            if self._latched or self._board_closed:
                return None
            if self._jogs:
                return ("jog", *self._jogs.popleft())
            if self._mode == "running":
                return ("goal", 0, self._goals[0])
        return None

    def _run_job(self, job) -> None:
        from coilbot.control.loop import run_loop

        kind, robot, *rest = job
        rig = self.rig
        if kind == "jog":
            action, target = rest
            policy, goal, max_steps = (lambda state: action), target, 1
        else:
            goal = rest[0]
            policy, max_steps = self._checked_policy(robot, goal), self.max_steps
        try:
            result = run_loop(_GuardedBoard(self), rig.camera, rig.tracker, rig.lattice, policy, goal,
                              wait=self._wait, max_steps=max_steps, period=rig.period, truth=rig.truth,
                              on_frame=self._on_step, clock=lambda: self._t - self._run_t0)
        except HardwareError as exc:
            with self._lock:
                self._mode, self._message = "failed", str(exc)
            return
        with self._lock:
            if kind == "jog":
                self._mode = "paused" if self._mode == "paused" else "idle"
                self._message = f"jog {action}: " + (f"robot {robot} at state {goal}" if result.reached
                                                     else result.stop_reason)
            elif self._mode == "running":
                if result.reached:
                    self._mode, self._message = "reached", f"robot {robot} reached state {goal}"
                else:
                    self._mode, self._message = "failed", f"robot {robot} stopped: {result.stop_reason}"

    def _checked_policy(self, robot: int, goal: int) -> Callable[[int], str]:
        """The goal's policy, which ends the run at a step boundary on pause, a new goal or a stop."""
        policy = self._policy(goal)

        def checked(state: int) -> str:
            with self._lock:
                if self._mode != "running" or self._goals[robot] != goal or self._latched:
                    raise _Interrupted
            return policy(state)

        return checked

    def _policy(self, goal: int) -> Callable[[int], str]:
        if goal not in self._policies:
            self._policies[goal] = self._make_policy(self.rig.lattice.n, goal)
        return self._policies[goal]

    def _plan(self, state: int | None, goal: int | None) -> list[int]:
        """Waypoints the policy would visit from ``state`` to ``goal`` if every move succeeded."""
        if state is None or goal is None:
            return []
        lat, policy = self.rig.lattice, self._policy(goal)
        path = [state]
        while path[-1] != goal and len(path) <= 4 * lat.n:
            r, c = lat.step(*lat.waypoint_point(path[-1]), policy(path[-1]))
            if not lat.contains(r, c) or lat.waypoint_number(r, c) in path:
                break
            path.append(lat.waypoint_number(r, c))
        return path

    def _new_run(self) -> None:
        """Begin a new run log (call with ``_lock`` held)."""
        self._run_id += 1
        self._log = []
        self._recorder = self._recorder_type()
        self._run_t0 = self._t

    def _on_step(self, frame, entry) -> None:
        with self._lock:
            entry = dataclasses.replace(entry, step=len(self._log))
            self._log.append(entry)
            recorder = self._recorder
        recorder(frame, entry)
        self._view_tick(frame)

    # -- time and frames -------------------------------------------------------------------

    def _frame_period(self) -> float:
        """Seconds between frames: ``1 / fps`` while someone watches, else :data:`UNWATCHED_PERIOD`."""
        return 1.0 / self.fps if self._subscribers else max(1.0 / self.fps, UNWATCHED_PERIOD)

    def _wait(self, seconds: float) -> None:
        """``run_loop``'s wait: let ``seconds`` of rig time pass, publishing a frame whenever one is due.

        Frames are due every frame period from the start of the last one, also inside a phase and
        across short phases: the rig time is cut at each due frame, not in fixed slices.  Each cut
        lets at least as much rig time pass as the last frame took (and a quarter period), so
        frames slower than their period (a crowded CPU) lower the frame rate, not the rig's pace.
        """
        left = float(seconds)
        while left > 1e-12:
            if self._latched or self._closing.is_set():
                raise _Interrupted
            period = self._frame_period()
            due = self._last_tick + period
            # Wall time until the frame is due, from where the rig's clock will stand.
            until = due - max(self._deadline, time.monotonic())
            dt = min(left, max(until, self._last_work, period / 4) * self.speed)
            self._pass(dt)
            left -= dt
            if time.monotonic() >= due - 1e-3:
                self._view_tick()

    def _idle(self) -> None:
        self._pass(self.speed * self._frame_period())
        self._view_tick()

    def _pass(self, dt: float) -> None:
        """Advance the rig by ``dt`` rig seconds and sleep so that rig time keeps pace with the clock."""
        cpu = time.thread_time()
        self.rig.advance(dt)
        self._physics_cpu += time.thread_time() - cpu
        self._t += dt
        now = time.monotonic()
        # Behind by more than a quarter second (a slow frame): carry on from now, do not race to catch up.
        self._deadline = max(self._deadline + dt / self.speed, now - 0.25)
        if self._deadline > now:
            self._closing.wait(self._deadline - now)

    def _view_tick(self, frame=None) -> None:
        """Read (or take) a frame, track the robot, publish the frame and the state."""
        import cv2

        start, cpu = time.monotonic(), time.thread_time()
        if frame is None:
            frame = self.rig.camera.read()
        self._observe(frame)
        jpeg = b""
        if self._subscribers:
            ok, buf = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
            jpeg = buf.tobytes() if ok else b""
        end = time.monotonic()
        self._view_cpu += time.thread_time() - cpu
        # CPU seconds of the loop thread so far: all of it, the physics (simulation), and the frames
        # (camera read or render, tracking, JPEG).
        self._timing = {"period_ms": round((start - self._last_tick) * 1e3, 2) if self._last_tick else None,
                        "work_ms": round((end - start) * 1e3, 2), "loop_cpu_s": round(time.thread_time(), 4),
                        "physics_cpu_s": round(self._physics_cpu, 4), "view_cpu_s": round(self._view_cpu, 4)}
        self._last_tick = start
        self._last_frame = end
        self._last_work = end - start
        self._publish(jpeg)

    def _observe(self, frame) -> None:
        rig, lat = self.rig, self.rig.lattice
        ob = rig.tracker.locate(frame)
        view = _RobotView()
        if ob is not None:
            xy_mm = ob.xy * 1e3
            view = _RobotView(state=ob.state, point=ob.point, xy_mm=(float(xy_mm[0]), float(xy_mm[1])),
                              pixel=(float(ob.pixel[0]), float(ob.pixel[1])),
                              offset_mm=float(np.linalg.norm(ob.xy - lat.position(*ob.point)) * 1e3))
            truth = rig.truth() if rig.truth is not None else None
            if truth is not None:
                view.camera_error_mm = float(np.linalg.norm(ob.xy - truth) * 1e3)
        self._robots[0] = view

    def _publish(self, jpeg: bytes) -> None:
        """Publish the state, with ``jpeg`` (b"": the state alone); the loop thread or the stop's thread."""
        with self._publish_lock:
            doc = self._state_doc()
            self._seq += 1
            doc["seq"] = seq = self._seq
            self._published = (seq, json.dumps(doc, allow_nan=False), jpeg)
        for callback in self._subscribers:
            try:
                callback(seq)
            except Exception:  # noqa: BLE001 - a viewer's failure must not reach the loop
                pass

    def _state_doc(self) -> dict:
        cur = self._commanded
        with self._lock:
            mode, message, goals = self._mode, self._message, list(self._goals)
            estop = None if self._estop_info is None else dict(self._estop_info)
            run = {"id": self._run_id, "steps": len(self._log), "frames": len(self._recorder.frames),
                   "finished": mode not in ("running", "paused") and bool(self._log)}
            latched = self._latched
        robots = []
        for k, (view, goal) in enumerate(zip(self._robots, goals)):
            status = ("lost" if view.state is None else "reached" if goal is not None and view.state == goal
                      else "moving" if mode == "running" else "holding")
            robots.append({"robot": k, "state": view.state, "goal": goal, "status": status,
                           "xy_mm": view.xy_mm, "pixel": view.pixel, "path": self._plan(view.state, goal),
                           "offset_mm": view.offset_mm, "camera_error_mm": view.camera_error_mm})
        return {"type": "state", "time": time.time(), "mode": mode, "message": message, "latched": latched,
                "estop": estop, "robots": robots, "currents": np.round(cur, 4).ravel().tolist(),
                "total_current_a": round(float(np.abs(cur).sum()), 4), "timing": dict(self._timing),
                "sim_time_s": round(self._t, 3), "run": run}

    def _build_config(self, frame_shape) -> dict:
        rig, lat = self.rig, self.rig.lattice
        pts = lat.position(lat.waypoints[:, 0], lat.waypoints[:, 1])
        px = board_pixels(rig.tracker.calibration, pts, rig.tracker.robot_top)
        half = lat.n * lat.pitch / 2
        corners = [[-half, half], [half, half], [half, -half], [-half, -half]]
        outline = board_pixels(rig.tracker.calibration, corners, 0.0)
        bm = rig.board_map
        return {"type": "config", "n": lat.n, "board": bm.name, "robots": self.n_robots, "simulated": rig.simulated,
                "frame": [int(frame_shape[1]), int(frame_shape[0])], "fps": self.fps, "speed": self.speed,
                "waypoints": [[k + 1, round(float(u), 1), round(float(v), 1)] for k, (u, v) in enumerate(px)],
                "outline": np.round(outline, 1).tolist(), "actions": list(JOG_ACTIONS),
                "coil_limit_a": bm.max_coil_current, "total_limit_a": bm.max_total_current}

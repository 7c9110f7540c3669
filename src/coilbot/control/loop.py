"""The closed loop: observe -> state -> action -> coil pattern -> coils -> settle -> repeat.

:func:`run_loop` is the same code for the real rig and the simulated one;
what differs is injected:

- ``board``: a :class:`~coilbot.hardware.board.CoilBoard` (real port, or the
  virtual board on a pty);
- ``camera`` + ``tracker``: frames and the robot's board position;
- ``wait(seconds)``: ``time.sleep`` on hardware, or :meth:`PhysicsPlant.advance`
  in simulation, where the commanded currents — read back from the virtual
  board's PCA9685/SX1509 registers — move the simulated magnet.

A robot that is not seen (lost, off the board) or a move with no coil
pattern stops the loop; every exit switches the coils off.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS, CoilArray, Lattice
from coilbot.progress import Task


@dataclass
class PhysicsPlant:
    """The simulated robot the virtual board drives.

    ``set_currents`` is the virtual board's ``on_change`` hook; ``advance``
    integrates the overdamped motion under the latest currents.

    Parameters
    ----------
    sim : coilbot.physics.simulator.Simulator
    xy : array_like (2,)
        Start position, m.
    noise : coilbot.physics.simulator.Noise, optional
        Per-phase disturbances (current spread, diffusion).
    seed : int or Generator
    latency : float
        Camera latency, s: :meth:`seen_position` is the position this long ago.
    tracking_sigma : float
        Tracking noise per axis of :meth:`seen_position`, m (its own random
        stream, so the physics draws do not depend on it).
    """

    sim: object
    xy: np.ndarray
    noise: object = None
    seed: object = 0
    t: float = 0.0
    lost: bool = False
    currents: np.ndarray = field(default=None, repr=False)
    latency: float = 0.0
    tracking_sigma: float = 0.0

    def __post_init__(self) -> None:
        self.xy = np.asarray(self.xy, dtype=float).copy()
        n = self.sim.coils.n
        self.currents = np.zeros((n, n)) if self.currents is None else np.asarray(self.currents, float)
        self.rng = np.random.default_rng(self.seed)
        _checks.non_negative_float(self.latency, "camera latency", unit="s")
        _checks.non_negative_float(self.tracking_sigma, "tracking noise", unit="m")
        self.track_rng = self.rng.spawn(1)[0]  # a child stream: the physics draws stay as they were
        self.history_t, self.history_xy = [0.0], [self.xy.copy()]

    def set_currents(self, currents: np.ndarray) -> None:
        """New coil currents, shape (n, n), A (row i-1, column j-1 for coil (i, j))."""
        self.currents = np.asarray(currents, dtype=float).copy()

    def advance(self, duration: float) -> None:
        """Let ``duration`` seconds pass under the present currents."""
        from coilbot.physics.simulator import NO_NOISE

        if self.lost or duration <= 0:
            self.t += max(duration, 0.0)
            return
        arr: CoilArray = self.sim.coils
        on = np.argwhere(self.currents != 0)
        if len(on):
            coil_xy = arr.coil_xy(on[:, 0] + 1, on[:, 1] + 1)
            cur = self.currents[on[:, 0], on[:, 1]][None, :]
            every = max(1, int(round(0.01 / self.sim.dt))) if self.latency > 0 else None
            roll = self.sim.run(self.xy, coil_xy, cur, [duration], noise=self.noise or NO_NOISE, seed=self.rng,
                                record_every=every)
            if every:  # keep the path at 10 ms for the delayed camera
                self.history_t += (self.t + roll.times).tolist()
                self.history_xy += list(roll.path[:, 0])
            self.xy = roll.final[0].copy()
            self.lost = bool(roll.lost[0])
        self.t += duration
        self.history_t.append(self.t)
        self.history_xy.append(None if self.lost else self.xy.copy())

    def position(self):
        """The robot's position (m), or None once it has left the board."""
        return None if self.lost else self.xy.copy()

    def seen_position(self):
        """What the camera sees: the position ``latency`` ago plus tracking noise (m), or None when lost then."""
        if self.latency > 0:
            k = int(np.searchsorted(self.history_t, self.t - self.latency, side="right")) - 1
            xy = self.history_xy[max(k, 0)]
        else:
            xy = self.position()
        if xy is None:
            return None
        return xy + self.tracking_sigma * self.track_rng.standard_normal(2) if self.tracking_sigma > 0 else xy.copy()


def pattern_currents(pattern, n: int) -> list[tuple[np.ndarray, float]]:
    """The phases of an ActuationPattern as ``(currents (n, n) A, duration s)``."""
    return [(grid, float(dur)) for grid, dur in zip(pattern.as_grid(n), pattern.durations)]


@dataclass(frozen=True)
class StepLog:
    step: int
    time_s: float
    state: int | None
    x_mm: float | None
    y_mm: float | None
    action: str | None
    true_x_mm: float | None = None
    true_y_mm: float | None = None


@dataclass(frozen=True)
class LoopResult:
    reached: bool
    steps: int
    path: list[int]
    final_error_mm: float | None
    stop_reason: str
    log: list[StepLog]
    #: ``(step, time s, duration s, currents (n, n) A)`` of every commanded phase (calibration data).
    phases: list = field(default_factory=list)
    #: ``(step, time s, tracked xy m or None)`` of every tracked frame, mid-move ones included.
    frames: list = field(default_factory=list)

    def as_json(self) -> dict:
        return {"reached": self.reached, "steps": self.steps, "path": self.path,
                "final_error_mm": self.final_error_mm, "stop_reason": self.stop_reason}


def policy_from_mapping(mapping: Mapping, lattice: Lattice) -> Callable[[int], str]:
    """A policy ``state number -> action name`` from ``{state: action}`` (keys may be strings).

    ``null`` actions (terminal states in ``coilbot solve --json``) and
    non-numeric states (the MDP's ``"off"``) are skipped.
    """
    table = {}
    for k, a in mapping.items():
        try:
            s = int(k)
        except (TypeError, ValueError):
            continue  # e.g. the MDP's "off" state
        if a is None:
            continue  # a terminal state: no action is ever asked for there
        if isinstance(a, Mapping):  # stochastic {action: p}: take the most likely
            a = max(a.items(), key=lambda kv: kv[1])[0]
        table[s] = _checks.choice(a, f"policy action for state {s}", WAYPOINT_ACTIONS)
    missing = [s for s in range(1, lattice.n_waypoints + 1) if s not in table]
    if len(missing) == lattice.n_waypoints:
        raise BadInput(f"the policy names none of the waypoint states 1..{lattice.n_waypoints}")

    def policy(state: int) -> str:
        if state not in table:
            raise BadInput(f"the policy has no action for state {state}")
        return table[state]

    return policy


def dp_policy(n: int, goal: int, *, case: str = "deterministic") -> Callable[[int], str]:
    """Value-iteration policy of the paper's waypoint MDP with ``goal`` (paper state number)."""
    from coilbot.mdp.builders import waypoint_mdp
    from coilbot.planning import value_iteration

    mdp = waypoint_mdp(n, case, goal=goal)
    res = value_iteration(mdp)
    return policy_from_mapping({mdp.states[s]: mdp.actions[int(a)] for s, a in enumerate(res.policy)}, Lattice(n))


#: Loop period on hardware, s: the paper's camera runs at 1 Hz, one observation per second at most.
HARDWARE_PERIOD = 1.0


def run_loop(board, camera, tracker, lattice: Lattice, policy: Callable[[int], str], goal: int, *,
             wait: Callable[[float], None] = time.sleep, max_steps: int = 60, period: float = 0.0,
             truth: Callable[[], object] | None = None, on_frame: Callable[[np.ndarray, StepLog], None] | None = None,
             clock: Callable[[], float] | None = None, frame_interval: float | None = None) -> LoopResult:
    """Drive the robot to waypoint ``goal`` under ``policy``; see the module docstring.

    Parameters
    ----------
    board : CoilBoard
    camera : Camera
    tracker : Tracker
        Calibrated.
    policy : callable
        ``state number -> action name``.
    goal : int
        Paper state number.
    wait : callable
        ``wait(seconds)`` while a phase's currents act.
    max_steps : int
        Moves before giving up.
    period : float
        Minimum time per loop step (:data:`HARDWARE_PERIOD` on hardware); the
        remainder after the pattern is waited with the last (hold) currents on.
    truth : callable, optional
        True robot position (m) for the log, in simulation.
    on_frame : callable, optional
        ``on_frame(frame, step_log)`` for every observed frame (video).
    clock : callable, optional
        Time for the log, s (default: the sum of waited durations).
    frame_interval : float, optional
        Also track a frame every this many seconds during moves (into
        ``LoopResult.frames``, for ``coilbot calibrate``).
    """
    from coilbot.actuation import pattern_for_move

    goal_rc = lattice.waypoint_point(goal)
    elapsed = [0.0]

    now = clock or (lambda: elapsed[0])
    phases: list = []
    frames: list = []

    def waited(seconds: float, currents: np.ndarray, step: int) -> None:
        phases.append((step, now(), seconds, currents))
        chunk = frame_interval if frame_interval else seconds
        left = seconds
        while left > 1e-12:
            w = min(chunk, left)
            wait(w)
            elapsed[0] += w
            left -= w
            if frame_interval and left > 1e-12:
                seen = tracker.locate(camera.read())
                frames.append((step, now(), None if seen is None else seen.xy))

    log: list[StepLog] = []
    path: list[int] = []
    reason, last_xy = "max steps", None
    task = Task("closed loop: moves", None)
    try:
        for step in range(max_steps + 1):
            task.update(step, note="" if not path else f"state {path[-1]}")
            frame = camera.read()
            ob = tracker.locate(frame)
            true_xy = truth() if truth is not None else None
            tx, ty = (None, None) if true_xy is None else (float(true_xy[0] * 1e3), float(true_xy[1] * 1e3))
            if ob is None:
                entry = StepLog(step, now(), None, None, None, None, tx, ty)
                log.append(entry)
                if on_frame:
                    on_frame(frame, entry)
                reason = "robot lost"
                break
            last_xy = ob.xy
            frames.append((step, now(), ob.xy))
            path.append(ob.state)
            action = None if ob.state == goal else policy(ob.state)
            entry = StepLog(step, now(), ob.state, float(ob.xy[0] * 1e3), float(ob.xy[1] * 1e3), action, tx, ty)
            log.append(entry)
            if on_frame:
                on_frame(frame, entry)
            if ob.state == goal:
                reason = "goal"
                break
            if step == max_steps:
                break
            try:
                pattern = pattern_for_move(lattice, ob.point, action)
            except BadInput:
                reason = f"no coil pattern for {action} from state {ob.state}"
                break
            spent = 0.0
            for currents, duration in pattern_currents(pattern, lattice.n):
                board.set_currents(currents)
                waited(duration, currents, step)
                spent += duration
            if period > spent:
                waited(period - spent, currents, step)
    finally:
        board.all_off()
        task.close()
    err = None if last_xy is None else float(np.linalg.norm(last_xy - lattice.position(*goal_rc)) * 1e3)
    steps = max(len(path) - 1, 0)
    return LoopResult(reached=reason == "goal", steps=steps, path=path, final_error_mm=err, stop_reason=reason, log=log,
                      phases=phases, frames=frames)


class VirtualRig:
    """The whole simulated rig: physics, virtual board on a pty (driven through pyserial), camera, tracker.

    Use as a context manager; :meth:`run` drives one closed-loop run.
    ``camera`` may be passed in to reuse its precomputed geometry across rigs.

    Parameters
    ----------
    n : int
        Board size (8 or 11: a shipped board map).
    start : int
        Paper state number where the robot is put.
    seed : int
        Seeds the physics noise and the camera noise.
    noise : coilbot.physics.simulator.Noise, optional
        Default: 3 % per-coil current spread, redrawn every phase.
    rig : coilbot.physics.rig.Rig, optional
        The simulated rig's physics, camera latency and tracking noise (default: nominal).
    """

    def __init__(self, n: int, start: int, *, seed: int = 0, noise=None, camera=None, board_map=None, rig=None):
        from coilbot.hardware.board_map import default_board_map
        from coilbot.hardware.camera import SimulatedCamera
        from coilbot.hardware.tracker import Tracker
        from coilbot.physics.simulator import Noise, Simulator

        self.lattice = Lattice(n)
        self.board_map = board_map or default_board_map(n)
        sim = Simulator(CoilArray(n)) if rig is None else rig.simulator(CoilArray(n))
        noise = Noise(current_sigma=0.03) if noise is None else noise
        self.plant = PhysicsPlant(sim, self.lattice.position(*self.lattice.waypoint_point(start)), noise=noise, seed=seed,
                                  latency=0.0 if rig is None else rig.latency,
                                  tracking_sigma=0.0 if rig is None else rig.tracking_sigma)
        self.camera = camera or SimulatedCamera(self.lattice, seed=seed)
        self.camera.position = None  # calibrate on an empty board
        self.tracker = Tracker(self.lattice, self.camera.model.K, self.camera.model.dist)
        self.tracker.calibrate(self.camera.read())
        self.camera.position = self.plant.seen_position
        self._server = None
        self.board = None

    def __enter__(self) -> VirtualRig:
        from coilbot.hardware.board import CoilBoard
        from coilbot.hardware.virtual_board import VirtualBoard, VirtualBoardServer

        self.virtual = VirtualBoard(self.board_map, on_change=self.plant.set_currents)
        self._server = VirtualBoardServer(self.virtual)
        port = self._server.serve_pty()
        self.board = CoilBoard.open(port, self.board_map)
        return self

    def __exit__(self, *exc) -> None:
        try:
            if self.board is not None:
                self.board.close()
        finally:
            if self._server is not None:
                self._server.stop()

    def run(self, policy: Callable[[int], str], goal: int, **kwargs) -> LoopResult:
        return run_loop(self.board, self.camera, self.tracker, self.lattice, policy, goal,
                        wait=self.plant.advance, truth=self.plant.position, **kwargs)

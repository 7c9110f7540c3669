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
from coilbot.layout import WAYPOINT_ACTIONS, CoilArray, Lattice, as_lattice
from coilbot.progress import Task


@dataclass
class PhysicsPlant:
    """The simulated robots the virtual board drives: one, or several that feel each other.

    ``set_currents`` is the virtual board's ``on_change`` hook; ``advance``
    integrates the overdamped motion under the latest currents with the
    multi-magnet simulator (:func:`coilbot.physics.multi.run_robots`: coil
    forces, magnet-magnet forces, hard-disc contacts).  Each phase draws
    its noise as :meth:`~coilbot.physics.simulator.Simulator.run` would for
    one robot (start offset, one current factor per driven coil, moment), so
    a single robot moves exactly as it did under the single-robot simulator.

    Parameters
    ----------
    sim : coilbot.physics.simulator.Simulator
    xy : array_like (2,) or (K, 2)
        Start position(s), m.
    noise : coilbot.physics.simulator.Noise, optional
        Per-phase disturbances (current spread, diffusion).
    seed : int or Generator
    latency : float
        Camera latency, s: :meth:`seen_position` is the position this long ago.
    tracking_sigma : float
        Tracking noise per axis of :meth:`seen_position`, m (its own random
        stream, so the physics draws do not depend on it).

    Attributes
    ----------
    lost : ndarray of bool, shape (K,)
        Robots that left the board (no longer simulated or drawn).
    contacts : int
        Contacts begun between any two robots so far.
    min_separation : float
        Smallest centre distance of any two robots so far, m (``inf`` for one robot).
    """

    sim: object
    xy: np.ndarray
    noise: object = None
    seed: object = 0
    t: float = 0.0
    lost: np.ndarray = field(default=None)
    currents: np.ndarray = field(default=None, repr=False)
    contacts: int = 0
    min_separation: float = float("inf")
    latency: float = 0.0
    tracking_sigma: float = 0.0

    def __post_init__(self) -> None:
        xy = np.asarray(self.xy, dtype=float)
        self.single = xy.ndim == 1
        self.xy = xy.reshape(-1, 2).copy()
        self.lost = np.zeros(len(self.xy), dtype=bool) if self.lost is None else self.lost
        shape = (self.sim.coils.rows, self.sim.coils.cols)
        self.currents = np.zeros(shape) if self.currents is None else np.asarray(self.currents, float)
        self.rng = _checks.rng(self.seed)
        self._walk = self.rng.spawn(1)[0]  # the simulator's own draws and the random walk, apart from rng
        _checks.non_negative_float(self.latency, "camera latency", unit="s")
        _checks.non_negative_float(self.tracking_sigma, "tracking noise", unit="m")
        self.track_rng = self.rng.spawn(1)[0]  # a child stream: the physics draws stay as they were
        self.history_t, self.history_xy = [0.0], [self.xy[0].copy()]

    def set_currents(self, currents: np.ndarray) -> None:
        """New coil currents, shape (rows, cols), A (row i-1, column j-1 for coil (i, j))."""
        self.currents = np.asarray(currents, dtype=float).copy()

    def advance(self, duration: float) -> None:
        """Let ``duration`` seconds pass under the present currents."""
        from coilbot.physics.multi import run_robots
        from coilbot.physics.simulator import NO_NOISE, Noise

        lost = np.broadcast_to(np.asarray(self.lost, dtype=bool), (len(self.xy),)).copy()
        on = np.flatnonzero(self.currents.ravel() != 0)
        active = np.flatnonzero(~lost)
        if duration <= 0 or not len(active) or (len(active) == 1 and not len(on)):
            self.t += max(duration, 0.0)  # one robot without current does not move
            return
        noise = self.noise or NO_NOISE
        K, C = len(active), self.sim.coils.n_coils
        start = self.xy[active] + noise.start_sigma * self.rng.standard_normal((1, K, 2))
        factor = np.ones((1, C))
        factor[0, on] = 1 + noise.current_sigma * self.rng.standard_normal((1, len(on)))
        moment = self.sim.robot.moment * (1 + noise.moment_sigma * self.rng.standard_normal((1, K)))
        if K == 1 and (self.latency > 0 or _rig_physics(self.sim)):
            # one robot through the single-robot simulator: it models a rig's static friction and current
            # scale, which the multi-robot kernel does not, and records the path for the delayed camera
            every = max(1, int(round(0.01 / self.sim.dt)))
            roll = self.sim.run(start[0], self.sim.coils.coil_centres[on], self.currents.ravel()[on][None, :],
                                [duration], moment=moment[0], current_factor=factor[:, on],
                                noise=Noise(diffusion=noise.diffusion), seed=self._walk, record_every=every)
            self.history_t += (self.t + roll.times).tolist()
            self.history_xy += list(roll.path[:, 0])
        else:
            roll = run_robots(self.sim, start, self.currents.reshape(1, C), [duration], moment=moment,
                              current_factor=factor, noise=Noise(diffusion=noise.diffusion), seed=self._walk)
            self.contacts += int(roll.contacts[0])
            self.min_separation = min(self.min_separation, float(roll.closest[0]))
        self.xy[active] = roll.final[0] if roll.final.ndim == 3 else roll.final
        lost[active] = roll.lost[0] if roll.lost.ndim == 2 else roll.lost
        self.lost = lost
        self.t += duration
        self.history_t.append(self.t)
        self.history_xy.append(None if self.lost[0] else self.xy[0].copy())

    def positions(self) -> np.ndarray:
        """Every robot's position, shape (K, 2), m; NaN rows for robots that left the board."""
        out = self.xy.copy()
        out[np.broadcast_to(np.asarray(self.lost, dtype=bool), (len(out),))] = np.nan
        return out

    def position(self):
        """The (first) robot's position (m), or None once it has left the board."""
        xy = self.positions()[0]
        return None if np.any(np.isnan(xy)) else xy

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


def _rig_physics(sim) -> bool:
    # whether the simulator has what only the single-robot simulator models (a rig's)
    return sim.static_friction != sim.friction or sim.current_scale != 1.0 or bool(sim.gap_tables)


def pattern_currents(pattern, board) -> list[tuple[np.ndarray, float]]:
    """The phases of an ActuationPattern as ``(currents (rows, cols) A, duration s)``.

    ``board``: coils per side of a square board, a Lattice or a CoilArray.
    """
    lat = as_lattice(board)
    grids = pattern.as_grid(lat.rows, lat.cols)
    return [(grid, float(dur)) for grid, dur in zip(grids, pattern.durations)]


@dataclass(frozen=True)
class StepLog:
    """One closed-loop step as logged: what was tracked, commanded and measured."""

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
    """The outcome of one closed-loop run."""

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
        """The result as a JSON object (the fields of ``run --json``)."""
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
            if not a:
                raise BadInput(f"the policy gives no action probabilities for state {s}")
            probs = {act: _checks.probability(p, f"policy probability of {act!r} in state {s}") for act, p in a.items()}
            a = max(probs.items(), key=lambda kv: kv[1])[0]
        table[s] = _checks.choice(a, f"policy action for state {s}", WAYPOINT_ACTIONS)
    missing = [s for s in range(1, lattice.n_waypoints + 1) if s not in table]
    if len(missing) == lattice.n_waypoints:
        raise BadInput(f"the policy names none of the waypoint states 1..{lattice.n_waypoints}")

    def policy(state: int) -> str:
        if state not in table:
            raise BadInput(f"the policy has no action for state {state}")
        return table[state]

    return policy


def dp_policy(board, goal: int, *, case: str = "deterministic") -> Callable[[int], str]:
    """Value-iteration policy of the paper's waypoint MDP with ``goal`` (paper state number).

    ``board``: coils per side of a square board, a Lattice or a CoilArray.
    """
    from coilbot.mdp.builders import waypoint_mdp
    from coilbot.planning import value_iteration

    lat = as_lattice(board)
    mdp = waypoint_mdp(lat, case, goal=goal)
    res = value_iteration(mdp)
    return policy_from_mapping({mdp.states[s]: mdp.actions[int(a)] for s, a in enumerate(res.policy)}, lat)


#: Loop period on hardware, s: the paper's camera runs at 1 Hz, one observation per second at most.
HARDWARE_PERIOD = 1.0


def apply_frames(board, frames, wait: Callable[[float], None]) -> float:
    """Drive ``(currents (rows, cols) A, duration s)`` frames, each one atomic board update then a wait; the time, s."""
    spent = 0.0
    for currents, duration in frames:
        board.set_currents(currents)
        wait(duration)
        spent += duration
    return spent


def timer(wait: Callable[[float], None], clock: Callable[[], float] | None):
    """``(wait that also sums the time, clock)``: the clock is ``clock`` or that sum."""
    elapsed = [0.0]

    def waited(seconds: float) -> None:
        wait(seconds)
        elapsed[0] += seconds

    return waited, clock or (lambda: elapsed[0])


def run_loop(board, camera, tracker, lattice: Lattice, policy: Callable[[int], str], goal: int, *,
             wait: Callable[[float], None] = time.sleep, max_steps: int = 60, period: float = 0.0,
             truth: Callable[[], object] | None = None, on_frame: Callable[[np.ndarray, StepLog], None] | None = None,
             clock: Callable[[], float] | None = None, params=None, polarity: int = 1,
             frame_interval: float | None = None) -> LoopResult:
    """Drive the robot to waypoint ``goal`` under ``policy``; see the module docstring.

    Parameters
    ----------
    board : CoilBoard
    camera : Camera
    tracker : Tracker
        Calibrated.
    policy : callable
        ``state number -> action name``; one with an ``observe(frame, tracker)``
        method (a pixel policy, :mod:`coilbot.control.pixel_policy`) is shown each
        frame before it is asked.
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
    params : PatternParams, optional
        Pattern numbers (default :data:`~coilbot.actuation.DEFAULT_PARAMS`);
        for a board file's board, its :meth:`~coilbot.boardfile.Board.params`.
    polarity : int
        The robot's, +1 north up or -1 south up (the patterns' currents reversed).
    """
    from coilbot.actuation import DEFAULT_PARAMS, pattern_for_move

    params = DEFAULT_PARAMS if params is None else params
    plain_wait, now = timer(wait, clock)
    moves = _MoveRecorder(plain_wait, now, camera, tracker, frame_interval)
    log: list[StepLog] = []
    path: list[int] = []
    reason, last_xy = "max steps", None
    task = Task("closed loop: moves", None)
    try:
        for step in range(max_steps + 1):
            task.update(step, note="" if not path else f"state {path[-1]}")
            # -- observe: frame -> tracked state -> action ---------------------
            frame, ob, entry = observe_step(step, camera, tracker, policy, goal, now, truth)
            log.append(entry)
            if on_frame:
                on_frame(frame, entry)
            if ob is None:
                reason = "robot lost"
                break
            last_xy = ob.xy
            moves.frames.append((step, now(), ob.xy))
            path.append(ob.state)
            if ob.state == goal or step == max_steps:
                reason = "goal" if ob.state == goal else reason
                break
            # -- act: the move's coil pattern ----------------------------------
            try:
                pattern = pattern_for_move(lattice, ob.point, entry.action, params=params, polarity=polarity)
            except BadInput:
                reason = f"no coil pattern for {entry.action} from state {ob.state}"
                break
            # -- apply: drive its phases, then hold out the period -------------
            moves.move(board, step, pattern_currents(pattern, lattice), period)
    finally:
        board.all_off()
        task.close()
    return _loop_result(lattice, goal, reason, path, last_xy, log, moves)


def _loop_result(lattice: Lattice, goal: int, reason: str, path: list[int], last_xy, log: list[StepLog],
                 moves: "_MoveRecorder") -> LoopResult:
    # the outcome; the final error is the last tracked position's distance to the goal waypoint, mm
    goal_xy = lattice.position(*lattice.waypoint_point(goal))
    err = None if last_xy is None else float(np.linalg.norm(last_xy - goal_xy) * 1e3)
    steps = max(len(path) - 1, 0)
    return LoopResult(reached=reason == "goal", steps=steps, path=path, final_error_mm=err, stop_reason=reason, log=log,
                      phases=moves.phases, frames=moves.frames)


def observe_step(step: int, camera, tracker, policy: Callable[[int], str], goal: int, now: Callable[[], float],
                 truth: Callable[[], object] | None = None):
    """One observation of the closed loop: read a frame, track the robot, ask the policy.

    Parameters
    ----------
    step : int
        Loop step number, for the log.
    camera, tracker
        As :func:`run_loop`'s.
    policy : callable
        As :func:`run_loop`'s (shown the frame first when it has ``observe``).
    goal : int
        Paper state number; no action is asked for there.
    now : callable
        Time for the log, s.
    truth : callable, optional
        True robot position (m) for the log.

    Returns
    -------
    frame : ndarray
        The camera frame.
    ob : tracked observation or None
        The tracker's answer (None: robot not seen).
    entry : StepLog
        The step as logged (its ``action`` None when not seen or at the goal).
    """
    frame = camera.read()
    ob = tracker.locate(frame)
    true_xy = truth() if truth is not None else None
    tx, ty = (None, None) if true_xy is None else (float(true_xy[0] * 1e3), float(true_xy[1] * 1e3))
    observe = getattr(policy, "observe", None)
    if observe is not None and ob is not None:
        observe(frame, tracker)
    action = None if ob is None or ob.state == goal else policy(ob.state)
    seen = (None, None, None) if ob is None else (ob.state, float(ob.xy[0] * 1e3), float(ob.xy[1] * 1e3))
    return frame, ob, StepLog(step, now(), *seen, action, tx, ty)


class _MoveRecorder:
    """The closed loop's moves: drives each pattern's phases and logs them (calibration data).

    Every phase goes into ``phases`` as ``(step, time s, duration s, currents)``;
    with a ``frame_interval`` the robot is also tracked every that many seconds
    within a phase, into ``frames`` as ``(step, time s, xy m or None)``.
    """

    def __init__(self, wait: Callable[[float], None], now: Callable[[], float], camera, tracker,
                 frame_interval: float | None):
        self.wait_plain, self.now, self.camera, self.tracker = wait, now, camera, tracker
        self.frame_interval = frame_interval
        self.phases: list = []
        self.frames: list = []
        self.step, self.grid = 0, None

    def wait(self, seconds: float) -> None:
        """Wait ``seconds`` with the current phase's currents on, logging the phase and any mid-move frames."""
        self.phases.append((self.step, self.now(), seconds, self.grid))
        left = seconds
        while left > 1e-12:
            w = min(self.frame_interval or seconds, left)
            self.wait_plain(w)
            left -= w
            if self.frame_interval and left > 1e-12:
                seen = self.tracker.locate(self.camera.read())
                self.frames.append((self.step, self.now(), None if seen is None else seen.xy))

    def _noted(self, phase_list):
        for grid, duration in phase_list:
            self.grid = grid
            yield grid, duration

    def move(self, board, step: int, phase_list, period: float) -> None:
        """Drive ``(currents (rows, cols) A, duration s)`` phases on ``board``, then wait out ``period`` s."""
        self.step = step
        spent = apply_frames(board, self._noted(phase_list), self.wait)
        if period > spent:
            self.wait(period - spent)


class VirtualRig:
    """The whole simulated rig: physics, virtual board on a pty (driven through pyserial), camera, tracker.

    Use as a context manager; :meth:`run` drives one robot in closed loop,
    :meth:`run_joint` several.  ``camera`` may be passed in to reuse its
    precomputed geometry across rigs.

    Parameters
    ----------
    board : int, Lattice or CoilArray
        Coils per side of a square board, or any board (its coils are
        ``sim``'s when a simulator is given).
    start : int or sequence of int
        Paper state number(s) where the robot(s) are put; several robots feel
        each other (the plant is the multi-magnet simulator).
    seed : int
        Seeds the physics noise and the camera noise.
    noise : coilbot.physics.simulator.Noise, optional
        Default: 3 % per-coil current spread, redrawn every phase.
    board_map : BoardMap, optional
        The electronics; default the shipped map of an 8x8 or 11x11 board,
        else :func:`~coilbot.hardware.board_map.generated_board_map` (at the
        coils' current limit).
    sim : Simulator, optional
        The physics (a board file's, or a rig's); default the default simulator of ``board``.
    params : PatternParams, optional
        Pattern numbers for :func:`run_loop` (default: ``params_for(sim)``).
    rig : coilbot.physics.rig.Rig, optional
        The camera's latency and tracking noise (its physics: pass ``rig.simulator(...)`` as ``sim``).
    """

    def __init__(self, board, start, *, seed: int = 0, noise=None, camera=None, board_map=None, sim=None,
                 params=None, rig=None):
        from coilbot.actuation import params_for
        from coilbot.hardware.camera import SimulatedCamera
        from coilbot.hardware.tracker import Tracker
        from coilbot.physics.simulator import Noise, Simulator

        lat = as_lattice(board)
        coils = board if isinstance(board, CoilArray) else CoilArray(lat.rows, lat.cols, pitch=lat.pitch)
        sim = Simulator(coils) if sim is None else sim
        if sim.coils.lattice != lat:
            raise BadInput(f"the simulator's board {sim.coils.lattice.dims} is not the rig's {lat.dims}")
        self.lattice = lat
        self.board_map = board_map or _virtual_map(sim.coils)
        if (self.board_map.rows, self.board_map.cols) != (lat.rows, lat.cols):
            raise BadInput(f"the board map {self.board_map.name!r} is {self.board_map.rows}x{self.board_map.cols}, "
                           f"the board {lat.dims}")
        self.params = params_for(sim) if params is None else params
        noise = Noise(current_sigma=0.03) if noise is None else noise
        starts = np.atleast_1d(np.asarray(start))
        xy = np.array([self.lattice.position(*self.lattice.waypoint_point(int(s))) for s in starts])
        self.plant = PhysicsPlant(sim, xy[0] if np.ndim(start) == 0 else xy, noise=noise, seed=seed,
                                  latency=0.0 if rig is None else rig.latency,
                                  tracking_sigma=0.0 if rig is None else rig.tracking_sigma)
        self.camera = camera or SimulatedCamera(self.lattice, seed=seed)
        self.camera.position = None  # calibrate on an empty board
        self.tracker = Tracker(self.lattice, self.camera.model.K, self.camera.model.dist)
        self.tracker.calibrate(self.camera.read())
        self.camera.position = self.plant.seen_position if self.plant.single else self.plant.positions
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
        """Run ``policy`` to ``goal`` on the simulated rig; keyword arguments go to :func:`run_loop`."""
        return run_loop(self.board, self.camera, self.tracker, self.lattice, policy, goal,
                        wait=self.plant.advance, truth=self.plant.position, params=self.params,
                        polarity=self.plant.sim.robot.polarity, **kwargs)

    def run_joint(self, goals, plan_from=None, **kwargs):
        """Several robots to ``goals`` (paper numbers) by :func:`coilbot.control.joint.run_joint_loop`.

        ``plan_from`` defaults to :func:`~coilbot.control.joint.joint_planner` under the physics rule;
        the result's ``min_separation_mm`` and ``contacts`` are the plant's (true, continuous).
        """
        from dataclasses import replace

        from coilbot.control.joint import joint_planner, run_joint_loop
        from coilbot.hardware.tracker import MultiTracker

        plan_from = joint_planner(self.lattice.n, goals) if plan_from is None else plan_from
        tracker = MultiTracker(self.tracker, self.plant.positions())
        result = run_joint_loop(self.board, self.camera, tracker, self.lattice, goals, plan_from,
                                wait=self.plant.advance, truth=self.plant.positions, **kwargs)
        sep = self.plant.min_separation
        return replace(result, min_separation_mm=float(sep * 1e3) if np.isfinite(sep) else None,
                       contacts=self.plant.contacts)


def _virtual_map(coils: CoilArray):
    # the shipped map of an 8x8 or 11x11 board, else a generated one at the coils' current limit
    from coilbot.hardware.board_map import default_board_map, generated_board_map

    if coils.rows == coils.cols and coils.rows in (8, 11):
        return default_board_map(coils.rows)
    return generated_board_map(coils.rows, coils.cols, max_coil_current=coils.max_current)

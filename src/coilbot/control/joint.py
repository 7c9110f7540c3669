"""The closed loop for several robots: observe -> assign identities -> joint plan -> phase -> board.

Every loop step is one lock-step phase (DESIGN.md, "Stage 2"):

1. *observe*: one camera frame shows every robot;
2. *assign identities*: :class:`~coilbot.hardware.tracker.MultiTracker`
   matches the blobs to the robots by optimal assignment and stops the run
   when a robot is lost or two merge;
3. *joint plan*: while every robot is where the plan says, the plan stands;
   when one ended off its planned waypoint, the robots are re-planned from
   where they are (``plan_from``, by default the planners of
   :mod:`coilbot.planning.mapf` under the physics-derived rule);
4. *phase*: each robot's move of this phase, robots without one (waiting or
   arrived) held by their waypoint's hold pattern;
5. *board*: the robots' patterns composed into one board schedule
   (:func:`coilbot.physics.multi.board_currents`), each of its steps one
   atomic update of every coil (stage, then one APPLY), within the board
   map's current limits (60 A in total on the paper's board), which
   :class:`~coilbot.hardware.board.CoilBoard` enforces before sending.

Any stop (goal, lost or merged robots, no plan, a refused frame, the step
limit) leaves the loop through one ``finally`` that switches every coil off.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from coilbot.actuation import (
    DEFAULT_PARAMS,
    PatternParams,
    path_actions,
    pattern_for_move,
)
from coilbot.control.loop import apply_frames, timer
from coilbot.errors import BadInput
from coilbot.hardware.tracker import TrackingLost
from coilbot.layout import CoilArray, Lattice
from coilbot.physics.multi import board_currents


@dataclass(frozen=True)
class PhaseLog:
    """One observation of the robots and the phase that followed it (mm, s)."""

    step: int
    time_s: float
    states: tuple
    xy_mm: tuple
    moves: tuple
    true_xy_mm: tuple | None
    replanned: bool
    total_current_a: float


@dataclass(frozen=True)
class JointLoopResult:
    """Outcome of :func:`run_joint_loop`.

    Attributes
    ----------
    reached : list of bool
        Whether each robot ended on its goal.
    steps : int
        Phases driven.
    paths : list of list of int
        Observed state of each robot at every observation.
    final_error_mm : list of float or None
        Distance of each robot's last observed position from its goal waypoint.
    min_separation_mm : float or None
        Smallest centre distance between two robots: observed at the frames here;
        the virtual rig replaces it by the simulator's (continuous in time).
    contacts : int or None
        Contacts between robots (simulation only).
    stop_reason : str
    replans : int
        Plans made after the first.
    log : list of PhaseLog
    """

    reached: list
    steps: int
    paths: list
    final_error_mm: list
    min_separation_mm: float | None
    contacts: int | None
    stop_reason: str
    replans: int
    log: list

    def as_json(self) -> dict:
        """The result as a JSON object (``run --robot ... --json``)."""
        peak = max((e.total_current_a for e in self.log), default=0.0)
        return {"reached": self.reached, "steps": self.steps, "paths": self.paths,
                "final_error_mm": self.final_error_mm, "min_separation_mm": self.min_separation_mm,
                "contacts": self.contacts, "stop_reason": self.stop_reason, "replans": self.replans,
                "max_total_current_a": peak}


def joint_planner(n: int, goals: Sequence[int], *, rule=None, objective: str = "sum", planner: str = "auto",
                  time_limit: float = 10.0) -> Callable[[list], np.ndarray]:
    """``plan_from(states) -> paper states (R, T + 1)``: a joint plan to ``goals`` from wherever the robots are.

    ``rule`` defaults to the physics-derived :class:`~coilbot.planning.mapf.physics.PhysicsRule`
    of the ``n``×``n`` board.
    """
    from coilbot.planning import mapf

    rule = mapf.PhysicsRule.for_board(n) if rule is None else rule

    def plan_from(states) -> np.ndarray:
        if isinstance(rule, mapf.PhysicsRule):
            rule.check_robots(states, goals)
        problem = mapf.Problem.from_labels(rule, [int(s) for s in states], [int(g) for g in goals])
        return np.asarray(mapf.plan(problem, objective=objective, planner=planner, time_limit=time_limit).labels)

    return plan_from


def phase_frames(board: CoilArray, points, actions, *, params: PatternParams = DEFAULT_PARAMS) -> list:
    """One phase on the board: every robot's move (or hold, ``"STAY"``) composed into frames.

    Parameters
    ----------
    board : CoilArray
    points : sequence of (int, int)
        Each robot's waypoint (lattice point).
    actions : sequence of str
        Each robot's move.

    Returns
    -------
    list of (ndarray (n, n), float)
        Board currents (A) and duration (s) of each step of the merged schedule.

    Raises
    ------
    BadInput
        A move without a pattern, or two patterns driving one coil with different currents.
    """
    pats = [pattern_for_move(board, p, a, params=params) for p, a in zip(points, actions)]
    cur, dur = board_currents(board.n_coils, [[board.coil_index(*c) for c in p.coils] for p in pats],
                              [p.currents for p in pats], [p.durations for p in pats])
    return [(c.reshape(board.n, board.n), float(d)) for c, d in zip(cur, dur)]


def _phase_actions(lattice: Lattice, plan: np.ndarray, k: int) -> list[str]:
    # each robot's move from column k of the plan to column k + 1 (holding once the plan ends)
    if k + 1 >= plan.shape[1]:
        return ["STAY"] * plan.shape[0]
    return [path_actions(lattice, [lattice.waypoint_point(int(a)), lattice.waypoint_point(int(b))])[0]
            if a != b else "STAY" for a, b in plan[:, k:k + 2]]


def _closest(xy: np.ndarray) -> float:
    d = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.diag(np.full(len(xy), np.inf))
    return float(d.min())


def run_joint_loop(board, camera, tracker, lattice: Lattice, goals: Sequence[int], plan_from, *,
                   wait: Callable[[float], None] = time.sleep, max_steps: int = 80,
                   truth: Callable[[], np.ndarray] | None = None, on_frame=None, clock=None,
                   params: PatternParams = DEFAULT_PARAMS) -> JointLoopResult:
    """Drive several robots to their goals, phase by phase; see the module docstring.

    Parameters
    ----------
    board : CoilBoard
    camera : Camera
        Every robot in view.
    tracker : MultiTracker
        Knows the robots' start positions (their identities).
    lattice : Lattice
    goals : sequence of int
        Paper state number of each robot's goal.
    plan_from : callable
        ``plan_from(states) -> (R, T + 1)`` paper states (:func:`joint_planner`).
    wait, clock, truth, on_frame
        As :func:`coilbot.control.loop.run_loop`; ``truth() -> (K, 2)`` m and
        ``on_frame(frame, PhaseLog)``.
    max_steps : int
        Phases before giving up.
    """
    goals = [int(g) for g in goals]
    arr = CoilArray(lattice.n, pitch=lattice.pitch)
    waited, now = timer(wait, clock)
    log, paths, plan, k, replans = [], [[] for _ in goals], None, 0, -1
    reason, last, closest = "max steps", None, np.inf
    try:
        for step in range(max_steps + 1):
            frame = camera.read()
            true = None if truth is None else tuple(map(tuple, np.round(truth() * 1e3, 6).tolist()))
            try:
                obs = tracker.update(frame)                                    # observe, assign identities
            except TrackingLost as exc:
                reason = str(exc)
                log.append(PhaseLog(step, now(), (), (), (), true, False, 0.0))
                break
            last, states = obs, [o.state for o in obs]
            closest = min(closest, _closest(np.array([o.xy for o in obs])))
            for p, s in zip(paths, states):
                p.append(s)
            done = states == goals or step == max_steps
            replan = not done and (plan is None or states != plan[:, min(k, plan.shape[1] - 1)].tolist())
            try:
                if replan:                                                     # joint plan
                    plan, k, replans = plan_from(states), 0, replans + 1
                actions = ["STAY"] * len(goals) if done else _phase_actions(lattice, plan, k)
                frames = [] if done else phase_frames(arr, [o.point for o in obs], actions, params=params)
            except BadInput as exc:                                            # no plan, or no frame
                reason = f"stopped: {exc}"
                done, actions, frames = True, [], []
            amps = max((float(np.abs(c).sum()) for c, _ in frames), default=0.0)
            log.append(PhaseLog(step, now(), tuple(states), tuple((float(o.xy[0] * 1e3), float(o.xy[1] * 1e3))
                                                                  for o in obs), tuple(actions), true, replan, amps))
            if on_frame:
                on_frame(frame, log[-1])
            if done:
                reason = "goal" if states == goals else reason
                break
            apply_frames(board, frames, waited)                                # phase -> board
            k += 1
    finally:
        board.all_off()
    return _result(lattice, goals, last, paths, log, reason, replans, closest)


def _result(lattice, goals, last, paths, log, reason, replans, closest) -> JointLoopResult:
    goal_xy = [lattice.position(*lattice.waypoint_point(g)) for g in goals]
    err = [None] * len(goals) if last is None else [float(np.linalg.norm(o.xy - g) * 1e3)
                                                     for o, g in zip(last, goal_xy)]
    reached = [False] * len(goals) if last is None else [o.state == g for o, g in zip(last, goals)]
    # every observation but the last was followed by a phase
    return JointLoopResult(reached=reached, steps=max(len(log) - 1, 0), paths=paths, final_error_mm=err,
                           min_separation_mm=float(closest * 1e3) if np.isfinite(closest) else None, contacts=None,
                           stop_reason=reason, replans=max(replans, 0), log=log)

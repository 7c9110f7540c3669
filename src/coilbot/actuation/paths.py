"""Moves in the simulator: one pattern from a start position, a planned path, the rest positions.

:func:`simulate_pattern` runs one :class:`~coilbot.actuation.patterns.ActuationPattern`;
:func:`simulate_path` chains the patterns of a planned waypoint path open loop;
:func:`rest_positions` is where each waypoint's hold (STAY) pattern leaves a
noise-free robot (on the waypoint inside the board, about 1 mm beyond it at
edge corners), the start of every verified move.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coilbot import _checks
from coilbot.actuation.patterns import (
    DEFAULT_PARAMS,
    SUCCESS_RADIUS,
    ActuationPattern,
    PatternParams,
    batch_patterns,
    pattern_for_move,
)
from coilbot.errors import BadInput
from coilbot.layout import STEPS, WAYPOINT_ACTIONS, Lattice
from coilbot.physics.simulator import DEFAULT_DRAG, NOMINAL_NOISE, Noise, Rollout, Simulator


def simulate_pattern(
    sim: Simulator, pattern: ActuationPattern, start_xy=None, *, rollouts: int = 1, noise: Noise = NOMINAL_NOISE,
    seed=None, record_every: int | None = None, moment=None,
) -> Rollout:
    """Run a pattern in the simulator from its start waypoint (or ``start_xy``, shape (2,) or (R, 2))."""
    lat = sim.coils.lattice
    xy = lat.position(*pattern.start) if start_xy is None else start_xy
    return sim.run(
        xy, pattern.coil_xy(sim.coils), pattern.currents, pattern.durations,
        rollouts=rollouts, noise=noise, seed=seed, record_every=record_every, moment=moment,
    )


def path_actions(lattice: Lattice, points) -> list[str]:
    """Waypoint move names along a path of lattice points (each step one diagonal)."""
    pts = [(int(r), int(c)) for r, c in points]
    names = {v: k for k, v in STEPS.items() if k in WAYPOINT_ACTIONS and k != "STAY"}
    out = []
    for (r, c), (r2, c2) in zip(pts, pts[1:]):
        for p in ((r, c), (r2, c2)):
            if not lattice.contains(*p) or not lattice.is_waypoint(*p):
                h, w = lattice.shape
                raise BadInput(f"path point {p} is not a waypoint of the {h}x{w} lattice")
        step = (r2 - r, c2 - c)
        if step not in names:
            raise BadInput(f"path steps must be single diagonal moves, got {(r, c)} -> {(r2, c2)}")
        out.append(names[step])
    return out


def path_duration(coils, points, *, params: PatternParams = DEFAULT_PARAMS) -> float:
    """Simulated seconds of following ``points`` (lattice points): the summed phase durations of its moves.

    Known before anything is simulated, so a caller can size what it will record or render.
    """
    pts = [(int(r), int(c)) for r, c in points]
    actions = path_actions(coils.lattice, pts)
    return float(sum(np.sum(pattern_for_move(coils, p, a, params=params).durations) for p, a in zip(pts, actions)))


@dataclass(frozen=True)
class PathRun:
    """A path followed in the simulator through the actuation patterns.

    Attributes
    ----------
    points : ndarray of int, shape (K, 2)
        The planned waypoints (lattice points).
    ideal : ndarray, shape (K, 2)
        Their board positions, m.
    actions : tuple of str
        The K-1 moves.
    arrivals : ndarray, shape (K, R, 2)
        Robot positions at the start and after each move, m.
    arrival_error : ndarray, shape (K, R)
        Distance of each arrival from its planned waypoint, m.
    cross_track : ndarray, shape (R,)
        Largest distance of the trajectory from the planned polyline, m.
    path : ndarray, shape (T, R, 2)
        Recorded trajectory, m.
    times : ndarray, shape (T,)
        Times of ``path``, s.
    max_lift : ndarray, shape (R,)
        Largest net vertical force over the whole path, N.
    max_torque_ratio : ndarray, shape (R,)
        Largest tipping ratio over the whole path.
    """

    points: np.ndarray
    ideal: np.ndarray
    actions: tuple
    arrivals: np.ndarray
    arrival_error: np.ndarray
    cross_track: np.ndarray
    path: np.ndarray
    times: np.ndarray
    max_lift: np.ndarray
    max_torque_ratio: np.ndarray

    @property
    def success(self) -> np.ndarray:
        """Whether every arrival after a move was within :data:`SUCCESS_RADIUS`, shape (R,)."""
        return np.all(self.arrival_error[1:] < SUCCESS_RADIUS, axis=0)


def _polyline_distance(p: np.ndarray, line: np.ndarray) -> np.ndarray:
    # distance of points p (..., 2) from the polyline (K, 2)
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(np.einsum("...kd,kd->...k", p[..., None, :] - a, ab) / np.maximum(np.sum(ab**2, axis=1), 1e-30), 0, 1)
    q = a + t[..., None] * ab
    return np.min(np.linalg.norm(p[..., None, :] - q, axis=-1), axis=-1)


def simulate_path(
    sim: Simulator, points, *, rollouts: int = 1, noise: Noise = NOMINAL_NOISE, seed=None, record_every: int = 10,
    params: PatternParams = DEFAULT_PARAMS,
) -> PathRun:
    """Follow a planned waypoint path in the physics, move by move, open loop.

    Each move's pattern starts from wherever the previous move left the
    robot; the start offset is drawn once at the beginning, each move's
    coil currents get their own errors, and each robot keeps one magnet
    moment throughout.

    Parameters
    ----------
    sim : Simulator
        Physics.
    points : sequence of (int, int)
        Lattice points of the path, consecutive points one diagonal apart.
    rollouts : int
        Robots followed at once.
    noise : Noise
        Disturbances.
    seed : int or Generator
        Randomness.
    record_every : int
        Simulator steps between recorded positions.
    params : PatternParams
        Pattern numbers.

    Returns
    -------
    PathRun
    """
    lat = sim.coils.lattice
    pts = np.array([(int(r), int(c)) for r, c in points], dtype=np.int64).reshape(-1, 2)
    if len(pts) < 1:
        raise BadInput("a path needs at least one waypoint")
    actions = path_actions(lat, pts)
    rng = _checks.rng(seed)
    ideal = lat.position(pts[:, 0], pts[:, 1])
    pos = np.broadcast_to(ideal[0], (rollouts, 2)) + noise.start_sigma * rng.standard_normal((rollouts, 2))
    moment = sim.robot.moment * (1 + noise.moment_sigma * rng.standard_normal(rollouts))
    later = Noise(current_sigma=noise.current_sigma, diffusion=noise.diffusion)
    arrivals, paths, times = [pos.copy()], [], []
    t0 = 0.0
    lift = np.full(rollouts, -np.inf)
    ratio = np.zeros(rollouts)
    for (r, c), a in zip(pts[:-1], actions):
        pat = pattern_for_move(sim.coils, (r, c), a, params=params, polarity=sim.robot.polarity)
        roll = simulate_pattern(sim, pat, pos, noise=later, seed=rng, record_every=record_every, moment=moment)
        paths.append(roll.path[:-1])
        times.append(roll.times[:-1] + t0)
        t0 += roll.times[-1]
        pos = roll.final
        arrivals.append(pos.copy())
        lift = np.maximum(lift, roll.max_lift)
        ratio = np.maximum(ratio, roll.max_torque_ratio)
    paths.append(pos[None])
    times.append(np.array([t0]))
    path = np.concatenate(paths)
    arr = np.array(arrivals)
    return PathRun(
        points=pts,
        ideal=ideal,
        actions=tuple(actions),
        arrivals=arr,
        arrival_error=np.linalg.norm(arr - ideal[:, None, :], axis=-1),
        cross_track=(
            np.max(_polyline_distance(path, ideal), axis=0) if len(ideal) > 1
            else np.linalg.norm(path - ideal[0], axis=-1).max(axis=0)
        ),
        path=path,
        times=np.concatenate(times),
        max_lift=lift,
        max_torque_ratio=ratio,
    )


#: How long :func:`rest_positions` lets the hold pattern settle, s (at the default drag).
REST_TIME = 2.0


def rest_positions(sim: Simulator, starts, *, params: PatternParams = DEFAULT_PARAMS) -> np.ndarray:
    """Where each waypoint's STAY pattern holds a noise-free robot.

    A robot that arrives at a waypoint sits where that waypoint's hold puts
    it: exactly on interior centres and corners (by symmetry), about 1 mm
    beyond the board edge at edge corners.

    Parameters
    ----------
    sim : Simulator
        Physics.
    starts : sequence of (int, int)
        Waypoints.
    params : PatternParams
        Pattern numbers.

    Returns
    -------
    ndarray, shape (N, 2)
        Rest positions, m.
    """
    arr = sim.coils
    pts = [(int(r), int(c)) for r, c in starts]
    if not pts:
        return np.zeros((0, 2))
    pats = [pattern_for_move(arr, p, "STAY", params=params, polarity=sim.robot.polarity) for p in pts]
    xy, amps = batch_patterns(arr, pats)
    start = arr.lattice.position(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
    roll = sim.run(start, xy, amps, [REST_TIME * sim.drag / DEFAULT_DRAG])
    return roll.final

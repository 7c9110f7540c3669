"""Verification of the actuation patterns: Monte Carlo rollouts under noise, one report per move.

A move meets the bar (:attr:`MoveReport.meets_bar`) when at least 99 % of
noisy rollouts end within :data:`~coilbot.actuation.patterns.SUCCESS_RADIUS`
of the target, the magnet is pressed to the glass throughout and it never
tips.  :func:`representative_moves` lists one move of every kind (interior,
edges, board corners) for the reports.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coilbot.actuation.paths import rest_positions, simulate_pattern
from coilbot.actuation.patterns import (
    DEFAULT_PARAMS,
    SUCCESS_RADIUS,
    ActuationPattern,
    PatternParams,
    check_board,
    coil_array,
    pattern_for_move,
)
from coilbot.layout import STEPS, as_lattice
from coilbot.physics.simulator import NOMINAL_NOISE, Noise, Rollout, Simulator


@dataclass(frozen=True)
class MoveReport:
    """Verification of one move over many noisy rollouts.

    Attributes
    ----------
    start, target : (int, int)
        Lattice points.
    action : str
        The move.
    interior : bool
        Whether the full pattern's coils all exist.
    rollouts : int
        Number of rollouts.
    success_rate : float
        Fraction ending within :data:`SUCCESS_RADIUS` of the target.
    reached_rate : float
        Fraction ending nearer the target than any other waypoint (and on the
        board): the MDP's notion of success.
    lost_rate : float
        Fraction that left the board.
    median_error, p99_error : float
        Final distance to the target, m.
    worst_lift : float
        Largest net vertical force ``F_z - weight`` over all rollouts and times, N
        (negative: always pressed to the glass).
    lifted_rate : float
        Fraction of rollouts with a positive net vertical force at some time.
    worst_torque_ratio : float
        Largest ``|tau_xy| / ((weight - F_z) radius)`` (the tipping criterion; < 1 holds flat).
    worst_gravity_torque_ratio : float
        Largest ``|tau_xy| / (weight radius)`` (gravity alone as the restoring torque).
    tipped_rate : float
        Fraction of rollouts whose tipping ratio exceeded 1 at some time.
    duration : float
        Pattern length, s.
    """

    start: tuple[int, int]
    target: tuple[int, int]
    action: str
    interior: bool
    rollouts: int
    success_rate: float
    reached_rate: float
    lost_rate: float
    median_error: float
    p99_error: float
    worst_lift: float
    lifted_rate: float
    worst_torque_ratio: float
    worst_gravity_torque_ratio: float
    tipped_rate: float
    duration: float

    @property
    def meets_bar(self) -> bool:
        """>= 99 % success, always pressed down and never tipped."""
        return self.success_rate >= 0.99 and self.worst_lift < 0 and self.worst_torque_ratio < 1

    def as_dict(self) -> dict:
        """JSON-ready fields (SI units; infinities as strings)."""
        out = {}
        for k, v in self.__dict__.items():
            if isinstance(v, tuple):
                v = list(v)
            elif isinstance(v, (float, np.floating)):
                v = float(v) if np.isfinite(v) else str(v)
            out[k] = v
        out["meets_bar"] = self.meets_bar
        return out



def report_from_rollout(sim: Simulator, pattern: ActuationPattern, roll: Rollout) -> MoveReport:
    """Summarise rollouts of a pattern as a :class:`MoveReport`."""
    lat = sim.coils.lattice
    goal = lat.position(*pattern.target)
    err = np.linalg.norm(roll.final - goal, axis=1)
    nearest = np.array([lat.nearest_waypoint(xy) == pattern.target for xy in roll.final])
    return MoveReport(
        start=pattern.start,
        target=pattern.target,
        action=pattern.action,
        interior=pattern.interior,
        rollouts=int(err.size),
        success_rate=float(np.mean((err < SUCCESS_RADIUS) & ~roll.lost)),
        reached_rate=float(np.mean(nearest & ~roll.lost)),
        lost_rate=float(np.mean(roll.lost)),
        median_error=float(np.median(err)),
        p99_error=float(np.percentile(err, 99)),
        worst_lift=float(np.max(roll.max_lift)),
        lifted_rate=float(np.mean(roll.max_lift > 0)),
        worst_torque_ratio=float(np.max(roll.max_torque_ratio)),
        worst_gravity_torque_ratio=float(np.max(roll.max_gravity_torque_ratio)),
        tipped_rate=float(np.mean(roll.max_torque_ratio > 1)),
        duration=pattern.duration,
    )


def verify_move(
    board, start, action: str, *, rollouts: int = 1000, noise: Noise = NOMINAL_NOISE, seed=0,
    sim: Simulator | None = None, params: PatternParams = DEFAULT_PARAMS, from_rest: bool = True,
) -> MoveReport:
    """Monte Carlo check of one move's pattern under noise.

    Parameters
    ----------
    board : CoilArray or Lattice
        The board.
    start : (int, int)
        Start waypoint.
    action : str
        Move.
    rollouts : int
        Independent noisy rollouts.
    noise : Noise
        Disturbances (default: the issue's nominal noise).
    seed : int or Generator
        Randomness.
    sim : Simulator, optional
        Simulator to use (default: one for ``board`` with default physics).
    params : PatternParams
        Pattern numbers.
    from_rest : bool
        Start (before the start offset) where the start waypoint's hold puts
        the robot (:func:`rest_positions`; the waypoint itself in the interior,
        ~1 mm beyond the edge at edge corners), rather than on the waypoint.

    Returns
    -------
    MoveReport
    """
    arr = coil_array(board)
    sim = sim if sim is not None else Simulator(arr)
    check_board(sim, arr)
    pat = pattern_for_move(arr, start, action, params=params, polarity=sim.robot.polarity)
    return verify_pattern(sim, pat, rollouts=rollouts, noise=noise, seed=seed, params=params, from_rest=from_rest)


def verify_pattern(sim: Simulator, pattern: ActuationPattern, *, rollouts: int = 1000, noise: Noise = NOMINAL_NOISE,
                   seed=0, params: PatternParams = DEFAULT_PARAMS, from_rest: bool = True) -> MoveReport:
    """Monte Carlo check of any pattern (one of :func:`pattern_for_move`'s or another) under noise.

    Parameters as for :func:`verify_move`; ``params`` gives the hold of the
    start waypoint that ``from_rest`` starts from.
    """
    xy = rest_positions(sim, [pattern.start], params=params)[0] if from_rest else None
    roll = simulate_pattern(sim, pattern, xy, rollouts=rollouts, noise=noise, seed=seed)
    return report_from_rollout(sim, pattern, roll)


def representative_moves(board) -> list[tuple[str, tuple[int, int], str]]:
    """One move of every kind on a board: interior, edge and corner cases.

    Parameters
    ----------
    board : int, Lattice or CoilArray
        Coils per side of a square board, or any board.

    Returns
    -------
    list of (kind, start, action)
        ``kind`` names the neighbourhood, e.g. ``"interior"``, ``"to top edge"``.
    """
    lat = as_lattice(board)
    mr = 2 * ((lat.rows + 1) // 2) - 1  # a centre row and column near the middle
    mc = 2 * ((lat.cols + 1) // 2) - 1
    out = []
    for a in ("NE", "SE", "SW", "NW"):
        out.append(("interior centre->corner", (mr, mc), a))
    for a in ("NE", "SE", "SW", "NW"):
        dr, dc = STEPS[a]
        out.append(("interior corner->centre", (mr - dr, mc - dc), a))
    out.append(("interior stay at centre", (mr, mc), "STAY"))
    out.append(("interior stay at corner", (mr + 1, mc + 1), "STAY"))
    # edges: centre next to the top edge moving onto it; corner on the top edge moving in
    out.append(("centre->corner on top edge", (1, mc), "NE"))
    out.append(("corner on top edge->centre", (0, mc + 1), "SW"))
    out.append(("stay at top-edge corner", (0, mc + 1), "STAY"))
    out.append(("centre->board corner", (1, 1), "NW"))
    out.append(("board corner->centre", (0, 0), "SE"))
    out.append(("stay at board corner", (0, 0), "STAY"))
    out.append(("centre->corner on left edge", (mr, 1), "SW"))
    out.append(("corner on left edge->centre", (mr + 1, 0), "NE"))
    return [(k, s, a) for k, s, a in out if lat.contains(*lat.step(*s, a))]

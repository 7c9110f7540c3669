"""The waypoint MDP with transition probabilities estimated from the physics.

:func:`coilbot.actuation.estimate.estimate_outcomes` rolls every move's coil
pattern out under noise and counts where the robot ends; this module turns
those counts into the outcome model of
:func:`coilbot.mdp.builders.waypoint_mdp`.  It sits in the MDP layer, above
the actuation layer it calls, so that the physics never imports the MDP.
"""

from __future__ import annotations

from dataclasses import dataclass

from coilbot.actuation.estimate import MoveOutcomes, estimate_outcomes
from coilbot.actuation.patterns import DEFAULT_PARAMS, PatternParams, coil_array
from coilbot.errors import BadInput
from coilbot.layout import CoilArray, as_lattice
from coilbot.mdp.builders import OFF, waypoint_mdp
from coilbot.mdp.model import TabularMDP
from coilbot.physics.rig import Rig, RigPrior
from coilbot.physics.simulator import NOMINAL_NOISE, Noise, Simulator


@dataclass(frozen=True, eq=False)
class EstimatedMDP:
    """A waypoint MDP whose transitions come from Monte Carlo rollouts of the physics.

    Attributes
    ----------
    mdp : TabularMDP
        The MDP (states: paper numbers ``1..W`` then ``"off"``; actions
        ``WAYPOINT_ACTIONS``), built by :func:`~coilbot.mdp.builders.waypoint_mdp`
        with the estimated outcomes; goal, obstacles and "off" are terminal.
    outcomes : MoveOutcomes
        The rollout statistics behind it, indexed like the MDP's states and
        actions.  Pure physics: every waypoint has counts, the task's goal and
        obstacles do not enter.
    """

    mdp: TabularMDP
    outcomes: MoveOutcomes


def physics_mdp(
    board, *, rollouts: int = 200, seed=0, step_reward: float = -5.0, gamma: float = 0.9, goal=None,
    obstacles=(), goal_reward: float = 500.0, edge_reward: float = -500.0, noise: Noise = NOMINAL_NOISE,
    sim: Simulator | None = None, params: PatternParams = DEFAULT_PARAMS, from_rest: bool = True,
    rig: Rig | None = None, prior: RigPrior | None = None,
) -> EstimatedMDP:
    """The waypoint MDP with transition probabilities estimated from physics rollouts.

    Parameters
    ----------
    board : int, Lattice or CoilArray
        Coils per side of a square board, or any board (a board file's
        ``coils``); it must be the simulator's board when ``sim`` is given.
    step_reward, gamma, goal, obstacles, goal_reward, edge_reward
        Task, as in :func:`coilbot.mdp.builders.waypoint_mdp`.
    rollouts, seed, noise, sim, params, from_rest
        Rollouts, as in :func:`coilbot.actuation.estimate.estimate_outcomes`
        (``sim`` defaults to the default simulator for ``board``; pass a board
        file's simulator and :func:`~coilbot.actuation.patterns.params_for` it
        for that board's coils, magnet and oil).
    rig : Rig, optional
        The rig's physics (``sim`` is then built from it; give one or the other).
    prior : RigPrior, optional
        Per-rollout spread of the rig (gap, friction, currents, moment, start),
        replacing ``noise`` (see :data:`coilbot.physics.rig.DEFAULT_PRIOR`).

    Returns
    -------
    EstimatedMDP
    """
    arr = coil_array(board if isinstance(board, CoilArray) else as_lattice(board))
    if prior is not None:
        if noise is not NOMINAL_NOISE:
            raise BadInput("give the rollouts' noise or a rig prior, not both: the prior replaces the noise")
        noise = prior.noise()
    if rig is not None or prior is not None:
        if sim is not None:
            raise BadInput("give a simulator or a rig (and prior), not both: the rig builds the simulator")
        sim = (rig or Rig()).simulator(arr, gap_span=0.0 if prior is None else prior.gap_spread)
    stats = estimate_outcomes(
        arr, rollouts=rollouts, seed=seed, noise=noise, sim=sim, params=params, from_rest=from_rest
    )
    mdp = waypoint_mdp(
        arr.lattice, "deterministic", step_reward=step_reward, goal_reward=goal_reward, edge_reward=edge_reward,
        gamma=gamma, goal=goal, obstacles=obstacles, outcomes=stats.distribution,
    )
    S = stats.counts.shape[0]
    if mdp.states[-1] != OFF or mdp.n_states != S:
        raise BadInput(
            f"waypoint_mdp returned {mdp.n_states} states ending {mdp.states[-1]!r}; expected {S} ending 'off'"
        )
    return EstimatedMDP(mdp=mdp, outcomes=stats)

# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Walkthrough: coil physics → MDP → value iteration → DQN
#
# This script is a notebook in [jupytext](https://jupytext.readthedocs.io)'s
# percent format: run it as it is (`python docs/walkthrough.py`, about half a
# minute), or open it as a notebook with `jupytext --to notebook`.  The test
# suite runs it, so every number printed below is what the code gives today.
#
# It follows one robot on the paper's 11×11 board from the magnetics of one
# coil to a policy, and ends with the shipped DQN checkpoint (which needs the
# `deep` extra: `pip install 'coilbot[deep]'`).

# %%
from importlib import resources

import numpy as np

from coilbot.actuation import simulate_path
from coilbot.layout import CoilArray, Lattice
from coilbot.mdp.builders import waypoint_mdp
from coilbot.mdp.physics import physics_mdp
from coilbot.physics.simulator import Simulator
from coilbot.planning import value_iteration

# %% [markdown]
# ## 1. Physics: one move in the simulator
#
# The board is an 11×11 array of 5.04 mm spiral coils.  Waypoints are the
# coil centres and corners, numbered 1..265 row by row (the paper's
# numbering): state 138 is the centre of coil (6, 11), lattice point
# (11, 21).  A move is a sequence of coil currents (the actuation pattern);
# the simulator runs the overdamped motion of the disc magnet in oil under
# those currents, with noise on the start, the currents and the magnet.

# %%
lattice = Lattice(11)
start, goal = 138, 85
print("state 138 is lattice point", lattice.waypoint_point(start), "; state 85 is", lattice.waypoint_point(goal))

sim = Simulator(CoilArray(11))
# Two NW moves: centre (11, 21) -> corner (10, 20) -> centre (9, 19), 20 noisy robots at once.
run = simulate_path(sim, [(11, 21), (10, 20), (9, 19)], rollouts=20, seed=0)
print(f"moves {run.actions}: {run.success.mean():.0%} of robots arrive each time, "
      f"worst arrival error {run.arrival_error[1:].max() * 1e3:.2f} mm, "
      f"{run.times[-1]:.1f} s of motion")

# %% [markdown]
# ## 2. MDP: the waypoint problem, from the paper's slip model and from the physics
#
# The paper's stochastic case assumes each move succeeds with probability
# 0.8, fails to move with 0.1 and slips to each neighbouring diagonal with
# 0.05.  `physics_mdp` estimates those probabilities instead, by rolling out
# every move's pattern in the simulator (here a 4×4 board and 10 rollouts a
# move, to keep this quick; `coilbot mdp physics` does the same).

# %%
paper = waypoint_mdp(11, "stochastic")
print(f"paper MDP: {paper.n_states} states (265 waypoints + 'off'), actions {paper.actions}, gamma {paper.gamma}")

interior = Lattice(4).waypoint_number(3, 3)  # the centre of coil (2, 2)
for name, model in (("slip model", waypoint_mdp(4, "stochastic")),
                    ("physics", physics_mdp(4, rollouts=10, seed=0).mdp)):
    succ, prob, _ = model.successors(model.state_index(interior), model.action_index("SE"))
    print(f"4x4 board, {name:10s}: SE from state {interior} ends in",
          {model.states[k]: round(float(p), 2) for k, p in zip(succ, prob)})

# %% [markdown]
# ## 3. Value iteration and the plan it gives
#
# Value iteration solves the paper's MDP (+500 at the goal, −500 for leaving
# the board, −5 a move, γ = 0.9) to the lecture's stopping rule.  Following
# the greedy policy from state 138, always taking the most likely outcome,
# gives a plan to state 85 (the paper's example) in 14 moves, the fewest
# there are.

# %%
mdp = waypoint_mdp(11, "stochastic", goal=goal)
solved = value_iteration(mdp)
state, plan = mdp.state_index(start), [start]
while not mdp.terminal[state] and len(plan) < 50:
    succ, prob, _ = mdp.successors(state, int(solved.policy[state]))
    state = int(succ[np.argmax(prob)])
    plan.append(mdp.states[state])
print(f"{solved.iterations} sweeps; V(138) = {solved.V[mdp.state_index(start)]:.1f}")
print("plan:", " -> ".join(map(str, plan)), f"({len(plan) - 1} moves)")

# %% [markdown]
# ## 4. DQN: the shipped checkpoint on the pixel task
#
# `coilbot/Pixels-v0` shows the same board as a 112×112 image; the DQN in
# `coilbot.deep.dqn` learned to drive the robot to coil (1, 1) from pixels.
# The checkpoint ships with the package; evaluating it runs greedy episodes
# from fresh random starts.

# %%
from coilbot.deep.dqn import evaluate_checkpoint  # noqa: E402  (torch: the `deep` extra)

checkpoint = resources.files("coilbot") / "data" / "checkpoints" / "pixels11_fixed"
report = evaluate_checkpoint(checkpoint, episodes=50, seed=1)
print(f"DQN on Pixels-v0: {report['success_rate']:.0%} of {report['episodes']} episodes reach the goal, "
      f"{report['mean_steps']:.1f} steps on average")

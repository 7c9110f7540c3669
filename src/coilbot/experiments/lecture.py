"""The lecture's MDP and dynamic-programming examples, recomputed.

Writes under ``out``:

* ``lecture.md`` / ``lecture.json`` — the cleaning robot (optimal values and
  policy, the q_π Bellman system of the "Bellman" slide, both in-place
  Q-value-iteration tables), the 4×4 grid world's policy-evaluation sweeps
  (k = 0, 1, 2, 3, 10, ∞) with the greedy policy of each, the 4×3 grid
  world's q* (the lecture's figure) and Russell & Norvig's utilities, and
  cliff walking's optimal values;
* ``lecture_grid_4x4.png`` — value heatmaps of the sweeps with the greedy
  policy's arrows (Sutton & Barto Fig. 4.1);
* ``lecture_grid_4x3.png`` and ``lecture_cliff.png`` — optimal values and
  policy arrows.

Where the slides misprint a number, the tables hold the computed value;
``docs/lecture_errata.md`` lists the misprints.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coilbot.experiments import md_table
from coilbot.files import write_json, write_text
from coilbot.mdp import examples
from coilbot.planning import (
    evaluate_exact,
    greedy_policy,
    policy_evaluation,
    q_value_iteration,
    value_iteration,
)

#: Sweeps of the 4×4 policy-evaluation slide (∞ = converged).
SWEEPS_4X4 = (0, 1, 2, 3, 10)
#: Rows of the in-place Q-value-iteration tables on the slides.
Q_ROWS_DETERMINISTIC = (0, 1, 2, 3, 4, 5)
Q_ROWS_STOCHASTIC = (0, 1, 2, 3, 4, 12, 22)


def _num(x: float, digits: int = 3) -> str:
    return f"{x:.{digits}f}".rstrip("0").rstrip(".") if abs(x) > 1e-12 else "0"


def cleaning_robot_results() -> dict:
    """Values, policies, the q_π system and the Q tables of the cleaning robot."""
    out: dict = {}
    for stochastic in (False, True):
        mdp = examples.cleaning_robot(stochastic=stochastic)
        key = "stochastic" if stochastic else "deterministic"
        vi = value_iteration(mdp, theta=1e-13)
        rows = Q_ROWS_STOCHASTIC if stochastic else Q_ROWS_DETERMINISTIC
        qi = q_value_iteration(mdp, sweep="in-place", theta=1e-300, max_iter=max(rows), trace=True)
        out[key] = {
            "V": vi.V.tolist(),
            "policy": {str(s): (None if mdp.terminal[s] else mdp.actions[a]) for s, a in enumerate(vi.policy)},
            "q_tables": {str(k): qi.trace[k].tolist() for k in rows if k <= qi.iterations},
        }
    # The "Bellman" slide's policy: π(1) = -1, π(2..4) = +1, evaluated on the stochastic robot.
    mdp = examples.cleaning_robot(stochastic=True)
    left, right = mdp.action_index(-1), mdp.action_index(1)
    pi = np.array([0, left, right, right, right, 0])
    q = evaluate_exact(mdp, pi).Q
    out["q_pi"] = {f"q({s},{mdp.actions[pi[s]]:+d})": float(q[s, pi[s]]) for s in range(1, 5)}
    return out


def grid_4x4_results() -> dict:
    """Policy evaluation of the equiprobable policy on the 4×4 grid, sweep by sweep."""
    mdp = examples.grid_world_4x4()
    uniform = np.full((mdp.n_states, mdp.n_actions), 1 / mdp.n_actions)
    res = policy_evaluation(mdp, uniform, sweep="sync", max_iter=max(SWEEPS_4X4), trace=True)
    converged = evaluate_exact(mdp, uniform).V
    stages = {str(k): res.trace[k] for k in SWEEPS_4X4}
    stages["inf"] = converged
    out = {}
    for k, V in stages.items():
        g = greedy_policy(mdp, V)
        out[k] = {
            "V": np.round(V, 12).tolist(),
            "greedy": ["" if mdp.terminal[s] else "".join(mdp.actions[a][0] for a in g.tied_actions(s))
                       for s in range(mdp.n_states)],
        }
    return out


def grid_4x3_results() -> dict:
    """q* of the lecture's 4×3 figure and Russell & Norvig's utilities."""
    figure = examples.grid_world_4x3()
    q = q_value_iteration(figure, theta=1e-13)
    rn = examples.grid_world_4x3(step_reward=-0.04, gamma=1.0)
    u = value_iteration(rn, theta=1e-13)
    cells = [s for s in figure.states if s != examples.EXIT]
    return {
        "q_star": {str(c): {a: float(q.Q[figure.state_index(c), j]) for j, a in enumerate(figure.actions)}
                   for c in cells},
        "policy": {str(c): figure.actions[q.policy[figure.state_index(c)]] for c in cells},
        "utilities_russell_norvig": {str(c): float(u.V[rn.state_index(c)]) for c in cells},
    }


def cliff_results() -> dict:
    """Value iteration on the lecture's cliff walking: values, greedy policy, value of the start."""
    mdp = examples.cliff_walking()
    vi = value_iteration(mdp, theta=1e-12)
    return {"V": vi.V.tolist(), "policy": [mdp.actions[a] for a in vi.policy],
            "V_start": float(vi.V[examples.CLIFF_START])}


def _markdown(robot: dict, g44: dict, g43: dict, cliff: dict) -> str:
    parts = ["# The lecture's MDP and dynamic-programming examples\n\n",
             "Computed by coilbot; misprinted slide numbers are listed in docs/lecture_errata.md.\n\n"]
    parts.append("## Cleaning robot (γ = 0.5)\n\n")
    rows = []
    for key in ("deterministic", "stochastic"):
        r = robot[key]
        rows.append([key] + [_num(v) for v in r["V"]] + [" ".join(str(r["policy"][str(s)]) for s in range(1, 5))])
    parts.append(md_table(["model"] + [f"V*({s})" for s in range(6)] + ["π*(1..4)"], rows) + "\n")
    parts.append("\nq_π of the Bellman slide's policy (stochastic robot): "
                 + ", ".join(f"{k} = {v:.4f}" for k, v in robot["q_pi"].items()) + "\n")
    for key in ("deterministic", "stochastic"):
        parts.append(f"\nIn-place Q-value iteration, {key} robot (state order, then action order):\n\n")
        header = ["k"] + [f"Q({s},{a:+d})" for s in range(6) for a in (-1, 1)]
        rows = [[k] + [_num(v) for v in np.ravel(tab)] for k, tab in robot[key]["q_tables"].items()]
        parts.append(md_table(header, rows) + "\n")
    parts.append("\n## 4×4 grid world: evaluating the equiprobable policy (synchronous sweeps)\n\n")
    for k, stage in g44.items():
        V = np.array(stage["V"]).reshape(4, 4)
        parts.append(f"k = {'∞' if k == 'inf' else k}: values, then the greedy actions (u r d l, ties listed)\n\n")
        parts.append(md_table(["", "c0", "c1", "c2", "c3"],
                              [[f"r{r}"] + [_num(v, 2) for v in V[r]] for r in range(4)]) + "\n")
        G = np.array(stage["greedy"]).reshape(4, 4)
        parts.append("\n" + md_table(["", "c0", "c1", "c2", "c3"],
                                     [[f"r{r}"] + [g or "·" for g in G[r]] for r in range(4)]) + "\n\n")
    parts.append("## 4×3 grid world\n\n")
    cells = list(g43["q_star"])
    parts.append(md_table(["cell", "q*(up)", "q*(right)", "q*(down)", "q*(left)", "π*", "U (Russell & Norvig)"],
                          [[c] + [_num(g43["q_star"][c][a], 3) for a in ("up", "right", "down", "left")]
                           + [g43["policy"][c], _num(g43["utilities_russell_norvig"][c], 3)] for c in cells]) + "\n")
    parts.append(f"\n## Cliff walking (Sutton & Barto Example 6.6)\n\nV*(start) = {cliff['V_start']:g} "
                 "(13 moves along the cliff edge).\n")
    return "".join(parts)


def _figures(out: Path, g44: dict, g43: dict, cliff: dict) -> list[Path]:
    from coilbot import plots

    names = {"u": "up", "r": "right", "d": "down", "l": "left"}
    # V_k of the sweeps side by side on one colour scale, and each greedy policy with its ties
    Vs = {k: np.array(stage["V"]).reshape(4, 4) for k, stage in g44.items()}
    clim = plots.shared_clim(*Vs.values())
    fig, axes = plots.plt.subplots(2, len(g44), figsize=(plots.PAGE_WIDTH, 3.4), layout="constrained",
                                   squeeze=False)
    term = np.zeros((4, 4), bool)
    term[0, 0] = term[3, 3] = True
    for j, (k, stage) in enumerate(g44.items()):
        label = "∞" if k == "inf" else k
        im = plots.value_heatmap(axes[0, j], Vs[k], title=f"k = {label}", fmt="{:.1f}", clim=clim)
        tied = np.array([plots.TIE.join(names[a] for a in g) for g in stage["greedy"]]).reshape(4, 4)
        plots.policy_arrows(axes[1, j], tied, terminal=term)
        for ax in axes[:, j]:
            ax.set_xticks([])
            ax.set_yticks([])
        for t in axes[0, j].texts:
            t.set_fontsize(6)
    axes[0, 0].set_ylabel("V_k")
    axes[1, 0].set_ylabel("greedy (ties: all)")
    fig.colorbar(im, ax=axes[0, :], shrink=0.9, label="V (expected return)")
    fig.suptitle("4×4 grid world, equiprobable policy, after k sweeps (Sutton & Barto Fig. 4.1); "
                 "green: terminal", fontsize=9)
    paths = [plots.save(fig, out / "lecture_grid_4x4.png", tight=False)]

    fig, (a1, a2) = plots.plt.subplots(1, 2, figsize=(plots.PAGE_WIDTH, 2.8), layout="constrained")
    V = np.full((3, 4), np.nan)
    A = np.full((3, 4), "", dtype=object)
    walls = np.zeros((3, 4), bool)
    for lab, (r, c) in examples._GRID43.items():
        V[r, c] = max(g43["q_star"][str(lab)].values())
        A[r, c] = g43["policy"][str(lab)] if lab not in (8, 12) else ("+1" if lab == 12 else "-1")
    walls[1, 1] = True
    im = plots.value_heatmap(a1, V, title="V* = max_a q* (γ = 0.9, noise 0.2)", fmt="{:.2f}")
    fig.colorbar(im, ax=a1, shrink=0.8, label="V* (expected return)")
    plots.policy_arrows(a2, A.astype(str), title="optimal policy (+1 goal, -1 trap)", walls=walls)
    plots.mark_cells(a2, {"S": examples._GRID43[1]})
    paths.append(plots.save(fig, out / "lecture_grid_4x3.png", tight=False))

    fig, (a1, a2) = plots.plt.subplots(2, 1, figsize=(plots.PAGE_WIDTH, 4.6), layout="constrained")
    rows, cols = examples.CLIFF_SHAPE
    V = np.array(cliff["V"]).reshape(rows, cols)
    mask = np.zeros((rows, cols), bool)
    mask.flat[list(examples.CLIFF_CELLS)] = True
    im = plots.value_heatmap(a1, V, title="cliff walking: V*", fmt="{:.0f}", mask=mask)
    fig.colorbar(im, ax=a1, shrink=0.9, label="V* (expected return)")
    A = np.array(cliff["policy"], dtype=object).reshape(rows, cols)
    A.flat[list(examples.CLIFF_CELLS)] = ""
    term = np.zeros((rows, cols), bool)
    term.flat[examples.CLIFF_GOAL] = True
    plots.policy_arrows(a2, A.astype(str), title="optimal policy (the cliff is the blank bottom row)", terminal=term)
    ends = {"S": divmod(examples.CLIFF_START, cols), "G": divmod(examples.CLIFF_GOAL, cols)}
    for ax in (a1, a2):
        plots.mark_cells(ax, ends)
    paths.append(plots.save(fig, out / "lecture_cliff.png"))
    return paths


def reproduce(out: Path, *, quick: bool, full: bool) -> list[Path]:
    """Write the lecture's tables and figures under ``out`` (takes about a second)."""
    robot, g44, g43, cliff = cleaning_robot_results(), grid_4x4_results(), grid_4x3_results(), cliff_results()
    results = {"cleaning_robot": robot, "grid_world_4x4": g44, "grid_world_4x3": g43, "cliff_walking": cliff}
    paths = [write_json(out / "lecture.json", results),
             write_text(out / "lecture.md", _markdown(robot, g44, g43, cliff))]
    return paths + _figures(out, g44, g43, cliff)

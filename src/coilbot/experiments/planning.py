"""The paper's planning (section III): the 138 → 85 path and the MDP policy.

Writes under ``out``:

* ``planning_paths.md`` / ``.json`` — the shortest path from state 138 to
  state 85 on the 11×11 board, with and without obstacles, under both
  running costs, next to Dijkstra's cost on the same graph;
* ``planning_paths.png`` — the board with those paths;
* ``planning_policy.md`` / ``.json`` — value iteration on the stochastic
  waypoint MDP (slip 0.8 / 0.1 / 0.05 / 0.05, −5 per step, +500 goal, −500
  off the board, γ = 0.9): sweeps, the start's value, and the exact
  probability of reaching the goal and expected number of moves under the
  greedy policy;
* ``planning_policy.png`` — the policy arrows (paper Fig. 3 (iii)).

The paper does not say where its obstacles were; the wall used here, the
coil corners of column c = 14 from row 0 down to row 16, cuts every
obstacle-free optimal path and forces the robot round its lower end.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from coilbot.experiments import md_table
from coilbot.files import write_json, write_text
from coilbot.layout import Lattice
from coilbot.mdp.builders import paper_goal, paper_start, waypoint_mdp
from coilbot.mdp.model import TabularMDP
from coilbot.planning import value_iteration
from coilbot.planning.shortest_path import COSTS, dijkstra, shortest_path, waypoint_graph

#: The paper's example (Fig. 2): from state 138 to state 85 on the 11×11 board.
BOARD, START, GOAL = 11, 138, 85


def detour_wall(n: int = BOARD, column: int = 14, last_row: int = 16) -> tuple[int, ...]:
    """Paper numbers of the coil corners ``(r, column)``, ``r = 0, 2, ..., last_row``."""
    lat = Lattice(n)
    return tuple(lat.waypoint_number(r, column) for r in range(0, last_row + 1, 2))


def path_rows(n: int = BOARD, start: int = START, goal: int = GOAL, obstacles=None) -> list[dict]:
    """One table row per (obstacles, cost): the DP path and Dijkstra's cost."""
    wall = detour_wall(n) if obstacles is None else tuple(obstacles)
    rows = []
    for label, obs in (("none", ()), ("wall", wall)):
        for cost in COSTS:
            res = shortest_path(n, start, goal, cost=cost, obstacles=obs)
            ref_cost, _ = dijkstra(waypoint_graph(n, goal, cost=cost, obstacles=obs), start)
            rows.append({
                "obstacles": label,
                "obstacle_states": list(obs),
                "cost_kind": cost,
                "moves": res.moves,
                "cost": res.cost,
                "dijkstra_cost": ref_cost,
                "first_stage": res.first_stage,
                "stages": res.stages,
                "path": list(res.path),
                "actions": list(res.actions),
                "points": [list(p) for p in res.points],
            })
    return rows


def absorption(mdp: TabularMDP, policy: np.ndarray, target: int) -> tuple[np.ndarray, np.ndarray]:
    """Exact probability of ending in ``target`` and expected moves to any terminal state.

    Parameters
    ----------
    mdp : TabularMDP
    policy : ndarray of int, shape (S,)
        Deterministic policy (action index per state).
    target : int
        Index of the terminal state of interest (the goal).

    Returns
    -------
    p_target : ndarray, shape (S,)
        Probability of being absorbed in ``target`` (0 where the policy
        never reaches a terminal state, e.g. a STAY forever).
    moves : ndarray, shape (S,)
        Expected number of moves until absorption (inf where it never ends).
    """
    S, A = mdp.n_states, mdp.n_actions
    rows = np.arange(S) * A + np.asarray(policy, dtype=np.int64)
    P = mdp.transitions[rows]  # (S, S) under the policy
    # States that reach a terminal state with positive probability; the rest
    # (a STAY loop, say) would make I - Q singular.
    reach = mdp.terminal.copy()
    while True:
        nxt = reach | ((P @ reach.astype(float)) > 0)
        if np.array_equal(nxt, reach):
            break
        reach = nxt
    p = np.zeros(S)
    p[target] = 1.0
    t = np.where(reach, 0.0, np.inf)
    live = np.flatnonzero(reach & ~mdp.terminal)
    if live.size:
        Q = P[live][:, live].tocsc()
        M = sp.identity(len(live), format="csc") - Q
        p[live] = spla.spsolve(M, P[live][:, [target]].toarray().ravel())
        t[live] = spla.spsolve(M, np.ones(len(live)))
    return p, t


def policy_rows(n: int = BOARD, start: int = START, wall=None) -> tuple[list[dict], dict]:
    """Value iteration on the stochastic waypoint MDP: the default goal and the 138 → 85 task."""
    lat = Lattice(n)
    default_start = lat.waypoint_number(*paper_start(n))
    default_goal = lat.waypoint_number(*paper_goal(n))
    wall = detour_wall(n) if wall is None else tuple(wall)
    tasks = (
        ("paper defaults", default_start, default_goal, ()),
        ("138 -> 85, wall", start, GOAL, wall),
    )
    rows, solved = [], {}
    for name, s0, g, obs in tasks:
        mdp = waypoint_mdp(n, "stochastic", goal=g, obstacles=obs)
        res = value_iteration(mdp)
        gi = mdp.state_index(g)
        p_goal, moves = absorption(mdp, res.policy, gi)
        si = mdp.state_index(s0)
        rows.append({
            "task": name, "start": s0, "goal": g, "obstacle_states": list(obs),
            "sweeps": int(res.iterations), "V_start": float(res.V[si]),
            "p_goal_from_start": float(p_goal[si]), "expected_moves_from_start": float(moves[si]),
            "deterministic_moves": shortest_path(n, s0, g, cost="steps", obstacles=obs).moves,
            # states whose best action is to stay forever (-5 / (1 - 0.9) = -50)
            # rather than risk a slip off the board (-500)
            "states_that_stay": [mdp.states[k] for k in np.flatnonzero(~mdp.terminal & ~np.isfinite(moves))],
        })
        solved[name] = (mdp, res, s0, g, obs)
    return rows, solved


def plot_paths(rows: list[dict], path: Path, n: int = BOARD) -> Path:
    """The board with the shortest paths of :func:`path_rows`, without and with the wall."""
    from coilbot import plots

    lat = Lattice(n)
    fig, axes = plots.plt.subplots(1, 2, figsize=(11, 5.5))
    styles = {"steps": dict(color="tab:blue", lw=2.0), "distance": dict(color="tab:orange", lw=1.6, ls="--")}
    for ax, label in zip(axes, ("none", "wall")):
        sel = [r for r in rows if r["obstacles"] == label]
        plots.board_axes(ax, lat, obstacles=sel[0]["obstacle_states"])
        for r in sel:
            xy = plots.board_xy(lat, r["points"])
            ax.plot(xy[:, 0], xy[:, 1], zorder=2, **styles[r["cost_kind"]],
                    label=f"{r['cost_kind']}: {r['moves']} moves, cost {r['cost']:.4g}")
        plots.mark_start_goal(ax, lat, sel[0]["path"][0], sel[0]["path"][-1])
        ax.set_title("no obstacles" if label == "none" else "wall of obstacles (column c = 14, rows 0-16)")
        ax.legend(loc="lower left", fontsize=7)
    fig.suptitle(f"Backward-recursion shortest path {rows[0]['path'][0]} -> {rows[0]['path'][-1]} on the {n}x{n} board")
    fig.tight_layout()
    return plots.save(fig, path, tight=False)


def plot_policy(solved: dict, path: Path, n: int = BOARD) -> Path:
    """Value and greedy arrows of value iteration on the stochastic waypoint MDP, one panel per task."""
    from coilbot import plots

    lat = Lattice(n)
    W = lat.n_waypoints
    fig, axes = plots.plt.subplots(1, len(solved), figsize=(6 * len(solved), 5.5), layout="constrained")
    axes = np.atleast_1d(axes)
    # the tasks side by side on one value scale
    vmin, vmax = plots.shared_clim(*(res.V[:W][~mdp.terminal[:W]] for mdp, res, *_ in solved.values()))
    for ax, (name, (mdp, res, s0, g, obs)) in zip(axes, solved.items()):
        plots.board_axes(ax, lat, obstacles=obs)
        xy = plots.board_xy(lat, lat.waypoints)
        live = ~mdp.terminal[:W]
        sc = ax.scatter(xy[live, 0], xy[live, 1], c=res.V[:W][live], s=14, cmap="viridis", zorder=2, vmin=vmin,
                        vmax=vmax)
        tied = [plots.TIE.join(mdp.actions[a] for a in res.tied_actions(s)) for s in range(W)]
        stay = plots.board_policy(ax, lat, tied, live=live, stay_label="STAY (forever)", stay_size=60)
        if stay.any():
            ax.legend(loc="lower left", fontsize=7)
        plots.mark_start_goal(ax, lat, s0, g)
        ax.set_title(f"stochastic waypoint MDP, {name}")
    fig.colorbar(sc, ax=list(axes), shrink=0.8, label="V, value iteration (expected return)")
    return plots.save(fig, path, tight=False)


def _paths_markdown(rows: list[dict]) -> str:
    wall = next(r["obstacle_states"] for r in rows if r["obstacles"] == "wall")
    lines = [
        f"# Shortest path {START} -> {GOAL} on the {BOARD}x{BOARD} board (backward recursion, free final time)",
        "",
        f"Obstacles 'wall': states {', '.join(map(str, wall))} (coil corners of column c = 14, rows 0-16).",
        "Distance cost: Euclidean distance from the predicted state to the goal, in lattice units (half a pitch, 2.52 "
        "mm).",
        "",
        md_table(
            ["obstacles", "cost", "moves", "cost value", "Dijkstra cost", "paper stop stage", "stages to fixed point",
             "path"],
            [[r["obstacles"], r["cost_kind"], r["moves"], f"{r['cost']:.6g}", f"{r['dijkstra_cost']:.6g}",
              r["first_stage"], r["stages"], " ".join(map(str, r["path"]))] for r in rows],
        ),
    ]
    return "\n".join(lines) + "\n"


def _policy_markdown(rows: list[dict]) -> str:
    lines = [
        "# Value iteration on the stochastic waypoint MDP (11x11)",
        "",
        "Slip: intended 0.8, no motion 0.1, each neighbouring diagonal 0.05; rewards -5 / +500 / -500; gamma 0.9.",
        "P(goal) and expected moves are exact (absorbing Markov chain of the greedy policy).",
        "",
        "'Stay forever' lists the states whose optimal action is STAY: -5 per step forever (-50) beats the",
        "discounted goal reward once the risk of slipping off the board (-500) along the edge is counted.",
        "",
        md_table(
            ["task", "start", "goal", "sweeps", "V(start)", "P(goal)", "expected moves", "deterministic moves",
             "stay forever"],
            [[r["task"], r["start"], r["goal"], r["sweeps"], f"{r['V_start']:.6g}", f"{r['p_goal_from_start']:.6f}",
              f"{r['expected_moves_from_start']:.4g}", r["deterministic_moves"],
              ", ".join(map(str, r["states_that_stay"])) or "-"] for r in rows],
        ),
    ]
    return "\n".join(lines) + "\n"


def reproduce(out: Path, *, quick: bool, full: bool) -> list[Path]:
    """Write the planning tables and figures under ``out``; return their paths.

    Everything here is exact and takes a few seconds, so ``quick`` and
    ``full`` change nothing.
    """
    out = Path(out)
    rows = path_rows()
    written = [
        write_json(out / "planning_paths.json", {"board": BOARD, "start": START, "goal": GOAL, "rows": rows}),
        write_text(out / "planning_paths.md", _paths_markdown(rows)),
        plot_paths(rows, out / "planning_paths.png"),
    ]
    prow, solved = policy_rows()
    written += [
        write_json(out / "planning_policy.json", {"board": BOARD, "rows": prow}),
        write_text(out / "planning_policy.md", _policy_markdown(prow)),
        plot_policy(solved, out / "planning_policy.png"),
    ]
    return written

"""The paper's SARSA study (section IV.E), re-run with many seeds and the optimal policy as yardstick.

Five cases, as the paper lists them: the 11×11 board deterministic with −5
and with −15 per transition, the 11×11 board with the slip model, and the
4×4 board deterministic and with slips (DESIGN.md: goal the centre of coil
(1, 1), +500, terminal; −500 and terminal for leaving the board; start the
centre of coil (n, n); slips 0.8 / 0.1 / 0.05 / 0.05; γ = 0.9).  Each case
runs 500 episodes of the paper's SARSA (behaviour policy refreshed every
W = 5 episodes, ε = exp(−3e/E), α = exp(−4e/E)), and, with the same
schedules, Q-learning and Expected SARSA, over 20 seeds (5 with
``quick``).  Reported per case and learner:

* total time steps over the 500 episodes, mean ± sd, next to the paper's
  28143 / 26875 / 60463 / 5149 / 8544 (one run each, seed unknown);
* the learning curve (return per episode, median and 10–90 % band);
* the greedy path from the start after 200 and 500 episodes (seed 0)
  next to the optimal one from value iteration;
* the fraction of seeds whose greedy policy is optimal from the start:
  its exact value there (policy evaluation on the model) equals V*(start).

The physics-estimated MDP (``coilbot.mdp.physics.physics_mdp``) is
studied the same way when that module exists.

Writes ``paper_sarsa_study.md`` / ``.json``, ``paper_learning_curves.png``
and ``paper_value_policy.png`` (value heatmaps and greedy arrows on the
board, learned vs value iteration).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coilbot.experiments import md_table
from coilbot.files import write_json, write_text
from coilbot.layout import Lattice
from coilbot.mdp.builders import paper_start, waypoint_mdp
from coilbot.mdp.model import TabularMDP
from coilbot.mdp.policy import greedy_from_q, greedy_path
from coilbot.planning import evaluate_exact, value_iteration
from coilbot.tabular import expected_sarsa, paper_alpha, paper_epsilon, paper_sarsa, q_learning

EPISODES, WINDOW, GAMMA = 500, 5, 0.9
SEEDS, QUICK_SEEDS = 20, 5
SNAPSHOTS = (200, 500)
#: A policy is optimal from the start when its value there is within this of V*(start).
VALUE_TOL = 1e-6


@dataclass(frozen=True)
class Case:
    """One of the paper's study cases."""

    key: str
    title: str
    n: int
    case: str
    step_reward: float
    paper_total_steps: int | None

    def mdp(self) -> TabularMDP:
        return waypoint_mdp(self.n, self.case, step_reward=self.step_reward, gamma=GAMMA)

    def start(self) -> int:
        return Lattice(self.n).waypoint_number(*paper_start(self.n))


CASES = (
    Case("11-det-5", "11x11 deterministic, -5 per transition (case 1)", 11, "deterministic", -5.0, 28143),
    Case("11-det-15", "11x11 deterministic, -15 per transition (case 2)", 11, "deterministic", -15.0, 26875),
    Case("11-stoch", "11x11 stochastic, -5 per transition", 11, "stochastic", -5.0, 60463),
    Case("4-det", "4x4 deterministic, -5 per transition", 4, "deterministic", -5.0, 5149),
    Case("4-stoch", "4x4 stochastic, -5 per transition", 4, "stochastic", -5.0, 8544),
)


def _paper(mdp, **kw):
    return paper_sarsa(mdp, window=WINDOW, **kw)


def _q(mdp, **kw):
    return q_learning(mdp, alpha=paper_alpha(), epsilon=paper_epsilon(), **kw)


def _expected(mdp, **kw):
    return expected_sarsa(mdp, alpha=paper_alpha(), epsilon=paper_epsilon(), **kw)


LEARNERS = {"paper-sarsa": _paper, "q-learning": _q, "expected-sarsa": _expected, "paper-sarsa, no STAY": _paper}
#: Learners run on the MDP without the STAY action: the paper's own action set is NE, SE, SW, NW.
NO_STAY = ("paper-sarsa, no STAY",)


def physics_case():
    """(title, mdp, start label) of the physics-estimated MDP, or a note why there is none."""
    from coilbot.mdp.physics import physics_mdp

    n = 4
    est = physics_mdp(n, step_reward=-5.0, gamma=GAMMA)
    return ("4x4 physics-estimated MDP", est.mdp, Lattice(n).waypoint_number(*paper_start(n))), None


def study_case(title: str, mdp: TabularMDP, start_label, seeds: list[int], paper_total=None) -> dict:
    """Run every learner on one case; return its numbers (plain JSON types) and seed-0 results."""
    vi = value_iteration(mdp)
    s0 = mdp.state_index(start_label)
    opt_path, _ = greedy_path(mdp, vi.policy, s0)
    row = {
        "title": title, "start": start_label, "n_states": mdp.n_states, "paper_total_steps": paper_total,
        "optimal_value_start": float(vi.V[s0]),
        "optimal_return_start": _undiscounted(mdp, vi.policy, s0),
        "optimal_path": [mdp.states[k] for k in opt_path],
        "learners": {},
    }
    keep = {}
    for name, fn in LEARNERS.items():
        model = mdp.without_action("STAY") if name in NO_STAY else mdp
        runs = fn(model, episodes=EPISODES, seeds=seeds, start=start_label, snapshots=SNAPSHOTS)
        totals = np.array([r.total_steps for r in runs], dtype=float)
        R = np.array([r.returns for r in runs])
        stats = {
            "total_steps": [int(t) for t in totals],
            "total_steps_mean": float(totals.mean()),
            "total_steps_sd": float(totals.std(ddof=1)) if len(totals) > 1 else 0.0,
            "curve_median": [float(x) for x in np.median(R, axis=0)],
            "curve_p10": [float(x) for x in np.percentile(R, 10, axis=0)],
            "curve_p90": [float(x) for x in np.percentile(R, 90, axis=0)],
        }
        for ep in SNAPSHOTS:
            qs = [start_quality(model, greedy_from_q(r.snapshots[ep], model.terminal, tol=0.0)[0], s0,
                                float(vi.V[s0]), len(opt_path) - 1) for r in runs]
            stats[f"optimal_from_start_{ep}"] = float(np.mean([q["optimal_from_start"] for q in qs]))
            stats[f"value_loss_median_{ep}"] = float(np.median([q["value_loss"] for q in qs]))
            stats[f"optimal_path_{ep}"] = float(np.mean([q["optimal_path"] for q in qs]))
            stats[f"reaches_goal_{ep}"] = float(np.mean([q["reaches_goal"] for q in qs]))
            path, reached = qs[0]["path"], qs[0]["reaches_goal"]
            stats[f"seed0_path_{ep}"] = [mdp.states[k] for k in path] + ([] if reached else ["..."])
        row["learners"][name] = stats
        keep[name] = runs[0]
    return row, vi, keep


def start_quality(model: TabularMDP, policy: np.ndarray, s0: int, v_star: float, optimal_moves: int) -> dict:
    """How good a greedy policy is from the start state ``s0``.

    Parameters
    ----------
    model : TabularMDP
    policy : ndarray of int, shape (S,)
        Action index per state.
    s0 : int
        Start state index.
    v_star, optimal_moves : float, int
        V*(start) and the moves of value iteration's greedy path from it.

    Returns
    -------
    dict
        ``optimal_from_start`` (the policy's exact value at the start is
        V*(start) within :data:`VALUE_TOL`), ``value_loss`` (V* - V_pi
        there), ``optimal_path`` (following each action's most likely
        outcome reaches the goal in ``optimal_moves``), ``reaches_goal``,
        and that ``path`` (state indices).
    """
    value = float(evaluate_exact(model, policy).V[s0])
    path, reached = greedy_path(model, policy, s0)
    return {"optimal_from_start": value >= v_star - VALUE_TOL * max(1.0, abs(v_star)), "value_loss": v_star - value,
            "optimal_path": bool(reached and len(path) == optimal_moves + 1), "reaches_goal": bool(reached),
            "path": path}


def _undiscounted(mdp: TabularMDP, policy: np.ndarray, s0: int) -> float | None:
    """Expected undiscounted return of ``policy`` from ``s0`` (what a learning curve shows), or None."""
    from coilbot.errors import BadInput

    try:
        return float(evaluate_exact(mdp.with_gamma(1.0), policy).V[s0])
    except BadInput:  # some state never terminates under the policy: no finite undiscounted value
        return None


def _smooth(x, k: int = 10) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    c = np.cumsum(np.insert(x, 0, 0.0))
    out = np.empty_like(x)
    for i in range(len(x)):
        lo = max(0, i - k + 1)
        out[i] = (c[i + 1] - c[lo]) / (i + 1 - lo)
    return out


def claim_verdict(rows: dict) -> str:
    """Whether −15 per step finds the optimal path where −5 does not (paper SARSA, after 500 episodes)."""
    a = rows["11-det-5"]["learners"]["paper-sarsa"]["optimal_from_start_500"]
    b = rows["11-det-15"]["learners"]["paper-sarsa"]["optimal_from_start_500"]
    if b > a and a < 0.5 <= b:
        verdict = "holds"
    elif b > a:
        verdict = "holds only as a tendency"
    else:
        verdict = "does not hold"
    return (f"Paper's claim (-15 per step finds the optimal path where -5 does not) {verdict}: after 500 episodes "
            f"the paper's SARSA is optimal from the start in {a:.0%} of seeds with -5 and {b:.0%} with -15.")


# -- writing --------------------------------------------------------------------------------------


def _markdown(rows: dict, seeds: list[int], notes: list[str]) -> str:
    L = list(LEARNERS)
    lines = [
        "# The paper's SARSA study, re-run (paper section IV.E)",
        "",
        f"{EPISODES} episodes per run, {len(seeds)} seeds (0..{len(seeds) - 1}); W = {WINDOW}, gamma = {GAMMA}; "
        "epsilon = exp(-3e/E), alpha = exp(-4e/E) for all three learners; +500 goal (centre of coil (1,1)), "
        "-500 off the board, start at the centre of coil (n,n).",
        "",
        "## Total time steps over 500 episodes (mean +- sd over seeds)",
        "",
    ]
    totals = []
    for row in rows.values():
        cells = [f"{row['learners'][n]['total_steps_mean']:.0f} +- {row['learners'][n]['total_steps_sd']:.0f}" for n in L]
        totals.append([row["title"], row["paper_total_steps"] or "-", *cells])
    lines.append(md_table(["case", "paper (one run)", *L], totals, align="lr" + "r" * len(L)))
    lines += [
        "",
    ]
    for ep in SNAPSHOTS:
        lines += [
            "",
            f"## Greedy policy after {ep} episodes: optimal from the start / optimal-length path / median value loss",
            "",
            "Optimal from the start: the policy's exact value at the start (policy evaluation on the model) equals "
            "V*(start); optimal-length path: following each action's most likely outcome reaches the goal in as "
            "many moves as value iteration's path; value loss: V*(start) - V_pi(start), median over seeds.",
            "",
        ]
        snapshot = []
        for row in rows.values():
            cells = []
            for n in L:
                st = row["learners"][n]
                cells.append(f"{st[f'optimal_from_start_{ep}']:.0%} / {st[f'optimal_path_{ep}']:.0%} / "
                             f"{st[f'value_loss_median_{ep}']:.3g}")
            snapshot.append([row["title"], f"{row['optimal_value_start']:.2f}", len(row["optimal_path"]) - 1, *cells])
        lines.append(md_table(["case", "V*(start)", "optimal moves", *L], snapshot, align="lrr" + "r" * len(L)))
    lines += ["", "## Greedy paths from the start (seed 0, most likely successors; '...' = cycles)", ""]
    for row in rows.values():
        lines.append(f"**{row['title']}**  ")
        lines.append(f"value iteration: {' '.join(map(str, row['optimal_path']))}  ")
        for n in L:
            for ep in SNAPSHOTS:
                p = row["learners"][n][f"seed0_path_{ep}"]
                lines.append(f"{n} after {ep}: {' '.join(map(str, p))}  ")
        lines.append("")
    lines += ["## Verdict", "", claim_verdict(rows), ""]
    lines += [
        "Notes on the setup:",
        "",
        "- DESIGN.md gives the waypoint MDP a fifth action, STAY; the paper lists only NE, SE, SW, NW. A frozen "
        "greedy behaviour table that says STAY keeps the robot in place until exploration moves it, which "
        "lengthens episodes; the column 'paper-sarsa, no STAY' runs the paper's own four actions.",
        "- An episode ends at the goal, off the board, or after 10000 steps (the paper states no cap; "
        "capped episodes are rare here).",
        "- The paper's totals come from one run each with an unknown seed; compare them with the spread, "
        "not just the mean.",
        "",
    ]
    lines += [f"Note: {n}" for n in notes]
    lines += ["", "Figures: paper_learning_curves.png (median and 10-90 % band of the return per episode), "
              "paper_value_policy.png (V and greedy arrows of the paper's SARSA, seed 0, after 500 episodes, vs value "
              "iteration; x marks STAY, the red line the greedy path from the start)."]
    return "\n".join(lines) + "\n"


def plot_curves(rows: dict, path: Path) -> Path:
    from coilbot import plots

    fig, axes = plots.plt.subplots(1, len(rows), figsize=(4.2 * len(rows), 3.6), squeeze=False)
    x = np.arange(1, EPISODES + 1)
    for ax, row in zip(axes[0], rows.values()):
        for name, color in zip(LEARNERS, ("tab:blue", "tab:orange", "tab:green", "tab:purple")):
            st = row["learners"][name]
            ax.plot(x, _smooth(st["curve_median"]), color=color, lw=1, label=name)
            ax.fill_between(x, _smooth(st["curve_p10"]), _smooth(st["curve_p90"]), color=color, alpha=0.15, lw=0)
        if row["optimal_return_start"] is not None:
            ax.axhline(row["optimal_return_start"], color="k", ls="--", lw=0.8, label="optimal policy's return")
        ax.set_title(row["title"], fontsize=8)
        ax.set_xlabel("episode")
        ax.set_ylim(-1200, 600)
    axes[0, 0].set_ylabel("return per episode (10-episode running mean)")
    axes[0, 0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return plots.save(fig, path, dpi=110, tight=False)


def _board(ax, mdp: TabularMDP, n: int, V: np.ndarray, policy: np.ndarray, path_idx, title: str):
    """Values (squares), greedy arrows (x: STAY) and the greedy path from the start (red) on the board."""
    from coilbot import plots

    lat = Lattice(n)
    W = lat.n_waypoints
    xy = plots.board_xy(lat, lat.waypoints)
    live = ~mdp.terminal[:W]
    plots.board_axes(ax, lat, waypoints=False, ticks=False)
    sc = ax.scatter(xy[:, 0], xy[:, 1], c=np.where(live, V[:W], np.nan), s=900 / n, cmap="viridis",
                    marker="s", vmin=-500, vmax=500, zorder=1)
    plots.board_policy(ax, lat, [mdp.actions[int(a)] for a in policy[:W]], live=live, length=0.6, color="w",
                       width=0.004)
    on_board = [k for k in path_idx if k < W]
    if on_board:
        pts = xy[on_board]
        ax.plot(pts[:, 0], pts[:, 1], color="tab:red", lw=1.5, zorder=4)
    ax.set_title(title, fontsize=7)
    return sc


def plot_boards(solved: dict, path: Path) -> Path:
    from coilbot import plots

    fig, axes = plots.plt.subplots(2, len(solved), figsize=(3.2 * len(solved), 6.6), squeeze=False)
    sc = None
    for j, (title, (mdp, n, vi, res, s0)) in enumerate(solved.items()):
        lp, _ = greedy_path(mdp, res.policy, s0)
        op, _ = greedy_path(mdp, vi.policy, s0)
        sc = _board(axes[0, j], mdp, n, res.V, res.policy, lp, f"{title}: paper SARSA, seed 0")
        _board(axes[1, j], mdp, n, vi.V, vi.policy, op, f"{title}: value iteration")
    fig.colorbar(sc, ax=axes, shrink=0.6, label="V (x: STAY; red: greedy path from the start)")
    return plots.save(fig, path, dpi=110, tight=False)


def run_study(seeds: list[int]) -> tuple[dict, dict, list[str]]:
    """All cases (and the physics one when available): rows for the tables, boards for the figure, notes."""
    rows, solved, notes = {}, {}, []
    for case in CASES:
        mdp = case.mdp()
        row, vi, keep = study_case(case.title, mdp, case.start(), seeds, case.paper_total_steps)
        rows[case.key] = row
        solved[case.key] = (mdp, case.n, vi, keep["paper-sarsa"], mdp.state_index(case.start()))
    phys, note = physics_case()
    if phys is None:
        notes.append(note)
    else:
        title, mdp, start = phys
        row, vi, keep = study_case(title, mdp, start, seeds)
        rows["physics"] = row
        solved["4-physics"] = (mdp, 4, vi, keep["paper-sarsa"], mdp.state_index(start))
    return rows, solved, notes


def reproduce(out: Path, *, quick: bool, full: bool) -> list[Path]:
    """Run the study and write its tables and figures under ``out``; return the paths."""
    out = Path(out)
    seeds = list(range(QUICK_SEEDS if quick else SEEDS))
    rows, solved, notes = run_study(seeds)
    payload = {"episodes": EPISODES, "window": WINDOW, "gamma": GAMMA, "seeds": seeds, "cases": rows,
               "verdict": claim_verdict(rows), "notes": notes}
    return [
        write_json(out / "paper_sarsa_study.json", payload),
        write_text(out / "paper_sarsa_study.md", _markdown(rows, seeds, notes)),
        plot_curves(rows, out / "paper_learning_curves.png"),
        plot_boards(solved, out / "paper_value_policy.png"),
    ]

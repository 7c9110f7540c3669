"""The paper's SARSA study (section IV.E), re-run with many seeds and the optimal policy as yardstick.

Five cases, as the paper lists them: the 11×11 board deterministic with −5
and with −15 per transition, the 11×11 board with the slip model, and the
4×4 board deterministic and with slips (DESIGN.md: goal the centre of coil
(1, 1), +500, terminal; −500 and terminal for leaving the board; start the
centre of coil (n, n); slips 0.8 / 0.1 / 0.05 / 0.05; γ = 0.9).  Each case
runs 500 episodes (ε = exp(−3e/E), α = exp(−4e/E)) over 20 seeds (5 with
``quick``).

**Readings.**  The paper leaves two things open that change the numbers a
lot: the action set (section IV lists NE, SE, SW, NW; DESIGN.md's waypoint
MDP adds STAY) and what the "policy update window = 5" counts (the text
calls it a "time window": steps; "policy-update limit = 100" times 5 gives
the 500 episodes: episodes).  :data:`READINGS` runs every combination, and
plain SARSA (ε-greedy on the current Q) beside them, against every total
the paper publishes.  :data:`PAPER_READING` — four actions, the behaviour
policy refreshed every 5 *steps* — is the one whose case-1 total matches
the paper's 28143 (the one case the text specifies completely), and it is
the study's ``paper-sarsa``: Q-learning and Expected SARSA run on its
action set too.

Reported per case and learner:

* total time steps over the 500 episodes, mean ± sd, next to the paper's
  28143 / 26875 / 60463 / 5149 / 8544 (one run each, seed unknown);
* the learning curve (return per episode, median and 10–90 % band);
* the greedy path from the start after 200 and 500 episodes (seed 0)
  next to the optimal one from value iteration;
* the fraction of seeds whose greedy policy is optimal from the start:
  its exact value there (policy evaluation on the model) equals V*(start);
* the paper's case-2 claim (−15 per step finds the optimal path where −5
  does not) under every reading.

The physics-estimated MDP (``coilbot.mdp.physics.physics_mdp``) is
studied the same way (no readings table), its rollouts spread over the
documented rig prior (:data:`coilbot.physics.rig.DEFAULT_PRIOR`); a note
says which moves the prior made uncertain, the reason the physics row
differs from the deterministic one (or that it cannot).

Writes ``paper_sarsa_study.md`` / ``.json``, ``paper_learning_curves.png``,
``paper_value_policy.png`` (value heatmaps and greedy arrows on the board,
learned vs value iteration) and ``paper_fig14.png`` … ``paper_fig18.png``
(per case: the greedy path after episode 200 and after the last episode,
and the return per episode, as the paper's Figs. 14–18).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coilbot.experiments import md_table
from coilbot.files import write_json, write_text
from coilbot.layout import WAYPOINT_ACTIONS, Lattice
from coilbot.mdp.builders import OFF, paper_goal, paper_start, waypoint_mdp
from coilbot.mdp.model import TabularMDP
from coilbot.mdp.policy import greedy_from_q, greedy_path
from coilbot.planning import evaluate_exact, value_iteration
from coilbot.tabular import expected_sarsa, paper_alpha, paper_epsilon, paper_sarsa, q_learning, sarsa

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
    figure: int | None = None
    short: str = ""

    def mdp(self) -> TabularMDP:
        """The case's waypoint MDP."""
        return waypoint_mdp(self.n, self.case, step_reward=self.step_reward, gamma=GAMMA)

    def start(self) -> int:
        """The paper's start waypoint on this board."""
        return Lattice(self.n).waypoint_number(*paper_start(self.n))


CASES = (
    Case("11-det-5", "11x11 deterministic, -5 per transition (case 1)", 11, "deterministic", -5.0, 28143, 14,
         "11x11 det. -5 (case 1)"),
    Case("11-det-15", "11x11 deterministic, -15 per transition (case 2)", 11, "deterministic", -15.0, 26875, 15,
         "11x11 det. -15 (case 2)"),
    Case("11-stoch", "11x11 stochastic, -5 per transition", 11, "stochastic", -5.0, 60463, 16, "11x11 stoch."),
    Case("4-det", "4x4 deterministic, -5 per transition", 4, "deterministic", -5.0, 5149, 17, "4x4 det."),
    Case("4-stoch", "4x4 stochastic, -5 per transition", 4, "stochastic", -5.0, 8544, 18, "4x4 stoch."),
)


def with_actions(mdp: TabularMDP, actions: int) -> TabularMDP:
    """The waypoint MDP with 5 actions (as built) or the paper's 4 (NE, SE, SW, NW: STAY removed)."""
    return mdp if actions == 5 else mdp.without_action("STAY")


@dataclass(frozen=True)
class Reading:
    """One reading of the paper's SARSA: its action set and what the policy-update window counts.

    ``window=None`` is plain SARSA: ε-greedy on the current Q, no frozen table.
    """

    label: str
    actions: int
    window: int | None
    unit: str = "steps"

    def model(self, mdp: TabularMDP) -> TabularMDP:
        """The waypoint MDP with this reading's actions."""
        return with_actions(mdp, self.actions)

    def run(self, model: TabularMDP, **kw):
        """Learn on ``model`` under this reading: plain SARSA without a window, else paper-SARSA."""
        if self.window is None:
            return sarsa(model, alpha=paper_alpha(), epsilon=paper_epsilon(), **kw)
        return paper_sarsa(model, window=self.window, window_unit=self.unit, **kw)


READINGS = tuple(
    Reading(f"{a} actions, " + (f"W = {w} {u[:-1] if w == 1 else u}" if w else "plain SARSA"), a, w, u)
    for a in (4, 5) for w, u in ((5, "steps"), (1, "steps"), (5, "episodes"), (None, "steps"))
)
#: The reading that matches the paper: its four actions, the behaviour policy refreshed every 5 steps.
PAPER_READING = READINGS[0]
#: DESIGN.md's earlier default: five actions, refreshed every 5 episodes.
DESIGN_READING = next(r for r in READINGS if r.actions == 5 and r.unit == "episodes")


def _q(model, **kw):
    return q_learning(model, alpha=paper_alpha(), epsilon=paper_epsilon(), **kw)


def _expected(model, **kw):
    return expected_sarsa(model, alpha=paper_alpha(), epsilon=paper_epsilon(), **kw)


#: The learners of the main tables, all on the paper reading's action set.
LEARNERS = {"paper-sarsa": PAPER_READING.run, "q-learning": _q, "expected-sarsa": _expected}


def physics_case():
    """(title, mdp, start label) of the physics-estimated MDP under the rig prior, and a note on what it changed.

    The rollouts spread over :data:`coilbot.physics.rig.DEFAULT_PRIOR` (gap,
    friction, coil currents, moment, start); the note says which moves that
    made uncertain, or that none did and why the row then repeats the
    deterministic one.
    """
    from coilbot.mdp.physics import physics_mdp
    from coilbot.physics.rig import DEFAULT_PRIOR, Rig

    n = 4
    est = physics_mdp(n, step_reward=-5.0, gamma=GAMMA, rig=Rig(), prior=DEFAULT_PRIOR)
    return ("4x4 physics-estimated MDP (rig prior)", est.mdp, Lattice(n).waypoint_number(*paper_start(n))), \
        prior_note(est.outcomes, DEFAULT_PRIOR)


def prior_note(outcomes, prior) -> str:
    """One sentence on how far the rig ``prior`` moved the physics MDP (its ``outcomes``) from the deterministic one."""
    p, sim = outcomes.probabilities, outcomes.simulated
    best = np.where(sim, p.max(axis=2), np.inf)
    uncertain = int(np.sum(best < 1))
    head = (f"Physics row: transition probabilities from {int(outcomes.trials[sim].max())} rollouts per move under the "
            f"rig prior (gap +-{prior.gap_spread * 1e3:g} mm, kinetic friction {prior.kinetic_friction[0]:g}-"
            f"{prior.kinetic_friction[1]:g}, static {prior.static_friction[0]:g}-{prior.static_friction[1]:g}, "
            f"{prior.current_sigma:.0%} coil currents, {prior.moment_sigma:.0%} moment, "
            f"{prior.start_sigma * 1e3:g} mm start; coilbot.physics.rig.DEFAULT_PRIOR).")
    if uncertain == 0:
        return (f"{head} Every one of the {int(sim.sum())} moves still ended on its target in every rollout "
                "(p = 1.000), so the physics row repeats the deterministic row: the coil patterns are robust to "
                "the whole prior, and the physics gives no reason for the paper's slip model at these spreads.")
    s, a = np.unravel_index(np.argmin(best), best.shape)
    lat = outcomes.lattice
    dist = outcomes.distribution(*lat.waypoint_point(int(s) + 1), WAYPOINT_ACTIONS[a])
    where = ", ".join(f"{'off' if pt is None else lat.waypoint_number(*pt)}: {q:.3f}" for pt, q in dist)
    return (f"{head} {uncertain} of {int(sim.sum())} moves have p < 1 (worst: {WAYPOINT_ACTIONS[a]} from state "
            f"{int(s) + 1}, outcomes {where}), so the physics row differs from the deterministic one for that reason.")


def _learner_stats(model: TabularMDP, vi, s0: int, runs, opt_len: int, opt_return: float | None) -> dict:
    """Totals, curves and greedy-policy quality of one learner's runs (plain JSON types).

    ``opt_len`` is the optimal path's length in states, ``opt_return`` the
    optimal policy's expected undiscounted return from the start (None when
    it has none).
    """
    totals = np.array([r.total_steps for r in runs], dtype=float)
    R = np.array([r.returns for r in runs])
    stats = {
        "total_steps": [int(t) for t in totals],
        "total_steps_mean": float(totals.mean()),
        "total_steps_sd": float(totals.std(ddof=1)) if len(totals) > 1 else 0.0,
        "curve_median": [float(x) for x in np.median(R, axis=0)],
        "curve_p10": [float(x) for x in np.percentile(R, 10, axis=0)],
        "curve_p90": [float(x) for x in np.percentile(R, 90, axis=0)],
        "seed0_returns": [float(x) for x in R[0]],
        # The paper's Figs. 14-18 (ii) show "the last episode": did its actual path score as the optimal policy?
        "last_episode_optimal": None if opt_return is None else float(np.mean(R[:, -1] >= opt_return - 1e-9)),
        "last_episode_length_median": float(np.median([r.lengths[-1] for r in runs])),
    }
    for ep in SNAPSHOTS:
        qs = [start_quality(model, greedy_from_q(r.snapshots[ep], model.terminal, tol=0.0)[0], s0,
                            float(vi.V[s0]), opt_len - 1) for r in runs]
        stats[f"optimal_from_start_{ep}"] = float(np.mean([q["optimal_from_start"] for q in qs]))
        stats[f"value_loss_median_{ep}"] = float(np.median([q["value_loss"] for q in qs]))
        stats[f"optimal_path_{ep}"] = float(np.mean([q["optimal_path"] for q in qs]))
        stats[f"reaches_goal_{ep}"] = float(np.mean([q["reaches_goal"] for q in qs]))
        path, ends = qs[0]["path"], model.terminal[qs[0]["path"][-1]]
        stats[f"seed0_path_{ep}"] = [model.states[k] for k in path] + ([] if ends else ["..."])
    return stats


def study_case(title: str, mdp: TabularMDP, start_label, seeds: list[int], paper_total=None,
               readings=READINGS) -> tuple[dict, dict]:
    """Run every learner and every reading on one case.

    Returns
    -------
    row : dict
        Plain JSON numbers: the optimal path and value (on the paper
        reading's action set), and ``learners``: stats per learner name and
        per reading label.
    keep : dict
        Name -> (model, value iteration on it, seed-0 LearnResult).
    """
    models = {a: with_actions(mdp, a) for a in {PAPER_READING.actions, *(r.actions for r in readings)}}
    vis = {a: value_iteration(m) for a, m in models.items()}
    s0 = mdp.state_index(start_label)
    base, vi = models[PAPER_READING.actions], vis[PAPER_READING.actions]
    opt_path, _ = greedy_path(base, vi.policy, s0)
    row = {
        "title": title, "start": start_label, "n_states": mdp.n_states, "paper_total_steps": paper_total,
        "actions": list(base.actions),
        "optimal_value_start": float(vi.V[s0]),
        "optimal_return_start": _undiscounted(base, vi.policy, s0),
        "optimal_path": [mdp.states[k] for k in opt_path],
        "learners": {},
    }
    jobs = [(name, PAPER_READING.actions, fn) for name, fn in LEARNERS.items()]
    jobs += [(r.label, r.actions, r.run) for r in readings if r != PAPER_READING]
    keep = {}
    kw = dict(episodes=EPISODES, seeds=seeds, start=start_label, snapshots=SNAPSHOTS)
    for name, a, fn in jobs:
        runs = fn(models[a], **kw)
        row["learners"][name] = _learner_stats(models[a], vis[a], s0, runs, len(opt_path), row["optimal_return_start"])
        keep[name] = (models[a], vis[a], runs[0])
    if PAPER_READING in readings:
        row["learners"][PAPER_READING.label] = row["learners"]["paper-sarsa"]
    return row, keep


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
        outcome reaches the goal in ``optimal_moves``), ``reaches_goal``
        (that path ends in a terminal state other than ``"off"``: leaving
        the board is not reaching the goal), and that ``path`` (state
        indices).
    """
    value = float(evaluate_exact(model, policy).V[s0])
    path, ended = greedy_path(model, policy, s0)
    reached = bool(ended and model.states[path[-1]] != OFF)
    return {"optimal_from_start": value >= v_star - VALUE_TOL * max(1.0, abs(v_star)), "value_loss": v_star - value,
            "optimal_path": bool(reached and len(path) == optimal_moves + 1), "reaches_goal": reached,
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


def claim_numbers(rows: dict, learner: str = "paper-sarsa") -> tuple[float, float, str]:
    """Optimal-from-start fractions after 500 episodes with −5 and −15, and whether the claim holds.

    The paper's claim: −15 per step finds the optimal path where −5 does not.
    ``"holds"``: −15 better and −5 optimal in under half the seeds, −15 in at
    least half; ``"holds only as a tendency"``: −15 better; else ``"does not hold"``.
    """
    a = rows["11-det-5"]["learners"][learner]["optimal_from_start_500"]
    b = rows["11-det-15"]["learners"][learner]["optimal_from_start_500"]
    if b > a and a < 0.5 <= b:
        return a, b, "holds"
    return a, b, "holds only as a tendency" if b > a else "does not hold"


def claim_verdict(rows: dict, learner: str = "paper-sarsa") -> str:
    """The claim's verdict for one learner, as a sentence."""
    a, b, verdict = claim_numbers(rows, learner)
    return (f"Paper's claim (-15 per step finds the optimal path where -5 does not) {verdict} for {learner}: after "
            f"500 episodes the greedy policy is optimal from the start in {a:.0%} of seeds with -5 and {b:.0%} "
            "with -15.")


def readings_table(rows: dict) -> list[dict]:
    """Per reading: total steps against every published total, and the case-2 claim (plain JSON)."""
    out = []
    for r in READINGS:
        cells = {}
        for key, row in rows.items():
            st = row["learners"].get(r.label)
            if st is None or row["paper_total_steps"] is None:
                continue
            mean, sd = st["total_steps_mean"], st["total_steps_sd"]
            cells[key] = {"mean": mean, "sd": sd, "paper": row["paper_total_steps"],
                          "z": (row["paper_total_steps"] - mean) / sd if sd > 0 else None,
                          "ratio": row["paper_total_steps"] / mean}
        entry = {"reading": r.label, "actions": r.actions, "window": r.window,
                 "window_unit": r.unit if r.window else None, "paper_reading": r == PAPER_READING, "totals": cells}
        if {"11-det-5", "11-det-15"} <= rows.keys():
            a, b, verdict = claim_numbers(rows, r.label)
            one, two = (rows[k]["learners"][r.label] for k in ("11-det-5", "11-det-15"))
            entry["claim"] = {
                "optimal_from_start_minus5": a, "optimal_from_start_minus15": b, "verdict": verdict,
                "reaches_goal_minus5": one["reaches_goal_500"], "reaches_goal_minus15": two["reaches_goal_500"],
                "last_episode_optimal_minus5": one["last_episode_optimal"],
                "last_episode_optimal_minus15": two["last_episode_optimal"],
            }
        out.append(entry)
    return out


# -- writing --------------------------------------------------------------------------------------


def _readings_markdown(rows: dict, table: list[dict]) -> list[str]:
    cases = [c for c in CASES if c.key in rows]
    keys = [c.key for c in cases]
    lines = [
        "## Readings of the paper's SARSA against every published total",
        "",
        "Total time steps over 500 episodes, mean +- sd over seeds; z = (paper - mean) / sd, how many of our "
        "seed-to-seed sds the paper's single run lies from our mean. Claim: greedy policy optimal from the start "
        "after 500 episodes with -5 / with -15 (greedy path reaches the goal; last episode as good as the "
        "optimal policy: -5 / -15 each), and the verdict. "
        f"'{PAPER_READING.label}' is the reproduction's default (paper-sarsa above); '{DESIGN_READING.label}' was "
        "DESIGN.md's.",
        "",
    ]
    body = []
    for e in table:
        cells = []
        for k in keys:
            c = e["totals"].get(k)
            z = "-" if c is None or c["z"] is None else f"{c['z']:+.1f}"
            cells.append("-" if c is None else f"{c['mean']:.0f} +- {c['sd']:.0f} (z {z})")
        cl = e.get("claim")
        claim = "-" if cl is None else (
            f"{cl['optimal_from_start_minus5']:.0%} / {cl['optimal_from_start_minus15']:.0%} "
            f"(reaches {cl['reaches_goal_minus5']:.0%} / {cl['reaches_goal_minus15']:.0%}; last episode "
            f"{cl['last_episode_optimal_minus5']:.0%} / {cl['last_episode_optimal_minus15']:.0%}): {cl['verdict']}")
        body.append([("**" + e["reading"] + "**") if e["paper_reading"] else e["reading"], *cells, claim])
    header = ["reading", *[f"{c.short} (paper {c.paper_total_steps})" for c in cases], "case-2 claim"]
    lines.append(md_table(header, body, align="l" + "r" * len(keys) + "l"))
    return lines + [""]


def _totals_markdown(rows: dict) -> list[str]:
    L = list(LEARNERS)
    totals = []
    for row in rows.values():
        cells = [f"{row['learners'][n]['total_steps_mean']:.0f} +- "
                 f"{row['learners'][n]['total_steps_sd']:.0f}" for n in L]
        totals.append([row["title"], row["paper_total_steps"] or "-", *cells])
    return ["## Total time steps over 500 episodes (mean +- sd over seeds)", "",
            md_table(["case", "paper (one run)", *L], totals, align="lr" + "r" * len(L)), ""]


def _snapshot_markdown(rows: dict, ep: int) -> list[str]:
    L = list(LEARNERS)
    lines = [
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
    return lines


def _markdown(rows: dict, seeds: list[int], notes: list[str], table: list[dict]) -> str:
    lines = [
        "# The paper's SARSA study, re-run (paper section IV.E)",
        "",
        f"{EPISODES} episodes per run, {len(seeds)} seeds (0..{len(seeds) - 1}); gamma = {GAMMA}; "
        "epsilon = exp(-3e/E), alpha = exp(-4e/E) for every learner; +500 goal (centre of coil (1,1)), "
        f"-500 off the board, start at the centre of coil (n,n). paper-sarsa is the paper reading "
        f"({PAPER_READING.label}); Q-learning and Expected SARSA use its {PAPER_READING.actions} actions.",
        "",
        *_totals_markdown(rows),
        *_readings_markdown(rows, table),
    ]
    for ep in SNAPSHOTS:
        lines += _snapshot_markdown(rows, ep)
    lines += ["", "## Greedy paths from the start (seed 0, most likely successors; '...' = cycles)", ""]
    for row in rows.values():
        lines.append(f"**{row['title']}**  ")
        lines.append(f"value iteration: {' '.join(map(str, row['optimal_path']))}  ")
        for n in LEARNERS:
            for ep in SNAPSHOTS:
                p = row["learners"][n][f"seed0_path_{ep}"]
                lines.append(f"{n} after {ep}: {' '.join(map(str, p))}  ")
        lines.append("")
    lines += ["## Verdict", "", claim_verdict(rows), ""]
    lines += [
        "Notes on the setup:",
        "",
        "- The paper gives 'policy update window = 5' and 'policy-update limit = 100' without units; 100 x 5 = 500 "
        "is its episode count (episodes), while the text calls it a 'time window' (steps). The totals decide: "
        "with four actions and W counted in steps, case 1 matches the paper's 28143; counted in episodes the "
        "frozen table repeats its mistakes for whole episodes and the totals are 2-4 times the paper's.",
        "- DESIGN.md's waypoint MDP has a fifth action, STAY; a frozen greedy table that says STAY keeps the robot "
        "in place until exploration moves it, which lengthens episodes.",
        "- An episode ends at the goal, off the board, or after 10000 steps (the paper states no cap; "
        "capped episodes are rare here).",
        "- The paper's totals come from one run each with an unknown seed; compare them with the spread, "
        "not just the mean. The stochastic cases use DESIGN.md's slip model (the paper's Figs. 12-13 with its "
        "transition probabilities did not survive the text extraction).",
        "",
    ]
    lines += [f"Note: {n}" for n in notes]
    lines += ["", "Figures: paper_learning_curves.png (median and 10-90 % band of the return per episode), "
              "paper_value_policy.png (V and greedy arrows of the paper's SARSA, seed 0, after 500 episodes, vs value "
              "iteration; x marks STAY, the red line the greedy path from the start), paper_fig14.png .. "
              "paper_fig18.png (per case: greedy path after episode 200 and after the last episode, seed 0, and "
              "the return per episode, as the paper's Figs. 14-18)."]
    return "\n".join(lines) + "\n"


def plot_curves(rows: dict, path: Path) -> Path:
    """The learning curves of every case in a grid at page width, on one return scale."""
    import textwrap

    from coilbot import plots

    fig, axes = plots.panel_grid(len(rows), ncols=3, sharey=True, sharex=True)
    x = np.arange(1, EPISODES + 1)
    for k, (ax, row) in enumerate(zip(axes, rows.values())):
        for name, color in zip(LEARNERS, ("tab:blue", "tab:orange", "tab:green")):
            st = row["learners"][name]
            ax.plot(x, _smooth(st["curve_median"]), color=color, lw=1, label=name)
            ax.fill_between(x, _smooth(st["curve_p10"]), _smooth(st["curve_p90"]), color=color, alpha=0.15, lw=0)
        if row["optimal_return_start"] is not None:
            ax.axhline(row["optimal_return_start"], color="k", ls="--", lw=0.8, label="optimal policy's return")
        ax.set_title(textwrap.fill(row["title"], 40), fontsize=7)
        ax.tick_params(labelsize=7)
        ax.set_ylim(-1200, 600)
        if k % 3 == 0:
            ax.set_ylabel("return per episode", fontsize=7)
        if k >= len(rows) - 3:
            ax.set_xlabel("episode", fontsize=7)
            ax.xaxis.set_tick_params(labelbottom=True)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=7, frameon=False)
    fig.suptitle("median and 10-90 % band over seeds, 10-episode running mean", fontsize=8)
    return plots.save(fig, path, dpi=150, tight=False)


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
    _draw_path(ax, lat, path_idx, color="tab:red", lw=1.5)
    if len(path_idx):
        plots.mark_start_goal(ax, lat, mdp.states[path_idx[0]], lat.waypoint_number(*paper_goal(n)))
    ax.set_title(title, fontsize=7)
    return sc


def _draw_path(ax, lat: Lattice, path_idx, **style) -> None:
    """A path of state indices (waypoints 0..W-1; "off" and later indices skipped) as a line on the board."""
    from coilbot import plots

    on_board = [k for k in path_idx if k < lat.n_waypoints]
    if on_board:
        pts = plots.board_xy(lat, [lat.waypoints[k] for k in on_board])
        ax.plot(pts[:, 0], pts[:, 1], zorder=4, **style)


def plot_boards(solved: dict, path: Path) -> Path:
    """Plot each case's values (top) and greedy paths (bottom) on the board and save to ``path``."""
    from coilbot import plots

    fig, axes = plots.plt.subplots(2, len(solved), figsize=(3.2 * len(solved), 6.6), squeeze=False)
    sc = None
    for j, (title, (mdp, n, vi, res, s0)) in enumerate(solved.items()):
        lp, _ = greedy_path(mdp, res.policy, s0)
        op, _ = greedy_path(mdp, vi.policy, s0)
        sc = _board(axes[0, j], mdp, n, res.V, res.policy, lp, f"{title}: paper SARSA, seed 0")
        _board(axes[1, j], mdp, n, vi.V, vi.policy, op, f"{title}: value iteration")
    fig.colorbar(sc, ax=axes, shrink=0.6, label="V (expected return); x: STAY, red: greedy path from the start")
    return plots.save(fig, path, dpi=110, tight=False)


def plot_case_figure(case: Case, row: dict, solved, path: Path) -> Path:
    """The paper's Figs. 14-18 for one case: greedy path after episode 200 and 500 (seed 0), return per episode."""
    from coilbot import plots

    mdp, n, vi, res, s0 = solved
    lat = Lattice(n)
    opt, _ = greedy_path(mdp, vi.policy, s0)
    fig, axes = plots.plt.subplots(1, 3, figsize=(13, 4.2), gridspec_kw={"width_ratios": [1, 1, 1.4]})
    for ax, ep, tag in zip(axes[:2], SNAPSHOTS, ("(i) at episode 200", "(ii) at the last episode")):
        pol = greedy_from_q(res.snapshots[ep], mdp.terminal, tol=0.0)[0]
        learned, reached = greedy_path(mdp, pol, s0)
        plots.board_axes(ax, lat, ticks=False)
        _draw_path(ax, lat, opt, color="0.4", lw=1.2, ls="--", label=f"optimal ({len(opt) - 1} moves)")
        end = f"{len(learned) - 1} moves" if reached else "cycles"
        _draw_path(ax, lat, learned, color="tab:red", lw=1.8, label=f"greedy, seed 0 ({end})")
        plots.mark_start_goal(ax, lat, mdp.states[s0], lat.waypoint_number(*paper_goal(n)))
        ax.legend(fontsize=7, loc="lower left")
        ax.set_title(tag, fontsize=9)
    st = row["learners"]["paper-sarsa"]
    x = np.arange(1, EPISODES + 1)
    ax = axes[2]
    ax.plot(x, st["seed0_returns"], color="tab:blue", lw=0.5, alpha=0.6, label="seed 0 (the paper plots one run)")
    ax.plot(x, _smooth(st["curve_median"]), color="k", lw=1.2, label="median over seeds (10-episode mean)")
    if row["optimal_return_start"] is not None:
        ax.axhline(row["optimal_return_start"], color="tab:green", ls="--", lw=0.8, label="optimal return")
    ax.set_xlabel("episode")
    ax.set_ylabel("total reward per episode")
    ax.set_title("(iii) total reward vs episode", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Fig. {case.figure}: {case.title} ({PAPER_READING.label})", fontsize=10)
    fig.tight_layout()
    return plots.save(fig, path, dpi=100, tight=False)


def run_study(seeds: list[int]) -> tuple[dict, dict, list[str]]:
    """All cases (and the physics one when available): rows for the tables, boards for the figure, notes."""
    rows, solved, notes = {}, {}, []
    for case in CASES:
        row, keep = study_case(case.title, case.mdp(), case.start(), seeds, case.paper_total_steps)
        rows[case.key] = row
        model, vi, res = keep["paper-sarsa"]
        solved[case.key] = (model, case.n, vi, res, model.state_index(case.start()))
    phys, note = physics_case()
    if note:
        notes.append(note)
    if phys is not None:
        title, mdp, start = phys
        row, keep = study_case(title, mdp, start, seeds, readings=())
        rows["physics"] = row
        model, vi, res = keep["paper-sarsa"]
        solved["4-physics"] = (model, 4, vi, res, model.state_index(start))
    return rows, solved, notes


def run_seeds(quick: bool) -> list[int]:
    """The SARSA seeds of the study (recorded in ``results/run.json``)."""
    return list(range(QUICK_SEEDS if quick else SEEDS))


def reproduce(out: Path, *, quick: bool, full: bool) -> list[Path]:
    """Run the study and write its tables and figures under ``out``; return the paths."""
    out = Path(out)
    seeds = run_seeds(quick)
    rows, solved, notes = run_study(seeds)
    table = readings_table(rows)
    payload = {"episodes": EPISODES, "window": WINDOW, "gamma": GAMMA, "seeds": seeds,
               "paper_reading": PAPER_READING.label, "cases": rows, "readings": table,
               "verdict": claim_verdict(rows), "notes": notes}
    written = [
        write_json(out / "paper_sarsa_study.json", payload),
        write_text(out / "paper_sarsa_study.md", _markdown(rows, seeds, notes, table)),
        plot_curves(rows, out / "paper_learning_curves.png"),
        plot_boards(solved, out / "paper_value_policy.png"),
    ]
    for case in CASES:
        if case.figure is not None and case.key in rows:
            written.append(plot_case_figure(case, rows[case.key], solved[case.key],
                                            out / f"paper_fig{case.figure}.png"))
    return written

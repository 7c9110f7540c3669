"""The paper's figures the other steps do not draw, and the numbers behind them.

Writes under ``out``:

* ``paper_fig01_coil_states.png`` — Fig. 1(iv) style: the coil currents of
  every phase of a centre → corner move, of the nine-coil pattern, of a
  corner → centre move and of the two holds (red attracts, blue repels,
  fraction of full current written in each coil);
* ``paper_nine_coils.md`` / ``.json`` — the paper's claim that a centre →
  corner move needs "all nine neighbouring coils" (section II.A), tested in
  the simulator: the target corner's four coils against all nine, in one
  step (every coil switched at once, as a figure of coil states reads) and
  staged (coilbot's pull → ramp → hold), over noisy rollouts: success
  within 0.5 mm, final error, lift and tipping margins;
* ``paper_fig05_cliff.png`` — Fig. 5: cliff walking, SARSA against
  Q-learning (ε = 0.1, α = 0.5): their greedy paths and the return per
  episode (Sutton & Barto Example 6.6, Fig. 6.4);
* ``paper_fig07_td_alpha.png`` — Fig. 7(ii): interim (first 100 episodes)
  and asymptotic return per episode of SARSA, Expected SARSA and
  Q-learning against α on cliff walking (Sutton & Barto Fig. 6.3);
* ``paper_fig09_views.png`` — Fig. 9: (i) a simulated camera frame
  (:class:`~coilbot.hardware.camera.SimulatedCamera`), (ii) the 112×112
  observation of the pixel simulator
  (:class:`~coilbot.envs.rendering.BoardRenderer`), (iii) the magnetic
  potential of the energised coils
  (:func:`~coilbot.physics.simulator.potential_map`);
* ``paper_figures.md`` / ``.json`` — the cliff-walking numbers and an
  index of the paper's figures: which file under ``results/`` shows each.

Figs. 2(ii) (the planned path with simulated deviation) and 14–18 (per SARSA
case) are drawn by the ``physics`` and ``paper`` steps (``physics_path.png``,
``paper_fig14.png`` … ``paper_fig18.png``); Fig. 11 (the paper's DQN curve)
by the DQN step when it runs the paper's configuration.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coilbot.actuation import DEFAULT_PARAMS, neighbourhood_pattern, pattern_for_move, verify_pattern
from coilbot.experiments import md_table
from coilbot.files import write_json, write_text
from coilbot.layout import CoilArray
from coilbot.mdp import examples
from coilbot.mdp.policy import greedy_path
from coilbot.physics.simulator import NOMINAL_NOISE, Simulator
from coilbot.planning.shortest_path import shortest_path
from coilbot.tabular import constant, expected_sarsa, q_learning, sarsa

BOARD = 11
MM = 1e3
#: The interior move of the coil-state figure and the nine-coil study: centre of coil (6, 6) to its NE corner.
CENTRE, MOVE = (11, 11), "NE"
#: (label, coils, staged, push): the centre -> corner variants the nine-coil study compares.
NINE_COIL_VARIANTS = (
    ("4 coils, staged (coilbot's pattern)", 4, True, 0.0),
    ("4 coils, one step", 4, False, 0.0),
    ("9 coils, one step, far five attract at 1.0", 9, False, 1.0),
    ("9 coils, one step, far five attract at 0.6", 9, False, 0.6),
    ("9 coils, staged, far five attract at 0.3", 9, True, 0.3),
    ("9 coils, staged, far five attract at 1.0", 9, True, 1.0),
)
#: Cliff walking as Sutton & Barto run it (Example 6.6).
CLIFF_EPSILON, CLIFF_ALPHA, CLIFF_EPISODES = 0.1, 0.5, 500
CLIFF_ALPHAS = tuple(round(0.1 * k, 1) for k in range(1, 11))
CLIFF_LEARNERS = {"SARSA": sarsa, "Expected SARSA": expected_sarsa, "Q-learning": q_learning}
INTERIM_EPISODES = 100

#: The paper's figures and where results/ shows each (file names relative to the results folder).
FIGURE_INDEX = (
    ("Fig. 1(iii)", "workspace seen by the camera", "paper_fig09_views.png (panel i)"),
    ("Fig. 1(iv)", "coil actuation states of each move", "paper_fig01_coil_states.png"),
    ("Fig. 2(i)", "planned path 138 -> 85", "planning_paths.png"),
    ("Fig. 2(ii)", "planned path with the robot's actual (simulated) deviation", "physics_path.png"),
    ("Fig. 3(iii)", "MDP solution: an action per state", "planning_policy.png"),
    ("Fig. 5", "cliff walking: SARSA vs Q-learning", "paper_fig05_cliff.png"),
    ("Fig. 7(ii)", "TD learners against the step size", "paper_fig07_td_alpha.png"),
    ("Fig. 9", "camera frame, observation, potentials", "paper_fig09_views.png"),
    ("Fig. 11", "the paper's DQN: rewards and steps over 3000 episodes", "not drawn here (the DQN step)"),
    ("Figs. 14-18", "per SARSA case: episode 200, last episode, total reward", "paper_fig14.png .. paper_fig18.png"),
)


# -- the nine-coil claim -----------------------------------------------------------------------------


def nine_coil_rows(sim: Simulator, *, rollouts: int, seed: int = 0) -> list[dict]:
    """Every variant of :data:`NINE_COIL_VARIANTS` verified over noisy rollouts (same seed for each)."""
    rows = []
    for label, coils, staged, push in NINE_COIL_VARIANTS:
        pat = neighbourhood_pattern(sim.coils, CENTRE, MOVE, coils=coils, staged=staged, push=push)
        rep = verify_pattern(sim, pat, rollouts=rollouts, seed=seed)
        d = rep.as_dict()
        d.update(variant=label, coils=coils, staged=staged, push=push, pattern=pat.as_dict())
        rows.append(d)
    return rows


def coils_needed(rows: list[dict]) -> int | None:
    """4 when a four-coil variant meets the bar, else 9 when a nine-coil one does, else None."""
    for k in (4, 9):
        if any(r["meets_bar"] for r in rows if r["coils"] == k):
            return k
    return None


def nine_coil_verdict(rows: list[dict]) -> str:
    """Whether four coils suffice or nine are needed, from the variants' numbers, as a sentence."""
    four = [r for r in rows if r["coils"] == 4]
    nine = [r for r in rows if r["coils"] == 9]
    best4 = max(four, key=lambda r: (r["meets_bar"], r["success_rate"]))
    best9 = max(nine, key=lambda r: (r["meets_bar"], r["success_rate"]))
    one4 = next(r for r in four if not r["staged"])
    one9 = max((r for r in nine if not r["staged"]), key=lambda r: r["success_rate"])
    if best4["meets_bar"]:
        head = (f"Four coils suffice: '{best4['variant']}' reaches the corner in {best4['success_rate']:.1%} of "
                f"rollouts, pressed to the glass and never tipping; nine are not needed.")
    elif best9["meets_bar"]:
        head = f"Nine coils are needed: only '{best9['variant']}' meets the bar."
    else:
        head = "Neither four nor nine coils meet the bar."
    return (f"{head} Switched in one step, nine coils beat four ({one9['success_rate']:.0%} against "
            f"{one4['success_rate']:.0%} success) but the magnet lifts (net up to {one9['worst_lift'] * MM:.1f} mN) "
            f"and tips in {one9['tipped_rate']:.0%} of rollouts; staged, the far five add nothing to success and "
            "only shrink the margins (less pressing force, more tipping torque as their push grows).")


def _nine_markdown(rows: list[dict], rollouts: int) -> str:
    body = []
    for r in rows:
        tip = r["worst_torque_ratio"]
        body.append([r["variant"], f"{r['success_rate']:.3f}", f"{r['median_error'] * MM:.3f}",
                     f"{r['p99_error'] * MM:.3f}", f"{-r['worst_lift'] * MM:+.3f}", f"{r['lifted_rate']:.2f}",
                     f"{tip:.2f}" if isinstance(tip, float) else "lifted", f"{r['tipped_rate']:.2f}",
                     f"{r['duration']:.2f}", "yes" if r["meets_bar"] else "no"])
    return "\n".join([
        "# Centre -> corner: four coils or all nine? (paper section II.A, Fig. 1(iv)(c))",
        "",
        f"Move {MOVE} from the centre of coil (6, 6) on the {BOARD}x{BOARD} board, {rollouts} noisy rollouts per "
        "variant (start offset 0.2 mm per axis, 5 % per-coil current, 5 % moment; the same draws for each).",
        "The four coils are the robot's and the three others around the target corner (repelling); the nine add "
        "the five on the far side of the robot's coil, attracting at the given fraction of full current (outside "
        "an attracting coil the field points against the moment: they push the robot toward the corner). One "
        "step: every coil at its final current for the whole move; staged: pull -> ramp -> hold, the far five "
        "off for the hold.",
        "",
        "Pressing margin: smallest weight - F_z over all rollouts (positive: pressed to the glass). Tip: largest "
        "|tau_xy| / ((weight - F_z) radius); the disc tips about its rim above 1.",
        "",
        md_table(["variant", "success", "median err (mm)", "p99 err (mm)", "pressing margin (mN)", "lifted",
                  "tip", "tipped", "duration (s)", "meets bar"], body, align="l" + "r" * 9),
        "",
        nine_coil_verdict(rows),
    ]) + "\n"


def _coil_panel(ax, pattern, phase: int, window: tuple[int, int], n: int, title: str) -> None:
    """One phase of a pattern on a coil window: colour = fraction of full current, number written in."""
    from coilbot import plots

    (i0, j0), size = window, 3 if pattern.start[0] % 2 else 4
    grid = pattern.as_grid(n)[phase][i0 - 1:i0 - 1 + size, j0 - 1:j0 - 1 + size] / DEFAULT_PARAMS.current
    plots.value_heatmap(ax, grid, title=title, fmt="{:+.2f}", cmap="RdBu_r", clim=(-1, 1))
    ax.set_xticks([])
    ax.set_yticks([])
    for (r, c), mark in ((pattern.start, "o"), (pattern.target, "*")):
        ax.plot((c + 1) / 2 - j0, (r + 1) / 2 - i0, mark, color="k", ms=9, mfc="none" if mark == "o" else "k")


def plot_coil_states(n: int, path: Path) -> Path:
    """Fig. 1(iv): the coil states of each phase of every kind of interior move."""
    from coilbot import plots

    arr = CoilArray(n)
    corner = arr.lattice.step(*CENTRE, MOVE)
    moves = [
        ("(c) centre -> corner", pattern_for_move(arr, CENTRE, MOVE)),
        ("(c) nine coils, one step", neighbourhood_pattern(arr, CENTRE, MOVE, coils=9, staged=False, push=1.0)),
        ("(d) corner -> centre", pattern_for_move(arr, corner, "SW")),
        ("hold at a centre", pattern_for_move(arr, CENTRE, "STAY")),
        ("hold at a corner", pattern_for_move(arr, corner, "STAY")),
    ]
    cols = max(len(p.durations) for _, p in moves)
    fig, axes = plots.plt.subplots(len(moves), cols, figsize=(1.9 * cols, 2.0 * len(moves)), squeeze=False)
    for row, (name, pat) in zip(axes, moves):
        r, c = pat.start
        # the window's top-left coil: 3x3 round a centre, 4x4 round a corner
        i0 = (r + 1) // 2 - 1 if r % 2 else r // 2 - 1
        j0 = (c + 1) // 2 - 1 if c % 2 else c // 2 - 1
        for k, ax in enumerate(row):
            if k >= len(pat.durations):
                ax.axis("off")
                continue
            _coil_panel(ax, pat, k, (i0, j0), n, f"{pat.phase_names[k]}\n{pat.durations[k]:.2f} s")
            ax.title.set_fontsize(6)
        row[0].set_ylabel(name, fontsize=8)
    fig.suptitle("Coil states per phase (fraction of full current; red attracts, blue repels; o start, * target)",
                 fontsize=9)
    fig.tight_layout()
    return plots.save(fig, path, dpi=100, tight=False)


# -- cliff walking (Figs. 5 and 7) -------------------------------------------------------------------


def cliff_curves(runs: int) -> dict:
    """SARSA and Q-learning at ε = 0.1, α = 0.5: mean return per episode and seed 0's greedy path."""
    mdp = examples.cliff_walking()
    out = {}
    for name in ("SARSA", "Q-learning"):
        res = CLIFF_LEARNERS[name](mdp, episodes=CLIFF_EPISODES, alpha=CLIFF_ALPHA, epsilon=CLIFF_EPSILON,
                                   start=examples.CLIFF_START, seeds=range(runs))
        R = np.array([r.returns for r in res])
        path, reached = greedy_path(mdp, res[0].policy, examples.CLIFF_START)
        out[name] = {"mean_return": [float(x) for x in R.mean(axis=0)],
                     "online_mean_after_100": float(R[:, 100:].mean()),
                     "seed0_greedy_path": [int(s) for s in path], "seed0_reaches_goal": bool(reached)}
    return out


def cliff_alpha_sweep(interim_runs: int, long_episodes: int, long_runs: int) -> dict:
    """Interim (first 100 episodes) and asymptotic mean return per episode against α (S&B Fig. 6.3)."""
    mdp = examples.cliff_walking()
    out = {}
    for name, fn in CLIFF_LEARNERS.items():
        interim, asym = [], []
        for alpha in CLIFF_ALPHAS:
            kw = dict(alpha=constant(alpha), epsilon=CLIFF_EPSILON, start=examples.CLIFF_START)
            short = fn(mdp, episodes=INTERIM_EPISODES, seeds=range(interim_runs), **kw)
            long = fn(mdp, episodes=long_episodes, seeds=range(1000, 1000 + long_runs), **kw)
            interim.append(float(np.mean([r.returns.mean() for r in short])))
            asym.append(float(np.mean([r.returns.mean() for r in long])))
        out[name] = {"interim": interim, "asymptotic": asym}
    return {"alphas": list(CLIFF_ALPHAS), "interim_runs": interim_runs, "long_episodes": long_episodes,
            "long_runs": long_runs, "learners": out}


def _cliff_xy(states) -> np.ndarray:
    cols = examples.CLIFF_SHAPE[1]
    s = np.asarray(states)
    return np.column_stack([s % cols, s // cols])


def plot_cliff(curves: dict, runs: int, path: Path) -> Path:
    """Fig. 5: (i) the grid with both greedy paths, (ii) return per episode."""
    from coilbot import plots

    rows, cols = examples.CLIFF_SHAPE
    fig, (a1, a2) = plots.plt.subplots(1, 2, figsize=(12, 3.6), gridspec_kw={"width_ratios": [1.2, 1]})
    for s in examples.CLIFF_CELLS:
        a1.add_patch(plots.plt.Rectangle((s % cols - 0.5, s // cols - 0.5), 1, 1, color="0.55"))
    styles = {"SARSA": dict(color="tab:blue", lw=2.2), "Q-learning": dict(color="tab:red", lw=1.6, ls="--")}
    for name, st in curves.items():
        xy = _cliff_xy(st["seed0_greedy_path"])
        a1.plot(xy[:, 0], xy[:, 1], label=f"{name} (greedy, seed 0)", **styles[name])
    a1.text(examples.CLIFF_START % cols, examples.CLIFF_START // cols, "S", ha="center", va="center", fontsize=11)
    a1.text(examples.CLIFF_GOAL % cols, examples.CLIFF_GOAL // cols, "G", ha="center", va="center", fontsize=11)
    a1.set_xlim(-0.5, cols - 0.5)
    a1.set_ylim(rows - 0.5, -0.5)
    a1.set_aspect("equal")
    a1.set_xticks(range(cols))
    a1.set_yticks(range(rows))
    a1.grid(True, lw=0.3)
    a1.legend(fontsize=7, loc="upper left")
    a1.set_title("(i) cliff walking (grey: the cliff): SARSA's safe path, Q-learning's edge path", fontsize=9)
    x = np.arange(1, CLIFF_EPISODES + 1)
    for name, st in curves.items():
        a2.plot(x, _running_mean(st["mean_return"]), color=styles[name]["color"], lw=1.2,
                label=f"{name} (online mean after ep. 100: {st['online_mean_after_100']:.1f})")
    a2.set_ylim(-100, 0)
    a2.set_xlabel("episode")
    a2.set_ylabel(f"sum of rewards per episode (mean of {runs} runs)")
    a2.set_title(f"(ii) eps = {CLIFF_EPSILON}, alpha = {CLIFF_ALPHA}", fontsize=9)
    a2.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return plots.save(fig, path, dpi=100, tight=False)


def _running_mean(x, k: int = 10) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    c = np.cumsum(np.insert(x, 0, 0.0))
    lo = np.maximum(0, np.arange(len(x)) - k + 1)
    return (c[1:] - c[lo]) / (np.arange(1, len(x) + 1) - lo)


def plot_alpha_sweep(sweep: dict, path: Path) -> Path:
    """Fig. 7(ii): interim and asymptotic performance against α."""
    from coilbot import plots

    fig, ax = plots.plt.subplots(figsize=(8.4, 4.2))
    colors = {"SARSA": "tab:blue", "Expected SARSA": "tab:green", "Q-learning": "tab:red"}
    for name, st in sweep["learners"].items():
        ax.plot(sweep["alphas"], st["asymptotic"], "-o", ms=3, color=colors[name], label=f"{name}, asymptotic")
        ax.plot(sweep["alphas"], st["interim"], "--s", ms=3, color=colors[name], label=f"{name}, interim")
    ax.set_xlabel("step size alpha")
    ax.set_ylabel("mean sum of rewards per episode")
    ax.set_title(f"cliff walking, eps = {CLIFF_EPSILON}: interim = first {INTERIM_EPISODES} episodes "
                 f"({sweep['interim_runs']} runs), asymptotic = {sweep['long_episodes']} episodes "
                 f"({sweep['long_runs']} runs)", fontsize=7)
    ax.set_ylim(-160, 0)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    return plots.save(fig, path, dpi=100, tight=False)


# -- Fig. 9: camera, observation, potentials -------------------------------------------------------------


def plot_views(sim: Simulator, path: Path, *, robot: int = 138, goal: int = 85) -> Path:
    """(i) simulated camera frame, (ii) the 112x112 observation, (iii) the potential of the energised coils."""
    from coilbot import plots
    from coilbot.envs.rendering import BoardRenderer
    from coilbot.hardware.camera import SimulatedCamera
    from coilbot.physics.simulator import potential_map

    lat = sim.coils.lattice
    rp, gp = lat.waypoint_point(robot), lat.waypoint_point(goal)
    xy = lat.position(*rp)
    frame = SimulatedCamera(lat, seed=0).render(xy)[..., ::-1]  # BGR -> RGB
    obs = BoardRenderer(lat.n).frame(rp, goal=gp)
    first = shortest_path(lat.n, robot, goal).actions[0]  # the coils of the first move of the planned path
    pat = pattern_for_move(sim.coils, rp, first)
    half, span = lat.n * lat.pitch / 2, 2.5 * lat.pitch  # a window of five coils round the robot, on the board
    xs = np.linspace(max(-half, xy[0] - span), min(half, xy[0] + span), 121)
    ys = np.linspace(max(-half, xy[1] - span), min(half, xy[1] + span), 121)
    U = potential_map(sim, xs, ys, pat.coil_xy(sim.coils), pat.currents[0])
    fig, axes = plots.plt.subplots(1, 3, figsize=(14, 4.6))
    axes[0].imshow(frame)
    axes[0].set_title("(i) simulated camera frame (1280x960, distortion, lighting, noise)", fontsize=8)
    axes[1].imshow(obs, interpolation="nearest")
    axes[1].set_title(f"(ii) observation: {obs.shape[0]}x{obs.shape[1]} pixels (robot white, goal green)", fontsize=8)
    for ax in axes[:2]:
        ax.set_xticks([])
        ax.set_yticks([])
    im = axes[2].contourf(xs * MM, ys * MM, (U - U.min()) * 1e6, levels=30, cmap="viridis")
    plots.board_axes(axes[2], lat, window=(xs[0] * MM, xs[-1] * MM, ys[0] * MM, ys[-1] * MM), waypoints=False,
                     grid={"color": "w", "alpha": 0.4, "zorder": 2})
    axes[2].plot(*(xy * MM), "r+", ms=12, mew=2)
    fig.colorbar(im, ax=axes[2], shrink=0.8, label="magnetic potential energy (uJ)")
    axes[2].set_title(f"(iii) potential of the coils of '{pat.phase_names[0]}' ({pat.action} from state {robot})",
                      fontsize=8)
    fig.tight_layout()
    return plots.save(fig, path, dpi=100, tight=False)


def _figures_markdown(curves: dict, sweep: dict) -> str:
    lines = ["# The paper's figures in results/", "",
             md_table(["paper", "what it shows", "file"], [list(r) for r in FIGURE_INDEX]), "",
             f"## Cliff walking (Figs. 5 and 7): eps = {CLIFF_EPSILON}", "",
             md_table(["learner", f"online mean return, episodes 101-{CLIFF_EPISODES} (alpha {CLIFF_ALPHA})",
                       "greedy path length (seed 0)"],
                      [[k, f"{v['online_mean_after_100']:.1f}", len(v["seed0_greedy_path"]) - 1]
                       for k, v in curves.items()]),
             "", "Mean return per episode against alpha (interim: first 100 episodes; asymptotic: "
             f"{sweep['long_episodes']} episodes):", ""]
    head = ["learner", "measure", *[f"{a:g}" for a in sweep["alphas"]]]
    body = [[k, m, *[f"{x:.1f}" for x in v[m]]]
            for k, v in sweep["learners"].items() for m in ("interim", "asymptotic")]
    lines.append(md_table(head, body, align="ll" + "r" * len(sweep["alphas"])))
    return "\n".join(lines) + "\n"


def reproduce(out: Path, *, quick: bool, full: bool) -> list[Path]:
    """Write the figures and tables above under ``out``; return their paths.

    ``quick``: 100 rollouts per nine-coil variant, 20 cliff runs, asymptotic
    sweep over 1000 episodes x 5 runs; default 300 / 50 / 5000 x 10;
    ``full``: 1000 / 100 / 20000 x 10.
    """
    out = Path(out)
    sim = Simulator(CoilArray(BOARD))
    rollouts, runs, long_eps, long_runs = (100, 20, 1000, 5) if quick else (1000, 100, 20000, 10) if full else (
        300, 50, 5000, 10)
    nine = nine_coil_rows(sim, rollouts=rollouts)
    curves = cliff_curves(runs)
    sweep = cliff_alpha_sweep(runs, long_eps, long_runs)
    return [
        plot_coil_states(BOARD, out / "paper_fig01_coil_states.png"),
        write_json(out / "paper_nine_coils.json", {"board": BOARD, "start": list(CENTRE), "action": MOVE,
                                                   "rollouts": rollouts, "noise": NOMINAL_NOISE.__dict__,
                                                   "rows": nine, "coils_needed": coils_needed(nine),
                                                   "verdict": nine_coil_verdict(nine)}),
        write_text(out / "paper_nine_coils.md", _nine_markdown(nine, rollouts)),
        plot_cliff(curves, runs, out / "paper_fig05_cliff.png"),
        plot_alpha_sweep(sweep, out / "paper_fig07_td_alpha.png"),
        plot_views(sim, out / "paper_fig09_views.png"),
        write_json(out / "paper_figures.json", {"figures": [dict(zip(("paper", "shows", "file"), r))
                                                            for r in FIGURE_INDEX],
                                                "cliff": {"curves": curves, "alpha_sweep": sweep}}),
        write_text(out / "paper_figures.md", _figures_markdown(curves, sweep)),
    ]

"""DQN from pixels: evaluate the shipped checkpoints and draw their learning curves.

The paper (section V.F) trained a DQN on its pixel simulator for 3000
episodes and saw "no visible trend" in the rewards.  coilbot ships DQN
checkpoints for ``coilbot/Pixels-v0`` on the 11×11 board (goal at coil
(1, 1), random starts; and, where present, a random goal each episode)
together with the CSV logs of the runs that produced them.

``reproduce`` evaluates each shipped checkpoint greedily (500 episodes, 100
with ``quick``), writes a markdown and a JSON table, and plots the greedy
success rate and the rolling training success against environment steps
from the shipped logs.  With ``full`` it retrains the fixed-goal run from
its saved config (hours on a shared 2-core CPU) and plots that curve too.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from coilbot.experiments import md_table
from coilbot.files import write_json, write_text

#: Shipped checkpoint directories under ``coilbot/data/checkpoints``.
CHECKPOINTS: dict[str, str] = {
    "fixed goal (1,1), random starts": "pixels11_fixed",
    "random goal, random starts": "pixels11_random",
}


def checkpoint_dir(name: str) -> Path:
    """Path of a shipped checkpoint directory."""
    return Path(__file__).resolve().parent.parent / "data" / "checkpoints" / name


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    lines = path.read_text(encoding="utf-8").splitlines()
    header = lines[0].split(",")
    rows = [[float(x) for x in ln.split(",")] for ln in lines[1:]]
    data = np.array(rows) if rows else np.zeros((0, len(header)))
    return {h: data[:, k] for k, h in enumerate(header)}


def _rolling(x: np.ndarray, w: int) -> np.ndarray:
    if len(x) < w:
        return np.cumsum(x) / np.arange(1, len(x) + 1)
    c = np.cumsum(np.concatenate([[0.0], x]))
    head = c[1:w] / np.arange(1, w)
    return np.concatenate([head, (c[w:] - c[:-w]) / w])


def plot_curves(runs: dict[str, Path], target: Path,
                title: str = "DQN on Pixels-v0, 11×11 board (paper: no visible trend after 3000 episodes)") -> Path:
    """Greedy success (eval.csv) and rolling training success (train.csv) vs env steps."""
    from coilbot import plots

    fig, ax = plots.plt.subplots(figsize=(7, 4))
    for label, d in runs.items():
        ev = _read_csv(d / "eval.csv")
        line = ax.plot(ev["step"], 100 * ev["success_rate"], marker="o", ms=3, label=f"{label}: greedy")[0]
        if (d / "train.csv").is_file():
            tr = _read_csv(d / "train.csv")
            if len(tr["step"]):
                ax.plot(tr["step"], 100 * _rolling(tr["success"], 200), color=line.get_color(), alpha=0.4, lw=1,
                        label=f"{label}: ε-greedy (200-episode mean)")
    ax.axhline(95, color="k", ls=":", lw=1)
    ax.axvline(300_000, color="grey", ls="--", lw=1)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(-2, 102)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return plots.save(fig, target, tight=False)


#: The paper's episode cap (Fig. 11: "Steps less than 50 represents the goal achievement").
PAPER_MAX_STEPS = 50
#: Episodes of the paper's DQN run: published (``full``), default, ``quick``.
PAPER_EPISODES = {"full": 3000, "default": 300, "quick": 100}


def paper_config(episodes: int, *, seed: int = 0):
    """The paper's DQN (section V.D-F) on Pixels-v0 11×11, goal at coil (1, 1), random starts.

    Published: the network (:class:`~coilbot.deep.networks.PaperCNN`), RMSProp,
    the squared error, one-step targets from the (non-double) network, 9 actions,
    rewards only at the end ("giving terminal state rewards": +1 at the goal, -1
    leaving the board, 0 per step), episodes of at most :data:`PAPER_MAX_STEPS`
    steps, and a run counted in episodes.  Not published, so taken from the
    literature it follows (Mnih et al. 2015): an update every 4 steps, a target
    copy every 1,000, ε from 1 to 0.1 over the first tenth of the run's steps
    at most, a 30,000-transition replay (the paper's 10^6 would not fill).
    """
    from coilbot.deep.dqn import DQNConfig

    cap = episodes * PAPER_MAX_STEPS
    return DQNConfig.from_variant(
        "paper", env_id="coilbot/Pixels-v0", seed=seed, total_steps=cap, total_episodes=episodes,
        env_kwargs={"n": 11, "goal": [1, 1], "start": "random", "max_steps": PAPER_MAX_STEPS,
                    "step_reward": 0.0, "goal_reward": 1.0, "edge_reward": -1.0},
        eps_end=0.1, eps_steps=max(1_000, cap // 10), learning_starts=min(2_000, cap // 10), buffer_size=30_000,
        train_freq=4, target_update=1_000, eval_every=10 * cap, eval_episodes=100,
    )


def paper_dqn(out: Path, *, episodes: int) -> list[Path]:
    """Train :func:`paper_config`; write ``dqn_paper.json`` / ``.md`` and its curve beside ours."""
    from coilbot.deep.dqn import train

    cfg = paper_config(episodes)
    res = train(cfg, out / "paper_run", progress=True)
    tr = _read_csv(out / "paper_run" / "train.csv")
    last = tr["success"][-100:]
    fig = plot_paper_curve(out / "paper_run", checkpoint_dir(CHECKPOINTS["fixed goal (1,1), random starts"]),
                           out / "dqn_paper.png")
    doc = {"episodes": int(res["episodes"]), "max_steps": PAPER_MAX_STEPS, "steps": int(res["steps"]),
           "success_rate_last_100": float(last.mean()) if len(last) else 0.0,
           "greedy_success_rate": res["final_eval"]["success_rate"], "wall_s": res["wall_s"],
           "figure": fig.name, "config": cfg.to_json()}
    text = md_table(["run", "episodes", "env steps", "training success, last 100 episodes", "greedy success (100)"],
                    [["paper's DQN configuration", doc["episodes"], f"{doc['steps']:,}",
                      f"{doc['success_rate_last_100']:.0%}", f"{doc['greedy_success_rate']:.0%}"]], align="lrrrr")
    return [write_json(out / "dqn_paper.json", doc), write_text(out / "dqn_paper.md", text + "\n"), fig]


def plot_paper_curve(paper_run: Path, ours: Path, target: Path) -> Path:
    """Fig. 11 (reward and steps per episode) for the paper's configuration, beside our shipped run's."""
    from coilbot import plots

    fig, axes = plots.plt.subplots(2, 2, figsize=(10, 5.5), sharey="row")
    runs = (("paper's configuration", paper_run), ("coilbot (shipped fixed-goal run)", ours))
    for col, (label, d) in enumerate(runs):
        tr = _read_csv(d / "train.csv")
        ep = tr["episode"]
        for row, (key, what) in enumerate((("return", "reward per episode"), ("length", "steps per episode"))):
            ax = axes[row, col]
            ax.plot(ep, tr[key], ".", ms=1.5, alpha=0.5)
            ax.plot(ep, _rolling(tr[key], 100), lw=1.2, label="100-episode mean")
            ax.set_ylabel(what)
            if row == 0:
                ax.set_title(f"{label}: {len(ep):,} episodes, {int(tr['step'][-1]) if len(ep) else 0:,} steps",
                             fontsize=9)
            else:
                ax.set_xlabel("episode")
            ax.legend(fontsize=7, loc="upper right")
    fig.suptitle("DQN on Pixels-v0, 11×11, goal coil (1, 1) (paper Fig. 11: reward > 0 or steps < 50 is the goal)",
                 fontsize=9)
    fig.tight_layout()
    return plots.save(fig, target, tight=False)


#: Ablation knobs of the dqn_ablation sweep, in its case order: option -> (value of the shipped recipe, label off).
ABLATED = {
    "double": (True, "no Double DQN"),
    "dueling": (True, "no dueling head"),
    "n-step": (3, "1-step returns"),
    "her": (0.5, "no hindsight relabelling"),
    "augment": (True, "no symmetry augmentation"),
    "optimizer": ("adam", "RMSProp instead of Adam"),
}


def ablation_label(params: dict) -> str:
    """What a setting of the ablation sweep removes from the shipped recipe (``param.*`` values as strings)."""
    removed = [label for key, (recipe, label) in ABLATED.items()
               if key in params and params[key] != "" and params[key].lower() != str(recipe).lower()]
    return ", ".join(removed) or "shipped recipe (all of them)"


def ablation_table(sweep_dir: Path) -> tuple[str, list[dict]]:
    """The ablation table of a ``dqn_ablation`` sweep: greedy success at the end, per setting, over seeds.

    Reads the sweep's ``results.csv`` (one row per trial; settings are the
    distinct ``param.*`` values, in the sweep's order).  Cells are the mean and
    the half-width of the two-sided 95 % Student-t interval over the seeds that
    finished, as ``coilbot sweep report`` gives them (which this module may not
    import: :mod:`coilbot.sweep` sits above the experiments).
    """
    import csv

    with open(Path(sweep_dir) / "results.csv", newline="", encoding="utf-8") as fh:
        trials = list(csv.DictReader(fh))
    settings: dict[tuple, list[dict]] = {}
    for t in trials:
        settings.setdefault(tuple((k, v) for k, v in t.items() if k.startswith("param.")), []).append(t)
    out, body = [], []
    for key, members in settings.items():
        ok = [t for t in members if t["status"] == "ok"]
        succ = _mean_interval([float(t["metric.final_eval.success_rate"]) for t in ok])
        steps = _mean_interval([float(t["metric.steps"]) for t in ok])
        params = {k.removeprefix("param."): v for k, v in key}
        row = {"setting": ablation_label(params), "seeds_ok": len(ok), "seeds_failed": len(members) - len(ok),
               "success": succ, "steps": steps}
        out.append(row)
        body.append([row["setting"], len(ok), "-" if succ is None else _pm(100 * succ[0], 100 * succ[1]),
                     "-" if steps is None else f"{steps[0]:,.0f}"])
    text = md_table(["removed from the recipe", "seeds", "greedy success at the end (%)", "env steps trained"], body,
                    align="lrrr")
    return text, out


def _mean_interval(values: list[float]) -> tuple[float, float] | None:
    """(mean, 95 % t half-width; NaN for one value), or None for no values."""
    from scipy import stats

    if not values:
        return None
    x = np.asarray(values)
    if len(x) < 2:
        return float(x.mean()), float("nan")
    return float(x.mean()), float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))


def _pm(mean: float, half_width: float) -> str:
    return f"{mean:.0f}" if np.isnan(half_width) else f"{mean:.0f} ± {half_width:.0f}"


def reproduce(out: Path, *, quick: bool, full: bool) -> list[Path]:
    """Evaluate the shipped DQN checkpoints, plot their curves, run the paper's DQN; retrain under ``full``."""
    from coilbot.deep.dqn import DQNConfig, evaluate_checkpoint, train

    out = Path(out) / "dqn"
    out.mkdir(parents=True, exist_ok=True)
    episodes = 100 if quick else 500
    rows, runs, written = [], {}, []
    for label, name in CHECKPOINTS.items():
        d = checkpoint_dir(name)
        if not (d / "model.safetensors").is_file():
            continue
        meta = json.loads((d / "config.json").read_text(encoding="utf-8"))
        ev = evaluate_checkpoint(d, episodes=episodes, seed=10_000)
        rows.append({"task": label, "checkpoint": name, "train_steps": meta["meta"]["step"],
                     "train_wall_s": meta["meta"]["wall_s"], **ev})
        runs[label] = d
    if full:
        d = checkpoint_dir(CHECKPOINTS["fixed goal (1,1), random starts"])
        cfg = DQNConfig.from_json(json.loads((d / "config.json").read_text(encoding="utf-8"))["config"])
        res = train(cfg, out / "retrain_fixed", progress=False)
        ev = evaluate_checkpoint(out / "retrain_fixed", episodes=episodes, seed=10_000)
        rows.append({"task": "fixed goal (retrained)", "checkpoint": "retrain_fixed", "train_steps": res["steps"],
                     "train_wall_s": res["wall_s"], **ev})
        runs["retrained"] = out / "retrain_fixed"
    written.append(write_json(out / "dqn.json", rows))
    table = md_table(
        ["task", "env steps trained", "greedy success", "mean steps", "mean return", "episodes"],
        [[r["task"], f"{r['train_steps']:,}", f"{r['success_rate']:.1%}", f"{r['mean_steps']:.2f}",
          f"{r['mean_return']:.3f}", r["episodes"]] for r in rows],
        align="lrrrrr",
    )
    written.append(write_text(out / "dqn.md", table + "\n"))
    if runs:
        written.append(plot_curves(runs, out / "dqn_learning_curves.png"))
    written += paper_dqn(out, episodes=PAPER_EPISODES["full" if full else "quick" if quick else "default"])
    if (out / "ablation" / "results.csv").is_file():
        text, table = ablation_table(out / "ablation")
        written += [write_text(out / "dqn_ablation.md", text + "\n"), write_json(out / "dqn_ablation.json", table)]
    return written

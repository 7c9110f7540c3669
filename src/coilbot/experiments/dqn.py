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
    data = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]]) if len(lines) > 1 else np.zeros((0, len(header)))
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


def reproduce(out: Path, *, quick: bool, full: bool) -> list[Path]:
    """Evaluate the shipped DQN checkpoints, plot their curves; retrain under ``full``."""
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
    return written

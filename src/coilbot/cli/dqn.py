"""``coilbot train-dqn`` and ``coilbot evaluate``: deep Q-learning on the board envs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from coilbot import _checks
from coilbot.cli import app
from coilbot.errors import BadInput


def _env_kwargs(env: str, board: Optional[int], goal: Optional[str], start: Optional[str], case: Optional[str]) -> dict:
    kw: dict = {}
    if board is not None:
        kw["n"] = board
    if case is not None:
        kw["case"] = case
    if goal is not None:
        if goal != "random" and env == "coilbot/Waypoint-v0":
            kw["goal"] = int(goal) if goal.isdigit() else [int(x) for x in goal.split(",")]
        elif goal != "random":
            kw["goal"] = [int(x) for x in goal.split(",")]
        else:
            kw["goal"] = goal
    if start is not None:
        if start == "random":
            kw["start"] = start
        elif start.isdigit():
            kw["start"] = int(start)
        else:
            kw["start"] = [int(x) for x in start.split(",")]
    return kw


@app.command("train-dqn")
def train_dqn(
    out: Path = typer.Option(..., "--out", help="Run directory (checkpoint, config.json, train.csv, eval.csv)."),
    env: str = typer.Option("coilbot/Pixels-v0", "--env", help="Gymnasium id: coilbot/Pixels-v0, coilbot/Lattice-v0, coilbot/Waypoint-v0, ..."),
    board: Optional[int] = typer.Option(None, "--board", help="Coils per side (default 11)."),
    steps: int = typer.Option(300_000, "--steps", help="Environment steps of training (lecture: episodes = steps / 20)."),
    variant: str = typer.Option("coilbot", "--variant", help="lecture, paper, double, dueling, nstep or coilbot."),
    seed: int = typer.Option(0, "--seed"),
    goal: Optional[str] = typer.Option(None, "--goal", help="Goal lattice point 'r,c' (waypoint: paper number) or 'random' (Pixels)."),
    start: Optional[str] = typer.Option(None, "--start", help="Start 'r,c', paper number, or 'random'."),
    case: Optional[str] = typer.Option(None, "--case", help="deterministic or stochastic."),
    stop_success: Optional[float] = typer.Option(None, "--stop-success", help="Stop once a greedy evaluation reaches this success rate."),
    eval_every: int = typer.Option(10_000, "--eval-every", help="Env steps between greedy evaluations."),
    target_update: int = typer.Option(1_000, "--target-update", help="Env steps between target-network syncs."),
    train_freq: Optional[int] = typer.Option(None, "--train-freq", help="Env steps per gradient update (default 4; the shipped fixed-goal run used 8, the random-goal run 4)."),
    augment: bool = typer.Option(False, "--augment", help="Board-symmetry augmentation of minibatches (Pixels-v0)."),
    her: float = typer.Option(0.0, "--her", help="Fraction of each minibatch relabelled with hindsight goals (Pixels-v0, random goal)."),
    double: Optional[bool] = typer.Option(None, "--double/--no-double", help="Double-DQN targets (default: the variant's)."),
    dueling: Optional[bool] = typer.Option(None, "--dueling/--no-dueling", help="Dueling head (default: the variant's)."),
    n_step: Optional[int] = typer.Option(None, "--n-step", help="Return length before bootstrapping (default: the variant's)."),
    optimizer: Optional[str] = typer.Option(None, "--optimizer", help="adam or rmsprop (default: the variant's)."),
    buffer_size: Optional[int] = typer.Option(None, "--buffer-size", help="Replay capacity, transitions (default 30,000)."),
    eps_steps: Optional[int] = typer.Option(None, "--eps-steps", help="Steps of the linear epsilon decay (default: a fifth of --steps, at most 30,000)."),
    eval_episodes: Optional[int] = typer.Option(None, "--eval-episodes", help="Episodes of each greedy evaluation (default 100)."),
    resume: bool = typer.Option(False, "--resume", help="Continue the run in --out from its train_state.pt."),
    config: Optional[Path] = typer.Option(
        None, "--config", help="Train exactly the config in this JSON file (a checkpoint's config.json reruns its recipe); "
        "the options above are then not used."),
    progress: bool = typer.Option(True, "--progress/--no-progress"),
    as_json: bool = typer.Option(False, "--json", help="Print the run summary as one JSON object."),
) -> None:
    """Train a DQN (or the lecture's NumPy DQN) and write a checkpoint directory."""
    if config is not None:
        from coilbot.deep.dqn import DQNConfig, train

        try:
            doc = json.loads(config.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise BadInput(f"--config needs a readable JSON file, got {config}: {exc}") from None
        if not isinstance(doc, dict) or not isinstance(doc.get("config", doc), dict):
            raise BadInput(f"--config {config}: expected a JSON object (a DQN config, or a checkpoint's config.json)")
        cfg = DQNConfig.from_json(doc.get("config", doc), source=f"--config {config}")
        summary = train(cfg, out, resume=resume, progress=progress and not as_json)
    elif variant == "lecture":
        kw = _env_kwargs(env, board, goal, start, case)
        summary = _train_lecture(out, env, kw, steps, seed)
    else:
        from coilbot.deep.dqn import DQNConfig, train

        kw = _env_kwargs(env, board, goal, start, case)
        given = {"train_freq": train_freq, "double": double, "dueling": dueling, "n_step": n_step,
                 "optimizer": optimizer, "buffer_size": buffer_size, "eval_episodes": eval_episodes}
        cfg = DQNConfig.from_variant(
            variant, env_id=env, env_kwargs=kw, total_steps=steps, seed=seed, stop_success=stop_success,
            eval_every=eval_every, target_update=target_update, augment=augment, her=her,
            **{k: v for k, v in given.items() if v is not None},
            # Short runs explore for a fifth of their steps (at most 30k) and start learning after a tenth.
            eps_steps=eps_steps if eps_steps is not None else max(1_000, min(30_000, steps // 5)),
            learning_starts=max(100, min(2_000, steps // 10)),
        )
        if resume:
            saved = out / "config.json"
            if saved.is_file():
                prev = DQNConfig.from_json(json.loads(saved.read_text(encoding="utf-8"))["config"])
                cfg = DQNConfig.from_json({**prev.to_json(), "total_steps": steps})
        summary = train(cfg, out, resume=resume, progress=progress and not as_json)
    typer.echo(json.dumps(summary) if as_json else "\n".join(f"{k}: {v}" for k, v in summary.items()))


def _train_lecture(out: Path, env_id: str, kw: dict, steps: int, seed: int) -> dict:
    import gymnasium as gym
    import numpy as np

    import coilbot.envs  # noqa: F401
    from coilbot.deep.lecture_dqn import train_lecture_dqn
    from coilbot.files import write_json, write_npz

    if env_id not in ("coilbot/Waypoint-v0", "coilbot/Lattice-v0"):
        raise BadInput(f"the lecture DQN needs a tabular env (coilbot/Waypoint-v0 or coilbot/Lattice-v0), got {env_id}")
    kw = {"start": "random", **kw}
    env = gym.make(env_id, **kw).unwrapped
    scale = 1 / 500 if env_id == "coilbot/Waypoint-v0" else 1.0
    episodes = max(1, steps // 20)
    res = train_lecture_dqn(env, episodes=episodes, hidden=(16,), eta=0.2, reward_scale=scale, seed=seed)
    write_npz(out / "lecture.npz", **{f"W{l + 1}": W for l, W in enumerate(res.net.weights)})
    write_json(out / "config.json", {"kind": "lecture", "env_id": env_id, "env_kwargs": kw,
                                     "acts": [list(a) for a in res.net.acts], "episodes": episodes, "seed": seed})
    return {"episodes": episodes, "train_success_last_10pct": float(np.mean(res.successes[-max(1, episodes // 10):]))}


@app.command("evaluate")
def evaluate(
    checkpoint: Path = typer.Argument(..., help="A train-dqn run directory (or a file in it)."),
    episodes: int = typer.Option(500, "--episodes", help="Greedy evaluation episodes."),
    seed: int = typer.Option(10_000, "--seed", help="Episode i is reset with seed + i."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Greedy success rate, mean steps and mean return of a trained checkpoint on its env."""
    _checks.positive_int(episodes, "--episodes")
    path = checkpoint.parent if checkpoint.is_file() else checkpoint
    cfg_file = path / "config.json"
    if not cfg_file.is_file():
        raise BadInput(f"{checkpoint} is not a checkpoint: no config.json in {path}")
    doc = json.loads(cfg_file.read_text(encoding="utf-8"))
    if doc.get("kind") == "lecture":
        result = _evaluate_lecture(path, doc, episodes, seed)
    else:
        from coilbot.deep.dqn import evaluate_checkpoint

        result = evaluate_checkpoint(path, episodes=episodes, seed=seed)
    if as_json:
        typer.echo(json.dumps(result))
    else:
        typer.echo(
            f"episodes {result['episodes']}  success {result['success_rate']:.1%}  "
            f"mean steps {result['mean_steps']:.2f}  mean return {result['mean_return']:.3f}"
        )


def _evaluate_lecture(path: Path, doc: dict, episodes: int, seed: int) -> dict:
    import gymnasium as gym
    import numpy as np

    import coilbot.envs  # noqa: F401
    from coilbot.deep.dqn import evaluate_policy
    from coilbot.deep.mlp import MLP

    with np.load(path / "lecture.npz", allow_pickle=False) as z:
        Ws = [z[f"W{l + 1}"] for l in range(len(z.files))]
    net = MLP(Ws, [tuple(a) for a in doc["acts"]])
    env = gym.make(doc["env_id"], **doc["env_kwargs"]).unwrapped
    eye = np.eye(env.observation_space.n)
    return evaluate_policy(lambda obs: net(eye[obs]).argmax(axis=1), env, episodes, seed)

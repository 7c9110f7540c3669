"""``coilbot train-dqn`` and ``coilbot evaluate``: deep Q-learning on the board envs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from coilbot import _checks, limits
from coilbot.cli import app
from coilbot.errors import BadInput


def _point(text: str, env: str, option: str):
    """A ``--goal``/``--start`` value: 'random', a paper state number (Waypoint-v0 only) or 'r,c'."""
    if text == "random":
        return text
    if text.strip().isdigit() and env == "coilbot/Waypoint-v0":
        return int(text)
    return list(_checks.int_list(text, option, count=2, example="1,1"))


def _env_kwargs(env: str, board: Optional[int], goal: Optional[str], start: Optional[str], case: Optional[str]) -> dict:
    kw: dict = {}
    if board is not None:
        kw["n"] = limits.board_size(board)
    if case is not None:
        kw["case"] = case
    if goal is not None:
        kw["goal"] = _point(goal, env, "--goal")
    if start is not None:
        kw["start"] = "random" if start == "random" else int(start) if start.strip().isdigit() else _point(start, env, "--start")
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
    resume: bool = typer.Option(False, "--resume", help="Continue the run in --out from its current checkpoint."),
    checkpoint_every: Optional[int] = typer.Option(
        None, "--checkpoint-every", help="Env steps between checkpoints (default 50000; always one at the end)."),
    config: Optional[Path] = typer.Option(
        None, "--config", help="Train exactly the config in this JSON file (a checkpoint's config.json, or a run "
        "directory, reruns its recipe); the options above are then not used."),
    progress: bool = typer.Option(True, "--progress/--no-progress"),
    as_json: bool = typer.Option(False, "--json", help="Print the run summary as one JSON object."),
) -> None:
    """Train a DQN (or the lecture's NumPy DQN) and write a checkpoint directory."""
    from coilbot.deep import checkpoint
    from coilbot.deep.dqn import LOGS

    checkpoint.check_run_dir(out, resume=resume and variant != "lecture", logs=LOGS)
    if config is not None:
        from coilbot.deep.dqn import read_config, train

        cfg, _ = read_config(checkpoint.resolve(config) / "config.json" if config.is_dir() else config, "--config")
        summary = train(cfg, out, resume=resume, progress=progress and not as_json)
    elif variant == "lecture":
        kw = _env_kwargs(env, board, goal, start, case)
        summary = _train_lecture(out, env, kw, _checks.positive_int(steps, "--steps"), _checks.seed(seed, "--seed"))
    else:
        from coilbot.deep.dqn import DQNConfig, read_config, train

        kw = _env_kwargs(env, board, goal, start, case)
        _checks.positive_int(steps, "--steps")
        cfg = DQNConfig.from_variant(
            variant, env_id=env, env_kwargs=kw, total_steps=steps, seed=seed, stop_success=stop_success,
            eval_every=eval_every, target_update=target_update, augment=augment, her=her,
            **({} if train_freq is None else {"train_freq": train_freq}),
            **({} if checkpoint_every is None else {"checkpoint_every": checkpoint_every}),
            # Short runs explore for a fifth of their steps (at most 30k) and start learning after a tenth.
            eps_steps=max(1_000, min(30_000, steps // 5)), learning_starts=max(100, min(2_000, steps // 10)),
        )
        if resume:
            saved = checkpoint.resolve(out) / "config.json"
            if saved.is_file():
                prev, _ = read_config(saved)
                cfg = DQNConfig.from_json({**prev.to_json(), "total_steps": steps, **(
                    {} if checkpoint_every is None else {"checkpoint_every": checkpoint_every})})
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
    try:
        env = gym.make(env_id, **kw).unwrapped
    except TypeError as exc:  # an argument the env does not take
        raise BadInput(f"cannot make env {env_id!r} with {kw}: {exc}") from None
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
    from coilbot.deep import checkpoint as ckpt
    from coilbot.files import read_json

    limits.EPISODES.check(_checks.positive_int(episodes, "--episodes"), "--episodes")
    _checks.seed(seed, "--seed")
    if not (checkpoint.exists() or checkpoint.is_symlink()):
        raise BadInput(f"{checkpoint}: no such checkpoint directory")
    path = ckpt.resolve(checkpoint)
    cfg_file = path / "config.json"
    if not cfg_file.is_file():
        raise BadInput(f"{checkpoint} is not a checkpoint: no config.json in {path}")
    doc = read_json(cfg_file, "checkpoint config")
    if isinstance(doc, dict) and doc.get("kind") == "lecture":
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
    from coilbot.files import read_npz

    where = f"lecture checkpoint {path}"
    arrays = read_npz(path / "lecture.npz", "lecture checkpoint weights")
    names = [f"W{l + 1}" for l in range(len(arrays))]
    if sorted(arrays) != sorted(names) or any(arrays[k].ndim != 2 or arrays[k].dtype.kind != "f" for k in names):
        raise BadInput(f"{where}: lecture.npz must hold float matrices W1..Wn, got {sorted(arrays)[:5]}")
    acts, env_id, env_kwargs = doc.get("acts"), doc.get("env_id"), doc.get("env_kwargs")
    if not (isinstance(acts, list) and all(isinstance(a, list) and len(a) == 2 for a in acts)
            and env_id in ("coilbot/Waypoint-v0", "coilbot/Lattice-v0") and isinstance(env_kwargs, dict)):
        raise BadInput(f"{where}: config.json needs 'acts' [[name, a], ...], 'env_id' (Waypoint-v0 or Lattice-v0) "
                       "and 'env_kwargs'")
    net = MLP([arrays[k] for k in names], [tuple(a) for a in acts])
    try:
        env = gym.make(env_id, **env_kwargs).unwrapped
    except TypeError as exc:
        raise BadInput(f"{where}: cannot make {env_id} with {env_kwargs}: {exc}") from None
    n_in, n_out = net.weights[0].shape[1] - 1, net.weights[-1].shape[0]  # column 0 of each W is the bias
    if (n_in, n_out) != (env.observation_space.n, env.action_space.n):
        raise BadInput(f"{where}: the network maps {n_in} inputs to {n_out} outputs, but {env_id} has "
                       f"{env.observation_space.n} states and {env.action_space.n} actions")
    eye = np.eye(env.observation_space.n)
    return evaluate_policy(lambda obs: net(eye[obs]).argmax(axis=1), env, episodes, seed)

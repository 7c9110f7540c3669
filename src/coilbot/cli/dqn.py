"""``coilbot train-dqn`` and ``coilbot evaluate``: deep Q-learning on the board envs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from coilbot import _checks, limits
from coilbot.cli import _options, app
from coilbot.errors import BadInput


def _board_size(env: str, board: Optional[int], board_file: Optional[Path]) -> Optional[int]:
    """``--board N``, or the coils per side of ``--board-file``: a run's config records its board as N.

    So the file must be square, and for Physics-v0 have the paper's coils, magnet and oil.
    """
    if board_file is None:
        return board
    from coilbot.boardfile import paper_board

    spec = _options.resolve_board(board, board_file)
    lat = spec.lattice
    if lat.rows != lat.cols:
        raise BadInput(f"train-dqn records its board as coils per side; the board file's {lat.dims} board is not "
                       "square (train on it from Python with the env's n=Lattice(rows, cols))")
    paper = paper_board(lat.n)
    physics = (spec.coils, spec.robot, spec.drag, spec.pattern_current)
    if env == "coilbot/Physics-v0" and physics != (paper.coils, paper.robot, paper.drag, paper.pattern_current):
        raise BadInput("train-dqn records Physics-v0 by coils per side, not a board file's coils, magnet and oil; "
                       "train on them from Python with the env's sim=board.simulator()")
    return lat.n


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
        numbered = start.strip().isdigit()
        kw["start"] = "random" if start == "random" else int(start) if numbered else _point(start, env, "--start")
    return kw


#: train-dqn option -> DQNConfig field, for the options that set one field each (``--config`` overrides).
CONFIG_FIELDS = {
    "env": "env_id", "steps": "total_steps", "seed": "seed", "stop_success": "stop_success",
    "eval_every": "eval_every", "target_update": "target_update", "train_freq": "train_freq", "augment": "augment",
    "her": "her", "lr": "lr", "gamma": "gamma", "batch_size": "batch_size", "buffer_size": "buffer_size",
    "checkpoint_every": "checkpoint_every",
    "double": "double", "dueling": "dueling", "n_step": "n_step", "optimizer": "optimizer", "eps_steps": "eps_steps",
    "eval_episodes": "eval_episodes",
}
#: Options that edit the env's constructor arguments.
ENV_OPTIONS = ("board", "goal", "start", "case")


def _given(ctx: typer.Context, name: str) -> bool:
    return ctx.get_parameter_source(name).name == "COMMANDLINE"


def check_run_dir(out: Path, *, resume: bool, overwrite: bool) -> bool:
    """Refuse to train into an existing run unless ``--resume`` or ``--overwrite``.

    Returns whether ``--overwrite`` must clear ``out``: the caller does so (:func:`_clear`) only once
    every other option has been checked, so bad input never costs the run it would have replaced.
    """
    from coilbot.deep import checkpoint
    from coilbot.deep.dqn import LOGS

    _options.out_dir(out, files=(checkpoint.POINTER, "config.json", "run.json", *LOGS))
    if resume and overwrite:
        raise BadInput("give --resume (continue the run in --out) or --overwrite (replace it), not both")
    held = out.is_dir() and any(out.iterdir())
    # a run: the pointer of a checkpoint set, or the flat config.json of a lecture run or of coilbot 0.1
    is_run = out.is_dir() and ((out / checkpoint.POINTER).is_file() or (out / "config.json").is_file())
    if resume and not is_run:
        raise BadInput(f"--resume needs a run in {out} (its '{checkpoint.POINTER}' file); train without --resume first")
    if held and not (resume or overwrite):
        raise BadInput(f"--out {out} already holds files (a run?); add --resume to continue it, --overwrite to "
                       "replace it, or pick another --out")
    if held and overwrite:
        if not is_run:
            raise BadInput(f"--overwrite replaces a coilbot run, but {out} has no '{checkpoint.POINTER}' or "
                           "config.json; remove it yourself or pick another --out")
    return held and overwrite


def _clear(out: Path, clear: bool) -> None:
    import shutil

    if clear:
        shutil.rmtree(out)


def build_config(ctx: typer.Context, values: dict, *, config: Optional[Path], resume: bool, out: Path):
    """The DQNConfig of a train-dqn call.

    The base is ``--config``, the run being resumed, or the options; every option given on the command line
    then overrides its field.
    """
    from coilbot.deep import checkpoint
    from coilbot.deep.dqn import VARIANTS, DQNConfig

    base = None
    if config is not None:
        base = _read_config(checkpoint.resolve(config) / "config.json" if config.is_dir() else config, "--config")
    elif resume:
        base = _read_config(checkpoint.resolve(out) / "config.json", f"the config of {out}")
    if base is None:
        steps = values["steps"]
        kw = _env_kwargs(values["env"], values["board"], values["goal"], values["start"], values["case"])
        _checks.positive_int(steps, "--steps")
        optional = {k: values[k] for k in ("train_freq", "lr", "gamma", "batch_size", "buffer_size", "checkpoint_every",
                                           "double", "dueling", "n_step", "optimizer", "eval_episodes")
                    if values[k] is not None}
        return DQNConfig.from_variant(
            values["variant"], env_id=values["env"], env_kwargs=kw, total_steps=steps, seed=values["seed"],
            stop_success=values["stop_success"], eval_every=values["eval_every"],
            target_update=values["target_update"], augment=values["augment"], her=values["her"], **optional,
            # Short runs explore for a fifth of their steps (at most 30k) and start learning after a tenth.
            eps_steps=values["eps_steps"] if values["eps_steps"] is not None else max(1_000, min(30_000, steps // 5)),
            learning_starts=max(100, min(2_000, steps // 10)),
        )
    fields = base.to_json()
    if _given(ctx, "variant"):
        if values["variant"] not in VARIANTS:
            raise BadInput(f"unknown DQN variant {values['variant']!r}; expected one of {', '.join(VARIANTS)}")
        fields.update(VARIANTS[values["variant"]], variant=values["variant"])
    fields.update({field: values[opt] for opt, field in CONFIG_FIELDS.items() if _given(ctx, opt)})
    given_env = [o for o in ENV_OPTIONS if _given(ctx, o) or (o == "board" and _given(ctx, "board_file"))]
    if given_env:
        kw = _env_kwargs(fields["env_id"], *(values[o] if o in given_env else None for o in ENV_OPTIONS))
        fields["env_kwargs"] = {**fields["env_kwargs"], **kw}
    return DQNConfig.from_json(fields)


def _read_config(path: Path, what: str):
    """The DQNConfig in ``path`` (:func:`coilbot.deep.dqn.read_config`); a lecture run's config refused."""
    from coilbot.deep.dqn import read_config
    from coilbot.files import read_json

    doc = read_json(path, what)
    if isinstance(doc, dict) and doc.get("kind") == "lecture":
        raise BadInput(f"{what} {path} is a lecture-DQN run; it cannot be resumed or reused with --config")
    return read_config(path, what)[0]


def _record(mode: str, seeds: list, **extra) -> dict:
    from coilbot.cli import ARGV
    from coilbot.runinfo import run_record

    return run_record(ARGV, seeds=seeds, mode=mode, **extra)


@app.command("train-dqn")
def train_dqn(
    ctx: typer.Context,
    out: Path = typer.Option(..., "--out", help="Run directory (checkpoint, config.json, train.csv, eval.csv, "
                                                "run.json)."),
    env: str = typer.Option("coilbot/Pixels-v0", "--env", help="Gymnasium id: coilbot/Pixels-v0, coilbot/Lattice-v0, "
                                                               "coilbot/Waypoint-v0, ..."),
    board: Optional[int] = typer.Option(None, "--board", help="Board size: coils per side (default 11)."),
    board_file: Optional[Path] = _options.board_file_option(),
    steps: int = typer.Option(300_000, "--steps",
                              help="Environment steps of training (lecture: episodes = steps / 20)."),
    variant: str = typer.Option("coilbot", "--variant", help="lecture, paper, double, dueling, nstep or coilbot."),
    seed: int = typer.Option(0, "--seed"),
    goal: Optional[str] = typer.Option(None, "--goal", help="Goal lattice point 'r,c' (waypoint: paper number) or "
                                                            "'random' (Pixels)."),
    start: Optional[str] = typer.Option(None, "--start", help="Start 'r,c', paper number, or 'random'."),
    case: Optional[str] = typer.Option(None, "--case", help="deterministic or stochastic."),
    stop_success: Optional[float] = typer.Option(None, "--stop-success", help="Stop once a greedy evaluation reaches "
                                                                              "this success rate."),
    eval_every: int = typer.Option(10_000, "--eval-every", help="Env steps between greedy evaluations."),
    target_update: int = typer.Option(1_000, "--target-update", help="Env steps between target-network syncs."),
    train_freq: Optional[int] = typer.Option(None, "--train-freq", help="Env steps per gradient update (default 4; the "
                                                                        "shipped fixed-goal run used 8, the "
                                                                        "random-goal run 4)."),
    augment: bool = typer.Option(False, "--augment", help="Board-symmetry augmentation of minibatches (Pixels-v0)."),
    her: float = typer.Option(0.0, "--her", help="Fraction of each minibatch relabelled with hindsight goals "
                                                 "(Pixels-v0, random goal)."),
    double: Optional[bool] = typer.Option(None, "--double/--no-double", help="Double-DQN targets (default: the "
                                                                             "variant's)."),
    dueling: Optional[bool] = typer.Option(None, "--dueling/--no-dueling",
                                           help="Dueling head (default: the variant's)."),
    n_step: Optional[int] = typer.Option(None, "--n-step", help="Return length before bootstrapping (default: the "
                                                                "variant's)."),
    optimizer: Optional[str] = typer.Option(None, "--optimizer", help="adam or rmsprop (default: the variant's)."),
    eps_steps: Optional[int] = typer.Option(None, "--eps-steps", help="Steps of the linear epsilon decay (default: a "
                                                                      "fifth of --steps, at most 30,000)."),
    eval_episodes: Optional[int] = typer.Option(None, "--eval-episodes", help="Episodes of each greedy evaluation "
                                                                              "(default 100)."),
    lr: Optional[float] = typer.Option(None, "--lr", help="Learning rate (default 5e-4; paper variant 2.5e-4)."),
    gamma: Optional[float] = typer.Option(None, "--gamma", help="Discount of the learner (default 0.99)."),
    batch_size: Optional[int] = typer.Option(None, "--batch-size", help="Minibatch size (default 32)."),
    buffer_size: Optional[int] = typer.Option(None, "--buffer-size", help="Replay buffer transitions (default 30000)."),
    resume: bool = typer.Option(False, "--resume", help="Continue the run in --out from its train_state.pt (its "
                                "config, with the options given here overriding fields, e.g. a larger --steps)."),
    checkpoint_every: Optional[int] = typer.Option(
        None, "--checkpoint-every", help="Env steps between checkpoints (default 50000; always one at the end)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace the run already in --out (otherwise refused)."),
    config: Optional[Path] = typer.Option(
        None, "--config", help="Start from the config in this JSON file (a checkpoint's config.json reruns its "
        "recipe); every option given on the command line overrides its field."),
    tensorboard: bool = typer.Option(False, "--tensorboard", help="Also log scalars for TensorBoard into --out/tb "
                                     "(needs: pip install tensorboard)."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Report training progress on stderr."),
    as_json: bool = typer.Option(False, "--json", help="Print the run summary as one JSON object."),
) -> None:
    """Train a DQN (or the lecture's NumPy DQN) and write a run directory.

    An existing --out is refused unless --resume (continue it) or --overwrite (replace it) is given.
    """
    import importlib.util

    if tensorboard and importlib.util.find_spec("tensorboard") is None:
        raise BadInput("--tensorboard needs the tensorboard package, which is not installed: pip install tensorboard")
    values = {**ctx.params, "board": _board_size(env, board, board_file)}
    clear = check_run_dir(out, resume=resume, overwrite=overwrite)
    if variant == "lecture" and config is None:
        summary = _lecture_run(out, env, values["board"], goal, start, case, steps, seed, resume=resume, clear=clear)
    else:
        from coilbot.deep.dqn import make_env

        cfg = build_config(ctx, values, config=config, resume=resume, out=out)
        if cfg.env_id not in _multi_env_names():
            make_env(cfg)  # BadInput for an env that cannot be made, before --overwrite clears anything
        _clear(out, clear)
        mode = "resume" if resume else "overwrite" if overwrite else "new"
        record = _record(mode, [cfg.seed], total_steps=cfg.total_steps, variant=cfg.variant, env_id=cfg.env_id)
        summary = _train_config(cfg, out, resume=resume, progress=progress, record=record, tensorboard=tensorboard)
    typer.echo(json.dumps(summary) if as_json else "\n".join(f"{k}: {v}" for k, v in summary.items()))


def _lecture_run(out: Path, env: str, board, goal, start, case, steps: int, seed: int, *, resume: bool, clear) -> dict:
    """Train the lecture's NumPy DQN into ``out`` once its options are checked (``clear``: what --overwrite removes)."""
    if resume:
        raise BadInput("the lecture DQN cannot be resumed; train it again with --overwrite")
    kw = {"start": "random", **_env_kwargs(env, board, goal, start, case)}
    lecture_env = _lecture_env(env, kw, "--env")
    _checks.positive_int(steps, "--steps")
    _checks.seed(seed, "--seed")
    _clear(out, clear)
    return _train_lecture(out, env, kw, lecture_env, steps, seed)


def _train_config(cfg, out: Path, **kw) -> dict:
    """Train a config: the single-robot DQN, or the shared DQN when ``env_id`` names a multi-robot env."""
    from coilbot.deep.dqn import train

    if cfg.env_id not in _multi_env_names():
        return train(cfg, out, **kw)
    from coilbot.deep.shared_dqn import train_shared

    if kw.pop("resume"):
        raise BadInput(f"--resume is not supported for the shared multi-robot DQN ({cfg.env_id!r}); train afresh")
    return train_shared(cfg, out, **kw)


def _lecture_env(env_id, kw, where: str, render_mode: str | None = None):
    """The unwrapped tabular env of the lecture DQN; BadInput for another env or arguments it does not take."""
    import gymnasium as gym

    from coilbot.envs import make_unwrapped

    if env_id not in ("coilbot/Waypoint-v0", "coilbot/Lattice-v0"):
        raise BadInput(f"{where}: the lecture DQN needs a tabular env (coilbot/Waypoint-v0 or coilbot/Lattice-v0), "
                       f"got {env_id}")
    try:
        return make_unwrapped(env_id, render_mode=render_mode, **kw)
    except (TypeError, gym.error.Error) as exc:  # an argument the env does not take
        raise BadInput(f"{where}: cannot make env {env_id!r} with {json.dumps(kw)[:200]}: {exc}") from None


def _train_lecture(out: Path, env_id: str, kw: dict, env, steps: int, seed: int) -> dict:
    import numpy as np

    from coilbot.deep.lecture_dqn import train_lecture_dqn
    from coilbot.files import write_json, write_npz

    scale = 1 / 500 if env_id == "coilbot/Waypoint-v0" else 1.0
    episodes = max(1, steps // 20)
    res = train_lecture_dqn(env, episodes=episodes, hidden=(16,), eta=0.2, reward_scale=scale, seed=seed)
    write_npz(out / "lecture.npz", **{f"W{k + 1}": W for k, W in enumerate(res.net.weights)})
    write_json(out / "config.json", {"kind": "lecture", "env_id": env_id, "env_kwargs": kw,
                                     "acts": [list(a) for a in res.net.acts], "episodes": episodes, "seed": seed})
    write_json(out / "run.json", {"sessions": [_record("new", [seed], episodes=episodes, variant="lecture",
                                                       env_id=env_id)]})
    return {"episodes": episodes, "train_success_last_10pct": float(np.mean(res.successes[-max(1, episodes // 10):]))}


def load_actor(path: Path, doc: dict, render_mode: str | None = None):
    """``(act, env)`` of a run directory: its greedy policy (a batch of observations -> actions) and its env."""
    from coilbot.envs import make_unwrapped

    if doc.get("kind") == "lecture":
        return _lecture_actor(path, doc, render_mode)
    import torch

    from coilbot.deep.dqn import greedy_actor, load_checkpoint

    torch.set_num_threads(1)
    cfg, q, _ = load_checkpoint(path)
    return greedy_actor(q), make_unwrapped(cfg.env_id, render_mode=render_mode, **cfg.env_kwargs)


def _lecture_actor(path: Path, doc: dict, render_mode: str | None):
    """``(act, env)`` of a lecture run, every part of its files checked (a BadInput, never a traceback)."""
    import numpy as np

    from coilbot.deep.mlp import MLP
    from coilbot.files import read_npz

    where = f"lecture checkpoint {path}"
    arrays = read_npz(path / "lecture.npz", "lecture checkpoint weights")
    names = [f"W{k + 1}" for k in range(len(arrays))]
    if sorted(arrays) != sorted(names) or any(arrays[k].ndim != 2 or arrays[k].dtype.kind != "f" for k in names):
        raise BadInput(f"{where}: lecture.npz must hold float matrices W1..Wn, got {sorted(arrays)[:5]}")
    acts, env_id, env_kwargs = doc.get("acts"), doc.get("env_id"), doc.get("env_kwargs")
    if not (isinstance(acts, list) and all(isinstance(a, list) and len(a) == 2 for a in acts)
            and isinstance(env_kwargs, dict)):
        raise BadInput(f"{where}: config.json needs 'acts' [[name, a], ...], 'env_id' (Waypoint-v0 or Lattice-v0) "
                       "and 'env_kwargs'")
    net = MLP([arrays[k] for k in names], [tuple(a) for a in acts])
    env = _lecture_env(env_id, env_kwargs, where, render_mode)
    n_in, n_out = net.weights[0].shape[1] - 1, net.weights[-1].shape[0]  # column 0 of each W is the bias
    if (n_in, n_out) != (env.observation_space.n, env.action_space.n):
        raise BadInput(f"{where}: the network maps {n_in} inputs to {n_out} outputs, but {env_id} has "
                       f"{env.observation_space.n} states and {env.action_space.n} actions")
    eye = np.eye(env.observation_space.n)
    return (lambda obs: net(eye[obs]).argmax(axis=1)), env


def episode_frames(act, env, episodes: int, seed: int) -> list:
    """Rendered frames of greedy episodes reset with ``seed``, ``seed + 1``, ... (the evaluation's first ones)."""
    import numpy as np

    frames = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        frames.append(env.render())
        done = False
        while not done:
            obs, _, term, trunc, _ = env.step(int(act(np.asarray(obs)[None])[0]))
            frames.append(env.render())
            done = term or trunc
    return frames


@app.command("evaluate")
def evaluate(
    checkpoint: Path = typer.Argument(..., help="A train-dqn run directory (or a file in it)."),
    episodes: int = typer.Option(500, "--episodes", help="Greedy evaluation episodes."),
    seed: int = typer.Option(10_000, "--seed", help="Episode i is reset with seed + i."),
    video: Optional[Path] = typer.Option(None, "--video", help="Also record the first evaluation episodes as a "
                                         ".gif or .mp4 (.mp4 needs OpenCV)."),
    video_episodes: int = typer.Option(3, "--video-episodes", help="Episodes in the --video."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Greedy success rate, mean steps and mean return of a trained checkpoint on its env.

    A shared multi-robot DQN reports joint success (every robot on its goal).
    """
    from coilbot.deep import checkpoint as ckpt
    from coilbot.files import read_json

    limits.EPISODES.check(_checks.positive_int(episodes, "--episodes"), "--episodes")
    _checks.seed(seed, "--seed")
    _checks.positive_int(video_episodes, "--video-episodes")
    if video is not None:
        _options.out_file(video, (".gif", ".mp4"), "--video")
    if not (checkpoint.exists() or checkpoint.is_symlink()):
        raise BadInput(f"{checkpoint}: no such checkpoint directory")
    path = ckpt.resolve(checkpoint)
    cfg_file = path / "config.json"
    if not cfg_file.is_file():
        raise BadInput(f"{checkpoint} is not a checkpoint: no config.json in {path}")
    doc = read_json(cfg_file, "checkpoint config")
    if not isinstance(doc, dict):
        raise BadInput(f"{cfg_file}: expected a JSON object (a checkpoint's config.json), got {type(doc).__name__}")
    saved = doc.get("config")
    if isinstance(saved, dict) and saved.get("env_id") in _multi_env_names():
        if video is not None:
            raise BadInput(f"--video records single-robot checkpoints; {checkpoint} is a shared multi-robot DQN "
                           "(evaluate it without --video)")
        from coilbot.deep.shared_dqn import evaluate_shared_checkpoint

        result = evaluate_shared_checkpoint(path, episodes=episodes, seed=seed)
    else:
        result = _evaluate_single(path, doc, episodes, seed, video, video_episodes)
    if as_json:
        typer.echo(json.dumps(result))
    else:
        typer.echo(
            f"episodes {result['episodes']}  success {result['success_rate']:.1%}  "
            f"mean steps {result['mean_steps']:.2f}  mean return {result['mean_return']:.3f}"
            + (f"  video {video} ({result['video_frames']} frames)" if video is not None else "")
        )


def _evaluate_single(path: Path, doc: dict, episodes: int, seed: int, video, video_episodes: int) -> dict:
    """Greedy evaluation of a single-robot run directory, and its --video."""
    from coilbot.deep.dqn import evaluate_policy

    act, env = load_actor(path, doc)
    result = evaluate_policy(act, env, episodes, seed)
    if video is not None:
        from coilbot.plots import save_video

        _, shown = load_actor(path, doc, render_mode="rgb_array")
        frames = episode_frames(act, shown, min(video_episodes, episodes), seed)
        save_video(frames, video, fps=shown.metadata.get("render_fps", 4), scale=4)
        result = {**result, "video": str(video), "video_frames": len(frames)}
    return result


def _multi_env_names() -> tuple[str, ...]:
    from coilbot.envs.multi import ENV_NAMES

    return ENV_NAMES

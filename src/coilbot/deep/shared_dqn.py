"""A parameter-shared DQN for several robots: one Q-network acts for every agent of a multi-robot env.

Every agent of a :func:`coilbot.envs.multi.parallel_env` (the ``"pixels"``
env: each agent sees the board, every robot and its own goal) is driven by
the same network from its own observation, and every agent's transitions
go into one replay buffer (parameter sharing; Tan 1993, Gupta et al. 2017).
What it reuses from the single-robot DQN (:mod:`coilbot.deep.dqn`): the
config (:class:`~coilbot.deep.dqn.DQNConfig`, ``env_id`` naming the multi
env and ``env_kwargs`` its arguments), the :class:`~coilbot.deep.dqn.Learner`
and :func:`~coilbot.deep.dqn.update_step`, the ε schedule, the
:class:`~coilbot.deep.replay.ReplayBuffer` and one
:class:`~coilbot.deep.replay.NStep` per agent, and
:class:`~coilbot.deep.dqn.RunLog` for checkpoints and logs (the same files
as a single-robot run: ``model.safetensors``, ``config.json``,
``train.csv``, ``eval.csv``, ``best/``).

An episode counts as a success when every robot stands on its goal
(joint success).  :func:`train_shared` reads top to bottom: seeding, then
per phase act → store → learn → sync target → evaluate → checkpoint.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import partial

import numpy as np

from coilbot.deep import checkpoint
from coilbot.deep.dqn import (
    DQNConfig,
    Learner,
    RunLog,
    _Episode,
    build_network,
    epsilon,
    evaluate_and_checkpoint,
    update_step,
)
from coilbot.deep.replay import NStep, ReplayBuffer
from coilbot.errors import BadInput


@dataclass(frozen=True)
class AgentSpaces:
    """The spaces one agent of a multi-robot env has (what :class:`Learner` and the networks read)."""

    observation_space: object
    action_space: object

    @classmethod
    def of(cls, env) -> "AgentSpaces":
        """The spaces of ``env``'s agents; BadInput unless every agent has the same ones."""
        agent = env.possible_agents[0]
        spaces = [(env.observation_space(a), env.action_space(a)) for a in env.possible_agents]
        if any(o != spaces[0][0] or a != spaces[0][1] for o, a in spaces):
            raise BadInput("a shared network needs every agent to have the same observation and action spaces")
        return cls(env.observation_space(agent), env.action_space(agent))


def make_multi_env(cfg: DQNConfig):
    """The multi-robot env of a config (``env_id`` one of :data:`coilbot.envs.multi.ENV_NAMES`)."""
    from coilbot.envs.multi import ENV_NAMES, parallel_env

    if cfg.env_id not in ENV_NAMES:
        raise BadInput(f"a shared DQN needs env_id in {', '.join(ENV_NAMES)}, got {cfg.env_id!r}")
    return parallel_env(cfg.env_id, **cfg.env_kwargs)


def greedy_actions(q, obs: dict) -> dict:
    """Greedy action of every agent in ``obs`` from one batched forward pass."""
    import torch

    names = list(obs)
    with torch.inference_mode():
        a = q(torch.as_tensor(np.stack([obs[k] for k in names]))).argmax(dim=1).numpy()
    return {k: int(x) for k, x in zip(names, a)}


def evaluate_shared(q, env, episodes: int, seed: int) -> dict:
    """Greedy roll-outs of the shared network on ``env`` (episode ``i`` reset with ``seed + i``).

    Returns
    -------
    dict
        ``episodes``, ``success_rate`` (joint), ``mean_steps``, ``mean_return``
        (per agent, averaged), ``violations`` (rule-refused pairs of made moves, total).
    """
    was_training = q.training
    q.eval()
    succ, steps, rets, viol = [], [], [], 0
    for e in range(episodes):
        obs, _ = env.reset(seed=seed + e)
        ret, t, ok = 0.0, 0, False
        while env.agents:
            obs, rew, _, _, infos = env.step(greedy_actions(q, obs))
            t += 1
            ret += float(np.mean(list(rew.values())))
            first = next(iter(infos.values()))
            ok, viol = first["is_success"], viol + first["violations"]
        succ.append(ok)
        steps.append(t)
        rets.append(ret)
    q.train(was_training)
    return {"episodes": episodes, "success_rate": float(np.mean(succ)), "mean_steps": float(np.mean(steps)),
            "mean_return": float(np.mean(rets)), "violations": int(viol)}


def train_shared(cfg: DQNConfig, out, *, progress: bool = False, record: dict | None = None,
                 tensorboard: bool = False) -> dict:
    """Train one Q-network for every agent of a multi-robot env; write checkpoints and logs under ``out``.

    ``record`` goes to ``run.json`` and ``tensorboard`` adds ``tb/``
    (both as in :func:`coilbot.deep.dqn.train`, through :class:`RunLog`).

    ``cfg.her`` and ``cfg.augment`` are single-robot tools and must be off.
    ``train_freq``, ``target_update``, ``eval_every``, ``checkpoint_every``
    and ``total_steps`` count env steps (phases); each phase adds one
    transition per agent to the buffer.

    Returns
    -------
    dict
        ``steps``, ``episodes``, ``wall_s``, ``final_eval`` and
        ``first_step_at_target`` (as :func:`coilbot.deep.dqn.train`).
    """
    import torch

    if cfg.her > 0 or cfg.augment:
        raise BadInput("the shared DQN does not support her or augment; set them to 0 / False")
    # -- seeding block ------------------------------------------------------
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(cfg.seed)
    env, eval_env = make_multi_env(cfg), make_multi_env(cfg)
    spaces = AgentSpaces.of(env)
    learner = Learner.build(cfg, spaces)
    buffer = ReplayBuffer(cfg.buffer_size, spaces.observation_space.shape, spaces.observation_space.dtype)
    nsteps = {a: NStep(cfg.n_step, cfg.gamma) for a in env.possible_agents}
    n_actions = int(spaces.action_space.n)
    step, episode, last_eval, first_at_target = 0, 0, None, None
    obs, _ = env.reset(seed=cfg.seed)
    ep = _Episode([0])
    evaluate = partial(evaluate_shared, learner.q, eval_env, cfg.eval_episodes)
    with RunLog(out, cfg, resume=False, step=0, wall_s=0.0, progress=progress, record=record,
                tensorboard=tensorboard) as log:
        while step < cfg.total_steps:
            # -- act: ε-greedy per agent around one batched greedy pass ------
            eps = epsilon(step, cfg)
            greedy = greedy_actions(learner.q, obs)
            actions = {a: int(rng.integers(n_actions)) if rng.random() < eps else greedy[a] for a in obs}
            next_obs, rewards, terms, truncs, infos = env.step(actions)
            step += 1
            ep.add({}, 0, float(np.mean(list(rewards.values()))))
            # -- store: each agent's n-step transitions, one shared buffer ----
            for a in actions:
                for tr in nsteps[a].push(obs[a], actions[a], rewards[a], next_obs[a], terms[a], truncs[a]):
                    buffer.add(*tr)
            obs = next_obs
            if not env.agents:
                episode += 1
                log.episode(step, episode, ep, success=int(next(iter(infos.values()))["is_success"]))
                obs, _ = env.reset(seed=cfg.seed + episode)
                ep = _Episode([0])
            # -- learn ----------------------------------------------------------
            if step >= cfg.learning_starts and step % cfg.train_freq == 0:
                for _ in range(cfg.gradient_steps):
                    loss = update_step(learner, buffer.sample(cfg.batch_size, rng))
                log.loss(step, loss)
            # -- sync target ----------------------------------------------------
            if step % cfg.target_update == 0:
                learner.sync_target()
            # -- evaluate / checkpoint --------------------------------------------
            last_eval, _, at_target = evaluate_and_checkpoint(log, learner, rng, step, episode, last_eval, evaluate)
            if at_target:
                first_at_target = step
                break
            log.progress(step)
        log.checkpoint(learner, rng, step, episode, last_eval)
        wall = log.wall_s()
    return {"steps": step, "episodes": episode, "wall_s": wall, "final_eval": last_eval,
            "first_step_at_target": first_at_target}


def load_shared(path) -> tuple[DQNConfig, object, object]:
    """Config, network (eval mode) and a fresh env of a shared-DQN checkpoint (see :mod:`coilbot.deep.checkpoint`)."""
    from safetensors.torch import load_file

    path = checkpoint.resolve(path)
    cfg_file, model_file = path / "config.json", path / "model.safetensors"
    if not cfg_file.is_file() or not model_file.is_file():
        raise BadInput(f"{path} is not a DQN checkpoint (expected config.json and model.safetensors in it)")
    cfg = DQNConfig.from_json(json.loads(cfg_file.read_text(encoding="utf-8"))["config"])
    env = make_multi_env(cfg)
    q = build_network(cfg, AgentSpaces.of(env))
    q.load_state_dict(load_file(str(model_file)))
    q.eval()
    return cfg, q, env


def evaluate_shared_checkpoint(path, *, episodes: int = 200, seed: int = 10_000, threads: int = 1) -> dict:
    """:func:`evaluate_shared` of a checkpoint on its own env."""
    import torch

    torch.set_num_threads(threads)
    _, q, env = load_shared(path)
    return evaluate_shared(q, env, episodes, seed)

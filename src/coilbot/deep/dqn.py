"""DQN in PyTorch: the paper's algorithm and the improvements that make it learn.

The training loop (:func:`train`) reads top to bottom, CleanRL-style: one
config dataclass, one seeding block, then act → store → learn → sync target
→ evaluate → checkpoint.  The pieces it calls: :class:`Learner` (networks,
optimizer, loss) and :func:`update_step`; :class:`Replay` (n-step buffer,
hindsight relabelling, symmetry augmentation); :func:`resume_training`; and
:class:`RunLog`, the only writer of the run's files.  Networks come from
:mod:`coilbot.deep.networks`, the buffer from :mod:`coilbot.deep.replay`.

Variants (:data:`VARIANTS`, the CLI's ``--variant``):

* ``paper``: Mnih et al. 2013 as the paper used it: 1-step targets
  ``r + γ max_a' Q_target(s', a')``, squared error, RMSProp;
* ``double``: Double DQN targets (online argmax, target network value), Adam, Huber;
* ``dueling``: ``double`` with a dueling head;
* ``nstep``: ``double`` with 3-step returns;
* ``coilbot``: Double + dueling + 3-step returns (the default; what the
  shipped checkpoint used).

What makes Pixels-v0 learnable in minutes on one CPU core (none of it
changes the task: rewards, dynamics and success are the env's):

* the frame is high-contrast (white robot, green goal, dark board) and
  exactly the same for the same state, so 529 hidden states give 529 images;
* Double DQN, a dueling head and 3-step returns (faster value propagation
  along the ≤ 22-step paths); Adam 5e-4, Huber loss, gradient norm 10;
* the learner's γ is 0.99 (see ``gamma``); the env's rewards are the
  paper's case 1 divided by 500, which ranks policies identically;
* one update per 8 env steps for the fixed goal, per 4 for the random goal
  (``train_freq``) — the update, not the env (~50,000 frames/s), is the
  cost — and the frames enter the network as a
  channels-last view of the uint8 buffer (about 1.7× faster convolutions
  on CPU than the contiguous NCHW batches SB3 feeds its network);
* a greedy evaluation every 10,000 steps and a stop at 98 % success;
* for a random goal: symmetry augmentation (``augment``), hindsight goal
  relabelling of half of each minibatch (``her``) and a 50,000-transition
  buffer; the shipped run reached 97.5 % greedy success after 240,000 steps
  (94.8 % over 500 fresh episodes).

Checkpoints are a directory: ``model.safetensors`` (online network),
``config.json`` (the config and run metadata), and for ``--resume``
``train_state.pt`` (target network, optimizer, counters; loaded with
``weights_only=True``).  Logs: ``train.csv`` (one row per episode),
``eval.csv`` (one row per evaluation), ``run.json`` (what ran it), TensorBoard on request.  The
network of the best greedy evaluation so far is kept in ``best/``.  All of
them are written by :class:`RunLog` through :mod:`coilbot.files`
(temporary file, then rename).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from coilbot import _checks, limits
from coilbot.deep import checkpoint
from coilbot.deep.replay import HindsightEpisodes, NStep, ReplayBuffer
from coilbot.errors import BadInput
from coilbot.files import atomic_path, read_json, read_text, write_json, write_text
from coilbot.progress import Task

#: Named hyper-parameter sets layered over :class:`DQNConfig`'s defaults.
VARIANTS: dict[str, dict] = {
    "paper": {"double": False, "dueling": False, "n_step": 1, "optimizer": "rmsprop", "loss": "mse", "lr": 2.5e-4},
    "double": {"double": True, "dueling": False, "n_step": 1},
    "dueling": {"double": True, "dueling": True, "n_step": 1},
    "nstep": {"double": True, "dueling": False, "n_step": 3},
    "coilbot": {"double": True, "dueling": True, "n_step": 3},
}


#: Counts of a DQN config and the most each may be (beyond these a run cannot do anything sensible).
_BOUNDED_COUNTS = {
    "total_steps": 10**12, "n_step": 1_000, "batch_size": 65_536, "buffer_size": 10**9, "train_freq": 10**9,
    "gradient_steps": 10_000, "target_update": 10**12, "eps_steps": 10**12, "eval_every": 10**12,
    "eval_episodes": 1_000_000, "checkpoint_every": 10**12,
}
_MAX_LAYERS = 16


def _check_type(value, name: str, types, expected: str) -> None:
    if not isinstance(value, types):
        _checks.fail(name, expected, value)


@dataclass
class DQNConfig:
    """Everything a DQN run depends on (saved as ``config.json``).

    Attributes
    ----------
    env_id : str
        A registered Gymnasium id (``coilbot/Pixels-v0`` ...).
    env_kwargs : dict
        Constructor arguments of the env (JSON values).
    total_steps : int
        Environment steps of training.
    total_episodes : int or None
        Also stop after this many episodes (the paper counts its run in
        episodes: 3000); None: steps only.
    seed : int
    variant : str
        Name of the :data:`VARIANTS` entry the run started from (informative).
    double, dueling : bool
        Double-DQN targets; dueling head.
    n_step : int
        Length of the return before bootstrapping.
    gamma : float
        Discount of the learner.  0.99 rather than the MDP's 0.9: with 0.9
        the values of the 1st and 2nd best actions 20 steps from the goal
        differ by ~1e-2, below the network's approximation noise.
    lr, optimizer, loss, max_grad_norm
        ``optimizer`` in {"adam", "rmsprop"}; ``loss`` in {"huber", "mse"}.
    batch_size, buffer_size, learning_starts, train_freq, gradient_steps
        Updates happen every ``train_freq`` env steps after
        ``learning_starts``, ``gradient_steps`` minibatches each.
    target_update : int
        Env steps between hard copies of the online network into the target.
    eps_start, eps_end, eps_steps
        Linear ε-greedy schedule over the first ``eps_steps`` env steps.
    hidden : list of int
        MLP widths for vector/discrete states.
    eval_every, eval_episodes : int
        Greedy evaluation cadence and size during training.
    stop_success : float or None
        Stop early once a greedy evaluation reaches this success rate.
    checkpoint_every : int
        Env steps between checkpoints (and at the end).
    threads : int
        ``torch.set_num_threads`` (1 on a shared CPU).
    augment : bool
        Symmetry augmentation: each minibatch is mapped through one random
        board symmetry that leaves the task unchanged (the env's
        ``symmetries()``; frames rotated/flipped, actions permuted).  The
        task is not changed, only the learner sees each transition in its
        symmetric forms.
    her : float
        Fraction of each minibatch made of hindsight-relabelled 1-step
        transitions (:class:`~coilbot.deep.replay.HindsightEpisodes`;
        needs an env with ``frame_of(s, goal)`` and ``outcome(s', goal)``,
        i.e. Pixels-v0 with ``frame_stack=1``).
    """

    env_id: str = "coilbot/Pixels-v0"
    env_kwargs: dict = field(default_factory=dict)
    total_steps: int = 300_000
    total_episodes: int | None = None
    seed: int = 0
    variant: str = "coilbot"
    double: bool = True
    dueling: bool = True
    n_step: int = 3
    gamma: float = 0.99
    lr: float = 5e-4
    optimizer: str = "adam"
    loss: str = "huber"
    max_grad_norm: float = 10.0
    batch_size: int = 32
    buffer_size: int = 30_000
    learning_starts: int = 2_000
    train_freq: int = 4
    gradient_steps: int = 1
    target_update: int = 1_000
    eps_start: float = 1.0
    eps_end: float = 0.05
    eps_steps: int = 30_000
    hidden: list = field(default_factory=lambda: [64, 64])
    eval_every: int = 10_000
    eval_episodes: int = 100
    stop_success: float | None = None
    checkpoint_every: int = 50_000
    threads: int = 1
    augment: bool = False
    her: float = 0.0

    def __post_init__(self) -> None:
        # Every field is checked here, so a config that could not be saved as JSON (a NaN, a string
        # where a number belongs) or could not run (a million threads) never starts a run.
        c = "DQN config"
        _check_type(self.env_id, f"{c} env_id", str, "a Gymnasium id string")
        _check_type(self.variant, f"{c} variant", str, "a string")
        _check_type(self.env_kwargs, f"{c} env_kwargs", dict, "a JSON object of env arguments")
        try:
            json.dumps(self.env_kwargs, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise BadInput(f"{c} env_kwargs must hold JSON values with finite numbers ({exc})") from None
        for name in ("double", "dueling", "augment"):
            _check_type(getattr(self, name), f"{c} {name}", bool, "true or false")
        for name, most in _BOUNDED_COUNTS.items():
            value = _checks.positive_int(getattr(self, name), f"{c} {name}")
            if value > most:
                _checks.fail(f"{c} {name}", f"a positive integer <= {most:,}", value)
        if self.total_episodes is not None:
            _checks.positive_int(self.total_episodes, f"{c} total_episodes")
        _checks.non_negative_int(self.learning_starts, f"{c} learning_starts")
        _checks.seed(self.seed, f"{c} seed")
        limits.THREADS.check(_checks.positive_int(self.threads, f"{c} threads"), f"{c} threads")
        _checks.choice(self.optimizer, f"{c} optimizer", ("adam", "rmsprop"))
        _checks.choice(self.loss, f"{c} loss", ("huber", "mse"))
        _checks.in_range(self.gamma, f"{c} gamma (discount)", 0.0, 1.0)
        _checks.in_range(self.lr, f"{c} lr (learning rate)", 0.0, 1.0, lo_open=True)
        _checks.positive_float(self.max_grad_norm, f"{c} max_grad_norm")
        _checks.in_range(self.her, f"{c} her (hindsight fraction)", 0.0, 1.0, hi_open=True)
        _checks.probability(self.eps_start, f"{c} eps_start")
        _checks.probability(self.eps_end, f"{c} eps_end")
        if self.stop_success is not None:
            _checks.probability(self.stop_success, f"{c} stop_success")
        if not (self.eps_end <= self.eps_start):
            raise BadInput(f"need 0 <= eps_end <= eps_start <= 1, got {self.eps_end!r}, {self.eps_start!r}")
        _check_type(self.hidden, f"{c} hidden", (list, tuple), "a list of layer widths")
        if len(self.hidden) > _MAX_LAYERS:
            _checks.fail(f"{c} hidden", f"at most {_MAX_LAYERS} layers", self.hidden)
        for k, width in enumerate(self.hidden):
            limits.NETWORK_WIDTH.check(_checks.positive_int(width, f"{c} hidden[{k}]"), f"{c} hidden[{k}]")

    @classmethod
    def from_variant(cls, variant: str, **overrides) -> "DQNConfig":
        """Defaults, then the named variant, then ``overrides``."""
        if variant not in VARIANTS:
            raise BadInput(f"unknown DQN variant {variant!r}; expected one of {', '.join(VARIANTS)} (or 'lecture')")
        return cls(**{**VARIANTS[variant], "variant": variant, **overrides})

    def to_json(self) -> dict:
        """The configuration as a JSON object; :meth:`from_json` reads it back."""
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, d: dict, *, source: str = "DQN config") -> "DQNConfig":
        """A config from its JSON table (keys and types checked by :func:`coilbot.config.from_mapping`)."""
        from coilbot.config import from_mapping

        return from_mapping(cls, d, where=source)


def epsilon(step: int, cfg: DQNConfig) -> float:
    """Linear ε schedule from ``eps_start`` to ``eps_end`` over ``eps_steps`` steps."""
    frac = min(1.0, step / cfg.eps_steps)
    return cfg.eps_start + frac * (cfg.eps_end - cfg.eps_start)


def make_env(cfg: DQNConfig):
    """The (unwrapped) env of a config; BadInput unless it exists, accepts ``env_kwargs`` and has discrete actions."""
    import gymnasium as gym
    from gymnasium import spaces

    from coilbot.deep.networks import observation_kind
    from coilbot.envs import make_unwrapped

    try:
        env = make_unwrapped(cfg.env_id, **cfg.env_kwargs)
    except BadInput as exc:
        raise BadInput(f"env {cfg.env_id!r}: {exc}") from None
    except (gym.error.Error, TypeError, ValueError, KeyError, ImportError, AttributeError) as exc:
        # gymnasium's errors for unknown ids, and the constructor's own for arguments it does not take
        raise BadInput(f"cannot make env {cfg.env_id!r} with {json.dumps(cfg.env_kwargs)[:200]}: "
                       f"{type(exc).__name__}: {exc}") from None
    if not isinstance(env.action_space, spaces.Discrete):
        raise BadInput(f"DQN needs an env with discrete actions; {cfg.env_id} has {env.action_space} "
                       "(try coilbot/Pixels-v0, coilbot/Lattice-v0 or coilbot/Waypoint-v0)")
    observation_kind(env.observation_space)  # BadInput for spaces the network cannot read
    return env


def build_network(cfg: DQNConfig, env):
    """The online Q-network for ``env``'s spaces."""
    from coilbot.deep.networks import QNetwork, observation_kind

    kind, shape = observation_kind(env.observation_space)
    return QNetwork(kind, shape, int(env.action_space.n), dueling=cfg.dueling, hidden=tuple(cfg.hidden))


def apply_symmetry(batch: dict, k: int, flip: bool, perm: np.ndarray) -> dict:
    """A minibatch of (B, H, W, C) frames seen through one board symmetry (see ``PixelsEnv.symmetries``)."""
    def t(x):
        # Move whole pixels (all C channels as one opaque item): the transposing copy then moves
        # C bytes per element instead of 1, about 2.4x faster for RGB frames; same bytes out.
        x = np.ascontiguousarray(x)
        B, H, W, C = x.shape
        px = x.view(np.dtype((np.void, C * x.itemsize))).reshape(B, H, W)
        if flip:
            px = px[:, :, ::-1]
        out = np.ascontiguousarray(np.rot90(px, k, axes=(1, 2)))
        return out.view(x.dtype).reshape(B, *out.shape[1:], C)

    return {**batch, "obs": t(batch["obs"]), "next_obs": t(batch["next_obs"]), "action": perm[batch["action"]]}


def hindsight_batch(env, her: HindsightEpisodes, k: int, rng: np.random.Generator, gamma: float) -> dict | None:
    """``k`` relabelled 1-step transitions, re-rendered and scored by the env's own rule (None if none drawn)."""
    rows = her.sample(k, rng, env.off)
    if not rows:
        return None
    outc = [env.outcome(s1, g) for _, _, s1, g in rows]
    return {
        "obs": np.stack([env.frame_of(s0, g) for s0, _, _, g in rows]),
        "next_obs": np.stack([env.frame_of(s1, g) for _, _, s1, g in rows]),
        "action": np.array([a for _, a, _, _ in rows], dtype=np.int64),
        "reward": np.array([x[0] for x in outc], dtype=np.float32),
        "done": np.array([float(x[1]) for x in outc], dtype=np.float32),
        "discount": np.full(len(rows), gamma, dtype=np.float32),
    }


def td_targets(q_target_next, q_online_next, reward, done, discount, *, double: bool):
    """Bootstrapped targets ``G + discount * (1 - done) * Q_target(s', a*)``.

    ``a* = argmax Q_online(s')`` (Double DQN) or ``argmax Q_target(s')``.
    All inputs are torch tensors, ``q_*`` of shape (B, A), the rest (B,).
    """
    if double:
        a_star = q_online_next.argmax(dim=1, keepdim=True)
        v_next = q_target_next.gather(1, a_star).squeeze(1)
    else:
        v_next = q_target_next.max(dim=1).values
    return reward + discount * (1.0 - done) * v_next


# -- evaluation ----------------------------------------------------------------


def evaluate_policy(act, env, episodes: int, seed: int, batch: int = 50) -> dict:
    """Greedy roll-outs of ``act`` (batch of observations -> actions).

    Episode ``i`` is reset with seed ``seed + i``, so results do not depend
    on the batching.  Copies of ``env`` are stepped in lockstep and their
    observations stacked for one network call per step.  Progress (episodes
    finished) is reported through :mod:`coilbot.progress`.

    Returns
    -------
    dict
        ``episodes``, ``success_rate``, ``mean_steps``, ``mean_return``
        (over all episodes).
    """
    _checks.positive_int(episodes, "episodes")
    envs = [copy.deepcopy(env) for _ in range(min(batch, episodes))]
    next_ep = 0
    live: dict[int, tuple[int, float, int]] = {}  # env slot -> (episode, return, steps)
    obs = [None] * len(envs)
    results = []
    for k, e in enumerate(envs):
        obs[k], _ = e.reset(seed=seed + next_ep)
        live[k] = (next_ep, 0.0, 0)
        next_ep += 1
    task = Task("evaluation episodes", episodes)
    while live:
        slots = sorted(live)
        actions = act(np.stack([obs[k] for k in slots]))
        for k, a in zip(slots, actions):
            o, r, term, trunc, info = envs[k].step(int(a))
            ep, ret, n = live[k]
            ret, n = ret + float(r), n + 1
            obs[k] = o
            if term or trunc:
                results.append((ep, bool(info.get("is_success", False)), n, ret))
                task.advance()
                if next_ep < episodes:
                    obs[k], _ = envs[k].reset(seed=seed + next_ep)
                    live[k] = (next_ep, 0.0, 0)
                    next_ep += 1
                else:
                    del live[k]
            else:
                live[k] = (ep, ret, n)
    task.close()
    results.sort()
    succ = np.array([r[1] for r in results])
    return {
        "episodes": len(results),
        "success_rate": float(succ.mean()),
        "mean_steps": float(np.mean([r[2] for r in results])),
        "mean_return": float(np.mean([r[3] for r in results])),
    }


def greedy_actor(q):
    """Batch of raw observations -> greedy actions, for :func:`evaluate_policy`."""
    import torch

    def act(obs_batch: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            return q(torch.as_tensor(obs_batch)).argmax(dim=1).numpy()

    return act


# -- checkpoints -----------------------------------------------------------------


def save_checkpoint(out: Path, cfg: DQNConfig, q, *, meta: dict, train_state: dict | None = None) -> None:
    """Write ``model.safetensors`` + ``config.json`` (+ ``train_state.pt``) into the directory ``out``.

    Each file is atomic; a set that must agree is written into a staged directory by
    :func:`coilbot.deep.checkpoint.save`, which :class:`RunLog` does for every checkpoint.
    """
    import torch
    from safetensors.torch import save_file

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    doc = json.dumps({"config": cfg.to_json(), "meta": meta}, indent=2, allow_nan=False)  # fails before any write
    with atomic_path(out / "model.safetensors") as tmp:
        save_file({k: v.detach().contiguous() for k, v in q.state_dict().items()}, str(tmp))
    if train_state is not None:
        with atomic_path(out / "train_state.pt") as tmp:
            torch.save(train_state, tmp)
    write_text(out / "config.json", doc + "\n")


def read_config(path, what: str = "DQN config") -> tuple[DQNConfig, dict]:
    """Config and metadata of a checkpoint's ``config.json`` (or of a plain config JSON file).

    Accepts ``{"config": {...}, "meta": {...}}`` as checkpoints write it, or a bare config object.
    ``what`` names the file in messages (``"--config"`` for the option).
    """
    doc = read_json(path, what)
    if not isinstance(doc, dict):
        raise BadInput(f"{what} {path}: expected a JSON object (a DQN config, or a checkpoint's config.json), "
                       f"got {type(doc).__name__}")
    if "meta" in doc and "config" not in doc:
        raise BadInput(f"{what} {path}: has 'meta' but no 'config' object (a checkpoint's config.json holds both)")
    body, meta = doc.get("config", doc), doc.get("meta", {}) if "config" in doc else {}
    if not isinstance(body, dict) or not isinstance(meta, dict):
        raise BadInput(f"{what} {path}: 'config' and 'meta' must be JSON objects")
    try:
        return DQNConfig.from_json(body, source=f"{what} {path}"), meta
    except BadInput as exc:  # the value checks of __post_init__ do not know the file: name it
        message = str(exc)
        raise BadInput(message if str(path) in message else f"{path}: {message}") from None


def load_weights(q, model_file: Path) -> None:
    """Load ``model.safetensors`` into network ``q``; BadInput if the file is corrupt or does not fit ``q``."""
    from safetensors.torch import load_file

    try:
        weights = load_file(str(model_file))
    except Exception as exc:  # safetensors raises its own error type (and OSError, ValueError) on corrupt files
        raise BadInput(f"{model_file} is not a readable safetensors file ({type(exc).__name__}: {exc})") from None
    try:
        q.load_state_dict(weights)
    except (RuntimeError, KeyError, ValueError, TypeError) as exc:
        first = str(exc).strip().splitlines()
        detail = " ".join(line.strip() for line in first[:3])
        raise BadInput(f"{model_file} does not match the network its config.json describes: {detail[:300]}") from None


def load_checkpoint(path) -> tuple[DQNConfig, object, dict]:
    """Config, online network (eval mode) and metadata of a checkpoint (see :mod:`coilbot.deep.checkpoint`)."""
    path = checkpoint.resolve(path)
    cfg_file, model_file = path / "config.json", path / "model.safetensors"
    if not cfg_file.is_file() or not model_file.is_file():
        raise BadInput(f"{path} is not a DQN checkpoint (expected config.json and model.safetensors in it)")
    cfg, meta = read_config(cfg_file)
    env = make_env(cfg)
    q = build_network(cfg, env)
    load_weights(q, model_file)
    q.eval()
    return cfg, q, meta


def evaluate_checkpoint(path, *, episodes: int = 500, seed: int = 10_000, threads: int = 1) -> dict:
    """Greedy success rate, mean steps and return of a checkpoint on its own env."""
    import torch

    _checks.positive_int(episodes, "episodes")
    _checks.seed(seed, "seed")
    torch.set_num_threads(limits.THREADS.check(_checks.positive_int(threads, "threads"), "threads"))
    cfg, q, _ = load_checkpoint(path)
    return evaluate_policy(greedy_actor(q), make_env(cfg), episodes, seed)


# -- training ------------------------------------------------------------------------


@dataclass(frozen=True)
class Learner:
    """What an update changes: the online network, its target copy, the optimizer and the loss.

    Built with :meth:`build`; :func:`update_step` takes one gradient step,
    :func:`training_state` / :func:`resume_training` save and restore it.
    """

    q: object
    target: object
    optimizer: object
    loss_fn: object
    double: bool
    max_grad_norm: float

    @classmethod
    def build(cls, cfg: DQNConfig, env) -> "Learner":
        """A fresh learner for ``env``'s spaces (draws the initial weights from torch's seeded RNG)."""
        import torch

        q = build_network(cfg, env)
        target = copy.deepcopy(q)
        for p in target.parameters():
            p.requires_grad_(False)
        if cfg.optimizer == "adam":
            # fused: one kernel for the whole update, ~15 % off a Pixels-v0 training step on CPU.
            opt = torch.optim.Adam(q.parameters(), lr=cfg.lr, eps=1.5e-4, fused=True)
        else:
            opt = torch.optim.RMSprop(q.parameters(), lr=cfg.lr, alpha=0.95, eps=0.01)
        loss_fn = torch.nn.functional.smooth_l1_loss if cfg.loss == "huber" else torch.nn.functional.mse_loss
        return cls(q, target, opt, loss_fn, cfg.double, cfg.max_grad_norm)

    def act(self, obs) -> int:
        """The greedy action of the online network for one observation."""
        import torch

        with torch.inference_mode():
            return int(self.q(torch.as_tensor(obs).unsqueeze(0)).argmax(dim=1)[0])

    def sync_target(self) -> None:
        """Hard copy of the online network into the target network."""
        self.target.load_state_dict(self.q.state_dict())


def update_step(learner: Learner, batch: dict) -> float:
    """One gradient step on a minibatch (dict of arrays, see :meth:`ReplayBuffer.sample`); returns the loss.

    ``loss(Q(o_tm1, a_tm1), G + discount * (1 - done) * Q_target(o_t, a*))``
    with :func:`td_targets`, gradients clipped to ``max_grad_norm``.
    """
    import torch

    B = len(batch["action"])
    q = learner.q
    with torch.no_grad():
        x_t = q.scale(torch.as_tensor(batch["next_obs"]))  # scaled once, for both networks
        q_t_target = learner.target.from_scaled(x_t)
    if learner.double:
        # One online pass over [o_tm1; o_t]: the o_t half picks a*, the o_tm1 half is trained.
        both = q.from_scaled(torch.cat([q.scale(torch.as_tensor(batch["obs"])), x_t]))
        q_tm1, q_t_online = both[:B], both[B:].detach()
    else:
        q_tm1, q_t_online = q(torch.as_tensor(batch["obs"])), None
    y = td_targets(
        q_t_target, q_t_online, torch.as_tensor(batch["reward"]), torch.as_tensor(batch["done"]),
        torch.as_tensor(batch["discount"]), double=learner.double,
    )
    q_a = q_tm1.gather(1, torch.as_tensor(batch["action"])[:, None]).squeeze(1)
    loss = learner.loss_fn(q_a, y)
    learner.optimizer.zero_grad(set_to_none=True)
    loss.backward()
    clip_gradients(q.parameters(), learner.max_grad_norm)
    learner.optimizer.step()
    return loss.item()


def clip_gradients(parameters, max_norm: float) -> None:
    """``torch.nn.utils.clip_grad_norm_``, bit for bit, without its multiply by exactly 1.0 when not clipping.

    The global norm is the same computation (``get_total_norm``); gradients are scaled only when the
    coefficient ``max_norm / (norm + 1e-6)`` is below 1, which is when torch's clamped coefficient
    differs from 1.  Otherwise the multiply is skipped: it would leave every gradient unchanged but
    costs a read and a write of all of them (4.7 MB for the paper network) on each update.
    """
    import torch

    params = [p for p in parameters if p.grad is not None]
    total = torch.nn.utils.get_total_norm([p.grad for p in params])
    coef = float(max_norm) / (total + 1e-6)  # torch's own float32 expression, so the test below is its clamp's
    if not bool(coef >= 1.0):  # (a NaN norm scales, as torch does)
        torch.nn.utils.clip_grads_with_norm_(params, max_norm, total)


def training_state(learner: Learner, rng: np.random.Generator, *, step: int, episode: int, wall_s: float,
                   best_success: float) -> dict:
    """What ``train_state.pt`` holds: both networks, the optimizer, the counters, the best score and the RNG state."""
    return {
        "q": learner.q.state_dict(), "target": learner.target.state_dict(),
        "optimizer": learner.optimizer.state_dict(),
        "step": step, "episode": episode, "wall_s": wall_s, "best_success": best_success,
        "rng": json.dumps(rng.bit_generator.state),
    }


def resume_training(out: Path, learner: Learner, rng: np.random.Generator) -> dict:
    """Restore ``learner`` and ``rng`` from the current checkpoint of ``out``; return its counters.

    The inverse of :func:`training_state`: returns ``{"step", "episode", "wall_s", "best_success"}``
    (``best_success`` -1 for checkpoints of earlier versions, which did not keep it).  The replay
    buffer is not saved: it refills for ``learning_starts`` steps before updates resume.  Every
    way the state file can be wrong (missing, corrupt, for another network) is one BadInput.
    """
    import torch

    state_file = checkpoint.resolve(out) / "train_state.pt"
    if not state_file.is_file():
        raise BadInput(f"--resume needs {state_file}; train without --resume first")
    try:
        st = torch.load(state_file, weights_only=True)
    except Exception as exc:  # torch.load raises many types on a corrupt or foreign file
        raise BadInput(f"{state_file} is not a readable train state ({type(exc).__name__}: {str(exc)[:200]})") from None
    keys = ("q", "target", "optimizer", "step", "episode", "wall_s", "rng")
    if not isinstance(st, dict) or any(k not in st for k in keys):
        raise BadInput(f"{state_file} is not a train state: it needs the keys {', '.join(keys)}")
    try:
        learner.q.load_state_dict(st["q"])
        learner.target.load_state_dict(st["target"])
        learner.optimizer.load_state_dict(st["optimizer"])
        rng.bit_generator.state = json.loads(st["rng"])
        counters = {"step": _checks.non_negative_int(st["step"], "step"),
                    "episode": _checks.non_negative_int(st["episode"], "episode"),
                    "wall_s": _checks.non_negative_float(st["wall_s"], "wall_s"),
                    "best_success": _checks.in_range(st.get("best_success", -1.0), "best_success", -1.0, 1.0)}
    except (RuntimeError, KeyError, ValueError, TypeError, IndexError) as exc:
        detail = " ".join(str(exc).split())[:300]
        raise BadInput(f"{state_file} does not fit this run's networks and optimizer: {detail}") from None
    return counters


@dataclass(frozen=True)
class Replay:
    """Where minibatches come from: n-step transitions in a replay buffer, hindsight episodes, board symmetries.

    ``her`` is None unless ``cfg.her > 0``; ``symmetries`` is None unless
    ``cfg.augment`` (then the env's ``symmetries()`` list).
    """

    buffer: ReplayBuffer
    nstep: NStep
    her: HindsightEpisodes | None
    symmetries: list | None
    batch_size: int
    n_her: int
    gamma: float

    @classmethod
    def build(cls, cfg: DQNConfig, env) -> "Replay":
        """An empty replay for ``env``; refuses ``augment`` / ``her`` on an env that cannot support them."""
        space = env.observation_space
        obs_shape = () if space.shape is None or space.shape == () else space.shape
        buffer = ReplayBuffer(cfg.buffer_size, obs_shape, np.int64 if not obs_shape else space.dtype)
        symmetries = env.symmetries() if cfg.augment and hasattr(env, "symmetries") else None
        if cfg.augment and symmetries is None:
            raise BadInput(f"augment=True needs an env with symmetries() (coilbot/Pixels-v0), got {cfg.env_id}")
        her = None
        if cfg.her > 0:
            if not (hasattr(env, "frame_of") and hasattr(env, "outcome")) or getattr(env, "frame_stack", 1) != 1:
                raise BadInput("her > 0 needs a goal env with frame_of/outcome and frame_stack=1 (coilbot/Pixels-v0), "
                               f"got {cfg.env_id}")
            her = HindsightEpisodes(cfg.buffer_size)
        return cls(buffer, NStep(cfg.n_step, cfg.gamma), her, symmetries, cfg.batch_size,
                   int(round(cfg.her * cfg.batch_size)), cfg.gamma)

    def store(self, obs, action: int, reward: float, next_obs, terminated: bool, truncated: bool) -> None:
        """Add one env step; the n-step returns it completes enter the buffer."""
        for tr in self.nstep.push(obs, action, reward, next_obs, terminated, truncated):
            self.buffer.add(*tr)

    def end_episode(self, states: list, actions: list) -> None:
        """Keep a finished episode's states and actions for hindsight relabelling (if ``her``)."""
        if self.her is not None:
            self.her.add(states, actions)

    def sample(self, env, rng: np.random.Generator) -> dict:
        """One minibatch: replayed rows, ``n_her`` of them relabelled with hindsight goals, one random symmetry."""
        use_her = self.her is not None and self.her.size > 0 and self.n_her > 0
        h = hindsight_batch(env, self.her, self.n_her, rng, self.gamma) if use_her else None
        b = self.buffer.sample(self.batch_size - (0 if h is None else len(h["action"])), rng)
        if h is not None:
            b = {key: np.concatenate([b[key], h[key]]) for key in b}
        if self.symmetries is not None:
            b = apply_symmetry(b, *self.symmetries[int(rng.integers(len(self.symmetries)))])
        return b


@dataclass
class _Episode:
    """The episode under way: states visited (for hindsight), actions taken, return so far."""

    states: list
    actions: list = field(default_factory=list)
    ret: float = 0.0

    def add(self, state: int, action: int, reward: float) -> None:
        self.states.append(state)
        self.actions.append(action)
        self.ret += reward


def _hidden_state(env) -> int:
    """The env's discrete hidden state (Pixels-v0's lattice index ``env.s``), for hindsight relabelling."""
    return int(getattr(env, "s", 0))


def evaluate_greedy(q, env, episodes: int, seed: int) -> dict:
    """:func:`evaluate_policy` of the greedy policy of a network being trained (eval mode during the roll-outs)."""
    q.eval()
    result = evaluate_policy(greedy_actor(q), env, episodes, seed=seed)
    q.train()
    return result


def _write_csv(path: Path, header: list[str], rows: list[list]) -> None:
    lines = [",".join(header)] + [",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in r) for r in rows]
    write_text(path, "\n".join(lines) + "\n")


def _read_csv(path: Path, header: list[str]) -> list[list]:
    """Rows of a log written by :func:`_write_csv`; BadInput if it is not one (wrong header, a bad number)."""
    if not path.is_file():
        return []
    lines = read_text(path, "training log").splitlines()
    if not lines or lines[0].split(",") != header:
        raise BadInput(f"training log {path} must start with the header {','.join(header)}")
    out = []
    for k, line in enumerate(lines[1:], start=2):
        try:
            row = [float(x) if ("." in x or "e" in x or "n" in x) else int(x) for x in line.split(",")]
        except ValueError:
            row = []
        if len(row) != len(header):
            raise BadInput(f"training log {path}, line {k}: expected {len(header)} numbers, got {line[:80]!r}")
        out.append(row)
    return out


TRAIN_HEADER = ["step", "episode", "return", "length", "success"]
EVAL_HEADER = ["step", "episodes", "success_rate", "mean_steps", "mean_return", "wall_s"]
#: The live logs in a run directory, also saved in every checkpoint.
LOGS = ("train.csv", "eval.csv")


def _tensorboard(out: Path):
    """A TensorBoard ``SummaryWriter`` on ``out/tb``; BadInput naming the package when it is not installed."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:  # TensorBoard is optional: CSV logs are always written
        raise BadInput("TensorBoard logging needs the tensorboard package: pip install tensorboard") from None
    return SummaryWriter(str(out / "tb"))


def _record_session(out: Path, record: dict | None, resume: bool) -> None:
    """Append this session's run record (:func:`coilbot.runinfo.run_record`) to ``run.json``."""
    if record is None:
        return
    path = out / "run.json"
    sessions = []
    if resume and path.is_file():
        try:  # through read_json: a FIFO or a huge file in its place is refused, not read
            sessions = read_json(path, "run record").get("sessions", [])
        except (BadInput, AttributeError):
            sessions = []
        if not isinstance(sessions, list):
            sessions = []  # an unreadable record is replaced, not fatal
    write_json(path, {"sessions": sessions + [record]})


def _best_score(best_dir: Path) -> float:
    """Greedy success of the network in ``best/`` (-1 when there is none or it cannot be read)."""
    try:
        cur = checkpoint.current(best_dir) if best_dir.is_dir() else None
        if cur is None:
            return -1.0
        _, meta = read_config(cur / "config.json")
        return _checks.probability(meta["final_eval"]["success_rate"], "success_rate")
    except (BadInput, KeyError, TypeError):
        return -1.0


class RunLog:
    """The record of one training run: every file it writes under ``out``, and its progress.

    ``train`` writes nothing itself; everything goes through :mod:`coilbot.files`:

    * the checkpoint (:meth:`checkpoint`, every ``checkpoint_every`` steps and at the end): one
      directory ``ckpt-<step>/`` holding ``model.safetensors``, ``config.json``, ``train_state.pt``,
      ``train.csv`` and ``eval.csv``, all at the same step, switched in whole by the pointer file
      ``checkpoint`` (:mod:`coilbot.deep.checkpoint`);
    * the live logs ``train.csv`` (one row per episode, :data:`TRAIN_HEADER`) and ``eval.csv``
      (one row per greedy evaluation, :data:`EVAL_HEADER`) in ``out``, rewritten after each
      evaluation and checkpoint;
    * ``best/``: the network of the best greedy evaluation so far (ties: the later one), a
      checkpoint set of its own (``model.safetensors`` + ``config.json``).  The best score is
      kept in the train state, so a resumed run never lets a worse network replace it;
    * ``tb/``: TensorBoard scalars with ``tensorboard=True`` (train/return,
      train/success, train/loss every 1000 steps, eval/success_rate);
    * ``run.json``: one record per session (``record``: version, git
      commit, command line, seeds, mode), a resumed run appending its own.

    A resumed run starts from the logs saved in its checkpoint, cut back to the resumed step
    (rows a killed session wrote after its last checkpoint are dropped, so no step repeats),
    and rewrites the live logs from them.  Use as a context manager: leaving it closes
    TensorBoard and the bar.
    """

    def __init__(self, out, cfg: DQNConfig, *, resume: bool, step: int, wall_s: float, progress: bool,
                 best_success: float = -1.0, record: dict | None = None, tensorboard: bool = False):
        self.out, self.cfg = Path(out), cfg
        self.out.mkdir(parents=True, exist_ok=True)
        self.train_rows: list[list] = []
        self.eval_rows: list[list] = []
        if resume:  # the saved logs are read (and checked) before anything in the run is written
            saved = checkpoint.resolve(self.out)
            self.train_rows = [r for r in _read_csv(saved / "train.csv", TRAIN_HEADER) if r[0] <= step]
            self.eval_rows = [r for r in _read_csv(saved / "eval.csv", EVAL_HEADER) if r[0] <= step]
            self._write_logs()
        _record_session(self.out, record, resume)
        self.recent: list[int] = []  # success of the last 100 episodes, for the bar
        self.best_success = max(best_success, _best_score(self.out / "best")) if resume else -1.0
        self.wall0 = wall_s
        self.writer = _tensorboard(self.out) if tensorboard else None
        self.bar = _Progress(cfg.total_steps, step, enabled=progress)
        self.t0 = time.perf_counter()

    def __enter__(self) -> "RunLog":
        return self

    def __exit__(self, *exc) -> None:
        self.bar.close()
        if self.writer is not None:
            self.writer.close()

    def elapsed_s(self) -> float:
        """Wall seconds of this session."""
        return time.perf_counter() - self.t0

    def wall_s(self) -> float:
        """Wall seconds of the whole run, earlier sessions included."""
        return self.wall0 + self.elapsed_s()

    def _write_logs(self, directory: Path | None = None) -> None:
        d = self.out if directory is None else directory
        _write_csv(d / "train.csv", TRAIN_HEADER, self.train_rows)
        _write_csv(d / "eval.csv", EVAL_HEADER, self.eval_rows)

    def episode(self, step: int, episode: int, ep: _Episode, success: int) -> None:
        """Record a finished episode (a ``train.csv`` row)."""
        self.train_rows.append([step, episode, ep.ret, len(ep.actions), success])
        self.recent = (self.recent + [success])[-100:]
        if self.writer is not None:
            self.writer.add_scalar("train/return", ep.ret, step)
            self.writer.add_scalar("train/success", success, step)

    def loss(self, step: int, loss: float) -> None:
        """Record the loss of the last update (TensorBoard, every 1000 steps)."""
        if self.writer is not None and step % 1000 == 0:
            self.writer.add_scalar("train/loss", loss, step)

    def evaluation(self, step: int, episode: int, result: dict, q) -> None:
        """Record a greedy evaluation (``eval.csv``); keep ``q`` in ``best/`` if it is the best so far."""
        wall = self.wall_s()
        self.eval_rows.append([step, result["episodes"], result["success_rate"], result["mean_steps"],
                               result["mean_return"], wall])
        if self.writer is not None:
            self.writer.add_scalar("eval/success_rate", result["success_rate"], step)
        self.bar.note(f"eval {result['success_rate']:.0%}")
        _write_csv(self.out / "eval.csv", EVAL_HEADER, self.eval_rows)
        if result["success_rate"] >= self.best_success:
            self.best_success = result["success_rate"]
            meta = {"step": step, "episode": episode, "wall_s": wall, "final_eval": result}
            checkpoint.save(self.out / "best", lambda d: save_checkpoint(d, self.cfg, q, meta=meta))

    def checkpoint(self, learner: Learner, rng: np.random.Generator, step: int, episode: int, final_eval) -> None:
        """Write the checkpoint of ``step`` (weights, config, train state and both logs) as one set."""
        wall = self.wall_s()
        meta = {"step": step, "episode": episode, "wall_s": wall, "final_eval": final_eval}
        state = training_state(learner, rng, step=step, episode=episode, wall_s=wall, best_success=self.best_success)

        def write(d: Path) -> None:
            save_checkpoint(d, self.cfg, learner.q, meta=meta, train_state=state)
            self._write_logs(d)

        checkpoint.save(self.out, write, step=step)
        self._write_logs()

    def progress(self, step: int) -> None:
        """Advance the progress bar (rolling success of the last 100 episodes)."""
        self.bar.update(step, np.mean(self.recent) if self.recent else 0.0)


def _start_run(out: Path, learner: Learner, rng: np.random.Generator, resume: bool) -> dict:
    """Prepare ``out`` for a session; return the counters it starts from (:func:`resume_training`'s).

    Removes what a killed session left (:func:`coilbot.deep.checkpoint.clean`); a fresh run also
    removes an earlier run's checkpoints, a resumed one restores the current checkpoint and checks
    that its config and train state are at the same step.
    """
    checkpoint.check_run_dir(out, resume=resume, logs=LOGS)
    checkpoint.clean(out, LOGS)
    checkpoint.clean(out / "best")
    if not resume:
        checkpoint.reset(out)
        checkpoint.reset(out / "best")
        return {"step": 0, "episode": 0, "wall_s": 0.0, "best_success": -1.0}
    counters = resume_training(out, learner, rng)
    saved = checkpoint.resolve(out)
    if (saved / "config.json").is_file():
        _, meta = read_config(saved / "config.json")
        if meta.get("step") != counters["step"]:
            raise BadInput(f"checkpoint {saved} is inconsistent: config.json is at step {meta.get('step')}, "
                           f"train_state.pt at step {counters['step']}")
    return counters


def evaluate_and_checkpoint(log: RunLog, learner: Learner, rng: np.random.Generator, step: int, episode: int,
                            last_eval: dict | None, evaluate, *, due: bool = False) -> tuple[dict | None, float, bool]:
    """The evaluate / checkpoint step that ends each step of a training loop (:func:`train`'s, the shared DQN's).

    Every ``eval_every`` steps, at ``total_steps`` and when ``due``: a greedy
    evaluation, logged (and kept in ``best/`` when best) by ``log``; one that
    reaches ``stop_success`` ends training before the checkpoint.  Every
    ``checkpoint_every`` steps: a checkpoint.

    Parameters
    ----------
    log : RunLog
        The session's log (its ``cfg`` gives the schedule).
    learner : Learner
    rng : numpy.random.Generator
        The training generator (its state goes into the checkpoint).
    step, episode : int
        Counters after this step.
    last_eval : dict or None
        The latest evaluation so far.
    evaluate : callable
        ``evaluate(seed=...) -> dict`` with ``success_rate``: greedy roll-outs of ``learner.q``.
    due : bool
        Evaluate now whatever the step (the last episode has ended).

    Returns
    -------
    last_eval : dict or None
        The latest evaluation, this step's if there was one.
    seconds : float
        Wall time of this step's evaluation, s (0 without one).
    at_target : bool
        Whether this step's evaluation reached ``stop_success`` (training ends).
    """
    cfg = log.cfg
    seconds = 0.0
    if step % cfg.eval_every == 0 or step == cfg.total_steps or due:
        te = time.perf_counter()
        last_eval = evaluate(seed=1_000_000 + step)
        seconds = time.perf_counter() - te
        log.evaluation(step, episode, last_eval, learner.q)
        if cfg.stop_success is not None and last_eval["success_rate"] >= cfg.stop_success:
            return last_eval, seconds, True
    if step % cfg.checkpoint_every == 0:
        log.checkpoint(learner, rng, step, episode, last_eval)
    return last_eval, seconds, False


def train(cfg: DQNConfig, out, *, resume: bool = False, progress: bool = True, record: dict | None = None,
          tensorboard: bool = False) -> dict:
    """Train a DQN; write checkpoints and logs under ``out`` (see :class:`RunLog`).

    ``resume`` continues from the current checkpoint in ``out`` (:func:`resume_training`);
    ``progress`` reports the steps and the rolling success rate through
    :mod:`coilbot.progress` (shown by the CLI; nothing is printed here);
    ``record`` goes to ``run.json`` and ``tensorboard`` adds ``tb/`` (see :class:`RunLog`).

    Returns
    -------
    dict
        ``steps``, ``episodes``, ``wall_s``, ``steps_per_s`` (training steps per second of
        wall time, evaluation time excluded), ``eval_s``, ``final_eval`` (the last greedy
        evaluation) and ``first_step_at_target`` (first evaluation step reaching
        ``stop_success``, or None).
    """
    import torch

    # -- seeding block ------------------------------------------------------
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(cfg.seed)
    env, eval_env = make_env(cfg), make_env(cfg)
    env.action_space.seed(cfg.seed)

    out = Path(out)
    learner = Learner.build(cfg, env)
    replay = Replay.build(cfg, env)
    counters = _start_run(out, learner, rng, resume)
    step, episode, wall0 = counters["step"], counters["episode"], counters["wall_s"]
    n_actions = int(env.action_space.n)
    start_step, last_eval, first_at_target, eval_s = step, None, None, 0.0
    obs, info = env.reset(seed=cfg.seed + episode)
    ep = _Episode([_hidden_state(env)])
    evaluate = partial(evaluate_greedy, learner.q, eval_env, cfg.eval_episodes)
    with RunLog(out, cfg, resume=resume, step=step, wall_s=wall0, progress=progress,
                best_success=counters["best_success"], record=record, tensorboard=tensorboard) as log:
        episodes_done = False
        while step < cfg.total_steps and not episodes_done:
            # -- act ----------------------------------------------------------
            if rng.random() < epsilon(step, cfg):
                action = int(rng.integers(n_actions))
            else:
                action = learner.act(obs)
            next_obs, reward, terminated, truncated, info = env.step(action)
            step += 1
            ep.add(_hidden_state(env), action, float(reward))
            # -- store --------------------------------------------------------
            replay.store(obs, action, float(reward), next_obs, terminated, truncated)
            obs = next_obs
            if terminated or truncated:
                episode += 1
                log.episode(step, episode, ep, success=int(bool(info.get("is_success", False))))
                replay.end_episode(ep.states, ep.actions)
                obs, info = env.reset(seed=cfg.seed + episode)
                ep = _Episode([_hidden_state(env)])
                episodes_done = cfg.total_episodes is not None and episode >= cfg.total_episodes
            # -- learn --------------------------------------------------------
            if step >= start_step + cfg.learning_starts and step % cfg.train_freq == 0:
                for _ in range(cfg.gradient_steps):
                    loss = update_step(learner, replay.sample(env, rng))
                log.loss(step, loss)
            # -- sync target --------------------------------------------------
            if step % cfg.target_update == 0:
                learner.sync_target()
            # -- evaluate / checkpoint ----------------------------------------
            last_eval, spent, at_target = evaluate_and_checkpoint(log, learner, rng, step, episode, last_eval,
                                                                  evaluate, due=episodes_done)
            eval_s += spent
            if at_target:
                first_at_target = step
                break
            log.progress(step)
        log.checkpoint(learner, rng, step, episode, last_eval)
        elapsed = log.elapsed_s()
    return {"steps": step, "episodes": episode, "wall_s": wall0 + elapsed,
            "steps_per_s": (step - start_step) / (elapsed - eval_s) if elapsed > eval_s else 0.0,
            "eval_s": eval_s, "final_eval": last_eval, "first_step_at_target": first_at_target}


class _Progress:
    """Training progress (steps, rolling success) as a :class:`coilbot.progress.Task`, or nothing."""

    def __init__(self, total: int, done: int, *, enabled: bool):
        self.task = Task("DQN training steps", total) if enabled else None
        self._last = done
        self._note = ""
        if self.task is not None:
            self.task.update(done)

    def update(self, step: int, success: float) -> None:
        if self.task is not None and step - self._last >= 500:
            self.task.update(step, note=f"success {success:.0%} {self._note}".strip())
            self._last = step

    def note(self, text: str) -> None:
        self._note = text

    def close(self) -> None:
        if self.task is not None:
            self.task.close()
